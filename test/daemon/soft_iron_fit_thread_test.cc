// The daemon's soft-iron fit thread (daemon/soft_iron_fit_thread.h): the
// stage with its fits on the thread gives the inline stage's numbers on
// every sample when the thread delivers in time, and neither the handoff
// nor the thread allocates while samples are fed.
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "../core/soft_iron_test_stage.h"
#include "compassd/soft_iron_calibrator.h"
#include "counting_allocator.h"
#include "daemon/soft_iron_fit_thread.h"

namespace compassd {
namespace {

TEST(SoftIronFitThreadTest, ThreadedStageMatchesInlineAndAllocatesNothing) {
  const std::vector<Eigen::Vector3d> samples = testing::SoftIronTumbleSamples(8000);
  auto inline_stage = testing::MakeLearningSoftIronStage();
  auto threaded = testing::MakeLearningSoftIronStage();
  auto thread = std::make_unique<SoftIronFitThread>();
  const SoftIronFitThread* fit_thread = thread.get();
  threaded->set_fit_executor(std::move(thread));
  uint64_t submitted = 0;
  uint64_t allocations = 0;
  for (int i = 0; i < static_cast<int>(samples.size()); ++i) {
    inline_stage->AddSample(0.01 * i, samples[i]);
    const bool was_in_flight = threaded->fit_in_flight();
    const uint64_t before = testing::HeapAllocationCount();
    threaded->AddSample(0.01 * i, samples[i]);
    allocations += testing::HeapAllocationCount() - before;
    if (!was_in_flight && threaded->fit_in_flight()) ++submitted;
    // Pace the feed like a sensor would: wait until the thread has
    // delivered the fit in flight, so the apply sample finds it ready (the
    // daemon gives it kFitDelayS = 50 ms).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (fit_thread->fits_computed() < submitted &&
           std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    const CalibrationEstimate& a = inline_stage->estimate();
    const CalibrationEstimate& b = threaded->estimate();
    ASSERT_EQ(a.offset_uT, b.offset_uT) << "sample " << i;
    ASSERT_EQ(a.soft_iron_correction, b.soft_iron_correction) << "sample " << i;
    ASSERT_EQ(a.state, b.state) << "sample " << i;
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(submitted, 10u);
  EXPECT_EQ(fit_thread->fits_computed(), submitted);
  EXPECT_EQ(threaded->soft_iron_late_fits(), 0u);
  EXPECT_EQ(threaded->soft_iron_fits(), inline_stage->soft_iron_fits());
  EXPECT_GT(threaded->soft_iron_adoptions(), 0u);
  EXPECT_TRUE(threaded->estimate().soft_iron_adopted);
  EXPECT_GT(threaded->soft_iron_fit_cpu_ns(), 0.0);  // the thread's own clock
}

// Fed as fast as the CPU allows (no pacing: the 5 samples of 50 ms take
// about 1 µs, the fit 25 µs plus the thread's wake-up), results come late; the stage
// applies each when it is ready, loses none, and nothing hangs.
TEST(SoftIronFitThreadTest, UnpacedFeedAppliesEveryFitLate) {
  const std::vector<Eigen::Vector3d> samples = testing::SoftIronTumbleSamples(8000);
  auto threaded = testing::MakeLearningSoftIronStage();
  auto thread = std::make_unique<SoftIronFitThread>();
  const SoftIronFitThread* fit_thread = thread.get();
  threaded->set_fit_executor(std::move(thread));
  int i = 0;
  for (; i < static_cast<int>(samples.size()); ++i) threaded->AddSample(0.01 * i, samples[i]);
  // Then at a sensor's pace until the fit in flight is applied.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (; threaded->fit_in_flight() && std::chrono::steady_clock::now() < deadline; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    threaded->AddSample(0.01 * i, samples[static_cast<size_t>(i) % samples.size()]);
  }
  EXPECT_FALSE(threaded->fit_in_flight());
  EXPECT_GT(threaded->soft_iron_fits(), 0u);
  EXPECT_EQ(threaded->soft_iron_fits(), fit_thread->fits_computed());
  std::printf("unpaced: %lu fits, %lu late\n",
              static_cast<unsigned long>(threaded->soft_iron_fits()),
              static_cast<unsigned long>(threaded->soft_iron_late_fits()));
}

}  // namespace
}  // namespace compassd
