// compassd — sequential hard-iron calibration by recursive least squares.
//
// OWNER NOTE (remove when written): the long-prose header comment stating the
// math (eqs. 7–9 of the paper), the invariants, and the design of the
// robustness extensions (anti-windup, disturbance gating, re-convergence,
// state/confidence, plausibility) goes here.
#ifndef COMPASSD_RLS_CALIBRATOR_H_
#define COMPASSD_RLS_CALIBRATOR_H_

#include <string>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"

namespace compassd {

// Tuning of the RLS calibrator. Field names are the config file's keys in
// the [calibration.rls] table (see config/compassd.toml).
struct RlsCalibratorOptions {
  double forgetting_factor = 0.995;       // ρ in (0, 1]
  double initial_covariance = 1.0e4;      // α: P0 = α·I
  Eigen::Vector3d initial_offset_uT = Eigen::Vector3d::Zero();
  double initial_field_uT = 45.0;         // initial R
  double field_min_uT = 22.0;             // plausible range of R (Earth's field)
  double field_max_uT = 67.0;
  double min_sample_spacing_uT = 1.5;     // anti-windup: novelty needed to update
  double disturbance_gate_uT = 4.0;       // |residual| above this rejects a sample
  double relearn_after_s = 1.0;           // persistent misfit before re-learning
  double calibrated_sigma_uT = 1.0;       // offset σ below which state = calibrated

  // Returns false and explains in *error if a value is out of range.
  bool Validate(std::string* error) const;
};

class RlsCalibrator final : public Calibrator {
 public:
  explicit RlsCalibrator(const RlsCalibratorOptions& options);
  // ... (owner completes)
};

}  // namespace compassd

#endif  // COMPASSD_RLS_CALIBRATOR_H_
