// compassd — from the config file's [sensor.i2c] and [sensor.data_ready]
// tables (config/config.h) to the hardware module's option structs.
//
// The single [sensor.i2c] data_rate_hz feeds both chips; each driver rounds
// it up to the next rate its chip offers (chip_driver.h), so one value
// works for a pair with different rate tables.
#ifndef COMPASSD_HARDWARE_HARDWARE_CONFIG_H_
#define COMPASSD_HARDWARE_HARDWARE_CONFIG_H_

#include "config/config.h"
#include "hardware/data_ready_line.h"
#include "hardware/i2c_source.h"

namespace compassd {

I2cSourceOptions I2cSourceOptionsFromConfig(const I2cSensorConfig& config);
DataReadyOptions DataReadyOptionsFromConfig(const DataReadyConfig& config);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_HARDWARE_CONFIG_H_
