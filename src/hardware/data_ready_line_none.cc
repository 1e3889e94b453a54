// compassd — DataReadyLine when compassd was built without libgpiod.
#include "hardware/data_ready_line.h"

namespace compassd {

std::string_view DataReadyLine::LibraryVersion() { return "none (built without libgpiod)"; }

std::unique_ptr<DataReadyLine> DataReadyLine::Open(const DataReadyOptions& options,
                                                   std::string* error) {
  if (!options.Validate(error)) return nullptr;
  *error = "data-ready GPIO: compassd was built without libgpiod, so [sensor.data_ready] "
           "gpio_chip = \"" + options.gpio_chip + "\" cannot be used — install libgpiod-dev "
           "and rebuild, or set gpio_chip = \"\" to poll";
  return nullptr;
}

}  // namespace compassd
