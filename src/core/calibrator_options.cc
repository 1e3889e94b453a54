// compassd — choice of calibrator: validation and construction.
#include "compassd/calibrator_options.h"

#include <stdexcept>
#include <utility>
#include <string>

#include "compassd/buffered_ellipsoid_calibrator.h"
#include "compassd/soft_iron_calibrator.h"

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
  return rls.Validate(error) && buffered.Validate(error) && soft_iron.Validate(error);
}

std::unique_ptr<Calibrator> MakeCalibrator(const CalibratorOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  std::unique_ptr<Calibrator> sphere;
  double field_min_uT = options.rls.field_min_uT, field_max_uT = options.rls.field_max_uT;
  if (options.mode == CalibratorMode::kBuffered) {
    sphere = std::make_unique<BufferedCalibrator>(options.buffered);
    field_min_uT = options.buffered.field_min_uT;
    field_max_uT = options.buffered.field_max_uT;
  } else {
    sphere = std::make_unique<RlsCalibrator>(options.rls);
  }
  if (!options.soft_iron.enabled && !options.soft_iron.use_known_correction) return sphere;
  // The buffered mode learns W the conventional way: an ellipsoid fitted
  // over its own buffer (compassd/buffered_ellipsoid_calibrator.h). A known
  // W instead whitens the samples of the buffered sphere fit (the stage).
  if (options.mode == CalibratorMode::kBuffered && !options.soft_iron.use_known_correction) {
    return std::make_unique<BufferedEllipsoidCalibrator>(options.buffered, options.soft_iron);
  }
  return std::make_unique<SoftIronCalibrator>(std::move(sphere), options.soft_iron,
                                              field_min_uT, field_max_uT);
}

}  // namespace compassd
