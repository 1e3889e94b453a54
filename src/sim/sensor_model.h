// compassd — the simulated sensor (internal to compassd_sim): turns the
// true pose and fields into magnetometer and accelerometer readings, with
// the physics of sim/sim_types.h, and fills in the truth.
#ifndef COMPASSD_SIM_SENSOR_MODEL_H_
#define COMPASSD_SIM_SENSOR_MODEL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/sim_random.h"
#include "sim/sim_types.h"
#include "sim/trajectory.h"

namespace compassd {

class SimSensorModel {
 public:
  explicit SimSensorModel(const SimDeviceOptions& options) noexcept;

  // Earth's field in the world frame (ENU, magnetic north), µT.
  const Eigen::Vector3d& earth_field_world_uT() const noexcept { return earth_field_world_uT_; }

  // Fills *sample (time, imu, truth) for the pose `point`, an extra
  // world-frame field `disturbance_world_uT` and the hard-iron offset in
  // effect. `disturbed` and `offset_changed` are copied into the truth;
  // in_coil is derived from point.field_scale == 0. Noise from *noise_rng.
  void Measure(int64_t sample_index, const TrajectoryPoint& point,
               const Eigen::Vector3d& disturbance_world_uT, const Eigen::Vector3d& offset_uT,
               bool disturbed, bool offset_changed, SimRandom* noise_rng,
               SimSample* sample) const noexcept;

 private:
  SimDeviceOptions options_;
  Eigen::Vector3d earth_field_world_uT_;
};

// Raised-cosine bump 0.5·(1 − cos(2π·(t − start)/duration)) on
// [start, start + duration], else 0.
double RaisedCosine(double time_s, double start_s, double duration_s) noexcept;

}  // namespace compassd

#endif  // COMPASSD_SIM_SENSOR_MODEL_H_
