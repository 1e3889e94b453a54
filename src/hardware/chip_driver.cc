// compassd — ChipDriver: probe, configure, burst read and decode of a ChipSpec.
#include "hardware/chip_driver.h"

#include <array>
#include <cassert>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "hardware/chip_registry.h"

namespace compassd {

std::string_view ToString(SensorKind kind) {
  return kind == SensorKind::kMagnetometer ? "magnetometer" : "accelerometer";
}

std::string FormatRegisterBytes(std::span<const uint8_t> bytes) {
  std::string text;
  for (const uint8_t b : bytes) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "%s0x%02x", text.empty() ? "" : " ", b);
    text += hex;
  }
  return text;
}

namespace {

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

const char* RangeUnit(SensorKind kind) { return kind == SensorKind::kMagnetometer ? "µT" : "g"; }
const char* RangeKey(SensorKind kind) {
  return kind == SensorKind::kMagnetometer ? "magnetometer_range_uT" : "accelerometer_range_g";
}

std::string ListRanges(const ChipSpec& spec) {
  std::string list;
  for (const ChipRange& r : spec.ranges) {
    list += (list.empty() ? "±" : ", ±") + Number(r.full_scale);
  }
  return list + " " + RangeUnit(spec.kind);
}

std::string ListRates(const ChipSpec& spec) {
  std::string list;
  for (const ChipRate& r : spec.rates) list += (list.empty() ? "" : ", ") + Number(r.hz);
  return list + " Hz";
}

// What errno means on an I²C bus, and what to do about it.
std::string ErrnoHint(int e) {
  switch (e) {
    case ENXIO:
    case EREMOTEIO:
      return " (the chip did not acknowledge: check wiring, power and the configured address)";
    case ETIMEDOUT:
    case EAGAIN:
      return " (bus timeout: check pull-ups and that no device holds SDA low)";
    case EOPNOTSUPP:
      return " (the adapter does not support this SMBus transfer)";
    default:
      return "";
  }
}

// Static strings for ReadResult::what, per kind.
struct ReadMessages {
  const char* status_failed;
  const char* burst_failed;
  const char* overflow;
  const char* saturated;
  const char* trigger_failed;
};
constexpr ReadMessages kMagMessages{
    "i2c magnetometer: status register read failed",
    "i2c magnetometer: data burst read failed",
    "i2c magnetometer: measurement overflow flagged by the chip (field beyond range)",
    "i2c magnetometer: saturated, an axis at full scale (raise magnetometer_range_uT)",
    "i2c magnetometer: writing the measurement trigger failed"};
constexpr ReadMessages kAccelMessages{
    "i2c accelerometer: status register read failed",
    "i2c accelerometer: data burst read failed",
    "i2c accelerometer: measurement overflow flagged by the chip",
    "i2c accelerometer: saturated, an axis at full scale (raise accelerometer_range_g)",
    "i2c accelerometer: writing the measurement trigger failed"};
const ReadMessages& MessagesFor(SensorKind kind) {
  return kind == SensorKind::kMagnetometer ? kMagMessages : kAccelMessages;
}

}  // namespace

