// Unit tests of BufferedEllipsoidCalibrator (the buffered mode with
// [calibration.soft_iron] enabled): the ellipsoid over the buffer is
// recovered, a sphere device stays exactly the sphere calibrator, flat
// motion never adopts, the cost covers both fits, the estimate persists.
#include "compassd/buffered_ellipsoid_calibrator.h"

#include <cmath>
#include <memory>
#include <string>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "calibration_test_util.h"
#include "compassd/calibrator_options.h"
#include "compassd/soft_iron_calibrator.h"
#include "compassd/soft_iron_status.h"

namespace compassd {
namespace {

using testing::FlatOrientation;
using testing::Stream;
using testing::TumbleOrientation;

// The device's soft iron S (m = S·B + c): symmetric, a few percent, as the
// issue's a = 0.05..0.15 devices. The correction that undoes it is S⁻¹
// scaled to det 1.
Eigen::Matrix3d SoftIron() {
  Eigen::Matrix3d s;
  s << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  return s;
}
Eigen::Matrix3d TrueCorrection() {
  const Eigen::Matrix3d w = SoftIron().inverse();
  return w / std::cbrt(w.determinant());
}

// refit_interval_samples = 10 (the minimum): an ellipsoid fit every 10
// sphere refits, so the short runs below fit often.
SoftIronOptions Enabled() {
  SoftIronOptions options;
  options.enabled = true;
  options.refit_interval_samples = 10;
  return options;
}

// Feeds `seconds` of tumbling (or flat) motion of a device with soft iron
// `s` and offset (152, −87, 231) µT; returns the number of disturbed verdicts.
template <typename Cal>
int Feed(Cal* cal, const Eigen::Matrix3d& s, double seconds, double noise_uT, bool flat = false,
         double t0 = 0.0) {
  Stream stream;
  stream.offset_uT = Eigen::Vector3d(152.0, -87.0, 231.0);
  stream.noise_uT = noise_uT;
  int disturbed = 0;
  for (double t = t0; t < t0 + seconds; t += 0.01) {
    const Eigen::Matrix3d r = flat ? FlatOrientation(t, 20.0) : TumbleOrientation(t, 4.0);
    Eigen::Vector3d m = stream.Sample(r) - stream.offset_uT;
    m = s * m + stream.offset_uT;
    disturbed += cal->AddSample(t, m).disturbed ? 1 : 0;
  }
  return disturbed;
}

TEST(BufferedEllipsoidCalibratorTest, RecoversTheEllipsoidOverItsBuffer) {
  BufferedCalibratorOptions options;
  options.buffer_size = 120;  // full within the test (the tumble repeats every 4 s)
  BufferedEllipsoidCalibrator cal(options, Enabled());
  const int disturbed = Feed(&cal, SoftIron(), 30.0, 0.1);
  ASSERT_TRUE(cal.adopted()) << cal.last_fit().why_not;
  EXPECT_LT((cal.correction() - TrueCorrection()).norm(), 0.01) << cal.correction();
  EXPECT_NEAR(cal.correction().determinant(), 1.0, 1e-9) << "scale convention det W = 1";
  EXPECT_LT((cal.correction() - cal.correction().transpose()).norm(), 1e-12) << "symmetric";
  EXPECT_LT((cal.estimate().offset_uT - Eigen::Vector3d(152.0, -87.0, 231.0)).norm(), 0.2);
  EXPECT_EQ(cal.estimate().soft_iron_correction, cal.correction());
  EXPECT_TRUE(cal.estimate().soft_iron_adopted);
  EXPECT_GT(cal.coverage(), 0.3);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  EXPECT_LT(cal.estimate().residual_rms_uT, 0.3) << "the ellipsoid's residual, not the sphere's";
  // After adoption the residuals are the ellipsoid's: the device's own
  // shape is no disturbance (the sphere's gate flags it all the time).
  EXPECT_EQ(Feed(&cal, SoftIron(), 10.0, 0.1, false, 30.0), 0);
  (void)disturbed;
  // A real disturbance still is one.
  const Eigen::Vector3d m = SoftIron() * (TumbleOrientation(40.0, 4.0).transpose() *
                                          testing::EarthFieldWorld()) +
                            Eigen::Vector3d(152.0, -87.0, 231.0) + Eigen::Vector3d(20.0, 0, 0);
  EXPECT_TRUE(cal.AddSample(40.0, m).disturbed);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kDisturbed);

