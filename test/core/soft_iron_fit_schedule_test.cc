// The soft-iron stage's fit schedule (compassd/soft_iron_calibrator.h,
// compassd/soft_iron_fit_executor.h): a fit is due on a sample and applied
// on the first sample kFitDelayS later whichever executor computes it, so the
// numbers do not depend on where (or how fast) the fit runs; a result that
// is not ready then is applied at the first sample after it is, and counted.
#include <cstdint>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "compassd/soft_iron_calibrator.h"
#include "soft_iron_test_stage.h"

namespace compassd {
namespace {

using testing::MakeLearningSoftIronStage;
using testing::SoftIronTumbleSamples;

// Feeds samples (at 100 Hz) from the first on until a fit falls due;
// returns the index of the next sample to feed.
int FeedUntilFitInFlight(SoftIronCalibrator& stage, const std::vector<Eigen::Vector3d>& samples) {
  int i = 0;
  for (; i < static_cast<int>(samples.size()) && !stage.fit_in_flight(); ++i)
    stage.AddSample(0.01 * i, samples[i]);
  return i;
}

// Computes the fit in Submit() but hands it out only once `release` is set
// (or at once when `hold` is false): a thread that is fast, or late.
class HeldExecutor final : public SoftIronFitExecutor {
 public:
  bool Submit(const SoftIronFitJob& job) noexcept override {
    if (busy_) return false;
    result_ = job.Run();
    busy_ = true;
    ++submitted;
    return true;
  }
  bool TryTake(EllipsoidFitResult* result, double* cpu_ns) noexcept override {
    if (!busy_ || (hold && !release)) return false;
    *result = result_;
    *cpu_ns = 1000.0;
    busy_ = false;
    release = false;
    return true;
  }
  bool hold = false;
  bool release = false;
  int submitted = 0;