std::unique_ptr<ChipDriver> ChipDriver::Create(const ChipSpec& spec, double full_scale,
                                               double rate_hz, std::string* error) {
  const std::string who = std::string(spec.name) + " (" + std::string(ToString(spec.kind)) + ")";
  if (!std::isfinite(full_scale) || full_scale < 0.0) {
    *error = who + ": range " + Number(full_scale) + " " + RangeUnit(spec.kind) +
             " is not a full scale; the " + std::string(spec.part) + " offers " +
             ListRanges(spec) + " (0 = default)";
    return nullptr;
  }
  const ChipRange* range = &spec.ranges[spec.default_range];
  if (full_scale > 0.0) {
    range = nullptr;
    for (const ChipRange& r : spec.ranges) {
      if (std::fabs(r.full_scale - full_scale) <= 1e-3 * r.full_scale) range = &r;
    }
    if (range == nullptr) {
      *error = who + ": range ±" + Number(full_scale) + " " + RangeUnit(spec.kind) +
               " is not supported; the " + std::string(spec.part) + " offers " +
               ListRanges(spec) + " (set " + RangeKey(spec.kind) + " to one of them, or 0 for " +
               "the default ±" + Number(spec.ranges[spec.default_range].full_scale) + ")";
      return nullptr;
    }
  }
  if (!std::isfinite(rate_hz) || rate_hz < 0.0) {
    *error = who + ": data rate " + Number(rate_hz) + " Hz is not a rate; the " +
             std::string(spec.part) + " offers " + ListRates(spec) + " (0 = default)";
    return nullptr;
  }
  const ChipRate* rate = &spec.rates[spec.default_rate];
  if (rate_hz > 0.0) {
    rate = nullptr;
    for (const ChipRate& r : spec.rates) {
      if (r.hz >= rate_hz * (1.0 - 1e-6)) {
        rate = &r;
        break;
      }
    }
    if (rate == nullptr) {
      *error = who + ": data rate " + Number(rate_hz) + " Hz is faster than the " +
               std::string(spec.part) + " can sample; it offers " + ListRates(spec) +
               " (data_rate_hz is rounded up to the next of these; 0 = default " +
               Number(spec.rates[spec.default_rate].hz) + " Hz)";
      return nullptr;
    }
  }
  return std::unique_ptr<ChipDriver>(new ChipDriver(spec, *range, *rate));
}

ConfigWrites ChipDriver::ConfigurationWrites() const {
  ConfigWrites writes;
  spec_.configure(range_, rate_, &writes);
  return writes;
}

bool ChipDriver::CheckIdentity(SmbusDevice& device, std::string* error) const {
  const std::string where = device.description() + ": ";
  std::array<uint8_t, 4> read{};
  const std::span<const uint8_t> expected(spec_.id_bytes.data(), spec_.id_length);
  char reg_text[8];
  std::snprintf(reg_text, sizeof reg_text, "0x%02x", spec_.id_register);
  for (uint8_t i = 0; i < spec_.id_length; ++i) {
    const int e = device.ReadByteData(static_cast<uint8_t>(spec_.id_register + i), &read[i]);
    if (e != 0) {
      *error = where + "reading the " + std::string(spec_.part) + " identification " +
               std::string(spec_.id_text) + " at " + reg_text + " failed: " + std::strerror(e) +
               ErrnoHint(e) + "; the " + std::string(spec_.part) + " answers at " +
               std::string(spec_.addresses);
      return false;
    }
  }
  const std::span<const uint8_t> got(read.data(), spec_.id_length);
  if (std::equal(got.begin(), got.end(), expected.begin())) return true;
  *error = where + "expected " + std::string(spec_.part) + " identification " +
           std::string(spec_.id_text) + " (" + FormatRegisterBytes(expected) + ") at " +
           reg_text + ", read " + FormatRegisterBytes(got) + " — wrong chip or address?";
  for (const ChipSpec* other : RegisteredChipSpecs()) {
    if (other == &spec_ || other->id_register != spec_.id_register ||
        other->id_length > spec_.id_length) {
      continue;
    }
    if (std::equal(other->id_bytes.begin(), other->id_bytes.begin() + other->id_length,
                   read.begin())) {
      *error += " (that is the identification of the " + std::string(other->part) +
                ": set the chip to \"" + std::string(other->name) + "\")";
      break;
    }
  }
  *error += " The " + std::string(spec_.part) + " answers at " + std::string(spec_.addresses) + ".";
  return false;
}

