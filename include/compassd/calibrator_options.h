// compassd — choice of calibrator and its tuning: the [calibration] table.
//
// [calibration.soft_iron] maps onto SoftIronOptions (the soft-iron stage).
//
// mode selects the calibrator ("rls", the paper's sequential method and the
// default, or "buffered", the conventional batch fit kept for comparison);
// the [calibration.rls] and [calibration.buffered] tables map one to one
// onto RlsCalibratorOptions and BufferedCalibratorOptions (field name = TOML
// key). Validate() checks both tables whatever the mode, and every message
// names the key ("calibration.rls.forgetting_factor must be in (0, 1], got
// 1.5").
#ifndef COMPASSD_CALIBRATOR_OPTIONS_H_
#define COMPASSD_CALIBRATOR_OPTIONS_H_

#include <memory>
#include <string>

#include "compassd/buffered_calibrator.h"
#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "compassd/rls_calibrator.h"
#include "compassd/soft_iron_estimator.h"

namespace compassd {

struct CalibratorOptions {
  CalibratorMode mode = CalibratorMode::kRls;
  RlsCalibratorOptions rls;
  BufferedCalibratorOptions buffered;
  // [calibration.soft_iron]: with enabled or a known correction,
  // MakeCalibrator wraps the selected calibrator in a SoftIronCalibrator
  // (compassd/soft_iron_calibrator.h) — except mode "buffered" with enabled
  // and no known correction, which becomes the conventional buffered
  // ellipsoid fit (compassd/buffered_ellipsoid_calibrator.h); with neither,
  // the selected calibrator runs alone (a sphere).
  SoftIronOptions soft_iron;

  bool Validate(std::string* error) const;
};

// Builds the calibrator the options select. Called at start-up and on
// reload, never from the realtime loop. Throws std::invalid_argument with
// Validate()'s message if the options are invalid.
std::unique_ptr<Calibrator> MakeCalibrator(const CalibratorOptions& options);

}  // namespace compassd

#endif  // COMPASSD_CALIBRATOR_OPTIONS_H_
