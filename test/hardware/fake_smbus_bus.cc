// compassd tests — FakeSmbusBus implementation.
#include "fake_smbus_bus.h"

#include <cerrno>
#include <cstring>

namespace compassd::testing {
namespace {

class FakeDevice final : public SmbusDevice {
 public:
  FakeDevice(FakeSmbusBus* bus, unsigned address)
      : bus_(bus), address_(address), description_(DescribeI2cTarget(bus->bus(), address)) {}

  const std::string& description() const noexcept override { return description_; }
  unsigned long functionality() const noexcept override { return bus_->functionality(); }

  int ReadByteData(uint8_t reg, uint8_t* value) noexcept override {
    FakeSmbusBus::Chip* chip = nullptr;
    if (const int e = bus_->Transact(address_, &chip)) return e;
    *value = chip->registers[reg];
    return 0;
  }
  int WriteByteData(uint8_t reg, uint8_t value) noexcept override {
    FakeSmbusBus::Chip* chip = nullptr;
    if (const int e = bus_->Transact(address_, &chip)) return e;
    if (chip->write_fail_errno != 0) return chip->write_fail_errno;
    chip->registers[reg] = value;
    if (chip->writes.size() < chip->writes.capacity()) chip->writes.push_back({reg, value});
    return 0;
  }
  int ReadI2cBlockData(uint8_t reg, std::span<uint8_t> data) noexcept override {
    if ((bus_->functionality() & kI2cFuncSmbusReadI2cBlock) == 0) return EOPNOTSUPP;
    if (data.empty() || data.size() > kSmbusBlockMax) return EINVAL;
    FakeSmbusBus::Chip* chip = nullptr;
    if (const int e = bus_->Transact(address_, &chip)) return e;
    const bool increment = !chip->needs_increment_flag || (reg & 0x80) != 0;
    uint8_t at = chip->needs_increment_flag ? static_cast<uint8_t>(reg & 0x7f) : reg;
    for (uint8_t& byte : data) {
      byte = chip->registers[at];
      if (increment) ++at;
    }
    return 0;
  }

 private:
  FakeSmbusBus* bus_;
  unsigned address_;
  std::string description_;
};

}  // namespace

FakeSmbusBus::Chip& FakeSmbusBus::AddChip(unsigned address) {
  Chip& chip = chips_[address];
  chip = Chip{};
  chip.writes.reserve(256);  // writes never allocate inside a measured Read()
  return chip;
}

FakeSmbusBus::Chip& FakeSmbusBus::AddChip(unsigned address, const ChipSpec& spec) {
  Chip& chip = AddChip(address);
  for (const RegisterWrite& w : spec.stub_image) chip.registers[w.reg] = w.value;
  chip.needs_increment_flag = spec.block_read_flag != 0;
  return chip;
}

int FakeSmbusBus::Transact(unsigned address, Chip** chip) {
  const auto it = chips_.find(address);
  if (it == chips_.end()) return ENXIO;
  ++it->second.transactions;
  if (it->second.fail_errno != 0) return it->second.fail_errno;
  *chip = &it->second;
  return 0;
}

std::unique_ptr<SmbusDevice> FakeSmbusBus::Open(unsigned address) {
  return std::make_unique<FakeDevice>(this, address);
}

SmbusOpener FakeSmbusBus::opener() {
  return [this](const std::string& bus, unsigned address,
                std::string* error) -> std::unique_ptr<SmbusDevice> {
    if (bus != bus_) {
      *error = "cannot open I2C bus " + bus + ": " + std::strerror(ENOENT);
      return nullptr;
    }
    return Open(address);
  };
}

}  // namespace compassd::testing
