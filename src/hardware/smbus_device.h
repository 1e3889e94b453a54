// compassd — SMBus transactions to one I²C target (one chip at one address).
//
// This is the seam between the userspace chip drivers (chip_driver.h) and the
// bus. Two implementations exist:
//   * I2cDevice (i2c_device.h): the real /dev/i2c-N character device,
//     ioctl(I2C_SMBUS) transactions;
//   * the in-process register-map fake used by the unit tests and the
//     benchmark (test/hardware/fake_smbus_bus.h).
//
// Only the SMBus subset every adapter driver and the kernel's i2c-stub
// implement is used: "read byte data", "write byte data" and "I²C block
// read" (a write of the register address followed by a repeated-start read
// of up to 32 bytes; the chip's own address pointer auto-increments).
// Plain read()/write() and I2C_RDWR are deliberately not used: i2c-stub and
// several SMBus-only adapters (e.g. i801, piix4) do not support them.
//
// Realtime contract: every transaction is noexcept, allocates nothing and
// returns 0 on success or a positive errno value (EIO, ENXIO when the chip
// NAKs, ETIMEDOUT, EREMOTEIO, ...). Exceptions are only thrown while opening
// (outside the realtime loop).
#ifndef COMPASSD_HARDWARE_SMBUS_DEVICE_H_
#define COMPASSD_HARDWARE_SMBUS_DEVICE_H_

#include <cstdint>
#include <span>
#include <string>

namespace compassd {

// Largest I²C block read (SMBus limit, I2C_SMBUS_BLOCK_MAX).
inline constexpr std::size_t kSmbusBlockMax = 32;

// Adapter capabilities, the I2C_FUNC_* bits of <linux/i2c.h> (repeated here
// so that drivers and fakes need not include kernel headers).
inline constexpr unsigned long kI2cFuncSmbusReadByteData = 0x00080000UL;
inline constexpr unsigned long kI2cFuncSmbusWriteByteData = 0x00100000UL;
inline constexpr unsigned long kI2cFuncSmbusReadI2cBlock = 0x04000000UL;
// What every compassd chip driver needs.
inline constexpr unsigned long kI2cFuncsNeededByChipDrivers =
    kI2cFuncSmbusReadByteData | kI2cFuncSmbusWriteByteData |
    kI2cFuncSmbusReadI2cBlock;

class SmbusDevice {
 public:
  virtual ~SmbusDevice() = default;

  // "/dev/i2c-1 0x1e": bus and 7-bit address, for messages.
  virtual const std::string& description() const noexcept = 0;
  // The adapter's I2C_FUNC_* bits (ioctl I2C_FUNCS).
  virtual unsigned long functionality() const noexcept = 0;

  // SMBus "read byte data": *value = register reg. Returns 0 or an errno.
  virtual int ReadByteData(uint8_t reg, uint8_t* value) noexcept = 0;
  // SMBus "write byte data": register reg = value. Returns 0 or an errno.
  virtual int WriteByteData(uint8_t reg, uint8_t value) noexcept = 0;
  // I²C block read of data.size() (1..32) bytes starting at command byte
  // reg. For chips that need an auto-increment flag in the register address
  // (ST parts: bit 7) the caller ORs it into reg. Returns 0 or an errno.
  virtual int ReadI2cBlockData(uint8_t reg, std::span<uint8_t> data) noexcept = 0;
};

// "0x1e" (two lower-case hex digits).
std::string FormatI2cAddress(unsigned address);
// "/dev/i2c-1 0x1e"
std::string DescribeI2cTarget(const std::string& bus, unsigned address);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_SMBUS_DEVICE_H_
