// compassd — I2cDevice: one chip on a Linux i2c-dev bus (/dev/i2c-N).
//
// A small RAII type in the style of libgpiod's C++ bindings: the constructor
// opens the bus node, queries the adapter's functionality (ioctl I2C_FUNCS)
// and binds the file descriptor to the target's 7-bit address (ioctl
// I2C_SLAVE); the destructor closes it. Opening errors are thrown as
// std::system_error carrying errno and a message naming the bus, address
// and the fix; the transactions used inside the realtime loop never throw
// and return errno values instead (smbus_device.h).
//
// Each I2cDevice owns its own descriptor, so a magnetometer and an
// accelerometer on the same bus never re-issue I2C_SLAVE between reads.
// I2C_SLAVE (not I2C_SLAVE_FORCE) is used: if a kernel driver has bound the
// address, opening fails with EBUSY and the message says which driver to
// unbind — compassd never fights a kernel driver for a chip.
#ifndef COMPASSD_HARDWARE_I2C_DEVICE_H_
#define COMPASSD_HARDWARE_I2C_DEVICE_H_

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "hardware/smbus_device.h"

namespace compassd {

class I2cDevice final : public SmbusDevice {
 public:
  // Opens bus (e.g. "/dev/i2c-1") for the chip at address (0x03..0x77).
  // Throws std::system_error (errno) with a message naming bus, address and
  // the fix (missing node → `modprobe i2c-dev`, EACCES → group i2c, EBUSY →
  // a kernel driver owns the address).
  I2cDevice(const std::string& bus, unsigned address);
  ~I2cDevice() override;
  I2cDevice(const I2cDevice&) = delete;
  I2cDevice& operator=(const I2cDevice&) = delete;

  // Non-throwing factory for Open() paths: nullptr and *error on failure.
  static std::unique_ptr<I2cDevice> Open(const std::string& bus, unsigned address,
                                         std::string* error);

  const std::string& description() const noexcept override { return description_; }
  unsigned long functionality() const noexcept override { return functionality_; }
  int ReadByteData(uint8_t reg, uint8_t* value) noexcept override;
  int WriteByteData(uint8_t reg, uint8_t value) noexcept override;
  int ReadI2cBlockData(uint8_t reg, std::span<uint8_t> data) noexcept override;

  int fd() const noexcept { return fd_; }

 private:
  int fd_ = -1;
  unsigned long functionality_ = 0;
  std::string description_;
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_I2C_DEVICE_H_
