// compassd — config structs → hardware options.
#include "hardware/hardware_config.h"

namespace compassd {

I2cSourceOptions I2cSourceOptionsFromConfig(const I2cSensorConfig& config) {
  I2cSourceOptions options;
  options.bus = config.bus;
  options.magnetometer_chip = config.magnetometer_chip;
  options.magnetometer_address = config.magnetometer_address;
  options.accelerometer_chip = config.accelerometer_chip;
  options.accelerometer_address = config.accelerometer_address;
  options.magnetometer_range_uT = config.magnetometer_range_uT;
  options.accelerometer_range_g = config.accelerometer_range_g;
  options.magnetometer_rate_hz = config.data_rate_hz;
  options.accelerometer_rate_hz = config.data_rate_hz;
  return options;
}

DataReadyOptions DataReadyOptionsFromConfig(const DataReadyConfig& config) {
  DataReadyOptions options;
  options.gpio_chip = config.gpio_chip;
  options.line = config.line;
  switch (config.edge) {
    case GpioEdge::kRising: options.edge = DataReadyEdge::kRising; break;
    case GpioEdge::kFalling: options.edge = DataReadyEdge::kFalling; break;
    case GpioEdge::kBoth: options.edge = DataReadyEdge::kBoth; break;
  }
  options.active_low = config.active_low;
  options.timeout_ms = config.timeout_ms;
  return options;
}

}  // namespace compassd