 private:
  bool busy_ = false;
  EllipsoidFitResult result_;
};

void ExpectSameEstimate(const CalibrationEstimate& a, const CalibrationEstimate& b, int i) {
  ASSERT_EQ(a.offset_uT, b.offset_uT) << "sample " << i;
  ASSERT_EQ(a.field_uT, b.field_uT) << "sample " << i;
  ASSERT_EQ(a.soft_iron_correction, b.soft_iron_correction) << "sample " << i;
  ASSERT_EQ(a.state, b.state) << "sample " << i;
  ASSERT_EQ(a.soft_iron_coverage, b.soft_iron_coverage) << "sample " << i;
}

// Inline: the fit that falls due on sample k (fit_in_flight() turns true)
// is applied on the first sample at least kFitDelayS later (5 samples at
// 100 Hz), not before.
TEST(SoftIronFitScheduleTest, InlineFitAppliesAFixedDelayAfterItIsDue) {
  const std::vector<Eigen::Vector3d> samples = SoftIronTumbleSamples(6000);
  auto stage = MakeLearningSoftIronStage();
  int due = -1, checked = 0;
  for (int i = 0; i < static_cast<int>(samples.size()); ++i) {
    const uint64_t fits_before = stage->soft_iron_fits();
    const bool was_in_flight = stage->fit_in_flight();
    stage->AddSample(0.01 * i, samples[i]);
    if (!was_in_flight && stage->fit_in_flight()) due = i;
    if (stage->soft_iron_fits() != fits_before) {
      ASSERT_GE(due, 0);
      EXPECT_GE(0.01 * i - 0.01 * due, SoftIronCalibrator::kFitDelayS) << "sample " << i;
      EXPECT_LT(0.01 * (i - 1) - 0.01 * due, SoftIronCalibrator::kFitDelayS) << "sample " << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 5);
  EXPECT_TRUE(stage->estimate().soft_iron_adopted);
  EXPECT_EQ(stage->soft_iron_late_fits(), 0u);
}

// An executor that delivers in time gives bit-identical estimates to the
// inline fit on every sample.
TEST(SoftIronFitScheduleTest, ExecutorInTimeGivesTheInlineNumbers) {
  const std::vector<Eigen::Vector3d> samples = SoftIronTumbleSamples(6000);
  auto inline_stage = MakeLearningSoftIronStage();
  auto executed = MakeLearningSoftIronStage();
  auto executor = std::make_unique<HeldExecutor>();
  HeldExecutor* held = executor.get();
  executed->set_fit_executor(std::move(executor));
  for (int i = 0; i < static_cast<int>(samples.size()); ++i) {
    inline_stage->AddSample(0.01 * i, samples[i]);
    executed->AddSample(0.01 * i, samples[i]);
    ExpectSameEstimate(inline_stage->estimate(), executed->estimate(), i);
  }
  EXPECT_GT(held->submitted, 5);
  EXPECT_EQ(executed->soft_iron_fits(), inline_stage->soft_iron_fits());
  EXPECT_EQ(executed->soft_iron_adoptions(), inline_stage->soft_iron_adoptions());
  EXPECT_GT(executed->soft_iron_adoptions(), 0u);
  EXPECT_EQ(executed->soft_iron_late_fits(), 0u);
}

// A result not ready at its apply count is applied at the first sample
// after it is, and counted once as late.
TEST(SoftIronFitScheduleTest, LateResultIsAppliedWhenReadyAndCounted) {
  const std::vector<Eigen::Vector3d> samples = SoftIronTumbleSamples(6000);
  auto stage = MakeLearningSoftIronStage();
  auto executor = std::make_unique<HeldExecutor>();
  HeldExecutor* held = executor.get();
  held->hold = true;
  stage->set_fit_executor(std::move(executor));
  int i = 0, due = -1;
  for (; i < static_cast<int>(samples.size()) && due < 0; ++i) {
    stage->AddSample(0.01 * i, samples[i]);
    if (stage->fit_in_flight()) due = i;
  }
  ASSERT_GE(due, 0);
  // 3 × the delay: still in flight, late once, nothing applied.
  for (; 0.01 * i <= 0.01 * due + 3 * SoftIronCalibrator::kFitDelayS; ++i)
    stage->AddSample(0.01 * i, samples[i]);
  EXPECT_TRUE(stage->fit_in_flight());
  EXPECT_EQ(stage->soft_iron_late_fits(), 1u);
  EXPECT_EQ(stage->soft_iron_fits(), 0u);
  EXPECT_EQ(held->submitted, 1);  // no second fit while one is in flight
  held->release = true;
  stage->AddSample(0.01 * i, samples[i]);
  ++i;
  EXPECT_FALSE(stage->fit_in_flight());
  EXPECT_EQ(stage->soft_iron_fits(), 1u);
  EXPECT_EQ(stage->soft_iron_late_fits(), 1u);
}

// Timestamps that stop advancing: the cap applies the fit
// kFitMaxDelaySamples samples after it fell due.
TEST(SoftIronFitScheduleTest, StalledClockAppliesAtTheSampleCap) {
  const std::vector<Eigen::Vector3d> samples = SoftIronTumbleSamples(6000);
  auto stage = MakeLearningSoftIronStage();
  int i = FeedUntilFitInFlight(*stage, samples);
  ASSERT_TRUE(stage->fit_in_flight());
  const double stalled_s = 0.01 * (i - 1);
  for (int k = 1; k < SoftIronCalibrator::kFitMaxDelaySamples; ++k)
    stage->AddSample(stalled_s, samples[static_cast<size_t>(i + k) % samples.size()]);
  EXPECT_TRUE(stage->fit_in_flight());
  EXPECT_EQ(stage->soft_iron_fits(), 0u);
  stage->AddSample(stalled_s, samples[static_cast<size_t>(i) % samples.size()]);
  EXPECT_EQ(stage->soft_iron_fits(), 1u);
}

// Reset() while a fit is in flight drops its result: it was of the samples
// Reset forgot.
TEST(SoftIronFitScheduleTest, ResetDropsTheFitInFlight) {
  const std::vector<Eigen::Vector3d> samples = SoftIronTumbleSamples(6000);
  auto stage = MakeLearningSoftIronStage();
  int i = FeedUntilFitInFlight(*stage, samples);
  ASSERT_TRUE(stage->fit_in_flight());
  stage->Reset();
  for (int k = 0; k <= 2 * SoftIronCalibrator::kFitDelayS / 0.01; ++k, ++i)
    stage->AddSample(0.01 * i, samples[i]);
  EXPECT_FALSE(stage->fit_in_flight());
  EXPECT_EQ(stage->soft_iron_fits(), 0u);
  EXPECT_FALSE(stage->estimate().soft_iron_adopted);
}

}  // namespace
}  // namespace compassd
