// Tests of the endless phone-like stream: determinism, truth, variety of
// motion, magnets at the configured rate, agreement with SolveHeading.
#include "sim/handheld_simulator.h"

#include <cmath>
#include <stdexcept>
#include <type_traits>

#include <gtest/gtest.h>

#include "compassd/heading_solver.h"

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;

static_assert(noexcept(std::declval<HandheldSimulator&>().Next(nullptr)),
              "Next() must be noexcept: the daemon calls it from its realtime loop");

double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

TEST(HandheldSimulatorTest, DeterministicPerSeedAndReset) {
  SimDeviceOptions device;
  device.seed = 99;
  HandheldSimulator a(device, {}), b(device, {});
  device.seed = 100;
  HandheldSimulator c(device, {});
  SimSample sa, sb, sc;
  int differ = 0;
  std::vector<Eigen::Vector3d> first;
  for (int i = 0; i < 20000; ++i) {
    a.Next(&sa);
    b.Next(&sb);
    c.Next(&sc);
    ASSERT_EQ(sa.imu.mag_device_uT, sb.imu.mag_device_uT) << i;
    ASSERT_EQ(sa.imu.accel_device_mps2, sb.imu.accel_device_mps2) << i;
    differ += sa.imu.mag_device_uT != sc.imu.mag_device_uT;
    if (i < 100) first.push_back(sa.imu.mag_device_uT);
  }
  EXPECT_GT(differ, 19000);
  a.Reset();
  for (int i = 0; i < 100; ++i) {
    a.Next(&sa);
    ASSERT_EQ(sa.imu.mag_device_uT, first[static_cast<size_t>(i)]);
  }
}

TEST(HandheldSimulatorTest, AnHourOfHandlingIsVariedPlausibleAndTrue) {
  SimDeviceOptions device;
  device.mag_noise_uT = 0.0;
  device.accel_noise_mps2 = 0.0;
  device.start_utime = 1'000'000'000;
  HandheldOptions handheld;  // 0.5 magnets per minute
  HandheldSimulator sim(device, handheld);
  const HeadingOptions heading_options;
  const int64_t n = static_cast<int64_t>(3600 * device.rate_hz);
  int64_t still = 0, disturbed = 0, magnet_starts = 0, compared = 0;
  bool was_disturbed = false;
  double min_heading = 360, max_heading = 0, max_tilt = 0, max_accel = 0, swept = 0,
         previous_heading = 0;
  SimSample s;
  for (int64_t i = 0; i < n; ++i) {
    sim.Next(&s);
    ASSERT_EQ(s.imu.utime, device.start_utime + static_cast<int64_t>(std::llround(i * 1e4)));
    ASSERT_TRUE(s.imu.mag_device_uT.allFinite() && s.imu.accel_device_mps2.allFinite());
    const Eigen::Vector3d corrected = s.imu.mag_device_uT - s.truth.offset_uT;
    ASSERT_LT((corrected - s.truth.field_device_uT).norm(), 1e-9);
    if (!s.truth.disturbed) {
      ASSERT_NEAR(corrected.norm(), device.earth_field_uT, 1e-9);
    }
    still += s.truth.still;
    disturbed += s.truth.disturbed;
    magnet_starts += s.truth.disturbed && !was_disturbed;
    was_disturbed = s.truth.disturbed;
    min_heading = std::min(min_heading, s.truth.heading_deg);
    max_heading = std::max(max_heading, s.truth.heading_deg);
    if (i > 0) swept += std::abs(AngleDiffDeg(s.truth.heading_deg, previous_heading));
    previous_heading = s.truth.heading_deg;
    max_tilt = std::max(max_tilt, std::asin(std::abs(s.truth.y_up)) * 180 / kPi);
    max_accel = std::max(max_accel, s.truth.linear_accel_world_mps2.norm());
    if (s.truth.still) {
      const Eigen::Matrix3d R = s.truth.q_world_device.toRotationMatrix();
      ASSERT_LT((s.imu.accel_device_mps2 - R.transpose() * Eigen::Vector3d(0, 0, 9.81)).norm(),
                1e-9);
      if (!s.truth.disturbed) {
        const HeadingSolution h = SolveHeading(corrected, s.imu.accel_device_mps2, heading_options);
        if (h.valid()) {
          ASSERT_NEAR(AngleDiffDeg(h.magnetic_heading_deg, s.truth.heading_deg), 0.0, 1e-6);
          ++compared;
        }
      }
    }
  }
  const double still_fraction = static_cast<double>(still) / static_cast<double>(n);
  EXPECT_GT(still_fraction, 0.1);
  EXPECT_LT(still_fraction, 0.6);
  EXPECT_GT(compared, n / 10);
  // Poisson with mean 30 per hour.
  EXPECT_GT(magnet_starts, 12);
  EXPECT_LT(magnet_starts, 55);
  EXPECT_NEAR(static_cast<double>(disturbed), magnet_starts * 2.0 * device.rate_hz,
              magnet_starts * 2.0 + 2 * device.rate_hz);  // overlaps merge
  EXPECT_LT(min_heading, 5);
  EXPECT_GT(max_heading, 355);
  EXPECT_GT(swept, 10 * 360.0);  // it really turns
  EXPECT_GT(max_tilt, 30.0);
  EXPECT_LT(max_tilt, 85.0);  // tilt moves stay within ±40° plus the wobble
  EXPECT_LT(max_accel, 15.0);
}

TEST(HandheldSimulatorTest, MagnetsCanBeSwitchedOff) {
  HandheldOptions handheld;
  handheld.magnets_per_minute = 0;
  HandheldSimulator sim(SimDeviceOptions{}, handheld);
  SimSample s;
  for (int i = 0; i < 100 * 600; ++i) {
    sim.Next(&s);
    ASSERT_FALSE(s.truth.disturbed);
  }
}

TEST(HandheldSimulatorTest, InvalidOptionsThrowWithTheMessage) {
  HandheldOptions handheld;
  handheld.max_tilt_deg = 95;
  std::string error;
  EXPECT_FALSE(handheld.Validate(&error));
  EXPECT_EQ(error.rfind("max_tilt_deg: must be in [0, 80]", 0), 0u) << error;
  try {
    HandheldSimulator sim(SimDeviceOptions{}, handheld);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_tilt_deg"), std::string::npos);
  }
  SimDeviceOptions device;
  device.rate_hz = -1;
  EXPECT_THROW(HandheldSimulator(device, HandheldOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace compassd
