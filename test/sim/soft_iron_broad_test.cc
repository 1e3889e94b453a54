// The soft-iron stage on real motion with a known soft iron (semi-real):
// the undisturbed BROAD trials (../shared/data/broad, see its README.md)
// with their magnetometer columns distorted about the recording's own
// centre c (the truth column), m' = c + S (m − c), S symmetric of condition
// number 1.30. The true correction W = S⁻¹ maps m' back onto the recording,
// so its per-sample heading is the floor. compass-bench --scenario
// broad-softiron prints the full table (test/bench/README.md); this test
// holds the stage to bounds a little wider than what it measured there, and
// the sphere alone to being far off, so that neither can regress unseen;
// and on the unmodified trials, the stage to ending at the ellipsoid of the
// trial's moving rows. Skipped (with a message) only when ../shared is absent.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "compassd/calibrator_options.h"
#include "compassd/heading_solver.h"
#include "compassd/soft_iron_estimator.h"
#include "compassd/vertical_field_monitor.h"
#include "io/replay_reader.h"

namespace compassd {
namespace {

const std::string kBroadDir = std::string(COMPASSD_SHARED_DIR) + "/data/broad";

// Condition 1.30, det 1, axes rotated off the sensor's (as compass-bench's
// second matrix).
Eigen::Matrix3d InjectedSoftIron() {
  const double r = std::sqrt(1.30);
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(2.1, Eigen::Vector3d(-2, 1, 1).normalized()).toRotationMatrix();
  return rot * Eigen::Vector3d(1.0 / r, 1.0, r).asDiagonal() * rot.transpose();
}

double WrapDeg(double d) { return std::remainder(d, 360.0); }

double RmsAboutMean(const std::vector<double>& d, const std::vector<double>& ref) {
  double s = 0, c = 0;
  for (double v : ref) s += std::sin(v * M_PI / 180), c += std::cos(v * M_PI / 180);
  const double mean = std::atan2(s, c) * 180 / M_PI;
  double sum = 0;
  for (double v : d) sum += WrapDeg(v - mean) * WrapDeg(v - mean);
  return std::sqrt(sum / static_cast<double>(d.size()));
}

struct Outcome {
  double final_offset_error_uT = NAN;
  double disturbed_share = NAN;
  double heading_above_floor_deg = NAN;
  double w_error = NAN;
};

Outcome RunTrial(const ReplayRecording& rec, const Eigen::Matrix3d& s, bool stage_on) {
  CalibratorOptions options;
  options.soft_iron.enabled = stage_on;
  auto cal = MakeCalibrator(options);
  VerticalFieldMonitor monitor;
  const HeadingOptions heading;
  double first_motion = NAN;
  long disturbed = 0;
  std::vector<double> est, flo;
  for (const ReplayRow& row : rec.rows) {
    const Eigen::Vector3d& c = row.truth.offset_uT;
    const Eigen::Vector3d m = c + s * (row.sample.mag_device_uT - c);
    AddMonitored(cal.get(), &monitor, row.time_s, m, row.sample.accel_device_mps2);
    if (std::isnan(first_motion) && row.truth.still == 0.0) first_motion = row.time_s;
    if (cal->estimate().state == CalibrationState::kDisturbed) ++disturbed;
    if (row.truth.still == 1.0 && row.truth.has_heading() && std::abs(row.truth.y_up) < 0.8 &&
        row.time_s >= first_motion + 15.0) {
      const HeadingSolution e =
          SolveHeading(cal->estimate().Correct(m), row.sample.accel_device_mps2, heading);
      const HeadingSolution f =
          SolveHeading(s.inverse() * (m - c), row.sample.accel_device_mps2, heading);
      if (e.valid() && f.valid()) {
        est.push_back(WrapDeg(e.magnetic_heading_deg - row.truth.heading_deg));
        flo.push_back(WrapDeg(f.magnetic_heading_deg - row.truth.heading_deg));
      }
    }
  }
  Outcome o;
  o.final_offset_error_uT = (cal->estimate().offset_uT - rec.rows.back().truth.offset_uT).norm();
  o.disturbed_share = static_cast<double>(disturbed) / static_cast<double>(rec.rows.size());
  o.heading_above_floor_deg = RmsAboutMean(est, flo) - RmsAboutMean(flo, flo);
  const Eigen::Matrix3d w_true = s.inverse() / std::cbrt(s.inverse().determinant());
  o.w_error = (cal->estimate().soft_iron_correction - w_true).norm();
  return o;
}

// Each test reads its trial in SetUp (skipped when ../shared is absent).
class SoftIronBroadTest : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (!std::filesystem::is_directory(kBroadDir))
      GTEST_SKIP() << kBroadDir << " is absent (the shared BROAD recordings, see "
                   << "/work/shared/README.md): nothing to test against";
    std::string error;
    ASSERT_TRUE(ReadReplayFile(kBroadDir + "/" + GetParam(), &rec, &error)) << error;
  }
  ReplayRecording rec;
};

