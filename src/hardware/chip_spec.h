// compassd — ChipSpec: a magnetometer or accelerometer described as data.
//
// Every userspace chip driver in compassd is one constant ChipSpec in one
// small file (src/hardware/chips/<chip>.cc) plus one line in
// chip_registry.cc. The generic ChipDriver (chip_driver.h) does the rest:
//
//   probe      read id_length bytes at id_register (SMBus byte reads) and
//              compare them with id_bytes; a mismatch names bus, address,
//              expected and read bytes (and the chip they belong to, if any).
//   configure  the caller's full scale and data rate are matched against
//              ranges[] / rates[] (errors list the allowed values) and
//              configure() turns the chosen entries into register writes.
//   read       one SMBus byte read of status_register (ready_mask: new data;
//              overflow_mask: measurement overflow → sample rejected;
//              overrun_mask: an older sample was overwritten → counted only),
//              then one I²C block read of data_length bytes from
//              data_register | block_read_flag (ST parts need bit 7 set to
//              auto-increment the register address).
//   trigger    single-measurement chips (trigger_after_read): after each
//              burst, trigger_value is written to trigger_register to start
//              the next conversion; the chip's rate then follows the reads
//              (the loop's rate), and the status bit means "new since the
//              last trigger", never a stale repeat.
//   decode     each axis is a 16-bit word at axis_offset[i] (byte_order),
//              sign-extended, arithmetically shifted right by right_shift
//              (left-justified 12-bit data: 4), then
//                  value_SI = count · range.si_per_count
//              (µT for magnetometers, m/s² for accelerometers). A count at
//              or beyond ±max_count (count ≥ max_count or count ≤ −max_count−1),
//              or equal to overflow_count when has_overflow_count, is a
//              saturated sample and rejected.
//
// Axes are the chip's own (as printed on its datasheet); the [frames] mount
// matrix of the config maps them to the device frame.
//
// stub_image[] is a register image that makes the chip probe and deliver
// one known sample (expected_sample_SI at the default range): the unit tests
// preload it into the register-map fake, and the QEMU tests preload it into
// the kernel's i2c-stub (FormatI2cStubPreload() in chip_registry.h).
#ifndef COMPASSD_HARDWARE_CHIP_SPEC_H_
#define COMPASSD_HARDWARE_CHIP_SPEC_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace compassd {

enum class SensorKind : uint8_t {
  kMagnetometer = 0,   // values in µT, ranges in ±µT
  kAccelerometer = 1,  // values in m/s², ranges in ±g
};
std::string_view ToString(SensorKind kind);  // "magnetometer", "accelerometer"

enum class ByteOrder : uint8_t { kLittleEndian = 0, kBigEndian = 1 };

// Standard gravity, m/s² per g (the datasheets' "g").
inline constexpr double kStandardGravity_mps2 = 9.80665;
// 1 gauss = 100 µT.
inline constexpr double kMicroteslaPerGauss = 100.0;

// One selectable full scale.
struct ChipRange {
  double full_scale;    // ± µT (magnetometer) or ± g (accelerometer)
  uint8_t code;         // the chip's register field value (used by configure())
  double si_per_count;  // µT or m/s² per count after justification
  int32_t max_count;    // positive saturation count (e.g. 2047 for 12-bit data)
};

// One selectable output data rate.
struct ChipRate {
  double hz;     // output data rate, Hz
  uint8_t code;  // the chip's register field value (used by configure())
};

struct RegisterWrite {
  uint8_t reg;
  uint8_t value;
};

// The register writes configure() produces, in order.
struct ConfigWrites {
  static constexpr std::size_t kCapacity = 12;
  std::array<RegisterWrite, kCapacity> writes{};
  std::size_t count = 0;
  // Appends one write (silently ignored beyond kCapacity; the registry's
  // spec check catches that in the unit tests).
  constexpr void Add(uint8_t reg, uint8_t value) {
    if (count < kCapacity) writes[count] = RegisterWrite{reg, value};
    ++count;
  }
};

// Members with a default are the common case; a chip file names them only
// when its chip differs (designated initializers, declaration order).
struct ChipSpec {
  // ---- naming -------------------------------------------------------------
  std::string_view name;          // registry key and config value: "hmc5883l"
  std::string_view part;          // datasheet part number: "HMC5883L"
  SensorKind kind;
  uint8_t default_address;        // 7-bit address used when the config says 0
  std::string_view addresses;     // for messages: "0x1e (fixed)", "0x18 or 0x19 (SA0)"

  // ---- identity -----------------------------------------------------------
  uint8_t id_register;
  uint8_t id_length;              // 1..4 bytes read from id_register upwards
  std::array<uint8_t, 4> id_bytes;
  std::string_view id_text;       // how the datasheet names it: "'H43'", "WHO_AM_I"

  // ---- configuration ------------------------------------------------------
  std::span<const ChipRange> ranges;  // ascending full_scale
  std::size_t default_range;          // index into ranges
  std::span<const ChipRate> rates;    // ascending hz
  std::size_t default_rate;           // index into rates
  void (*configure)(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes);

  // ---- status ---------------------------------------------------------------
  bool has_status;                // false: every read is treated as new data
  uint8_t status_register;
  uint8_t ready_mask;             // all bits set = new data on every axis
  uint8_t overflow_mask = 0;      // any bit set = measurement overflow (reject)
  uint8_t overrun_mask = 0;       // any bit set = a sample was lost (count only)

  // ---- data -----------------------------------------------------------------
  uint8_t data_register;          // first data register
  uint8_t block_read_flag = 0;    // OR'ed into data_register for the burst (0x80 on ST)
  uint8_t data_length = 6;        // bytes in the burst, <= 32
  std::array<uint8_t, 3> axis_offset = {0, 2, 4};  // byte offset of X, Y, Z words in the burst
  ByteOrder byte_order = ByteOrder::kLittleEndian;
  uint8_t right_shift = 0;        // left-justified data: bits to drop
  bool has_overflow_count = false;  // the chip marks overflow with a sentinel count
  int16_t overflow_count = 0;     // e.g. −4096 on the HMC5883L

  // ---- per-read trigger (single-measurement mode) -----------------------------
  bool trigger_after_read = false;
  uint8_t trigger_register = 0;
  uint8_t trigger_value = 0;

  // ---- test image -----------------------------------------------------------
  std::span<const RegisterWrite> stub_image;
  std::array<double, 3> expected_sample_SI;  // what stub_image decodes to (default range)
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_CHIP_SPEC_H_
