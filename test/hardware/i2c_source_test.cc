// I2cSource: option checks, open/probe, combined reads, faults and re-probe,
// and the real /dev/i2c backend's message for a missing bus.
#include "hardware/i2c_source.h"

#include <cerrno>
#include <system_error>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fake_smbus_bus.h"
#include "hardware/chip_registry.h"
#include "hardware/data_ready_source.h"
#include "hardware/hardware_config.h"
#include "hardware/i2c_device.h"

namespace compassd {
namespace {

using ::testing::HasSubstr;
using testing::FakeSmbusBus;

I2cSourceOptions HmcAdxl() {
  I2cSourceOptions options;
  options.bus = "/dev/i2c-1";
  options.magnetometer_chip = "hmc5883l";
  options.accelerometer_chip = "adxl345";
  return options;
}

struct Rig {
  FakeSmbusBus bus;
  std::unique_ptr<SensorSource> source;
  explicit Rig(const I2cSourceOptions& options = HmcAdxl()) {
    bus.AddChip(0x1e, *FindChipSpec(options.magnetometer_chip));
    bus.AddChip(0x53, *FindChipSpec(options.accelerometer_chip));
    std::string error;
    source = MakeI2cSource(options, bus.opener(), &error);
    EXPECT_NE(source, nullptr) << error;
  }
};

std::string MakeError(const I2cSourceOptions& options) {
  std::string error;
  EXPECT_EQ(MakeI2cSource(options, &error), nullptr);
  return error;
}

TEST(I2cSourceOptionsTest, UnknownChipListsTheKnownOnes) {
  I2cSourceOptions options = HmcAdxl();
  options.magnetometer_chip = "ak8963";
  EXPECT_EQ(MakeError(options),
            "[sensor.i2c] magnetometer_chip = \"ak8963\" is not a known magnetometer; choose one "
            "of: " + ListChipNames(SensorKind::kMagnetometer));
  options = HmcAdxl();
  options.accelerometer_chip = "hmc5883l";
  EXPECT_THAT(MakeError(options), HasSubstr("is not a known accelerometer (it is a magnetometer)"));
}

TEST(I2cSourceOptionsTest, BadAddressRangeAndSharedAddress) {
  I2cSourceOptions options = HmcAdxl();
  options.magnetometer_address = 0x80;
  EXPECT_THAT(MakeError(options), HasSubstr("magnetometer_address = 128 is not a 7-bit I2C address"));
  options = HmcAdxl();
  options.accelerometer_address = 0x1e;
  EXPECT_THAT(MakeError(options), HasSubstr("both at 0x1e on /dev/i2c-1"));
  options = HmcAdxl();
  options.accelerometer_range_g = 3;
  EXPECT_THAT(MakeError(options), HasSubstr("[sensor.i2c] adxl345 (accelerometer): range ±3 g"));
  options = HmcAdxl();
  options.bus.clear();
  EXPECT_THAT(MakeError(options), HasSubstr("bus is empty"));
}

TEST(I2cSourceTest, IdentityNamesBusAddressesAndChips) {
  Rig rig;
  const SensorIdentity& id = rig.source->identity();
  EXPECT_EQ(id.source, "i2c");
  EXPECT_EQ(id.mag_device, "/dev/i2c-1@0x1e");
  EXPECT_EQ(id.mag_chip, "hmc5883l");
  EXPECT_EQ(id.accel_device, "/dev/i2c-1@0x53");
  EXPECT_EQ(id.accel_chip, "adxl345");
  EXPECT_EQ(rig.source->nominal_rate_hz(), 0.0);  // HMC5883L: triggered, loop rate rules
  EXPECT_EQ(rig.source->event_fd(), -1);
}

TEST(I2cSourceTest, ReadsBothChipsInSiUnits) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  ImuSample sample;
  const ReadResult r = rig.source->Read(&sample);
  ASSERT_EQ(r.status, ReadStatus::kOk);
  EXPECT_NEAR(sample.mag_device_uT.x(), 20.0, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.y(), -10.0, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.z(), 40.0, 1e-12);
  EXPECT_NEAR(sample.accel_device_mps2.z(), kStandardGravity_mps2, 1e-12);
  EXPECT_GT(sample.utime, 0);
}

TEST(I2cSourceTest, SlowAccelerometerReusesItsLastValue) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  FakeSmbusBus::Chip& accel = rig.bus.chip(0x53);
  accel.registers[0x30] = 0x00;  // no accelerometer data yet
  ImuSample sample;
  EXPECT_EQ(rig.source->Read(&sample).status, ReadStatus::kNotReady);
  accel.registers[0x30] = 0x80;
  ASSERT_EQ(rig.source->Read(&sample).status, ReadStatus::kOk);
  accel.registers[0x30] = 0x00;
  accel.registers[0x36] = 0x55;  // would change Z if it were read
  ImuSample next;
  ASSERT_EQ(rig.source->Read(&next).status, ReadStatus::kOk);
  EXPECT_EQ(next.accel_device_mps2, sample.accel_device_mps2);
}

