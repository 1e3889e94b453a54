// Tests of VerticalFieldMonitor: a magnet passing a resting (or tilted,
// turning) device is flagged; turns about the vertical, tilting and noise
// with a large offset are not; a steady new level is accepted after
// settle_s; free fall, non-finite input and `enabled = false` give no
// verdict; AddMonitored keeps flagged samples from the calibrator; option
// errors name the config key; no allocation per sample.
#include "compassd/vertical_field_monitor.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "compassd/calibrator.h"
#include "counting_allocator.h"

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kG = 9.81;
constexpr double kRateHz = 100.0;
// 48 µT at 65° dip, world frame x east, y north, z up.
const Eigen::Vector3d kEarthWorld_uT(0.0, 48.0 * std::cos(65.0 * kDeg),
                                     -48.0 * std::sin(65.0 * kDeg));
// |c| ≈ 330 µT: the tolerance's hard case.
const Eigen::Vector3d kOffset_uT(250.0, -180.0, 120.0);

// The device's attitude: heading (about world up), then pitch and roll.
Eigen::Matrix3d R_world_device(double heading_deg, double pitch_deg, double roll_deg) {
  return (Eigen::AngleAxisd(-heading_deg * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

struct Sample {
  Eigen::Vector3d mag_uT;
  Eigen::Vector3d accel_mps2;
};

class Device {
 public:
  explicit Device(double mag_noise_uT = 0.4, double accel_noise_mps2 = 0.02, uint64_t seed = 7)
      : mag_noise_uT_(mag_noise_uT), accel_noise_mps2_(accel_noise_mps2), rng_(seed) {}

  // A sample at the given attitude with an extra world-frame field.
  Sample At(const Eigen::Matrix3d& R,
            const Eigen::Vector3d& extra_world_uT = Eigen::Vector3d::Zero()) {
    Sample s;
    s.mag_uT =
        R.transpose() * (kEarthWorld_uT + extra_world_uT) + kOffset_uT + Noise(mag_noise_uT_);
    s.accel_mps2 = R.transpose() * Eigen::Vector3d(0, 0, kG) + Noise(accel_noise_mps2_);
    return s;
  }

 private:
  Eigen::Vector3d Noise(double sigma) {
    // One draw per statement, z first (src/sim/sequenced_draws.h).
    const double z = normal_(rng_);
    const double y = normal_(rng_);
    const double x = normal_(rng_);
    return Eigen::Vector3d(sigma * x, sigma * y, sigma * z);
  }
  double mag_noise_uT_, accel_noise_mps2_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

// A magnet passing: a raised-cosine bump of `peak_uT` over 2 s along `direction`.
Eigen::Vector3d MagnetAt(double t_s, double start_s, double peak_uT,
                         const Eigen::Vector3d& direction) {
  const double local = t_s - start_s;
  if (local <= 0.0 || local >= 2.0) return Eigen::Vector3d::Zero();
  return peak_uT * 0.5 * (1.0 - std::cos(kPi * local)) * direction.normalized();
}

TEST(VerticalFieldMonitorTest, MagnetPassingARestingDeviceIsFlagged) {
  VerticalFieldMonitor monitor;
  Device device;
  const Eigen::Matrix3d R = R_world_device(40.0, 10.0, -5.0);
  int flagged_before = 0, flagged_during = 0, flagged_after = 0, strong = 0;
  for (int i = 0; i < 8 * 100; ++i) {
    const double t = i / kRateHz;
    const Eigen::Vector3d magnet = MagnetAt(t, 3.0, 80.0, Eigen::Vector3d(1.0, -0.5, 0.8));
    const Sample s = device.At(R, magnet);
    const bool flagged = monitor.Update(t, s.mag_uT, s.accel_mps2);
    if (t < 3.0) flagged_before += flagged;
    else if (t < 5.0) flagged_during += flagged;
    else flagged_after += flagged;
    // Where the magnet's vertical component is well above the tolerance.
    if (t >= 3.0 && t < 5.0 && std::abs(magnet.z()) > 8.0) {
      ++strong;
      EXPECT_TRUE(flagged) << "t = " << t << " s, magnet up component " << magnet.z() << " uT";
    }
  }
  EXPECT_EQ(flagged_before, 0);
  EXPECT_GT(strong, 100);
  EXPECT_GE(flagged_during, strong);
  EXPECT_EQ(flagged_after, 0) << "the field is back: nothing to flag";
  EXPECT_EQ(monitor.flagged_samples(), flagged_during);
}

TEST(VerticalFieldMonitorTest, TurningAboutTheVerticalWhileTiltedIsNotFlagged) {
  // Two slow 360° turns held at pitch 30°, roll 20°, with a 330 µT offset:
  // the raw field swings by ±40 µT on every axis, its vertical part not.
  VerticalFieldMonitor monitor;
  Device device;
  for (int i = 0; i < 40 * 100; ++i) {
    const double t = i / kRateHz;
    const Sample s = device.At(R_world_device(18.0 * t, 30.0, 20.0));
    ASSERT_FALSE(monitor.Update(t, s.mag_uT, s.accel_mps2)) << "t = " << t << " s";
  }
}

TEST(VerticalFieldMonitorTest, TiltingTakesANewAnchorInsteadOfFlagging) {
  // Tilt sweeps (±40° pitch and roll) change m·û by up to |m|·|Δû|, hundreds
  // of µT with this offset: the device is moving, nothing is flagged.
  VerticalFieldMonitor monitor;
  Device device;
  for (int i = 0; i < 30 * 100; ++i) {
    const double t = i / kRateHz;
    const Sample s =
        device.At(R_world_device(10.0 * t, 40.0 * std::sin(0.7 * t), 40.0 * std::sin(0.45 * t)));
    ASSERT_FALSE(monitor.Update(t, s.mag_uT, s.accel_mps2)) << "t = " << t << " s";
  }
}

TEST(VerticalFieldMonitorTest, MagnetPassingDuringAFlatTurnIsFlagged) {
  VerticalFieldMonitor monitor;
  Device device;
  int flagged_during = 0, flagged_outside = 0;
  for (int i = 0; i < 20 * 100; ++i) {
    const double t = i / kRateHz;
    const Sample s = device.At(R_world_device(18.0 * t, 0.0, 0.0),
                               MagnetAt(t, 8.0, 80.0, Eigen::Vector3d(0.3, 0.2, -1.0)));
    const bool flagged = monitor.Update(t, s.mag_uT, s.accel_mps2);
    ((t >= 8.0 && t < 10.0) ? flagged_during : flagged_outside) += flagged;
  }
  EXPECT_EQ(flagged_outside, 0);
  EXPECT_GT(flagged_during, 150) << "of the 200 samples of the pass";
}

TEST(VerticalFieldMonitorTest, ASteadyNewLevelIsAcceptedAfterSettleTime) {
  // A part is magnetised while the device rests: the field steps by 30 µT
  // (with a vertical part) and stays. Flagged for settle_s, then passed on.
  VerticalFieldMonitorOptions options;
  options.settle_s = 2.0;
  VerticalFieldMonitor monitor(options);
  Device device;
  const Eigen::Matrix3d R = R_world_device(200.0, -15.0, 25.0);
  const Eigen::Vector3d step_device_uT(0.0, 10.0, 28.0);
  double last_flagged_t = -1.0;
  for (int i = 0; i < 10 * 100; ++i) {
    const double t = i / kRateHz;
    Sample s = device.At(R);
    if (t >= 2.0) s.mag_uT += step_device_uT;
    if (monitor.Update(t, s.mag_uT, s.accel_mps2)) {
      EXPECT_GE(t, 2.0);
      last_flagged_t = t;
    }
  }
  EXPECT_NEAR(last_flagged_t, 4.0, 0.1) << "flagged from the step for settle_s, then accepted";
}

TEST(VerticalFieldMonitorTest, NoiseAloneIsNeverFlagged) {
  // An hour at rest with noise 0.4 µT and 0.02 m/s²: not one false flag.
  VerticalFieldMonitor monitor;
  Device device(0.4, 0.02, 12345);
  const Eigen::Matrix3d R = R_world_device(123.0, 20.0, -30.0);
  long flagged = 0;
  for (long i = 0; i < 3600L * 100; ++i) {
    const Sample s = device.At(R);
    flagged += monitor.Update(i / kRateHz, s.mag_uT, s.accel_mps2);
  }
  EXPECT_EQ(flagged, 0);
}

TEST(VerticalFieldMonitorTest, NoAttitudeNoVerdict) {
  VerticalFieldMonitor monitor;
  Device device;
  const Eigen::Matrix3d R = R_world_device(0.0, 0.0, 0.0);
  Sample s = device.At(R);
  EXPECT_FALSE(monitor.Update(0.0, s.mag_uT, s.accel_mps2));
  // Free fall, then non-finite values: no verdict, and the anchor is gone:
  // the changed field afterwards is a new anchor, not a flag.
  EXPECT_FALSE(monitor.Update(0.01, s.mag_uT + Eigen::Vector3d(0, 0, 50),
                              Eigen::Vector3d(0.1, 0.2, 0.3)));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(monitor.Update(0.02, Eigen::Vector3d(nan, 0, 0), s.accel_mps2));
  EXPECT_FALSE(monitor.Update(0.03, s.mag_uT, Eigen::Vector3d(0, nan, 9.81)));
  EXPECT_FALSE(monitor.Update(nan, s.mag_uT, s.accel_mps2));
  EXPECT_FALSE(monitor.Update(0.05, s.mag_uT + Eigen::Vector3d(0, 0, 50), s.accel_mps2));
  EXPECT_TRUE(monitor.Update(0.06, s.mag_uT, s.accel_mps2)) << "50 µT back down: flagged";
}

TEST(VerticalFieldMonitorTest, DisabledNeverFlagsAndResetForgetsTheAnchor) {
  VerticalFieldMonitorOptions off;
  off.enabled = false;
  VerticalFieldMonitor disabled(off);
  VerticalFieldMonitor monitor;
  Device device;
  const Eigen::Matrix3d R = R_world_device(0.0, 0.0, 0.0);
  const Sample s = device.At(R);
  EXPECT_FALSE(disabled.Update(0.0, s.mag_uT, s.accel_mps2));
  EXPECT_FALSE(disabled.Update(0.01, s.mag_uT + Eigen::Vector3d(0, 0, 80), s.accel_mps2));
  EXPECT_FALSE(monitor.Update(0.0, s.mag_uT, s.accel_mps2));
  EXPECT_TRUE(monitor.Update(0.01, s.mag_uT + Eigen::Vector3d(0, 0, 80), s.accel_mps2));
  monitor.Reset();
  EXPECT_EQ(monitor.flagged_samples(), 0);
  EXPECT_FALSE(monitor.Update(0.02, s.mag_uT + Eigen::Vector3d(0, 0, 80), s.accel_mps2))
      << "after Reset() the first sample is the anchor";
}

// Counts what reaches it; a sphere that never changes.
class CountingCalibrator final : public Calibrator {
 public:
  CalibratorMode mode() const noexcept override { return CalibratorMode::kRls; }
  SampleVerdict AddSample(double, const Eigen::Vector3d&) noexcept override {
    ++samples;
    SampleVerdict verdict;
    verdict.accepted = true;
    return verdict;
  }
  const CalibrationEstimate& estimate() const noexcept override { return estimate_; }
  void Reset() noexcept override {}
  CalibrationSnapshot Snapshot() const noexcept override { return {}; }
  bool Restore(const CalibrationSnapshot&, std::string*) override { return false; }
  int samples = 0;

 private:
  CalibrationEstimate estimate_;
};

TEST(VerticalFieldMonitorTest, AddMonitoredKeepsFlaggedSamplesFromTheCalibrator) {
  CountingCalibrator calibrator;
  VerticalFieldMonitor monitor;
  Device device;
  const Sample s = device.At(R_world_device(0.0, 0.0, 0.0));
  const Eigen::Vector3d magnet_uT(0, 0, 60);
  EXPECT_TRUE(AddMonitored(&calibrator, &monitor, 0.0, s.mag_uT, s.accel_mps2).accepted);
  EXPECT_EQ(calibrator.samples, 1);
  const SampleVerdict verdict =
      AddMonitored(&calibrator, &monitor, 0.01, s.mag_uT + magnet_uT, s.accel_mps2);
  EXPECT_TRUE(verdict.disturbed);
  EXPECT_FALSE(verdict.accepted);
  EXPECT_EQ(calibrator.samples, 1) << "a flagged sample never reaches the calibrator";
  // Without a monitor every sample goes to the calibrator.
  EXPECT_TRUE(
      AddMonitored(&calibrator, nullptr, 0.02, s.mag_uT + magnet_uT, s.accel_mps2).accepted);
  EXPECT_EQ(calibrator.samples, 2);
}

TEST(VerticalFieldMonitorTest, OptionErrorsNameTheConfigKey) {
  std::string error;
  VerticalFieldMonitorOptions options;
  EXPECT_TRUE(options.Validate(&error)) << error;
  options.change_uT = 0.0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("calibration.vertical_check.change_uT"), std::string::npos) << error;
  options = {};
  options.tilt_deg = 11.0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("calibration.vertical_check.tilt_deg"), std::string::npos) << error;
  options = {};
  options.settle_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("calibration.vertical_check.settle_s"), std::string::npos) << error;
  EXPECT_THROW(VerticalFieldMonitor{options}, std::invalid_argument);
}

TEST(VerticalFieldMonitorTest, UpdateDoesNotAllocate) {
  VerticalFieldMonitor monitor;
  Device device;
  const Eigen::Matrix3d R = R_world_device(10.0, 5.0, 5.0);
  const Sample s = device.At(R);
  const Sample moved = device.At(R, Eigen::Vector3d(0, 0, 30));
  const uint64_t before = testing::HeapAllocationCount();
  for (int i = 0; i < 1000; ++i) {
    (void)monitor.Update(i / kRateHz, (i / 100) % 2 ? moved.mag_uT : s.mag_uT, s.accel_mps2);
  }
  EXPECT_EQ(testing::HeapAllocationCount() - before, 0u);
}

}  // namespace
}  // namespace compassd