  const SoftIronStatus status = SoftIronStatusOf(cal);
  EXPECT_EQ(status.source, SoftIronSource::kLearnt);
  EXPECT_EQ(status.fits, cal.ellipsoid_fits());
  EXPECT_GT(status.adoptions, 0u);
  EXPECT_GT(status.deviation, 0.05);
  EXPECT_GT(status.fit_cpu_ns, 0.0);
}

// No soft iron: the ellipsoid is not significantly better than the sphere,
// so nothing is adopted and the estimate is bit for bit the conventional
// sphere calibrator's on the same samples.
TEST(BufferedEllipsoidCalibratorTest, SphereDeviceIsExactlyTheSphereCalibrator) {
  BufferedEllipsoidCalibrator cal({}, Enabled());
  BufferedCalibrator sphere({});
  Feed(&cal, Eigen::Matrix3d::Identity(), 30.0, 0.4);
  Feed(&sphere, Eigen::Matrix3d::Identity(), 30.0, 0.4);
  EXPECT_FALSE(cal.adopted()) << "F " << cal.last_fit().f_ratio;
  EXPECT_GE(cal.ellipsoid_fits(), 2u);
  EXPECT_EQ(cal.ellipsoid_adoptions(), 0u);
  EXPECT_TRUE(cal.last_fit().sphere_suffices) << cal.last_fit().why_not;
  EXPECT_EQ(cal.estimate().offset_uT, sphere.estimate().offset_uT);
  EXPECT_EQ(cal.estimate().field_uT, sphere.estimate().field_uT);
  EXPECT_EQ(cal.estimate().state, sphere.estimate().state);
  EXPECT_EQ(cal.estimate().confidence, sphere.estimate().confidence);
  EXPECT_TRUE(cal.estimate().soft_iron_correction.isIdentity(0.0));
  EXPECT_EQ(SoftIronStatusOf(cal).source, SoftIronSource::kIdentity);
}

// Turns in one plane leave the ellipsoid unobservable: never adopted.
TEST(BufferedEllipsoidCalibratorTest, FlatMotionNeverAdopts) {
  BufferedEllipsoidCalibrator cal({}, Enabled());
  Feed(&cal, SoftIron(), 60.0, 0.4, /*flat=*/true);
  EXPECT_FALSE(cal.adopted());
  EXPECT_EQ(cal.ellipsoid_adoptions(), 0u);
  EXPECT_TRUE(cal.correction().isIdentity(0.0));
}

// cost(): one refit = one sphere fit + one ellipsoid fit; the CPU of both.
TEST(BufferedEllipsoidCalibratorTest, CostCoversBothFits) {
  BufferedEllipsoidCalibrator cal({}, Enabled());
  Feed(&cal, SoftIron(), 20.0, 0.4);
  const CalibratorCost cost = cal.cost();
  EXPECT_EQ(cost.fits, cal.sphere().cost().fits);
  ASSERT_GT(cost.fits, 20u);
  // The first sphere refit, then every refit_interval_samples-th.
  EXPECT_EQ(cal.ellipsoid_fits(), 1 + (cost.fits - 1) / 10);
  EXPECT_NEAR(cost.total_fit_cpu_ns,
              cal.sphere().cost().total_fit_cpu_ns + cal.ellipsoid_fit_cpu_ns(), 1e-6);
  EXPECT_GT(cal.ellipsoid_fit_cpu_ns(), 0.0);
  EXPECT_GE(cost.last_fit_cpu_ns, cal.sphere().cost().last_fit_cpu_ns);
}

// A buffer larger than kMaxFitPoints is subsampled, not truncated.
TEST(BufferedEllipsoidCalibratorTest, LargeBufferIsSubsampled) {
  BufferedCalibratorOptions options;
  options.buffer_size = 1200;
  options.min_sample_spacing_uT = 0.3;
  options.min_fill_fraction = 0.9;  // the fits start above kMaxFitPoints samples
  BufferedEllipsoidCalibrator cal(options, Enabled());
  Feed(&cal, SoftIron(), 16.0, 0.4);  // full after about 14 s
  ASSERT_GT(cal.sphere().buffered_samples(), BufferedEllipsoidCalibrator::kMaxFitPoints);
  ASSERT_TRUE(cal.adopted()) << cal.last_fit().why_not;
  EXPECT_LE(cal.last_fit().samples, BufferedEllipsoidCalibrator::kMaxFitPoints);
  EXPECT_LT((cal.correction() - TrueCorrection()).norm(), 0.02);
}

TEST(BufferedEllipsoidCalibratorTest, SnapshotRestoreCarriesWAndRefusesABadOne) {
  BufferedEllipsoidCalibrator cal({}, Enabled());
  Feed(&cal, SoftIron(), 30.0, 0.1);
  ASSERT_TRUE(cal.adopted());
  const CalibrationSnapshot snapshot = cal.Snapshot();
  EXPECT_EQ(snapshot.mode, CalibratorMode::kBuffered);
  EXPECT_EQ(snapshot.soft_iron_correction, cal.correction());
  EXPECT_EQ(snapshot.offset_uT, cal.estimate().offset_uT);

  BufferedEllipsoidCalibrator again({}, Enabled());
  std::string error;
  ASSERT_TRUE(again.Restore(snapshot, &error)) << error;
  EXPECT_TRUE(again.adopted());
  EXPECT_EQ(again.correction(), cal.correction());
  EXPECT_EQ(again.estimate().offset_uT, snapshot.offset_uT);
  EXPECT_EQ(again.estimate().field_uT, snapshot.field_uT);
  EXPECT_EQ(SoftIronStatusOf(again).source, SoftIronSource::kLearnt);

  CalibrationSnapshot bad = snapshot;
  bad.soft_iron_correction *= 1.1;
  EXPECT_FALSE(again.Restore(bad, &error));
  EXPECT_NE(error.find("determinant 1"), std::string::npos) << error;
  bad.soft_iron_correction = snapshot.soft_iron_correction;
  bad.soft_iron_correction(0, 1) += 0.01;
  EXPECT_FALSE(again.Restore(bad, &error));
  EXPECT_NE(error.find("symmetric"), std::string::npos) << error;
  EXPECT_EQ(again.correction(), cal.correction()) << "unchanged after a refusal";
  // A sphere snapshot (every file of the sphere calibrator) restores too.
  BufferedCalibrator sphere({});
  Feed(&sphere, Eigen::Matrix3d::Identity(), 20.0, 0.4);
  ASSERT_TRUE(again.Restore(sphere.Snapshot(), &error)) << error;
  EXPECT_FALSE(again.adopted());
  EXPECT_EQ(again.estimate().offset_uT, sphere.estimate().offset_uT);

  again.Reset();
  EXPECT_FALSE(again.adopted());
  EXPECT_EQ(again.estimate().state, CalibrationState::kUncalibrated);
  EXPECT_EQ(again.ellipsoid_fits(), 0u);
}

// MakeCalibrator: buffered + enabled is this class; buffered + a known W
// is the stage around the sphere (the known W whitens the buffer); rls +
// enabled is the stage around the RLS.
TEST(BufferedEllipsoidCalibratorTest, FactoryChoosesItForTheBufferedMode) {
  CalibratorOptions options;
  options.mode = CalibratorMode::kBuffered;
  options.soft_iron.enabled = true;
  EXPECT_NE(dynamic_cast<BufferedEllipsoidCalibrator*>(MakeCalibrator(options).get()), nullptr);
  options.soft_iron.use_known_correction = true;
  options.soft_iron.known_correction = SoftIron();
  auto known = MakeCalibrator(options);
  EXPECT_NE(dynamic_cast<SoftIronCalibrator*>(known.get()), nullptr);
  EXPECT_EQ(SoftIronStatusOf(*known).source, SoftIronSource::kKnown);
  EXPECT_EQ(known->mode(), CalibratorMode::kBuffered);
  options.soft_iron.use_known_correction = false;
  options.mode = CalibratorMode::kRls;
  EXPECT_NE(dynamic_cast<SoftIronCalibrator*>(MakeCalibrator(options).get()), nullptr);
}

}  // namespace
}  // namespace compassd
