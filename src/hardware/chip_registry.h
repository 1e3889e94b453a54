// compassd — the registry of chip drivers, by name.
//
// Built-in chips (one file each in src/hardware/chips/):
//   magnetometers   qmc5883l, hmc5883l, lis3mdl
//   accelerometers  lis3dh, adxl345, mpu6050
// Adding a chip: write src/hardware/chips/<chip>.cc defining
// `extern const ChipSpec k<Chip>Spec` (see chip_spec.h and any existing chip
// file), add it to the list in chip_registry.cc and to the CMake source
// list. Out-of-tree or test chips can be added at start-up with
// RegisterChipSpec().
//
// Thread safety: lookups are safe from any thread once start-up
// registration is over; RegisterChipSpec() must not race with lookups.
#ifndef COMPASSD_HARDWARE_CHIP_REGISTRY_H_
#define COMPASSD_HARDWARE_CHIP_REGISTRY_H_

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hardware/chip_spec.h"

namespace compassd {

// The chip called name (e.g. "hmc5883l"), or nullptr.
const ChipSpec* FindChipSpec(std::string_view name);
// Every registered chip (built-in first).
std::vector<const ChipSpec*> RegisteredChipSpecs();
// "qmc5883l, hmc5883l, lis3mdl" — the registered chips of one kind.
std::string ListChipNames(SensorKind kind);

// Checks a spec's internal consistency (names, id length, ranges/rates
// ascending and non-empty, defaults in range, finite positive scales, burst
// covering every axis, configure() output within capacity). Returns false
// and *error naming the spec and the field.
bool CheckChipSpec(const ChipSpec& spec, std::string* error);
// Adds a chip (spec must outlive every use; usually a constant). Fails if
// the spec is inconsistent or its name is taken.
bool RegisterChipSpec(const ChipSpec* spec, std::string* error);

// The shell commands that create a kernel i2c-stub chip image for spec at
// address on bus number bus_number, e.g. for the HMC5883L on i2c-0:
//   i2cset -y 0 0x1e 0x0a 0x48 b
//   ...
// The stub serves SMBus byte and I²C-block transfers from a flat 256-byte
// register array and knows nothing of ST's auto-increment flag, so the data
// registers are also written at data_register | block_read_flag, where the
// driver's burst reads them under the stub. Load the stub first with
//   modprobe i2c-stub chip_addr=0x1e[,0x19...]
// (an i2c-dev node appears for it: `i2cdetect -l` shows "SMBus stub driver").
std::string FormatI2cStubPreload(const ChipSpec& spec, int bus_number, unsigned address);
// The register image of FormatI2cStubPreload as (register, value) pairs,
// including the mirrored burst registers.
std::vector<RegisterWrite> I2cStubImage(const ChipSpec& spec);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_CHIP_REGISTRY_H_
