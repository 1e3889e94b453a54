// compassd tests — FakeSmbusBus: an in-process I²C bus of register-map chips
// behind the same SmbusDevice interface as the real /dev/i2c-N backend.
//
// Each chip is a flat 256-byte register array (like the kernel's i2c-stub),
// preloaded from a ChipSpec's stub image. Behaviour modelled:
//   * no chip at an address → every transaction fails with ENXIO (a NAK);
//   * fail_errno != 0 → every transaction to that chip fails with it;
//   * I²C block reads auto-increment from the command byte; a chip marked
//     needs_increment_flag (ST parts) only auto-increments when bit 7 of the
//     command is set and otherwise returns the same register repeatedly —
//     so a driver that forgets the flag reads garbage, as on the real part;
//   * functionality() is settable (to test adapters lacking I²C-block read);
//   * every write is logged (to check configuration register values).
#ifndef COMPASSD_TEST_HARDWARE_FAKE_SMBUS_BUS_H_
#define COMPASSD_TEST_HARDWARE_FAKE_SMBUS_BUS_H_

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hardware/chip_spec.h"
#include "hardware/i2c_source.h"
#include "hardware/smbus_device.h"

namespace compassd::testing {

class FakeSmbusBus {
 public:
  struct Chip {
    std::array<uint8_t, 256> registers{};
    bool needs_increment_flag = false;  // ST-style auto-increment (bit 7)
    int fail_errno = 0;                 // != 0: every transaction fails with it
    int write_fail_errno = 0;           // != 0: every write fails with it
    std::vector<RegisterWrite> writes;  // every write, in order
    uint64_t transactions = 0;
  };

  explicit FakeSmbusBus(std::string bus = "/dev/i2c-1") : bus_(std::move(bus)) {}

  // Adds (or resets) a blank chip at address.
  Chip& AddChip(unsigned address);
  // Adds a chip preloaded with spec's stub image (ST auto-increment modelled
  // when the spec has a block_read_flag).
  Chip& AddChip(unsigned address, const ChipSpec& spec);
  void RemoveChip(unsigned address) { chips_.erase(address); }
  Chip& chip(unsigned address) { return chips_.at(address); }

  void set_functionality(unsigned long funcs) { functionality_ = funcs; }
  unsigned long functionality() const { return functionality_; }
  const std::string& bus() const { return bus_; }

  // A device handle for address (succeeds like I2C_SLAVE does; an absent
  // chip only shows in its transactions).
  std::unique_ptr<SmbusDevice> Open(unsigned address);
  // An opener for MakeI2cSource(); opening a different bus path fails with
  // ENOENT, as the real one does.
  SmbusOpener opener();

  // Used by the device handles.
  int Transact(unsigned address, Chip** chip);

 private:
  std::string bus_;
  unsigned long functionality_ = kI2cFuncsNeededByChipDrivers;
  std::map<unsigned, Chip> chips_;
};

}  // namespace compassd::testing

#endif  // COMPASSD_TEST_HARDWARE_FAKE_SMBUS_BUS_H_
