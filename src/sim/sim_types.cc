// compassd — SimDeviceOptions::Validate (see sim/sim_types.h).
#include "sim/sim_types.h"

#include <cmath>
#include <sstream>

#include <Eigen/SVD>

#include "sim/option_checks.h"

namespace compassd {
namespace {

using sim_internal::InRange;

}  // namespace

bool SimDeviceOptions::Validate(std::string* error) const {
  if (!InRange("rate_hz", rate_hz, 0.0, 10000.0, error, true) ||
      !InRange("earth_field_uT", earth_field_uT, 1.0, 200.0, error) ||
      !InRange("dip_deg", dip_deg, -90.0, 90.0, error) ||
      !InRange("hard_iron_offset_uT.x", hard_iron_offset_uT.x(), -2000.0, 2000.0, error) ||
      !InRange("hard_iron_offset_uT.y", hard_iron_offset_uT.y(), -2000.0, 2000.0, error) ||
      !InRange("hard_iron_offset_uT.z", hard_iron_offset_uT.z(), -2000.0, 2000.0, error) ||
      !InRange("mag_noise_uT", mag_noise_uT, 0.0, 100.0, error) ||
      !InRange("mag_quantum_uT", mag_quantum_uT, 0.0, 10.0, error) ||
      !InRange("accel_noise_mps2", accel_noise_mps2, 0.0, 20.0, error) ||
      !InRange("accel_quantum_mps2", accel_quantum_mps2, 0.0, 1.0, error) ||
      !InRange("gravity_mps2", gravity_mps2, 0.0, 20.0, error, true)) {
    return false;
  }
  if (!soft_iron.allFinite()) {
    if (error != nullptr) *error = "soft_iron: must be finite";
    return false;
  }
  const Eigen::Vector3d singular_values =
      Eigen::JacobiSVD<Eigen::Matrix3d>(soft_iron).singularValues();
  if (!(singular_values[2] > 0.0) || singular_values[0] / singular_values[2] > 10.0) {
    if (error != nullptr) {
      std::ostringstream message;
      message << "soft_iron: must be invertible with condition number <= 10, got singular values "
              << singular_values.transpose();
      *error = message.str();
    }
    return false;
  }
  return true;
}

}  // namespace compassd
