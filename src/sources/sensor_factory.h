// compassd — builds the SensorSource that [sensor] source selects.
//
// Runs outside the realtime loop (start-up, reload). Returns nullptr with a
// message in *error when the source cannot be built (unknown kind, a
// hardware source not compiled in). The source is not opened yet: the
// caller calls Open() and reports its error. With the hardware module in the
// build, "iio" and "i2c" come from its factories (MakeIioSensorSource,
// MakeI2cSensorSource), with the [sensor.data_ready] line attached.
#ifndef COMPASSD_SOURCES_SENSOR_FACTORY_H_
#define COMPASSD_SOURCES_SENSOR_FACTORY_H_

#include <functional>
#include <memory>
#include <string>

#include "config/config.h"
#include "sources/sensor_source.h"

namespace compassd {

std::unique_ptr<SensorSource> MakeSensorSource(const SensorConfig& config, std::string* error);

// The same with the [frames] table (use_kernel_mount_matrix selects whether
// an IIO source applies the kernel's in_*_mount_matrix) and a logger for the
// hardware sources' Open()-time choices (which device, which chip).
std::unique_ptr<SensorSource> MakeSensorSource(const SensorConfig& config,
                                               const FramesConfig& frames, std::string* error,
                                               std::function<void(const std::string&)> log = {});

}  // namespace compassd

#endif  // COMPASSD_SOURCES_SENSOR_FACTORY_H_
