// compassd — config structs → hardware options.
#include "hardware/hardware_config.h"

#include <utility>

#include "hardware/data_ready_source.h"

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

std::unique_ptr<SensorSource> AttachDataReadyLine(std::unique_ptr<SensorSource> source,
                                                  const DataReadyConfig& config,
                                                  std::string* error) {
  if (source == nullptr) return nullptr;
  DataReadyOptions options = DataReadyOptionsFromConfig(config);
  if (!options.enabled()) return source;
  if (!options.Validate(error)) return nullptr;
  return std::make_unique<DataReadySource>(std::move(source), std::move(options));
}

std::unique_ptr<SensorSource> MakeI2cSensorSource(const SensorConfig& config, std::string* error) {
  return AttachDataReadyLine(MakeI2cSource(I2cSourceOptionsFromConfig(config.i2c), error),
                             config.data_ready, error);
}

}  // namespace compassd
