// compassd — DataReadyOptions validation (shared by every libgpiod backend).
#include "hardware/data_ready_line.h"

namespace compassd {

std::string_view ToString(DataReadyEdge edge) {
  switch (edge) {
    case DataReadyEdge::kRising: return "rising";
    case DataReadyEdge::kFalling: return "falling";
    case DataReadyEdge::kBoth: return "both";
  }
  return "?";
}

bool DataReadyOptions::Validate(std::string* error) const {
  if (line < 0 || line > 65535) {
    *error = "[sensor.data_ready] line = " + std::to_string(line) +
             " is not a line offset (0..65535; `gpioinfo " +
             (gpio_chip.empty() ? std::string("gpiochip0") : gpio_chip) + "` lists them)";
    return false;
  }
  if (timeout_ms < 1 || timeout_ms > 60000) {
    *error = "[sensor.data_ready] timeout_ms = " + std::to_string(timeout_ms) +
             " is out of range (1..60000 ms: how long to wait for an edge before polling)";
    return false;
  }
  if (edge != DataReadyEdge::kRising && edge != DataReadyEdge::kFalling &&
      edge != DataReadyEdge::kBoth) {
    *error = "[sensor.data_ready] edge must be \"rising\", \"falling\" or \"both\"";
    return false;
  }
  if (consumer.empty()) {
    *error = "data-ready line: the consumer name must not be empty";
    return false;
  }
  return true;
}

}  // namespace compassd

// ---- messages shared by the backends (data_ready_errors.h) ----------------

#include <cerrno>
#include <cstring>

#include "hardware/data_ready_errors.h"

namespace compassd {

std::string GpioChipPath(const std::string& gpio_chip) {
  if (gpio_chip.find('/') != std::string::npos) return gpio_chip;
  return "/dev/" + gpio_chip;
}

std::string GpioChipOpenError(const DataReadyOptions& options, int e) {
  std::string text = "data-ready GPIO: cannot open GPIO chip '" + options.gpio_chip + "' (" +
                     GpioChipPath(options.gpio_chip) + "): " + std::strerror(e);
  if (e == ENOENT || e == ENODEV || e == ENOTTY) {
    text += " — check [sensor.data_ready] gpio_chip (`gpiodetect` lists the chips), or set it "
            "to \"\" to poll without a data-ready line";
  } else if (e == EACCES || e == EPERM) {
    text += " — permission denied: run compassd as a member of the group owning the chip "
            "(usually `gpio`)";
  }
  return text;
}

std::string GpioLineRangeError(const DataReadyOptions& options, unsigned num_lines) {
  return "data-ready GPIO: line " + std::to_string(options.line) + " does not exist on " +
         options.gpio_chip + ", which has " + std::to_string(num_lines) +
         " lines (0.." + std::to_string(num_lines == 0 ? 0 : num_lines - 1) +
         ") — check [sensor.data_ready] line (`gpioinfo " + options.gpio_chip + "`)";
}

std::string GpioLineRequestError(const DataReadyOptions& options, int e,
                                 const std::string& consumer) {
  std::string text = "data-ready GPIO: cannot request line " + std::to_string(options.line) +
                     " of " + options.gpio_chip + " for " + std::string(ToString(options.edge)) +
                     "-edge events: " + std::strerror(e);
  if (e == EBUSY) {
    text += " — the line is in use" + (consumer.empty() ? std::string() : " by '" + consumer + "'") +
            " (`gpioinfo " + options.gpio_chip + "`); free it or choose another line";
  } else if (e == EINVAL || e == EOPNOTSUPP) {
    text += " — the GPIO controller cannot report edges on this line";
  }
  return text;
}

}  // namespace compassd
