// compassd — the error messages shared by the libgpiod v1 and v2 backends of
// DataReadyLine (so that both name the chip, the line and the fix alike).
#ifndef COMPASSD_HARDWARE_DATA_READY_ERRORS_H_
#define COMPASSD_HARDWARE_DATA_READY_ERRORS_H_

#include <string>

#include "hardware/data_ready_line.h"

namespace compassd {

// "/dev/gpiochip0" for "gpiochip0"; paths are returned unchanged.
std::string GpioChipPath(const std::string& gpio_chip);
// Opening the chip failed with errno e.
std::string GpioChipOpenError(const DataReadyOptions& options, int e);
// The line offset is beyond the chip's num_lines lines.
std::string GpioLineRangeError(const DataReadyOptions& options, unsigned num_lines);
// Requesting the line failed with errno e; consumer = its holder ("" unknown).
std::string GpioLineRequestError(const DataReadyOptions& options, int e,
                                 const std::string& consumer);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_DATA_READY_ERRORS_H_
