// compassd — one magnetometer + accelerometer sample in the device frame.
//
// Frame convention (used everywhere in compassd, documented once here):
//   device frame "device": X to the right, Y forward (towards the top edge),
//   Z out of the face (towards the user looking at the screen).
//   The accelerometer reads +9.81 m/s² on the axis pointing up while at rest
//   (it measures specific force, the reaction to gravity).
//   Magnetometer samples are raw: they contain the hard-iron offset that the
//   calibrators estimate.
#ifndef COMPASSD_IMU_SAMPLE_H_
#define COMPASSD_IMU_SAMPLE_H_

#include <cstdint>

#include <Eigen/Core>

namespace compassd {

struct ImuSample {
  // Sample time in microseconds. In the daemon this is CLOCK_MONOTONIC (or
  // the kernel's IIO timestamp); in replay it is the recording's time base.
  int64_t utime = 0;
  // Raw magnetic flux density, device frame, microtesla (offset included).
  Eigen::Vector3d mag_device_uT = Eigen::Vector3d::Zero();
  // Specific force, device frame, m/s² (+9.81 on the up axis at rest).
  Eigen::Vector3d accel_device_mps2 = Eigen::Vector3d::Zero();
};

}  // namespace compassd

#endif  // COMPASSD_IMU_SAMPLE_H_
