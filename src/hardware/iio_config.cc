#include "hardware/iio_config.h"

namespace compassd {

IioSourceOptions IioSourceOptionsFromConfig(const IioSensorConfig& iio,
                                            const FramesConfig& frames) {
  IioSourceOptions options;
  options.magnetometer = iio.magnetometer;
  options.accelerometer = iio.accelerometer;
  options.mode = iio.mode == IioMode::kBuffered ? IioReadMode::kBuffered : IioReadMode::kPolled;
  options.sampling_frequency_hz = iio.sampling_frequency_hz;
  options.trigger = iio.trigger;
  options.buffer_length = iio.buffer_length;
  options.watermark = iio.watermark;
  options.sysfs_root = iio.sysfs_root;
  options.dev_root = iio.dev_root;
  options.use_kernel_mount_matrix = frames.use_kernel_mount_matrix;
  return options;
}

}  // namespace compassd
