// Tests of InclinationMonitor (compassd/inclination_monitor.h): a correct
// calibration on a hand-held device (random turns and tilts, zero-mean
// linear acceleration of 1 m/s²) agrees with the model; a wrong mount
// matrix, a wrong location and a magnetised enclosure (the field bent,
// its magnitude right) contradict it; single accelerating samples do not;
// only good, calibrated, undisturbed samples are judged; the allowed error
// grows with the offset σ; hysteresis; option errors name the key; no
// allocation per sample.
#include "compassd/inclination_monitor.h"

#include <cmath>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "counting_allocator.h"

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kG = 9.81;
constexpr double kRateHz = 50.0;
constexpr double kDipDeg = 65.0;  // the true field: 48 µT at 65° dip

// World frame x east, y north, z up.
Eigen::Vector3d EarthWorld(double dip_deg, double field_uT = 48.0) {
  return {0.0, field_uT * std::cos(dip_deg * kDeg), -field_uT * std::sin(dip_deg * kDeg)};
}

InclinationMonitorOptions Options(double model_dip_deg = kDipDeg) {
  InclinationMonitorOptions o;
  o.enabled = true;
  o.model_inclination_deg = model_dip_deg;
  return o;
}

CalibrationEstimate Calibrated(double sigma_uT = 0.2) {
  CalibrationEstimate e;
  e.state = CalibrationState::kCalibrated;
  e.field_uT = 48.0;
  e.offset_sigma_uT = Eigen::Vector3d::Constant(sigma_uT);
  return e;
}

// A hand-held device for `seconds`: heading sweeping, tilt wandering up to
// ±30°, linear acceleration ~N(0, 1 m/s²) per axis; `bend` maps the world
// field as the device sees it (identity = the Earth's field) and `mount`
// the field into the magnetometer's axes (identity = a correct mount).
struct HandheldRun {
  InclinationCheckState state = InclinationCheckState::kOff;
  int changes = 0;
  double mean_deg = 0.0;
};
HandheldRun Handheld(InclinationMonitor* monitor, double seconds, const Eigen::Vector3d& field_world_uT,
             const Eigen::Matrix3d& mount = Eigen::Matrix3d::Identity(),
             const CalibrationEstimate& estimate = Calibrated(), uint32_t seed = 1,
             double start_s = 0.0) {
  std::mt19937 random(seed);
  std::normal_distribution<double> accel(0.0, 1.0);
  HandheldRun run;
  const int samples = static_cast<int>(seconds * kRateHz);
  for (int i = 0; i < samples; ++i) {
    const double t = start_s + i / kRateHz;
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(0.7 * t, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(30.0 * kDeg * std::sin(0.31 * t), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(20.0 * kDeg * std::sin(0.23 * t + 1.0), Eigen::Vector3d::UnitY()))
            .toRotationMatrix();  // device → world
    const Eigen::Vector3d linear(accel(random), accel(random), 0.3 * accel(random));
    const Eigen::Vector3d accel_device = R.transpose() * (Eigen::Vector3d(0, 0, kG) + linear);
    const Eigen::Vector3d mag_device = mount * (R.transpose() * field_world_uT);
    const HeadingSolution solution = SolveHeading(mag_device, accel_device, HeadingOptions{});
    if (monitor->Update(t, solution, estimate, false)) ++run.changes;
  }
  run.state = monitor->state();
  run.mean_deg = monitor->mean_inclination_deg();
  return run;
}

TEST(InclinationMonitor, ACorrectCalibrationAgreesOnEverySeed) {
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    InclinationMonitor monitor(Options());
    const HandheldRun run = Handheld(&monitor, 60.0, EarthWorld(kDipDeg), Eigen::Matrix3d::Identity(),
                             Calibrated(), seed);
    EXPECT_EQ(run.state, InclinationCheckState::kAgrees) << "seed " << seed;
    EXPECT_EQ(run.changes, 1) << "seed " << seed << ": pending -> agrees only";
    // The averaged error of a zero-mean 1 m/s² push is well inside 1°.
    EXPECT_NEAR(run.mean_deg, kDipDeg, 1.0) << "seed " << seed;
    EXPECT_GT(monitor.judged_samples(), 1000);
  }
}

