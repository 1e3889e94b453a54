// [sensor.iio] + [frames] → IioSourceOptions: every key reaches its option.
#include "hardware/iio_config.h"

#include <gtest/gtest.h>

namespace compassd {
namespace {

TEST(IioConfig, EveryKeyMaps) {
  IioSensorConfig iio;
  iio.magnetometer = "compass";
  iio.accelerometer = "iio:device3";
  iio.mode = IioMode::kBuffered;
  iio.sampling_frequency_hz = 50;
  iio.trigger = "hrtimer:compassd";
  iio.buffer_length = 128;
  iio.watermark = 4;
  iio.sysfs_root = "/tmp/sys";
  iio.dev_root = "/tmp/dev";
  iio.magnetometer_scale_override = 0.00092;
  FramesConfig frames;
  frames.use_kernel_mount_matrix = false;

  const IioSourceOptions options = IioSourceOptionsFromConfig(iio, frames);
  EXPECT_EQ(options.magnetometer, "compass");
  EXPECT_EQ(options.accelerometer, "iio:device3");
  EXPECT_EQ(options.mode, IioReadMode::kBuffered);
  EXPECT_DOUBLE_EQ(options.sampling_frequency_hz, 50);
  EXPECT_EQ(options.trigger, "hrtimer:compassd");
  EXPECT_EQ(options.buffer_length, 128);
  EXPECT_EQ(options.watermark, 4);
  EXPECT_EQ(options.sysfs_root, "/tmp/sys");
  EXPECT_EQ(options.dev_root, "/tmp/dev");
  EXPECT_DOUBLE_EQ(options.magnetometer_scale_override_G, 0.00092);
  EXPECT_FALSE(options.use_kernel_mount_matrix);
  EXPECT_EQ(options.Validate(), "");

  // Defaults of the config are valid options, polled, kernel matrix used.
  const IioSourceOptions defaults = IioSourceOptionsFromConfig({}, {});
  EXPECT_EQ(defaults.mode, IioReadMode::kPolled);
  EXPECT_TRUE(defaults.use_kernel_mount_matrix);
  EXPECT_EQ(defaults.sysfs_root, "/sys/bus/iio/devices");
  EXPECT_EQ(defaults.magnetometer_scale_override_G, 0.0);
  EXPECT_EQ(defaults.Validate(), "");
}

TEST(IioConfig, DaemonFactory) {
  SensorConfig config;
  config.source = SensorSourceKind::kIio;
  config.iio.magnetometer = "hmc5883l";
  std::string error;
  auto source = MakeIioSensorSource(config, true, &error);
  ASSERT_NE(source, nullptr) << error;
  EXPECT_EQ(source->identity().source, "iio");
  EXPECT_EQ(source->event_fd(), -1);  // polled, not opened
  config.iio.watermark = 0;
  EXPECT_EQ(MakeIioSensorSource(config, true, &error), nullptr);
  EXPECT_NE(error.find("[sensor.iio] watermark"), std::string::npos) << error;
}

}  // namespace
}  // namespace compassd
