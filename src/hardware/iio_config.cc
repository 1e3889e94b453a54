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
  options.magnetometer_scale_override_G = iio.magnetometer_scale_override;
  options.use_kernel_mount_matrix = frames.use_kernel_mount_matrix;
  return options;
}

std::unique_ptr<SensorSource> MakeIioSensorSource(const SensorConfig& config,
                                                  bool use_kernel_mount_matrix,
                                                  std::string* error,
                                                  std::function<void(const std::string&)> log) {
  FramesConfig frames;
  frames.use_kernel_mount_matrix = use_kernel_mount_matrix;
  IioSourceOptions options = IioSourceOptionsFromConfig(config.iio, frames);
  options.log = std::move(log);
  return MakeIioSource(options, error);
}

}  // namespace compassd