bool ChipDriver::Initialize(SmbusDevice& device, std::string* error) const {
  const unsigned long missing = kI2cFuncsNeededByChipDrivers & ~device.functionality();
  if (missing != 0) {
    std::string what;
    if (missing & kI2cFuncSmbusReadByteData) what += "SMBus read-byte-data ";
    if (missing & kI2cFuncSmbusWriteByteData) what += "SMBus write-byte-data ";
    if (missing & kI2cFuncSmbusReadI2cBlock) what += "SMBus I2C-block read ";
    char funcs[24];
    std::snprintf(funcs, sizeof funcs, "0x%08lx", device.functionality());
    *error = device.description() + ": the I2C adapter lacks " + what + "(I2C_FUNCS " + funcs +
             "), which the " + std::string(spec_.part) +
             " driver needs — use another bus/adapter or the chip's kernel driver (source = "
             "\"iio\")";
    return false;
  }
  if (!CheckIdentity(device, error)) return false;
  const ConfigWrites writes = ConfigurationWrites();
  for (std::size_t i = 0; i < writes.count && i < ConfigWrites::kCapacity; ++i) {
    const RegisterWrite& w = writes.writes[i];
    const int e = device.WriteByteData(w.reg, w.value);
    if (e != 0) {
      char step[48];
      std::snprintf(step, sizeof step, "0x%02x to register 0x%02x", w.value, w.reg);
      *error = device.description() + ": configuring the " + std::string(spec_.part) +
               " (writing " + step + ") failed: " + std::strerror(e) + ErrnoHint(e);
      return false;
    }
  }
  return true;
}

ReadResult ChipDriver::Read(SmbusDevice& device, Eigen::Vector3d* value_SI) noexcept {
  const ReadMessages& messages = MessagesFor(spec_.kind);
  if (spec_.has_status) {
    uint8_t status = 0;
    const int e = device.ReadByteData(spec_.status_register, &status);
    if (e != 0) return ReadResult{ReadStatus::kError, e, messages.status_failed};
    if ((status & spec_.ready_mask) != spec_.ready_mask) {
      return ReadResult{ReadStatus::kNotReady, 0, nullptr};
    }
    if ((status & spec_.overrun_mask) != 0) ++overrun_count_;
    if ((status & spec_.overflow_mask) != 0) {
      // Read the data anyway so that the chip's ready flag clears.
      std::array<uint8_t, kSmbusBlockMax> discard{};
      (void)device.ReadI2cBlockData(spec_.data_register | spec_.block_read_flag,
                                    std::span<uint8_t>(discard.data(), spec_.data_length));
      return ReadResult{ReadStatus::kRejected, 0, messages.overflow};
    }
  }
  std::array<uint8_t, kSmbusBlockMax> burst{};
  const std::span<uint8_t> data(burst.data(), spec_.data_length);
  const int e = device.ReadI2cBlockData(spec_.data_register | spec_.block_read_flag, data);
  if (e != 0) return ReadResult{ReadStatus::kError, e, messages.burst_failed};
  if (spec_.trigger_after_read) {
    // Without the next trigger the status bit would stay set on stale data.
    const int t = device.WriteByteData(spec_.trigger_register, spec_.trigger_value);
    if (t != 0) return ReadResult{ReadStatus::kError, t, messages.trigger_failed};
  }
  return Decode(data, value_SI);
}

ReadResult ChipDriver::Decode(std::span<const uint8_t> burst,
                              Eigen::Vector3d* value_SI) const noexcept {
  assert(burst.size() >= spec_.data_length);
  const ReadMessages& messages = MessagesFor(spec_.kind);
  std::array<int32_t, 3> counts{};
  for (int axis = 0; axis < 3; ++axis) {
    const uint8_t* word = burst.data() + spec_.axis_offset[axis];
    const uint16_t bits = spec_.byte_order == ByteOrder::kLittleEndian
                              ? static_cast<uint16_t>(word[0] | (word[1] << 8))
                              : static_cast<uint16_t>((word[0] << 8) | word[1]);
    const int16_t raw = static_cast<int16_t>(bits);
    if (spec_.has_overflow_count && raw == spec_.overflow_count) {
      return ReadResult{ReadStatus::kRejected, 0, messages.overflow};
    }
    // Arithmetic shift of a negative value: well defined since C++20.
    counts[axis] = static_cast<int32_t>(raw) >> spec_.right_shift;
  }
  for (const int32_t count : counts) {
    if (count >= range_.max_count || count <= -range_.max_count - 1) {
      return ReadResult{ReadStatus::kRejected, 0, messages.saturated};
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    (*value_SI)[axis] = static_cast<double>(counts[axis]) * range_.si_per_count;
  }
  // CheckChipSpec guarantees a finite, positive scale, so this holds.
  assert(value_SI->allFinite());
  return ReadResult{ReadStatus::kOk, 0, nullptr};
}

}  // namespace compassd
