// compassd — from the config file's [sensor.i2c] and [sensor.data_ready]
// tables (config/config.h) to the hardware module's option structs.
//
// The single [sensor.i2c] data_rate_hz feeds both chips; each driver rounds
// it up to the next rate its chip offers (chip_driver.h), so one value
// works for a pair with different rate tables.
#ifndef COMPASSD_HARDWARE_HARDWARE_CONFIG_H_
#define COMPASSD_HARDWARE_HARDWARE_CONFIG_H_

#include <memory>
#include <string>

#include "config/config.h"
#include "hardware/data_ready_line.h"
#include "hardware/i2c_source.h"

namespace compassd {

I2cSourceOptions I2cSourceOptionsFromConfig(const I2cSensorConfig& config);
DataReadyOptions DataReadyOptionsFromConfig(const DataReadyConfig& config);

// Wraps source in a DataReadySource when [sensor.data_ready] gpio_chip is
// set (any source: i2c, iio polled); returns it unchanged otherwise. nullptr
// and *error when the [sensor.data_ready] values are invalid. Not opened.
std::unique_ptr<SensorSource> AttachDataReadyLine(std::unique_ptr<SensorSource> source,
                                                  const DataReadyConfig& config,
                                                  std::string* error);

// The daemon's one call for source = "i2c": MakeI2cSource from
// [sensor.i2c], with the [sensor.data_ready] line attached. Not opened.
std::unique_ptr<SensorSource> MakeI2cSensorSource(const SensorConfig& config, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_HARDWARE_CONFIG_H_
