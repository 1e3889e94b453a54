// compassd — names of the shared calibration enums.
#include "compassd/calibration.h"

namespace compassd {

std::string_view ToString(CalibratorMode mode) {
  switch (mode) {
    case CalibratorMode::kRls: return "rls";
    case CalibratorMode::kBuffered: return "buffered";
  }
  return "unknown";
}

std::string_view ToString(CalibrationState state) {
  switch (state) {
    case CalibrationState::kUncalibrated: return "uncalibrated";
    case CalibrationState::kConverging: return "converging";
    case CalibrationState::kCalibrated: return "calibrated";
    case CalibrationState::kDisturbed: return "disturbed";
  }
  return "unknown";
}

bool ParseCalibratorMode(std::string_view text, CalibratorMode* mode) {
  CalibratorMode parsed;
  if (text == "rls") {
    parsed = CalibratorMode::kRls;
  } else if (text == "buffered") {
    parsed = CalibratorMode::kBuffered;
  } else {
    return false;
  }
  if (mode != nullptr) *mode = parsed;
  return true;
}

}  // namespace compassd
