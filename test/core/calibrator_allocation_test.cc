// Proves that AddSample() of both calibrators performs no heap allocation:
// a counting global operator new (test/counting_allocator.h) counts every
// allocation while samples are fed, including through disturbance gating,
// re-learning and the buffered fits.
#include <cstdlib>

#include <gtest/gtest.h>

#include "counting_allocator.h"
#include "calibration_test_util.h"
#include "compassd/buffered_calibrator.h"
#include "compassd/rls_calibrator.h"
#include "compassd/buffered_ellipsoid_calibrator.h"
#include "compassd/soft_iron_calibrator.h"

namespace compassd {
namespace {

using testing::Stream;
using testing::TumbleOrientation;

// Every path of AddSample: converging, calibrated, skipped (rest),
// disturbed (coil), re-learning after an offset step.
template <typename Cal>
uint64_t AllocationsWhileFeeding(Cal* cal,
                                 const Eigen::Matrix3d& soft_iron = Eigen::Matrix3d::Identity()) {
  Stream s;
  s.offset_uT = Eigen::Vector3d(100.0, -50.0, 200.0);
  s.noise_uT = 0.4;
  // Precompute the samples so only AddSample runs while counting.
  constexpr int kSamples = 4000;
  static Eigen::Vector3d samples[kSamples];
  for (int i = 0; i < kSamples; ++i) {
    const double t = 0.01 * i;
    if (i == 1500) s.field_world_uT.setZero();                  // coil
    if (i == 1800) s.field_world_uT = testing::EarthFieldWorld();
    if (i == 2200) s.offset_uT.x() += 60.0;                     // step
    samples[i] = s.Sample(i >= 1500 && i < 1800 ? Eigen::Matrix3d::Identity()
                                                 : TumbleOrientation(t, 4.0));
  }
  for (int i = 0; i < kSamples; ++i) samples[i] = soft_iron * samples[i];
  samples[100].x() = std::numeric_limits<double>::quiet_NaN();
  const uint64_t before = testing::HeapAllocationCount();
  for (int i = 0; i < kSamples; ++i) cal->AddSample(0.01 * i, samples[i]);
  return testing::HeapAllocationCount() - before;
}

TEST(CalibratorAllocationTest, CounterWorks) {
  static int* volatile sink = nullptr;
  const uint64_t before = testing::HeapAllocationCount();
  sink = new int(3);
  delete sink;
  EXPECT_EQ(testing::HeapAllocationCount() - before, 1u);
}

// The soft-iron stage around the RLS, with a soft iron in the samples: the
// bins, the fits (inline, every refit_interval_samples) and the adoption
// (a Restore of the inner calibrator) allocate nothing either.
TEST(CalibratorAllocationTest, SoftIronStageAllocatesNothing) {
  SoftIronOptions options;
  options.enabled = true;
  options.refit_interval_samples = 100;
  SoftIronCalibrator cal(std::make_unique<RlsCalibrator>(RlsCalibratorOptions{}), options, 22.0,
                         67.0);
  Eigen::Matrix3d s;
  s << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  EXPECT_EQ(AllocationsWhileFeeding(&cal, s), 0u);
  EXPECT_GT(cal.soft_iron_fits(), 0u);
  std::printf("soft-iron stage: %lu fits, %lu adoptions, %.1f us CPU per fit\n",
              static_cast<unsigned long>(cal.soft_iron_fits()),
              static_cast<unsigned long>(cal.soft_iron_adoptions()),
              cal.soft_iron_fits() ? 1e-3 * cal.soft_iron_fit_cpu_ns() / cal.soft_iron_fits() : 0.0);
}

TEST(CalibratorAllocationTest, RlsAddSampleAllocatesNothing) {
  RlsCalibrator cal({});
  EXPECT_EQ(AllocationsWhileFeeding(&cal), 0u);
  EXPECT_EQ(cal.relearn_count(), 1u);  // the re-learning path ran too
  EXPECT_GT(cal.estimate().rejected_samples, 100u);
}

TEST(CalibratorAllocationTest, BufferedAddSampleAllocatesNothing) {
  BufferedCalibratorOptions options;
  options.buffer_size = 300;
  BufferedCalibrator cal(options);
  EXPECT_EQ(AllocationsWhileFeeding(&cal), 0u);
  EXPECT_GT(cal.cost().fits, 10u);
}

// The buffered mode with [calibration.soft_iron] enabled: the buffered
// ellipsoid fit (every sphere refit) allocates nothing either.
TEST(CalibratorAllocationTest, BufferedEllipsoidAddSampleAllocatesNothing) {
  BufferedCalibratorOptions options;
  options.buffer_size = 200;  // fills (and fits) before the coil phase
  SoftIronOptions soft_iron;
  soft_iron.enabled = true;
  soft_iron.refit_interval_samples = 10;
  BufferedEllipsoidCalibrator cal(options, soft_iron);
  Eigen::Matrix3d s;
  s << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  EXPECT_EQ(AllocationsWhileFeeding(&cal, s), 0u);
  EXPECT_GT(cal.ellipsoid_fits(), 10u);
  EXPECT_GT(cal.ellipsoid_adoptions(), 0u);
  std::printf("buffered ellipsoid: %lu fits, %lu adoptions, %.1f us CPU per ellipsoid fit\n",
              static_cast<unsigned long>(cal.ellipsoid_fits()),
              static_cast<unsigned long>(cal.ellipsoid_adoptions()),
              1e-3 * cal.ellipsoid_fit_cpu_ns() / static_cast<double>(cal.ellipsoid_fits()));
}

}  // namespace
}  // namespace compassd
