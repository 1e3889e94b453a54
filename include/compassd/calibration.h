// compassd — the vocabulary shared by every hard-iron calibrator.
//
// A calibrator consumes raw magnetometer samples m (device frame, µT) and
// estimates the hard-iron offset c and the magnitude R of the ambient field,
// so that the corrected field is
//
//     mag_cal_device_uT = soft_iron_correction · (m − c),   |mag_cal| ≈ R.
//
// (soft_iron_correction is the identity unless a calibrator estimates an
// ellipsoid.) The estimate carries a state for clients, a confidence in
// [0, 1] and sample counters; a verdict on every sample tells the caller
// whether the sample was used and whether it was inconsistent with the
// current sphere (a disturbance: heading from it is unreliable).
#ifndef COMPASSD_CALIBRATION_H_
#define COMPASSD_CALIBRATION_H_

#include <cstdint>
#include <string_view>

#include <Eigen/Core>

namespace compassd {

// Which calibration method runs. Values are stable: they are published over
// LCM and persisted.
enum class CalibratorMode : uint8_t {
  kRls = 0,       // sequential recursive least squares (the paper's method)
  kBuffered = 1,  // conventional buffer + batch sphere fit (for comparison)
};

// Calibration state reported to clients. Values are stable (LCM, state file).
enum class CalibrationState : uint8_t {
  kUncalibrated = 0,  // no usable estimate yet: heading must not be trusted
  kConverging = 1,    // an estimate exists but its uncertainty is still large
  kCalibrated = 2,    // converged: offset uncertainty below the threshold
  kDisturbed = 3,     // converged, but recent samples do not fit the sphere
};

std::string_view ToString(CalibratorMode mode);
std::string_view ToString(CalibrationState state);
// Parses "rls" / "buffered"; returns false for anything else.
bool ParseCalibratorMode(std::string_view text, CalibratorMode* mode);

// The calibrator's current belief. Plain data; cheap to copy.
struct CalibrationEstimate {
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();  // hard iron c, device frame
  double field_uT = 0.0;                                 // ambient field magnitude R
  // Maps (m − c) to the corrected field; identity without a soft-iron stage.
  Eigen::Matrix3d soft_iron_correction = Eigen::Matrix3d::Identity();
  // 1-σ uncertainty of each offset component, µT (from P and residuals).
  Eigen::Vector3d offset_sigma_uT = Eigen::Vector3d::Constant(1e3);
  double residual_rms_uT = 0.0;  // recent RMS of |m − c| − R over accepted samples
  double confidence = 0.0;       // [0, 1]; 1 = fully trusted
  CalibrationState state = CalibrationState::kUncalibrated;
  uint64_t accepted_samples = 0;  // samples that updated the estimate
  uint64_t rejected_samples = 0;  // samples gated out (disturbance, implausible)
  uint64_t skipped_samples = 0;   // samples that carried no new information
  // Soft-iron stage (compassd/soft_iron_calibrator.h): the fraction of the
  // direction bins holding samples, [0, 1] (0 without the stage), and
  // whether soft_iron_correction is a learnt or configured W (not identity
  // by default).
  double soft_iron_coverage = 0.0;
  bool soft_iron_adopted = false;

  // The corrected field for a raw sample.
  Eigen::Vector3d Correct(const Eigen::Vector3d& mag_device_uT) const {
    return soft_iron_correction * (mag_device_uT - offset_uT);
  }
};

// What the calibrator did with one sample.
struct SampleVerdict {
  bool accepted = false;    // the sample updated the estimate
  bool disturbed = false;   // the sample is inconsistent with the current sphere
  double residual_uT = 0.0; // |m − c| − R against the estimate before the update
};

// Everything needed to resume a calibration after a restart. Persisted by
// the daemon (with the sensor identity and a format version around it).
struct CalibrationSnapshot {
  CalibratorMode mode = CalibratorMode::kRls;
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();
  double field_uT = 0.0;
  Eigen::Matrix3d soft_iron_correction = Eigen::Matrix3d::Identity();
  // RLS covariance of the state (calibrator-defined parametrisation).
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();
  double residual_rms_uT = 0.0;
  double confidence = 0.0;
  CalibrationState state = CalibrationState::kUncalibrated;
  uint64_t accepted_samples = 0;
  uint64_t rejected_samples = 0;
  // Soft-iron coverage when the snapshot was taken (state file version 2).
  double soft_iron_coverage = 0.0;
};

// CPU cost bookkeeping for the paper's comparison (Fig. 8), measured with the
// thread CPU clock where it is affordable.
struct CalibratorCost {
  uint64_t fits = 0;              // batch fits run (buffered mode)
  double last_fit_cpu_ns = 0.0;   // CPU time of the most recent fit
  double total_fit_cpu_ns = 0.0;  // CPU time of all fits
};

}  // namespace compassd

#endif  // COMPASSD_CALIBRATION_H_
