// Small, self-contained trajectories for the calibrator unit tests (the
// simulator library has the realistic ones; these keep the core tests free
// of other modules). Frames: R_device_world maps world vectors into the
// device frame; the Earth's field is fixed in the world frame.
#ifndef COMPASSD_TEST_CORE_CALIBRATION_TEST_UTIL_H_
#define COMPASSD_TEST_CORE_CALIBRATION_TEST_UTIL_H_

#include <cmath>
#include <cstdint>
#include <random>

#include <Eigen/Geometry>

namespace compassd::testing {

// Earth-like field in the world frame (north, east, down): 47.4 µT.
inline Eigen::Vector3d EarthFieldWorld() { return Eigen::Vector3d(22.0, 0.0, -42.0); }

inline Eigen::Matrix3d Euler(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

// A tumbling device: one "turn" (period_s) sweeps yaw through 360° while
// pitch and roll swing ±70° / ±50°, covering most of the sphere.
inline Eigen::Matrix3d TumbleOrientation(double t, double period_s, double phase = 0.0) {
  const double w = 2.0 * M_PI / period_s;
  return Euler(w * t + phase, 1.2 * std::sin(1.5 * w * t + phase),
               0.9 * std::sin(2.5 * w * t + 0.7));
}

// Slow flat turn: face up, yaw only.
inline Eigen::Matrix3d FlatOrientation(double t, double period_s) {
  return Euler(2.0 * M_PI * t / period_s, 0.0, 0.0);
}

struct Stream {
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();
  Eigen::Vector3d field_world_uT = EarthFieldWorld();
  double noise_uT = 0.0;
  double rate_hz = 100.0;
  std::mt19937_64 rng{1};

  Eigen::Vector3d Sample(const Eigen::Matrix3d& R_world_device,
                         const Eigen::Vector3d& extra_world_uT = Eigen::Vector3d::Zero()) {
    std::normal_distribution<double> noise(0.0, 1.0);
    Eigen::Vector3d m = R_world_device.transpose() * (field_world_uT + extra_world_uT) + offset_uT;
    if (noise_uT > 0.0) {
      // One draw per statement, z first: a call's argument order is
      // unspecified (src/sim/sequenced_draws.h), and x86-64's was z, y, x.
      const double z = noise(rng);
      const double y = noise(rng);
      const double x = noise(rng);
      m += noise_uT * Eigen::Vector3d(x, y, z);
    }
    return m;
  }
};

}  // namespace compassd::testing

#endif  // COMPASSD_TEST_CORE_CALIBRATION_TEST_UTIL_H_
