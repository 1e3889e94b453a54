// i2c_stub_preload — prints the shell commands that make the kernel's
// i2c-stub impersonate compassd's chips, for the QEMU VM tests.
//
//   i2c_stub_preload BUS_NUMBER CHIP[@ADDRESS] [CHIP[@ADDRESS] ...]
//   i2c_stub_preload 0 hmc5883l adxl345@0x1d
//
// prints
//   # modprobe i2c-stub chip_addr=0x1e,0x1d
//   # hmc5883l at 0x1e: reads (20, -10, 40) in µT / m/s²
//   i2cset -y 0 0x1e 0x0a 0x48 b
//   ...
// With no chip arguments it lists the chips and their images.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "hardware/chip_registry.h"
#include "hardware/smbus_device.h"

namespace {

void PrintChip(const compassd::ChipSpec& spec, int bus, unsigned address) {
  std::printf("# %s at %s: reads (%g, %g, %g) %s\n", std::string(spec.name).c_str(),
              compassd::FormatI2cAddress(address).c_str(), spec.expected_sample_SI[0],
              spec.expected_sample_SI[1], spec.expected_sample_SI[2],
              spec.kind == compassd::SensorKind::kMagnetometer ? "uT" : "m/s^2");
  std::fputs(compassd::FormatI2cStubPreload(spec, bus, address).c_str(), stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s BUS_NUMBER CHIP[@ADDRESS]...\nchips:\n", argv[0]);
    for (const compassd::ChipSpec* spec : compassd::RegisteredChipSpecs()) {
      std::fprintf(stderr, "  %-10s %-13s default %s\n", std::string(spec->name).c_str(),
                   std::string(compassd::ToString(spec->kind)).c_str(),
                   compassd::FormatI2cAddress(spec->default_address).c_str());
    }
    return 2;
  }
  const int bus = std::atoi(argv[1]);
  std::vector<std::pair<const compassd::ChipSpec*, unsigned>> chips;
  std::string modprobe = "# modprobe i2c-stub chip_addr=";
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    const std::size_t at = arg.find('@');
    const compassd::ChipSpec* spec = compassd::FindChipSpec(arg.substr(0, at));
    if (spec == nullptr) {
      std::fprintf(stderr, "%s: unknown chip '%s'\n", argv[0], arg.substr(0, at).c_str());
      return 2;
    }
    const unsigned address =
        at == std::string::npos
            ? spec->default_address
            : static_cast<unsigned>(std::strtoul(arg.substr(at + 1).c_str(), nullptr, 0));
    modprobe += (chips.empty() ? "" : ",") + compassd::FormatI2cAddress(address);
    chips.emplace_back(spec, address);
  }
  std::printf("%s\n", modprobe.c_str());
  for (const auto& [spec, address] : chips) PrintChip(*spec, bus, address);
  return 0;
}
