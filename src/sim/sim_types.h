// compassd — vocabulary of the simulated device (module compassd_sim).
//
// Frames. The world frame "world" is East-North-Up with magnetic north:
// x east, y magnetic north, z up. The device frame is the one of
// compassd/imu_sample.h (X right, Y forward/top edge, Z out of the face).
// R_world_device maps device coordinates to world coordinates; a device
// lying face up with its top edge pointing north has R_world_device = I.
//
// Physics of one sample (all noise-free quantities are in SimTruth):
//
//     B_world      = earth_field_uT · (0, cos dip, −sin dip)   (× 0 inside the coil)
//                    + disturbance_world_uT(t)                 (passing magnet)
//     field_device = R_world_deviceᵀ · B_world
//     mag_device   = quantise(soft_iron · field_device + offset(t) + N(0, σ_mag²·I))
//     accel_device = quantise(R_world_deviceᵀ · (p̈_world + (0, 0, g)) + N(0, σ_acc²·I))
//
// p̈_world is the linear acceleration of the trajectory (zero unless
// SimDeviceOptions::linear_acceleration). At rest the accelerometer reads
// R_world_deviceᵀ·(0, 0, g): +g on the axis pointing up, as the real sensor.
//
// Truth heading: clockwise angle from magnetic north to the horizontal
// projection of the device's +Y axis, in [0, 360): with y_world =
// R_world_device·(0, 1, 0), heading = atan2(y_world.x, y_world.y).
//
// Randomness comes from one seeded generator (xoshiro256** seeded by
// splitmix64, with our own Box–Muller transform) so that a seed gives the
// same stream on every platform and standard library.
#ifndef COMPASSD_SIM_SIM_TYPES_H_
#define COMPASSD_SIM_SIM_TYPES_H_

#include <cstdint>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "compassd/imu_sample.h"

namespace compassd {

// The simulated sensor and its environment. Defaults: a phone-like
// magnetometer in a mid-latitude Earth field at 100 Hz.
struct SimDeviceOptions {
  uint64_t seed = 1;                  // same seed → identical stream
  double rate_hz = 100.0;             // sample rate, (0, 10000]
  double earth_field_uT = 48.0;       // magnitude of the Earth's field, [1, 200]
  double dip_deg = 65.0;              // inclination, + = field points below horizontal, [-90, 90]
  // Hard-iron offset added to every magnetometer sample, device frame, µT.
  // Components within ±2000 µT.
  Eigen::Vector3d hard_iron_offset_uT = Eigen::Vector3d(45.0, -30.0, 80.0);
  // Soft iron: mag = soft_iron · field_device + offset. Identity = none.
  // Must be invertible with a condition number below 10.
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  double mag_noise_uT = 0.4;          // σ of white Gaussian noise per axis, >= 0
  double mag_quantum_uT = 0.0;        // LSB size, 0 = no quantisation, >= 0
  double accel_noise_mps2 = 0.02;     // σ per axis, >= 0
  double accel_quantum_mps2 = 0.0;    // LSB size, 0 = none, >= 0
  bool linear_acceleration = true;    // add the trajectory's p̈ to the accelerometer
  double gravity_mps2 = 9.81;         // g, (0, 20]
  int64_t start_utime = 0;            // imu.utime of the first sample, µs

  // Returns false and explains in *error if a value is out of range.
  bool Validate(std::string* error) const;
};

// What was really going on at one sample.
struct SimTruth {
  Eigen::Quaterniond q_world_device = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position_world_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();  // hard iron in effect, device frame
  // Noise-free field at the sensor (Earth + disturbance), device frame,
  // before soft iron: |field_device_uT| is the sphere radius the calibrators see
  // (with identity soft iron).
  Eigen::Vector3d field_device_uT = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear_accel_world_mps2 = Eigen::Vector3d::Zero();  // p̈
  double heading_deg = 0.0;  // +Y clockwise from magnetic north, [0, 360)
  double y_up = 0.0;         // vertical component of unit +Y (1 = pointing up)
  bool still = true;         // the device rests (no rotation, no translation)
  bool disturbed = false;    // a passing magnet is active or the coil cancels the field
  bool in_coil = false;      // inside the field-cancelling coil (Earth field = 0)
  bool offset_changed = false;  // an offset step has happened at or before this sample
};

// One simulated sample: what the sensor reports plus the truth.
struct SimSample {
  double time_s = 0.0;  // seconds since the start of the stream
  ImuSample imu;        // imu.utime = llround(time_s · 1e6) + start_utime
  SimTruth truth;
};

}  // namespace compassd

#endif  // COMPASSD_SIM_SIM_TYPES_H_