TEST(InclinationMonitor, SingleSamplesOfAHandheldDeviceAreOffByDegrees) {
  // Why the mean is judged, not a sample: the same motion, sample by sample.
  std::mt19937 random(3);
  std::normal_distribution<double> accel(0.0, 1.0);
  int beyond = 0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d linear(accel(random), accel(random), 0.3 * accel(random));
    const HeadingSolution s =
        SolveHeading(EarthWorld(kDipDeg), Eigen::Vector3d(0, 0, kG) + linear, HeadingOptions{});
    if (s.quality == HeadingQuality::kGood && std::abs(s.inclination_deg - kDipDeg) > 3.0) ++beyond;
  }
  EXPECT_GT(beyond, 100);
}

TEST(InclinationMonitor, PendingUntilAveragingTimeOfJudgedSamples) {
  InclinationMonitor monitor(Options());
  EXPECT_EQ(monitor.state(), InclinationCheckState::kPending);
  Handheld(&monitor, 5.0, EarthWorld(kDipDeg));
  EXPECT_EQ(monitor.state(), InclinationCheckState::kPending);
  Handheld(&monitor, 6.0, EarthWorld(kDipDeg), Eigen::Matrix3d::Identity(), Calibrated(), 2, 5.0);
  EXPECT_EQ(monitor.state(), InclinationCheckState::kAgrees);
}

TEST(InclinationMonitor, AWrongMountMatrixContradicts) {
  // The magnetometer's board turned 90° about x against the accelerometer's,
  // or upside down (|b| is exactly right: the magnitude check cannot see
  // either). (A swap of x and y alone leaves the dip of a level device
  // unchanged and moves it by a few degrees when tilted: a heading error the
  // dip barely shows.)
  Eigen::Matrix3d on_its_side;
  on_its_side << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Eigen::Matrix3d upside_down = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (const Eigen::Matrix3d& mount : {on_its_side, upside_down}) {
    InclinationMonitor monitor(Options());
    const HandheldRun run = Handheld(&monitor, 60.0, EarthWorld(kDipDeg), mount);
    EXPECT_EQ(run.state, InclinationCheckState::kContradicts) << mount;
    EXPECT_GT(std::abs(run.mean_deg - kDipDeg), monitor.allowed_deg()) << mount;
  }
}

TEST(InclinationMonitor, AWrongLocationContradicts) {
  // Configured for a place with 30° dip, used where it is 65°.
  InclinationMonitor monitor(Options(30.0));
  EXPECT_EQ(Handheld(&monitor, 30.0, EarthWorld(kDipDeg)).state,
            InclinationCheckState::kContradicts);
}

TEST(InclinationMonitor, AFieldBentByTheEnclosureContradicts) {
  // The enclosure turns the field 10° towards the horizontal; magnitude kept.
  InclinationMonitor monitor(Options());
  EXPECT_EQ(Handheld(&monitor, 30.0, EarthWorld(kDipDeg - 10.0)).state,
            InclinationCheckState::kContradicts);
  // 2° (the WMM's crustal error, a misalignment) is within the default 3°.
  InclinationMonitor small(Options());
  EXPECT_EQ(Handheld(&small, 30.0, EarthWorld(kDipDeg - 2.0)).state,
            InclinationCheckState::kAgrees);
}

TEST(InclinationMonitor, AnUncertainCalibrationIsAllowedItsOwnSigma) {
  // σ = 2 µT per axis at 48 µT: asin(3·3.46/48) = 12.5° more; a 10° bend agrees.
  InclinationMonitor monitor(Options());
  EXPECT_EQ(Handheld(&monitor, 30.0, EarthWorld(kDipDeg - 10.0), Eigen::Matrix3d::Identity(),
                     Calibrated(2.0))
                .state,
            InclinationCheckState::kAgrees);
  EXPECT_NEAR(monitor.allowed_deg(), 3.0 + std::asin(3.0 * std::sqrt(12.0) / 48.0) / kDeg, 1e-9);
}

