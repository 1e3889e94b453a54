// SoftIronStatusOf (compassd/soft_iron_status.h): what calibration_t's
// soft_iron_* fields, compassctl status and compassd --watch say about W.
#include "compassd/soft_iron_status.h"

#include <cmath>
#include <memory>
#include <string>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "compassd/calibrator_options.h"
#include "compassd/soft_iron_estimator.h"

namespace compassd {
namespace {

Eigen::Matrix3d SomeW() {
  Eigen::Matrix3d w;
  w << 1.04, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.0;
  return w / std::cbrt(w.determinant());
}

TEST(SoftIronStatusTest, NamesAreStable) {
  EXPECT_EQ(ToString(SoftIronSource::kOff), "off");
  EXPECT_EQ(ToString(SoftIronSource::kIdentity), "identity");
  EXPECT_EQ(ToString(SoftIronSource::kLearnt), "learnt");
  EXPECT_EQ(ToString(SoftIronSource::kKnown), "known");
}

TEST(SoftIronStatusTest, SphereCalibratorsAreOff) {
  for (CalibratorMode mode : {CalibratorMode::kRls, CalibratorMode::kBuffered}) {
    CalibratorOptions options;
    options.mode = mode;
    options.soft_iron.enabled = false;
    const SoftIronStatus status = SoftIronStatusOf(*MakeCalibrator(options));
    EXPECT_EQ(status.source, SoftIronSource::kOff);
    EXPECT_TRUE(status.correction.isIdentity(0.0));
    EXPECT_EQ(status.coverage, 0.0);
    EXPECT_EQ(status.deviation, 0.0);
    EXPECT_EQ(status.fits, 0u);
  }
}

TEST(SoftIronStatusTest, LearningStageStartsAtTheIdentityAndReportsARestoredW) {
  CalibratorOptions options;
  options.soft_iron.enabled = true;
  auto calibrator = MakeCalibrator(options);
  SoftIronStatus status = SoftIronStatusOf(*calibrator);
  EXPECT_EQ(status.source, SoftIronSource::kIdentity);
  EXPECT_EQ(status.deviation, 0.0);

  CalibrationSnapshot snapshot;
  snapshot.offset_uT = Eigen::Vector3d(45.0, -30.0, 80.0);
  snapshot.field_uT = 48.0;
  snapshot.covariance = Eigen::Matrix4d::Identity() * 1e-3;
  snapshot.state = CalibrationState::kCalibrated;
  snapshot.confidence = 0.9;
  snapshot.accepted_samples = 1000;
  snapshot.soft_iron_correction = SomeW();
  std::string error;
  ASSERT_TRUE(calibrator->Restore(snapshot, &error)) << error;
  status = SoftIronStatusOf(*calibrator);
  EXPECT_EQ(status.source, SoftIronSource::kLearnt);
  EXPECT_LT((status.correction - SomeW()).norm(), 1e-12);
  EXPECT_NEAR(status.deviation, SoftIronDeviation(SomeW()), 1e-12);
  EXPECT_GT(status.deviation, 0.05);

  calibrator->Reset();  // compassctl reset forgets a learnt W
  EXPECT_EQ(SoftIronStatusOf(*calibrator).source, SoftIronSource::kIdentity);
}

TEST(SoftIronStatusTest, KnownCorrectionIsKnownWithoutCoverage) {
  CalibratorOptions options;
  options.soft_iron.enabled = false;
  options.soft_iron.use_known_correction = true;
  options.soft_iron.known_correction = 2.0 * SomeW();  // scaled to det 1 by the stage
  const SoftIronStatus status = SoftIronStatusOf(*MakeCalibrator(options));
  EXPECT_EQ(status.source, SoftIronSource::kKnown);
  EXPECT_NEAR(status.correction.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(status.deviation, SoftIronDeviation(SomeW()), 1e-12);
  EXPECT_EQ(status.coverage, 0.0);
}

}  // namespace
}  // namespace compassd
