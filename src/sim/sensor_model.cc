// compassd — the simulated sensor (see sensor_model.h, sim_types.h).
#include "sim/sensor_model.h"

#include <cmath>

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Quantise(double value, double quantum) noexcept {
  return quantum > 0.0 ? std::round(value / quantum) * quantum : value;
}

}  // namespace

double RaisedCosine(double time_s, double start_s, double duration_s) noexcept {
  const double local = time_s - start_s;
  if (!(duration_s > 0.0) || local <= 0.0 || local >= duration_s) return 0.0;
  return 0.5 * (1.0 - std::cos(2.0 * kPi * local / duration_s));
}

SimSensorModel::SimSensorModel(const SimDeviceOptions& options) noexcept
    : options_(options),
      earth_field_world_uT_(options.earth_field_uT *
                            Eigen::Vector3d(0.0, std::cos(options.dip_deg * kPi / 180.0),
                                            -std::sin(options.dip_deg * kPi / 180.0))) {}

void SimSensorModel::Measure(int64_t sample_index, const TrajectoryPoint& point,
                             const Eigen::Vector3d& disturbance_world_uT,
                             const Eigen::Vector3d& offset_uT, bool disturbed,
                             bool offset_changed, SimRandom* noise_rng,
                             SimSample* sample) const noexcept {
  const double time_s = static_cast<double>(sample_index) / options_.rate_hz;
  const Eigen::Matrix3d R_world_device = point.q_world_device.toRotationMatrix();
  const Eigen::Vector3d field_world_uT =
      point.field_scale * earth_field_world_uT_ + disturbance_world_uT;
  const Eigen::Vector3d field_device_uT = R_world_device.transpose() * field_world_uT;
  Eigen::Vector3d specific_force_world = Eigen::Vector3d(0.0, 0.0, options_.gravity_mps2);
  if (options_.linear_acceleration) specific_force_world += point.linear_accel_world_mps2;
  const Eigen::Vector3d accel_device = R_world_device.transpose() * specific_force_world;

  Eigen::Vector3d mag = options_.soft_iron * field_device_uT + offset_uT;
  Eigen::Vector3d accel = accel_device;
  for (int i = 0; i < 3; ++i) {
    mag[i] = Quantise(mag[i] + options_.mag_noise_uT * noise_rng->Normal(), options_.mag_quantum_uT);
  }
  for (int i = 0; i < 3; ++i) {
    accel[i] = Quantise(accel[i] + options_.accel_noise_mps2 * noise_rng->Normal(),
                        options_.accel_quantum_mps2);
  }

  sample->time_s = time_s;
  sample->imu.utime = options_.start_utime + static_cast<int64_t>(std::llround(time_s * 1e6));
  sample->imu.mag_device_uT = mag;
  sample->imu.accel_device_mps2 = accel;

  SimTruth& truth = sample->truth;
  truth.q_world_device = point.q_world_device;
  truth.position_world_m = point.position_world_m;
  truth.offset_uT = offset_uT;
  truth.field_device_uT = field_device_uT;
  truth.linear_accel_world_mps2 =
      options_.linear_acceleration ? point.linear_accel_world_mps2 : Eigen::Vector3d::Zero();
  const Eigen::Vector3d y_world = R_world_device.col(1);
  double heading_deg = std::atan2(y_world.x(), y_world.y()) * 180.0 / kPi;
  if (heading_deg < 0.0) heading_deg += 360.0;
  if (heading_deg >= 360.0) heading_deg = 0.0;
  truth.heading_deg = heading_deg;
  truth.y_up = y_world.z();
  truth.still = point.still;
  truth.in_coil = point.field_scale == 0.0;
  truth.disturbed = disturbed || point.field_scale != 1.0;
  truth.offset_changed = offset_changed;
}

}  // namespace compassd
