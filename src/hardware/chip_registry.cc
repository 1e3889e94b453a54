// compassd — the chip registry: built-in specs plus start-up registrations.
#include "hardware/chip_registry.h"

#include <cmath>
#include <cstdio>

#include "hardware/smbus_device.h"

namespace compassd {

// One line per built-in chip (defined in src/hardware/chips/<chip>.cc).
extern const ChipSpec kQmc5883lSpec;
extern const ChipSpec kHmc5883lSpec;
extern const ChipSpec kLis3mdlSpec;
extern const ChipSpec kLis3dhSpec;
extern const ChipSpec kAdxl345Spec;
extern const ChipSpec kMpu6050Spec;

namespace {

std::vector<const ChipSpec*>& Registry() {
  static std::vector<const ChipSpec*> registry = {
      &kQmc5883lSpec, &kHmc5883lSpec, &kLis3mdlSpec,
      &kLis3dhSpec,   &kAdxl345Spec,  &kMpu6050Spec,
  };
  return registry;
}

}  // namespace

const ChipSpec* FindChipSpec(std::string_view name) {
  for (const ChipSpec* spec : Registry()) {
    if (spec->name == name) return spec;
  }
  return nullptr;
}

std::vector<const ChipSpec*> RegisteredChipSpecs() { return Registry(); }

std::string ListChipNames(SensorKind kind) {
  std::string list;
  for (const ChipSpec* spec : Registry()) {
    if (spec->kind != kind) continue;
    list += (list.empty() ? "" : ", ") + std::string(spec->name);
  }
  return list;
}

bool CheckChipSpec(const ChipSpec& spec, std::string* error) {
  const std::string who = "chip spec '" + std::string(spec.name) + "': ";
  auto fail = [&](const char* what) {
    *error = who + what;
    return false;
  };
  if (spec.name.empty() || spec.part.empty()) return fail("name and part must be set");
  for (const char c : spec.name) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) {
      return fail("name must be lower-case letters, digits and '_'");
    }
  }
  if (spec.default_address < 0x03 || spec.default_address > 0x77) {
    return fail("default_address must be a 7-bit address 0x03..0x77");
  }
  if (spec.id_length < 1 || spec.id_length > spec.id_bytes.size()) {
    return fail("id_length must be 1..4");
  }
  if (spec.ranges.empty() || spec.default_range >= spec.ranges.size()) {
    return fail("ranges must be non-empty and default_range index one of them");
  }
  if (spec.rates.empty() || spec.default_rate >= spec.rates.size()) {
    return fail("rates must be non-empty and default_rate index one of them");
  }
  for (std::size_t i = 0; i < spec.ranges.size(); ++i) {
    const ChipRange& r = spec.ranges[i];
    if (!(std::isfinite(r.si_per_count) && r.si_per_count > 0.0 && std::isfinite(r.full_scale) &&
          r.full_scale > 0.0 && r.max_count > 0 && r.max_count <= 32767)) {
      return fail("every range needs a finite positive full_scale and si_per_count and "
                  "0 < max_count <= 32767");
    }
    if (i > 0 && !(spec.ranges[i - 1].full_scale < r.full_scale)) {
      return fail("ranges must be in ascending full_scale");
    }
  }
  for (std::size_t i = 0; i < spec.rates.size(); ++i) {
    if (!(std::isfinite(spec.rates[i].hz) && spec.rates[i].hz > 0.0)) {
      return fail("every rate needs a finite positive hz");
    }
    if (i > 0 && !(spec.rates[i - 1].hz < spec.rates[i].hz)) {
      return fail("rates must be in ascending hz");
    }
  }
  if (spec.data_length < 2 || spec.data_length > kSmbusBlockMax) {
    return fail("data_length must be 2..32 bytes");
  }
  for (const uint8_t offset : spec.axis_offset) {
    if (offset + 2 > spec.data_length) return fail("axis_offset beyond data_length");
  }
  if (spec.right_shift > 8) return fail("right_shift must be 0..8");
  if (spec.has_status && spec.ready_mask == 0) return fail("has_status needs a ready_mask");
  if (spec.configure == nullptr) return fail("configure must be set");
  for (const ChipRange& r : spec.ranges) {
    for (const ChipRate& q : spec.rates) {
      ConfigWrites writes;
      spec.configure(r, q, &writes);
      if (writes.count > ConfigWrites::kCapacity) return fail("configure() writes too many registers");
    }
  }
  return true;
}

bool RegisterChipSpec(const ChipSpec* spec, std::string* error) {
  if (spec == nullptr) {
    *error = "RegisterChipSpec: null spec";
    return false;
  }
  if (!CheckChipSpec(*spec, error)) return false;
  if (FindChipSpec(spec->name) != nullptr) {
    *error = "chip spec '" + std::string(spec->name) + "': a chip of that name is registered";
    return false;
  }
  Registry().push_back(spec);
  return true;
}

std::vector<RegisterWrite> I2cStubImage(const ChipSpec& spec) {
  std::vector<RegisterWrite> image(spec.stub_image.begin(), spec.stub_image.end());
  if (spec.block_read_flag != 0) {
    // i2c-stub serves the burst from data_register | flag: mirror the data.
    const unsigned first = spec.data_register;
    const unsigned last = first + spec.data_length;
    for (const RegisterWrite& w : spec.stub_image) {
      if (w.reg >= first && w.reg < last) {
        image.push_back(RegisterWrite{static_cast<uint8_t>(w.reg | spec.block_read_flag), w.value});
      }
    }
  }
  return image;
}

std::string FormatI2cStubPreload(const ChipSpec& spec, int bus_number, unsigned address) {
  std::string commands;
  for (const RegisterWrite& w : I2cStubImage(spec)) {
    char line[64];
    std::snprintf(line, sizeof line, "i2cset -y %d 0x%02x 0x%02x 0x%02x b\n", bus_number,
                  address & 0x7fU, w.reg, w.value);
    commands += line;
  }
  return commands;
}

}  // namespace compassd
