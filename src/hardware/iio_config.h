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

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_CONFIG_H_
