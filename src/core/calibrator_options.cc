// compassd — choice of calibrator: validation and construction.
#include "compassd/calibrator_options.h"

#include <stdexcept>
#include <string>

namespace compassd {

bool CalibratorOptions::Validate(std::string* error) const {
  if (mode != CalibratorMode::kRls && mode != CalibratorMode::kBuffered) {
    if (error != nullptr)
      *error = "calibration.mode must be \"rls\" or \"buffered\", got value " +
               std::to_string(static_cast<unsigned>(mode));
    return false;
  }
  // Both tables are checked, whichever mode is selected: a typo in the
  // unused one is still a typo, and the mode can be switched on reload.
  return rls.Validate(error) && buffered.Validate(error);
}

std::unique_ptr<Calibrator> MakeCalibrator(const CalibratorOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  if (options.mode == CalibratorMode::kBuffered)
    return std::make_unique<BufferedCalibrator>(options.buffered);
  return std::make_unique<RlsCalibrator>(options.rls);
}

}  // namespace compassd
