// compassd — conventional buffered hard-iron calibration (for comparison).
//
// OWNER NOTE (remove when written): long-prose comment on the method the
// paper compares against (buffer of well-spaced samples, batch least-squares
// sphere fit once full enough), its invariants, and the CPU accounting.
#ifndef COMPASSD_BUFFERED_CALIBRATOR_H_
#define COMPASSD_BUFFERED_CALIBRATOR_H_

#include <string>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"

namespace compassd {

// Tuning of the buffered calibrator: the [calibration.buffered] table.
struct BufferedCalibratorOptions {
  int buffer_size = 200;                  // samples kept (ring buffer capacity)
  double min_sample_spacing_uT = 5.0;     // a sample closer than this to a kept one is skipped
  double min_fill_fraction = 0.5;         // fit once this fraction of the buffer is filled
  double field_min_uT = 22.0;             // plausible range of the fitted R
  double field_max_uT = 67.0;

  bool Validate(std::string* error) const;
};

class BufferedCalibrator final : public Calibrator {
 public:
  explicit BufferedCalibrator(const BufferedCalibratorOptions& options);
  // ... (owner completes)
};

}  // namespace compassd

#endif  // COMPASSD_BUFFERED_CALIBRATOR_H_
