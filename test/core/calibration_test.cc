// Unit tests of the shared calibration vocabulary and of MakeCalibrator.
#include "compassd/calibration.h"

#include <string>

#include <gtest/gtest.h>

#include "compassd/calibrator_options.h"

namespace compassd {
namespace {

TEST(CalibrationTest, ModeNamesRoundTrip) {
  for (CalibratorMode mode : {CalibratorMode::kRls, CalibratorMode::kBuffered}) {
    CalibratorMode parsed = CalibratorMode::kBuffered;
    ASSERT_TRUE(ParseCalibratorMode(ToString(mode), &parsed));
    EXPECT_EQ(parsed, mode);
  }
  EXPECT_EQ(ToString(CalibratorMode::kRls), "rls");
  EXPECT_EQ(ToString(CalibratorMode::kBuffered), "buffered");
  CalibratorMode untouched = CalibratorMode::kBuffered;
  EXPECT_FALSE(ParseCalibratorMode("RLS", &untouched));
  EXPECT_FALSE(ParseCalibratorMode("", &untouched));
  EXPECT_FALSE(ParseCalibratorMode("rls ", &untouched));
  EXPECT_EQ(untouched, CalibratorMode::kBuffered);
  EXPECT_EQ(ToString(static_cast<CalibratorMode>(7)), "unknown");
}

TEST(CalibrationTest, StateNames) {
  EXPECT_EQ(ToString(CalibrationState::kUncalibrated), "uncalibrated");
  EXPECT_EQ(ToString(CalibrationState::kConverging), "converging");
  EXPECT_EQ(ToString(CalibrationState::kCalibrated), "calibrated");
  EXPECT_EQ(ToString(CalibrationState::kDisturbed), "disturbed");
  EXPECT_EQ(ToString(static_cast<CalibrationState>(9)), "unknown");
}

TEST(CalibrationTest, EstimateCorrectAppliesOffsetAndSoftIron) {
  CalibrationEstimate e;
  e.offset_uT = Eigen::Vector3d(1.0, 2.0, 3.0);
  e.soft_iron_correction = Eigen::Vector3d(2.0, 1.0, 1.0).asDiagonal();
  EXPECT_EQ(e.Correct(Eigen::Vector3d(2.0, 2.0, 4.0)), Eigen::Vector3d(2.0, 0.0, 1.0));
}

TEST(CalibratorOptionsTest, MakeCalibratorBuildsTheSelectedMode) {
  CalibratorOptions options;
  std::string error;
  ASSERT_TRUE(options.Validate(&error)) << error;
  EXPECT_EQ(MakeCalibrator(options)->mode(), CalibratorMode::kRls);
  options.mode = CalibratorMode::kBuffered;
  EXPECT_EQ(MakeCalibrator(options)->mode(), CalibratorMode::kBuffered);
}

TEST(CalibratorOptionsTest, ValidateChecksBothTablesAndTheMode) {
  CalibratorOptions options;
  options.mode = CalibratorMode::kBuffered;
  options.rls.forgetting_factor = 1.5;  // the unused table is still checked
  std::string error;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_EQ(error, "calibration.rls.forgetting_factor must be in (0, 1], got 1.5");
  EXPECT_THROW(MakeCalibrator(options), std::invalid_argument);
  options = {};
  options.buffered.buffer_size = 0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("calibration.buffered.buffer_size"), std::string::npos);
  options = {};
  options.mode = static_cast<CalibratorMode>(5);
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("calibration.mode"), std::string::npos);
}

}  // namespace
}  // namespace compassd