TEST(InclinationMonitor, OnlyGoodCalibratedUndisturbedSamplesAreJudged) {
  InclinationMonitor monitor(Options());
  const HeadingSolution good =
      SolveHeading(EarthWorld(30.0), Eigen::Vector3d(0, 0, kG), HeadingOptions{});
  ASSERT_EQ(good.quality, HeadingQuality::kGood);
  HeadingSolution accelerating = good;
  accelerating.quality = HeadingQuality::kAccelerating;
  CalibrationEstimate converging = Calibrated();
  converging.state = CalibrationState::kConverging;
  for (int i = 0; i < 2000; ++i) {
    const double t = i / kRateHz;
    monitor.Update(t, accelerating, Calibrated(), false);
    monitor.Update(t, good, converging, false);
    monitor.Update(t, good, Calibrated(), /*disturbed=*/true);
  }
  EXPECT_EQ(monitor.judged_samples(), 0);
  EXPECT_EQ(monitor.state(), InclinationCheckState::kPending);
  EXPECT_TRUE(std::isnan(monitor.mean_inclination_deg()));
}

TEST(InclinationMonitor, HysteresisAndReset) {
  InclinationMonitor monitor(Options());
  const HeadingOptions h;
  auto feed = [&](double dip_deg, double from_s, double seconds) {
    const HeadingSolution s = SolveHeading(EarthWorld(dip_deg), Eigen::Vector3d(0, 0, kG), h);
    for (int i = 0; i < static_cast<int>(seconds * kRateHz); ++i) {
      monitor.Update(from_s + i / kRateHz, s, Calibrated(), false);
    }
  };
  feed(kDipDeg + 6.0, 0.0, 60.0);
  EXPECT_EQ(monitor.state(), InclinationCheckState::kContradicts);
  const double allowed = monitor.allowed_deg();
  // Back to within the tolerance but not within 0.75 of it: still contradicts.
  feed(kDipDeg + 0.9 * allowed, 60.0, 100.0);
  EXPECT_EQ(monitor.state(), InclinationCheckState::kContradicts);
  feed(kDipDeg + 0.5 * allowed, 160.0, 100.0);
  EXPECT_EQ(monitor.state(), InclinationCheckState::kAgrees);
  monitor.Reset();
  EXPECT_EQ(monitor.state(), InclinationCheckState::kPending);
  EXPECT_EQ(monitor.judged_samples(), 0);
}

TEST(InclinationMonitor, DisabledIsOffAndOptionErrorsNameTheKey) {
  InclinationMonitor off;
  EXPECT_EQ(off.state(), InclinationCheckState::kOff);
  EXPECT_FALSE(off.Update(0.0, HeadingSolution{}, Calibrated(), false));
  InclinationMonitorOptions o = Options();
  o.tolerance_deg = 0.0;
  std::string error;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("heading.inclination_tolerance_deg"), std::string::npos) << error;
  o = Options(91.0);
  EXPECT_FALSE(o.Validate(&error));
  o = Options();
  o.averaging_s = std::nan("");
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_THROW(InclinationMonitor{o}, std::invalid_argument);
  EXPECT_EQ(ToString(InclinationCheckState::kContradicts), "contradicts");
}

TEST(InclinationMonitor, UpdateDoesNotAllocate) {
  InclinationMonitor monitor(Options());
  const HeadingSolution s =
      SolveHeading(EarthWorld(kDipDeg), Eigen::Vector3d(0, 0, kG), HeadingOptions{});
  const CalibrationEstimate e = Calibrated();
  const uint64_t before = testing::HeapAllocationCount();
  for (int i = 0; i < 1000; ++i) monitor.Update(i / kRateHz, s, e, false);
  EXPECT_EQ(testing::HeapAllocationCount() - before, 0u);
}

}  // namespace
}  // namespace compassd
