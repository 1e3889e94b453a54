// compassd — from the config file's [sensor.iio] and [frames] tables
// (config/config.h) to IioSourceOptions.
//
// Mapping: every [sensor.iio] key maps to the option of the same name;
// [frames] use_kernel_mount_matrix maps to use_kernel_mount_matrix (the
// [frames] matrices themselves are applied by the daemon's loop, not here).
// Options without a config key keep their defaults: configfs_root
// (/sys/kernel/config) and buffer_timeout_s (0 = max(1 s, 10 periods)).
#ifndef COMPASSD_HARDWARE_IIO_CONFIG_H_
#define COMPASSD_HARDWARE_IIO_CONFIG_H_

#include "config/config.h"
#include "hardware/iio_source.h"

namespace compassd {

IioSourceOptions IioSourceOptionsFromConfig(const IioSensorConfig& iio,
                                            const FramesConfig& frames);

// The daemon's one call for [sensor] source = "iio": MakeIioSource from
// [sensor.iio] and [frames] use_kernel_mount_matrix (MakeSensorSource gets
// only SensorConfig, hence the flag), `log` receiving Open()'s choices.
// nullptr and *error for invalid values. Not opened. A [sensor.data_ready]
// line, if any, is attached by the caller (AttachDataReadyLine).
std::unique_ptr<SensorSource> MakeIioSensorSource(
    const SensorConfig& config, bool use_kernel_mount_matrix, std::string* error,
    std::function<void(const std::string&)> log = {});

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_CONFIG_H_
