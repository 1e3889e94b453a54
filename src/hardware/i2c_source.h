// compassd — I2cSource: one magnetometer + one accelerometer driven directly
// over /dev/i2c-N by compassd's userspace chip drivers (no kernel driver).
//
// Typical use (the daemon's MakeSensorSource):
//
//   I2cSourceOptions options;          // or I2cSourceOptionsFromConfig(config.sensor.i2c)
//   options.magnetometer_chip = "hmc5883l";
//   std::string error;
//   std::unique_ptr<SensorSource> source = MakeI2cSource(options, &error);
//   if (!source || !source->Open(&error)) { log(error); ... }
//
// MakeI2cSource() checks the options (chips known, addresses valid, ranges
// and rates supported) without touching the bus. Open() opens one
// descriptor per chip, checks the adapter functionality and each chip's
// identity registers, and writes the configuration; after a fault the loop
// calls Close() and Open() again, which re-probes both chips (a chip swapped
// or reset while running is caught here, a reset chip is reconfigured).
//
// Read() (realtime): the magnetometer's status register decides — no new
// magnetometer data → kNotReady. The accelerometer is read in the same call;
// when it has no new data yet (slower rate) the previous accelerometer value
// is reused, and until a first accelerometer value exists Read() returns
// kNotReady. utime is CLOCK_MONOTONIC at the read, µs. Any failing
// transaction → kError with errno and a static `what` naming the chip kind
// and step; overflow / saturation → kRejected with the reason.
//
// nominal_rate_hz() is the magnetometer's output data rate, or 0 (the loop's
// rate rules) for a magnetometer triggered once per read (HMC5883L).
//
// Axes are the chips' own; the daemon applies the [frames] mount matrices.
#ifndef COMPASSD_HARDWARE_I2C_SOURCE_H_
#define COMPASSD_HARDWARE_I2C_SOURCE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "hardware/smbus_device.h"
#include "sources/sensor_source.h"

namespace compassd {

struct I2cSourceOptions {
  std::string bus = "/dev/i2c-1";          // i2c-dev node
  std::string magnetometer_chip = "qmc5883l";   // a registered magnetometer (chip_registry.h)
  int magnetometer_address = 0;            // 7-bit, 0x03..0x77; 0 = the chip's default
  std::string accelerometer_chip = "lis3dh";    // a registered accelerometer
  int accelerometer_address = 0;           // as magnetometer_address
  double magnetometer_range_uT = 0.0;      // ± full scale, µT, one the chip offers; 0 = default
  double accelerometer_range_g = 0.0;      // ± full scale, g, one the chip offers; 0 = default
  // Output data rates, Hz; rounded up to the next rate the chip offers;
  // 0 = the chip's default.
  double magnetometer_rate_hz = 0.0;
  double accelerometer_rate_hz = 0.0;
};

// Opens one chip: the real implementation is I2cDevice::Open(bus, address).
// Tests substitute a register-map fake.
using SmbusOpener = std::function<std::unique_ptr<SmbusDevice>(
    const std::string& bus, unsigned address, std::string* error)>;

// nullptr and *error (naming the option and the allowed values) if the
// options are invalid. No I/O.
std::unique_ptr<SensorSource> MakeI2cSource(const I2cSourceOptions& options, std::string* error);
// The same with another way to reach the chips (tests, benchmarks).
std::unique_ptr<SensorSource> MakeI2cSource(const I2cSourceOptions& options, SmbusOpener opener,
                                            std::string* error);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_I2C_SOURCE_H_
