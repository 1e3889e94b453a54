// compassd — checks shared inside compassd_core (see calibration_checks.h).
#include "core/calibration_checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace compassd {
namespace internal {

std::string Num(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

bool CheckSoftIronCorrection(const Eigen::Matrix3d& w, double max_condition, std::string* error) {
  if (!w.allFinite() || (w - w.transpose()).norm() > 1e-9 * std::max(1.0, w.norm()))
    return Fail(error, "calibration snapshot soft_iron_correction is not a finite symmetric "
                       "matrix");
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(w);
  const Eigen::Vector3d l = eig.eigenvalues();
  if (!(l.minCoeff() > 0.0) || l.maxCoeff() / l.minCoeff() > max_condition)
    return Fail(error, "calibration snapshot soft_iron_correction is not positive definite "
                       "with a condition number <= " + Num(max_condition));
  if (std::abs(w.determinant() - 1.0) > 1e-6)
    return Fail(error, "calibration snapshot soft_iron_correction must have determinant 1, "
                       "got " + Num(w.determinant()));
  return true;
}

bool CheckRange(std::string_view table, std::string_view key, double value, double lo,
                double hi, bool lo_open, std::string* error) {
  if (std::isfinite(value) && (lo_open ? value > lo : value >= lo) && value <= hi) return true;
  return Fail(error, std::string(table) + "." + std::string(key) + ": must be in " +
                         (lo_open ? "(" : "[") + Num(lo) + ", " + Num(hi) + "], got " +
                         Num(value));
}

bool CheckSphereCalibratorSnapshot(const CalibrationSnapshot& snapshot, CalibratorMode mode,
                                   double max_offset_uT, double field_min_uT,
                                   double field_max_uT, std::string* error) {
  if (snapshot.mode != mode)
    return Fail(error, "calibration snapshot is for mode '" +
                           std::string(ToString(snapshot.mode)) + "', not '" +
                           std::string(ToString(mode)) + "'");
  if (!ValidateCalibrationSnapshot(snapshot, max_offset_uT, field_min_uT, field_max_uT, error))
    return false;
  return snapshot.soft_iron_correction.isIdentity(1e-12) ||
         CheckSoftIronCorrection(snapshot.soft_iron_correction, 10.0, error);
}

}  // namespace internal

using internal::Fail;
using internal::Num;

bool ValidateCalibrationSnapshot(const CalibrationSnapshot& snapshot, double max_offset_uT,
                                 double field_min_uT, double field_max_uT,
                                 std::string* error) {
  if (!snapshot.offset_uT.allFinite() || snapshot.offset_uT.norm() > max_offset_uT)
    return Fail(error, "calibration snapshot offset is not finite or larger than " +
                           Num(max_offset_uT) + " uT");
  if (!(snapshot.field_uT >= field_min_uT && snapshot.field_uT <= field_max_uT))
    return Fail(error, "calibration snapshot field " + Num(snapshot.field_uT) +
                           " uT is outside the plausible range [" + Num(field_min_uT) + ", " +
                           Num(field_max_uT) + "] uT");
  if (!snapshot.covariance.allFinite())
    return Fail(error, "calibration snapshot covariance is not finite");
  // Above the largest prior the config allows (calibration.rls.initial_covariance
  // <= 1e12): implausible, and products of such entries overflow to inf/NaN.
  if (snapshot.covariance.cwiseAbs().maxCoeff() > 1e12)
    return Fail(error, "calibration snapshot covariance has an entry above 1e12");
  const double asymmetry = (snapshot.covariance - snapshot.covariance.transpose()).norm();
  if (asymmetry > 1e-9 * std::max(1.0, snapshot.covariance.norm()))
    return Fail(error, "calibration snapshot covariance is not symmetric");
  const Eigen::LLT<Eigen::Matrix4d> llt(snapshot.covariance);
  if (llt.info() != Eigen::Success)
    return Fail(error, "calibration snapshot covariance is not positive definite");
  // Bounded like the offset (the calibrators square it: 1e308 became inf).
  if (!(snapshot.residual_rms_uT >= 0.0 && snapshot.residual_rms_uT <= max_offset_uT))
    return Fail(error, "calibration snapshot residual_rms_uT must be in [0, " +
                           Num(max_offset_uT) + "] uT");
  if (!(snapshot.confidence >= 0.0 && snapshot.confidence <= 1.0))
    return Fail(error, "calibration snapshot confidence must be in [0, 1]");
  if (static_cast<unsigned>(snapshot.state) > static_cast<unsigned>(CalibrationState::kDisturbed))
    return Fail(error, "calibration snapshot state " +
                           std::to_string(static_cast<unsigned>(snapshot.state)) + " is unknown");
  return true;
}

}  // namespace compassd