TEST(I2cSourceTest, MagnetometerNotReadyIsNotReady) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  rig.bus.chip(0x1e).registers[0x09] = 0x00;
  ImuSample sample;
  EXPECT_EQ(rig.source->Read(&sample).status, ReadStatus::kNotReady);
}

TEST(I2cSourceTest, IoErrorThenReopenReprobes) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  rig.bus.chip(0x1e).fail_errno = EIO;
  ImuSample sample;
  ReadResult r = rig.source->Read(&sample);
  EXPECT_EQ(r.status, ReadStatus::kError);
  EXPECT_EQ(r.errno_value, EIO);
  EXPECT_STREQ(r.what, "i2c magnetometer: status register read failed");
  // The chip comes back as something else: re-open re-checks the identity.
  rig.bus.chip(0x1e).fail_errno = 0;
  rig.bus.chip(0x1e).registers[0x0a] = 0x00;
  rig.source->Close();
  EXPECT_FALSE(rig.source->Open(&error));
  EXPECT_THAT(error, HasSubstr("/dev/i2c-1 0x1e: expected HMC5883L identification 'H43'"));
  EXPECT_EQ(rig.source->Read(&sample).status, ReadStatus::kError);  // closed
  // Restored: the re-open reconfigures the chip.
  rig.bus.chip(0x1e).registers[0x0a] = 0x48;
  rig.bus.chip(0x1e).writes.clear();
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  EXPECT_FALSE(rig.bus.chip(0x1e).writes.empty());
  EXPECT_EQ(rig.source->Read(&sample).status, ReadStatus::kOk);
}

TEST(I2cSourceTest, VanishedAccelerometerIsEnxio) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  rig.bus.RemoveChip(0x53);
  ImuSample sample;
  const ReadResult r = rig.source->Read(&sample);
  EXPECT_EQ(r.status, ReadStatus::kError);
  EXPECT_EQ(r.errno_value, ENXIO);
  EXPECT_STREQ(r.what, "i2c accelerometer: status register read failed");
  EXPECT_FALSE(rig.source->Open(&error));
  EXPECT_THAT(error, HasSubstr("/dev/i2c-1 0x53: reading the ADXL345 identification"));
}

TEST(I2cSourceTest, SaturatedMagnetometerIsRejected) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(rig.source->Open(&error)) << error;
  rig.bus.chip(0x1e).registers[0x03] = 0x07;  // X = 0x07da = 2010 … 
  rig.bus.chip(0x1e).registers[0x04] = 0xff;  // … 0x07ff = 2047: full scale
  ImuSample sample;
  const ReadResult r = rig.source->Read(&sample);
  EXPECT_EQ(r.status, ReadStatus::kRejected);
  EXPECT_THAT(r.what, HasSubstr("raise magnetometer_range_uT"));
}

TEST(I2cSourceTest, StChipsOnTheirDefaultAddresses) {
  I2cSourceOptions options;
  options.magnetometer_chip = "lis3mdl";
  options.accelerometer_chip = "lis3dh";
  FakeSmbusBus bus;
  bus.AddChip(0x1e, *FindChipSpec("lis3mdl"));
  bus.AddChip(0x18, *FindChipSpec("lis3dh"));
  std::string error;
  auto source = MakeI2cSource(options, bus.opener(), &error);
  ASSERT_NE(source, nullptr) << error;
  ASSERT_TRUE(source->Open(&error)) << error;
  ImuSample sample;
  ASSERT_EQ(source->Read(&sample).status, ReadStatus::kOk);
  EXPECT_NEAR(sample.accel_device_mps2.z(), kStandardGravity_mps2, 1e-12);
  EXPECT_NEAR(sample.mag_device_uT.x(), 1368.0 * 100.0 / 6842.0, 1e-12);
}

TEST(I2cSourceTest, MissingBusGivesTheFix) {
  I2cSourceOptions options = HmcAdxl();
  options.bus = "/dev/i2c-99";
  std::string error;
  auto source = MakeI2cSource(options, &error);  // the real /dev/i2c backend
  ASSERT_NE(source, nullptr) << error;
  EXPECT_FALSE(source->Open(&error));
  EXPECT_THAT(error, HasSubstr("i2c magnetometer HMC5883L: cannot open I2C bus /dev/i2c-99"));
  EXPECT_THAT(error, HasSubstr("i2cdetect -l"));
  EXPECT_THAT(error, HasSubstr("modprobe i2c-dev"));
}

