// Unit tests of BufferedCalibrator: fit correctness, buffer policy,
// plausibility, cost accounting, persistence.
#include "compassd/buffered_calibrator.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "calibration_test_util.h"

namespace compassd {
namespace {

using testing::Stream;
using testing::TumbleOrientation;

TEST(BufferedCalibratorTest, NoiseFreeSphereFitIsExact) {
  BufferedCalibratorOptions options;
  options.buffer_size = 100;
  BufferedCalibrator cal(options);
  Stream s;
  s.offset_uT = Eigen::Vector3d(152.0, -87.0, 231.0);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kUncalibrated);
  for (double t = 0.0; t < 20.0; t += 0.01) cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
  EXPECT_LT((cal.estimate().offset_uT - s.offset_uT).norm(), 1e-6);
  EXPECT_NEAR(cal.estimate().field_uT, s.field_world_uT.norm(), 1e-6);
  EXPECT_LT(cal.estimate().residual_rms_uT, 1e-6);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  EXPECT_EQ(cal.buffered_samples(), 100);
}

TEST(BufferedCalibratorTest, NoFitBeforeMinimumFillAndSpacingSkipsRestingSamples) {
  BufferedCalibratorOptions options;
  options.buffer_size = 50;
  options.min_fill_fraction = 0.5;
  BufferedCalibrator cal(options);
  Stream s;
  s.offset_uT = Eigen::Vector3d(10.0, 0.0, 0.0);
  s.noise_uT = 0.4;
  for (int i = 0; i < 1000; ++i) cal.AddSample(0.01 * i, s.Sample(Eigen::Matrix3d::Identity()));
  EXPECT_EQ(cal.buffered_samples(), 1);  // a resting device adds one point
  EXPECT_EQ(cal.cost().fits, 0u);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kUncalibrated);
  EXPECT_EQ(cal.estimate().skipped_samples, 999u);
}

TEST(BufferedCalibratorTest, FitCostIsAccountedPerFit) {
  BufferedCalibratorOptions options;
  options.buffer_size = 200;
  BufferedCalibrator cal(options);
  Stream s;
  s.offset_uT = Eigen::Vector3d(-40.0, 30.0, 20.0);
  s.noise_uT = 0.4;
  uint64_t kept = 0;
  for (double t = 0.0; t < 30.0; t += 0.01) {
    kept += cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0))).accepted;
  }
  const CalibratorCost cost = cal.cost();
  // One fit per kept sample once the buffer is half full.
  EXPECT_EQ(cost.fits, kept - (options.buffer_size / 2 - 1));
  EXPECT_GT(cost.last_fit_cpu_ns, 0.0);
  EXPECT_GE(cost.total_fit_cpu_ns, cost.last_fit_cpu_ns);
  EXPECT_LT((cal.estimate().offset_uT - s.offset_uT).norm(), 0.5);
  cal.Reset();
  EXPECT_EQ(cal.cost().fits, 0u);
}

TEST(BufferedCalibratorTest, ImplausibleFieldIsNeverAdopted) {
  for (double field : {15.0, 90.0}) {
    BufferedCalibratorOptions options;
    options.buffer_size = 50;  // a 15 µT sphere holds few samples 5 µT apart
    BufferedCalibrator cal(options);
    Stream s;
    s.offset_uT = Eigen::Vector3d(50.0, -30.0, 70.0);
    s.field_world_uT = s.field_world_uT.normalized() * field;
    for (double t = 0.0; t < 60.0; t += 0.01) cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
    EXPECT_GT(cal.cost().fits, 0u);
    EXPECT_EQ(cal.estimate().state, CalibrationState::kUncalibrated) << field;
    EXPECT_EQ(cal.estimate().offset_uT, Eigen::Vector3d::Zero()) << field;
  }
}

TEST(BufferedCalibratorTest, FlagsDisturbedSamples) {
  BufferedCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(5.0, 5.0, 5.0);
  for (double t = 0.0; t < 30.0; t += 0.01) cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
  s.field_world_uT.setZero();
  const SampleVerdict v = cal.AddSample(30.0, s.Sample(Eigen::Matrix3d::Identity()));
  EXPECT_TRUE(v.disturbed);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kDisturbed);
}

TEST(BufferedCalibratorTest, SnapshotRestoreAndRejection) {
  BufferedCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(100.0, 0.0, -100.0);
  s.noise_uT = 0.4;
  for (double t = 0.0; t < 30.0; t += 0.01) cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
  const CalibrationSnapshot snapshot = cal.Snapshot();
  BufferedCalibrator restored({});
  std::string error;
  ASSERT_TRUE(restored.Restore(snapshot, &error)) << error;
  EXPECT_EQ(restored.estimate().offset_uT, cal.estimate().offset_uT);
  EXPECT_EQ(restored.estimate().state, CalibrationState::kConverging);
  CalibrationSnapshot bad = snapshot;
  bad.mode = CalibratorMode::kRls;
  EXPECT_FALSE(restored.Restore(bad, &error));
  EXPECT_NE(error.find("not 'buffered'"), std::string::npos) << error;
  bad = snapshot;
  bad.covariance(3, 3) = -5.0;
  EXPECT_FALSE(restored.Restore(bad, &error));
  bad = snapshot;
  bad.field_uT = 10.0;
  EXPECT_FALSE(restored.Restore(bad, &error));
  EXPECT_NE(error.find("plausible range"), std::string::npos) << error;
}

TEST(BufferedCalibratorOptionsTest, ValidateExplainsBadValues) {
  std::string error;
  EXPECT_TRUE(BufferedCalibratorOptions{}.Validate(&error)) << error;
  BufferedCalibratorOptions o;
  o.buffer_size = 5;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(error, "calibration.buffered.buffer_size must be in [10, 100000], got 5");
  EXPECT_THROW(BufferedCalibrator{o}, std::invalid_argument);
  o = {};
  o.min_fill_fraction = 1.5;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("min_fill_fraction must be in (0, 1], got 1.5"), std::string::npos);
  o = {};
  o.field_max_uT = 10.0;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("field_max_uT"), std::string::npos);
  o = {};
  o.min_sample_spacing_uT = -1.0;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("min_sample_spacing_uT"), std::string::npos);
}

}  // namespace
}  // namespace compassd