TEST_P(SoftIronBroadTest, LearnsAnInjectedSoftIronOnRealMotion) {
  const Eigen::Matrix3d s = InjectedSoftIron();
  const Outcome on = RunTrial(rec, s, true);
  const Outcome sphere = RunTrial(rec, s, false);
  std::printf("%s: stage: offset %.3f uT, disturbed %.2f %%, heading %+.3f deg above the floor, "
              "|W - W_true| %.4f; sphere alone: %.3f uT, %.2f %%, %+.3f deg\n",
              GetParam(), on.final_offset_error_uT, 100 * on.disturbed_share,
              on.heading_above_floor_deg, on.w_error, sphere.final_offset_error_uT,
              100 * sphere.disturbed_share, sphere.heading_above_floor_deg);
  // Measured (compass-bench --scenario broad-softiron, condition 1.30):
  // offset 0.24–0.41 µT, disturbed 0.26–4.29 %, heading +0.086…+0.108°
  // above the floor, ‖W − W_true‖ 0.022–0.027 (the recordings' own soft
  // iron, which W_true ignores).
  EXPECT_LT(on.final_offset_error_uT, 0.5);
  EXPECT_LT(on.disturbed_share, 0.06);
  EXPECT_LT(on.heading_above_floor_deg, 0.2);
  EXPECT_LT(on.w_error, 0.04);
  // The sphere alone: far off (5.7–8.8 µT, +1.4…+11.3°).
  EXPECT_GT(sphere.heading_above_floor_deg, 1.0);
}

// The unmodified trials, stage on: the stage's final (c, W) is the ellipsoid
// of the trial's MOVING rows (the reference), fitted here over all
// of them at once by the same adjusted fit. Measured here: 0.039 / 0.071 /
// 0.095 µT and ‖W − W_mov‖_F 0.0014 / 0.0103 / 0.0043 on 03 / 05 / 21
// (compass-bench --scenario broad-softiron, "why:" lines, against a plain
// algebraic fit of those rows: 0.036 / 0.049 / 0.111 µT, 0.0010 / 0.0095 /
// 0.0044; its per-sample heading figures on these trials measure the noise
// gain of W at the scored rests instead, see there). The bounds fail for
// the sphere (0.20–0.27 µT, ‖W_mov/∛det − I‖_F 0.022–0.028) and for the
// whole-trial ellipsoid that also fits the rests, a table with its own
// field (its centre 0.16 / 0.11 / 0.22 µT from the moving rows' one).
TEST_P(SoftIronBroadTest, UnmodifiedTrialEndsAtTheMovingRowsEllipsoid) {
  CalibratorOptions options;
  options.soft_iron.enabled = true;
  auto cal = MakeCalibrator(options);
  VerticalFieldMonitor monitor;
  std::vector<Eigen::Vector3d> moving;
  for (const ReplayRow& row : rec.rows) {
    AddMonitored(cal.get(), &monitor, row.time_s, row.sample.mag_device_uT,
                 row.sample.accel_device_mps2);
    if (row.truth.still == 0.0) moving.push_back(row.sample.mag_device_uT);
  }
  const Eigen::Vector3d centre = rec.rows.back().truth.offset_uT;
  const EllipsoidFitResult reference =
      FitEllipsoid(moving.data(), static_cast<int>(moving.size()), centre,
                   (moving.front() - centre).norm(), 1.0, options.soft_iron, 10.0, 100.0);
  ASSERT_TRUE(reference.correction.allFinite() && reference.field_uT > 0.0) << reference.why_not;
  const double offset_from = (cal->estimate().offset_uT - reference.offset_uT).norm();
  const double w_from = (cal->estimate().soft_iron_correction - reference.correction).norm();
  std::printf("%s unmodified: the stage ends %.3f uT and |W - W_mov|_F %.4f from the moving "
              "rows' ellipsoid (|W_mov/cbrt(det) - I|_F %.4f)\n",
              GetParam(), offset_from, w_from, SoftIronDeviation(reference.correction));
  EXPECT_TRUE(cal->estimate().soft_iron_adopted);
  EXPECT_LT(offset_from, 0.15);
  EXPECT_LT(w_from, 0.015);
}

INSTANTIATE_TEST_SUITE_P(Broad, SoftIronBroadTest,
                         ::testing::Values("03_undisturbed_slow_rotation_C.csv",
                                           "05_undisturbed_slow_rotation_with_breaks_B.csv",
                                           "21_undisturbed_fast_combined.csv"));

}  // namespace
}  // namespace compassd