TEST(I2cDeviceTest, ThrowsSystemErrorWithErrno) {
  try {
    I2cDevice device("/dev/i2c-99", 0x1e);
    FAIL() << "opened /dev/i2c-99";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), ENOENT);
    EXPECT_THAT(e.what(), HasSubstr("cannot open I2C bus /dev/i2c-99"));
  }
  EXPECT_THROW(I2cDevice("/dev/null", 0x90), std::system_error);  // not a 7-bit address
  std::string error;
  EXPECT_EQ(I2cDevice::Open("/dev/null", 0x1e, &error), nullptr);  // not an i2c-dev node
  EXPECT_THAT(error, HasSubstr("/dev/null: ioctl(I2C_FUNCS) failed — is this an i2c-dev node?"));
}

TEST(HardwareConfigTest, MapsTheConfigTables) {
  I2cSensorConfig config;
  config.bus = "/dev/i2c-7";
  config.magnetometer_chip = "lis3mdl";
  config.magnetometer_address = 0x1c;
  config.accelerometer_chip = "mpu6050";
  config.accelerometer_address = 0x69;
  config.magnetometer_range_uT = 800;
  config.accelerometer_range_g = 4;
  config.data_rate_hz = 50;
  const I2cSourceOptions options = I2cSourceOptionsFromConfig(config);
  EXPECT_EQ(options.bus, "/dev/i2c-7");
  EXPECT_EQ(options.magnetometer_chip, "lis3mdl");
  EXPECT_EQ(options.magnetometer_address, 0x1c);
  EXPECT_EQ(options.accelerometer_chip, "mpu6050");
  EXPECT_EQ(options.accelerometer_address, 0x69);
  EXPECT_EQ(options.magnetometer_range_uT, 800);
  EXPECT_EQ(options.accelerometer_range_g, 4);
  EXPECT_EQ(options.magnetometer_rate_hz, 50);
  EXPECT_EQ(options.accelerometer_rate_hz, 50);
  std::string error;
  EXPECT_NE(MakeI2cSource(options, &error), nullptr) << error;

  DataReadyConfig ready;
  ready.gpio_chip = "gpiochip2";
  ready.line = 17;
  ready.edge = GpioEdge::kFalling;
  ready.active_low = true;
  ready.timeout_ms = 250;
  const DataReadyOptions line = DataReadyOptionsFromConfig(ready);
  EXPECT_EQ(line.gpio_chip, "gpiochip2");
  EXPECT_EQ(line.line, 17);
  EXPECT_EQ(line.edge, DataReadyEdge::kFalling);
  EXPECT_TRUE(line.active_low);
  EXPECT_EQ(line.timeout_ms, 250);
}

TEST(HardwareConfigTest, DataReadyLineIsAttachedWhenConfigured) {
  SensorConfig config;
  std::string error;
  auto plain = MakeI2cSensorSource(config, &error);
  ASSERT_NE(plain, nullptr) << error;
  EXPECT_EQ(dynamic_cast<DataReadySource*>(plain.get()), nullptr);
  config.data_ready.gpio_chip = "gpiochip99";
  config.data_ready.timeout_ms = 40;
  auto woken = MakeI2cSensorSource(config, &error);
  ASSERT_NE(woken, nullptr) << error;
  auto* data_ready = dynamic_cast<DataReadySource*>(woken.get());
  ASSERT_NE(data_ready, nullptr);
  EXPECT_EQ(data_ready->timeout_ms(), 40);
  EXPECT_EQ(woken->identity().source, "i2c");
  config.data_ready.timeout_ms = 0;
  EXPECT_EQ(MakeI2cSensorSource(config, &error), nullptr);
  EXPECT_THAT(error, HasSubstr("timeout_ms = 0"));
  config.i2c.magnetometer_chip = "nope";
  EXPECT_EQ(MakeI2cSensorSource(config, &error), nullptr);
  EXPECT_THAT(error, HasSubstr("magnetometer_chip = \"nope\""));
}

TEST(HardwareConfigTest, ShippedDefaultsMakeASource) {
  std::string error;
  EXPECT_NE(MakeI2cSource(I2cSourceOptionsFromConfig(I2cSensorConfig{}), &error), nullptr)
      << error;
}

}  // namespace
}  // namespace compassd
