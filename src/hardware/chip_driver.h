// compassd — ChipDriver: runs one ChipSpec (chip_spec.h) over an SmbusDevice.
//
// Lifecycle:
//   1. ChipDriver::Create(spec, full_scale, rate_hz, &error) — validates the
//      requested settings against the spec, no I/O. full_scale is ±µT for a
//      magnetometer and ±g for an accelerometer and must be one of the chip's
//      ranges (0 = the chip's default); rate_hz is rounded up to the next
//      rate the chip offers (0 = default) so that one data_rate_hz can serve
//      two chips with different rate tables; above the fastest rate is an
//      error. Errors list the allowed values.
//   2. Initialize(device, &error) — outside the realtime loop: checks the
//      adapter's functionality, the identity registers, then writes the
//      configuration. Called again by every re-open (re-probe after faults).
//   3. Read(device, &value_SI) — inside the loop: no allocation, no
//      exceptions; status byte read, burst read, decode.
#ifndef COMPASSD_HARDWARE_CHIP_DRIVER_H_
#define COMPASSD_HARDWARE_CHIP_DRIVER_H_

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include <Eigen/Core>

#include "hardware/chip_spec.h"
#include "hardware/smbus_device.h"
#include "sources/sensor_source.h"

namespace compassd {

class ChipDriver {
 public:
  // nullptr and *error if full_scale or rate_hz is not supported.
  static std::unique_ptr<ChipDriver> Create(const ChipSpec& spec, double full_scale,
                                            double rate_hz, std::string* error);

  // Identity check + configuration (see above). *error names the device
  // (device.description()), the chip and the fix.
  bool Initialize(SmbusDevice& device, std::string* error) const;
  // The identity check alone.
  bool CheckIdentity(SmbusDevice& device, std::string* error) const;
  // The configuration register writes for the chosen range and rate.
  ConfigWrites ConfigurationWrites() const;

  // One sample in SI units (µT or m/s²), chip axes. kNotReady when the
  // status register says no new data, kError with errno when a transaction
  // fails, kRejected on overflow / saturation. Realtime-safe.
  ReadResult Read(SmbusDevice& device, Eigen::Vector3d* value_SI) noexcept;
  // Decodes a burst (spec().data_length bytes) — the arithmetic of Read().
  ReadResult Decode(std::span<const uint8_t> burst, Eigen::Vector3d* value_SI) const noexcept;

  const ChipSpec& spec() const noexcept { return spec_; }
  const ChipRange& range() const noexcept { return range_; }
  const ChipRate& rate() const noexcept { return rate_; }
  // Samples the chip reported as overwritten before they were read.
  uint64_t overrun_count() const noexcept { return overrun_count_; }

 private:
  ChipDriver(const ChipSpec& spec, const ChipRange& range, const ChipRate& rate)
      : spec_(spec), range_(range), rate_(rate) {}

  const ChipSpec& spec_;
  const ChipRange& range_;
  const ChipRate& rate_;
  uint64_t overrun_count_ = 0;
};

// "0x48 0x34 0x33"
std::string FormatRegisterBytes(std::span<const uint8_t> bytes);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_CHIP_DRIVER_H_
