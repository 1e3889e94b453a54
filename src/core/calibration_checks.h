// compassd — checks shared inside compassd_core: the option range check of
// the heading solver and filter, and the CalibrationSnapshot checks of the
// calibrators.
//
// Internal to compassd_core. Both sphere calibrators' Restore() accept a
// snapshot only if it passes CheckSphereCalibratorSnapshot() (the mode,
// ValidateCalibrationSnapshot() and the soft-iron correction). The daemon
// does not call this directly: it restores through Calibrator::Restore().
#ifndef COMPASSD_CORE_CALIBRATION_CHECKS_H_
#define COMPASSD_CORE_CALIBRATION_CHECKS_H_

#include <string>
#include <string_view>

#include "compassd/calibration.h"

namespace compassd {
namespace internal {

// printf "%g" of `value`, as used in every core error message.
std::string Num(double value);

// Sets *error to `message` when `error` is not null; returns false.
bool Fail(std::string* error, const std::string& message);

// True when `value` is finite and in [lo, hi] (in (lo, hi] when lo_open).
// Otherwise false, and *error (when not null) is
// "<table>.<key>: must be in [lo, hi], got <value>", the config file's key.
bool CheckRange(std::string_view table, std::string_view key, double value, double lo,
                double hi, bool lo_open, std::string* error);

// A saved soft-iron correction W as the soft-iron stage writes it: finite,
// symmetric, positive definite, condition number <= max_condition and
// det W = 1 (to 1e-6). Returns false with a "calibration snapshot
// soft_iron_correction ..." message otherwise.
bool CheckSoftIronCorrection(const Eigen::Matrix3d& w, double max_condition, std::string* error);

// What a sphere calibrator (RLS or buffered) accepts in Restore():
// snapshot.mode == `mode`, ValidateCalibrationSnapshot() with the given
// bounds, and a soft-iron correction that is the identity or passes
// CheckSoftIronCorrection(·, 10): a correction saved while
// [calibration.soft_iron] was on restores as hard iron, since the offset c
// is the raw-space centre either way (mag_cal = W (m − c)); the caller
// drops W, and the daemon warns (persistence.cc).
bool CheckSphereCalibratorSnapshot(const CalibrationSnapshot& snapshot, CalibratorMode mode,
                                   double max_offset_uT, double field_min_uT,
                                   double field_max_uT, std::string* error);

}  // namespace internal

// Checks the calibrator-independent invariants of `snapshot`, in this order:
//   - offset_uT finite and |offset_uT| <= max_offset_uT;
//   - field_uT in [field_min_uT, field_max_uT] (NaN fails);
//   - covariance finite, symmetric (‖P − Pᵀ‖ <= 1e-9·max(1, ‖P‖)) and
//     positive definite (Cholesky succeeds);
//   - residual_rms_uT finite and >= 0;
//   - confidence in [0, 1];
//   - state one of the known CalibrationState values.
// Does not look at mode or soft_iron_correction. Returns false and, when
// `error` is not null, sets it to a message starting "calibration snapshot"
// on the first check that fails; returns true and leaves `error` untouched
// otherwise.
bool ValidateCalibrationSnapshot(const CalibrationSnapshot& snapshot, double max_offset_uT,
                                 double field_min_uT, double field_max_uT,
                                 std::string* error);

}  // namespace compassd

#endif  // COMPASSD_CORE_CALIBRATION_CHECKS_H_
