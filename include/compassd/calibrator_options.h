// compassd — choice of calibrator and its tuning: the [calibration] table.
#ifndef COMPASSD_CALIBRATOR_OPTIONS_H_
#define COMPASSD_CALIBRATOR_OPTIONS_H_

#include <memory>
#include <string>

#include "compassd/buffered_calibrator.h"
#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "compassd/rls_calibrator.h"

namespace compassd {

struct CalibratorOptions {
  CalibratorMode mode = CalibratorMode::kRls;
  RlsCalibratorOptions rls;
  BufferedCalibratorOptions buffered;

  bool Validate(std::string* error) const;
};

// Builds the calibrator the options select. Called at start-up and on
// reload, never from the realtime loop.
std::unique_ptr<Calibrator> MakeCalibrator(const CalibratorOptions& options);

}  // namespace compassd

#endif  // COMPASSD_CALIBRATOR_OPTIONS_H_
