// compassd — I2cDevice: ioctl(I2C_SMBUS) transactions on /dev/i2c-N.
#include "hardware/i2c_device.h"

#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace compassd {

std::string FormatI2cAddress(unsigned address) {
  char text[8];
  std::snprintf(text, sizeof text, "0x%02x", address & 0xffU);
  return text;
}

std::string DescribeI2cTarget(const std::string& bus, unsigned address) {
  return bus + " " + FormatI2cAddress(address);
}

namespace {

static_assert(kI2cFuncSmbusReadByteData == I2C_FUNC_SMBUS_READ_BYTE_DATA);
static_assert(kI2cFuncSmbusWriteByteData == I2C_FUNC_SMBUS_WRITE_BYTE_DATA);
static_assert(kI2cFuncSmbusReadI2cBlock == I2C_FUNC_SMBUS_READ_I2C_BLOCK);
static_assert(kSmbusBlockMax == I2C_SMBUS_BLOCK_MAX);

// The sysfs name of the I²C client bus/address ("1-001e"), or "".
std::string I2cClientName(const std::string& bus, unsigned address) {
  const std::string node = std::filesystem::path(bus).filename().string();  // "i2c-1"
  if (node.rfind("i2c-", 0) != 0) return "";
  char client[32];
  std::snprintf(client, sizeof client, "%s-%04x", node.substr(4).c_str(), address);
  return client;
}

// The name of the kernel driver bound to bus/address, or "".
std::string BoundKernelDriver(const std::string& client) {
  if (client.empty()) return "";
  std::error_code ec;
  const auto driver = std::filesystem::read_symlink(
      std::filesystem::path("/sys/bus/i2c/devices") / client / "driver", ec);
  return ec ? std::string() : driver.filename().string();
}

std::string OpenHint(int errno_value, const std::string& bus) {
  switch (errno_value) {
    case ENOENT:
      return " — no such i2c-dev node: check [sensor.i2c] bus (list buses with `i2cdetect -l`), "
             "load the i2c-dev module (`modprobe i2c-dev`) and enable the bus (e.g. "
             "dtparam=i2c_arm=on on a Raspberry Pi)";
    case EACCES:
    case EPERM:
      return " — permission denied: run compassd as a member of the group owning " + bus +
             " (usually `i2c`)";
    default:
      return "";
  }
}

}  // namespace

I2cDevice::I2cDevice(const std::string& bus, unsigned address)
    : description_(DescribeI2cTarget(bus, address)) {
  if (address < 0x03 || address > 0x77) {
    throw std::system_error(EINVAL, std::generic_category(),
                            description_ + ": not a 7-bit I2C device address (0x03–0x77)");
  }
  fd_ = ::open(bus.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) {
    const int e = errno;
    throw std::system_error(e, std::generic_category(),
                            "cannot open I2C bus " + bus + OpenHint(e, bus));
  }
  if (::ioctl(fd_, I2C_FUNCS, &functionality_) < 0) {
    const int e = errno;
    ::close(fd_);
    throw std::system_error(e, std::generic_category(),
                            bus + ": ioctl(I2C_FUNCS) failed — is this an i2c-dev node?");
  }
  if (::ioctl(fd_, I2C_SLAVE, static_cast<unsigned long>(address)) < 0) {
    const int e = errno;
    ::close(fd_);
    std::string hint;
    if (e == EBUSY) {
      const std::string client = I2cClientName(bus, address);
      const std::string driver = BoundKernelDriver(client);
      hint = " — the address is claimed by a kernel driver" +
             (driver.empty() ? std::string() : " ('" + driver + "')") +
             ": use source = \"iio\" for it, or unbind it (echo " +
             (client.empty() ? std::string("<bus>-00<addr>") : client) + " > /sys/bus/i2c/drivers/" +
             (driver.empty() ? std::string("<driver>") : driver) + "/unbind)";
    }
    throw std::system_error(e, std::generic_category(),
                            description_ + ": ioctl(I2C_SLAVE) failed" + hint);
  }
}

I2cDevice::~I2cDevice() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<I2cDevice> I2cDevice::Open(const std::string& bus, unsigned address,
                                           std::string* error) {
  try {
    return std::make_unique<I2cDevice>(bus, address);
  } catch (const std::system_error& e) {
    if (error != nullptr) *error = e.what();
    return nullptr;
  }
}

namespace {

int Smbus(int fd, uint8_t read_write, uint8_t command, uint32_t size,
          i2c_smbus_data* data) noexcept {
  i2c_smbus_ioctl_data args{};
  args.read_write = read_write;
  args.command = command;
  args.size = size;
  args.data = data;
  if (::ioctl(fd, I2C_SMBUS, &args) < 0) return errno != 0 ? errno : EIO;
  return 0;
}

}  // namespace

int I2cDevice::ReadByteData(uint8_t reg, uint8_t* value) noexcept {
  i2c_smbus_data data{};
  const int e = Smbus(fd_, I2C_SMBUS_READ, reg, I2C_SMBUS_BYTE_DATA, &data);
  if (e == 0) *value = data.byte;
  return e;
}

int I2cDevice::WriteByteData(uint8_t reg, uint8_t value) noexcept {
  i2c_smbus_data data{};
  data.byte = value;
  return Smbus(fd_, I2C_SMBUS_WRITE, reg, I2C_SMBUS_BYTE_DATA, &data);
}

int I2cDevice::ReadI2cBlockData(uint8_t reg, std::span<uint8_t> out) noexcept {
  if (out.empty() || out.size() > I2C_SMBUS_BLOCK_MAX) return EINVAL;
  i2c_smbus_data data{};
  data.block[0] = static_cast<uint8_t>(out.size());
  const int e = Smbus(fd_, I2C_SMBUS_READ, reg, I2C_SMBUS_I2C_BLOCK_DATA, &data);
  if (e != 0) return e;
  if (data.block[0] < out.size()) return EIO;  // short read
  std::memcpy(out.data(), &data.block[1], out.size());
  return 0;
}

}  // namespace compassd
