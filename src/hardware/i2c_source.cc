// compassd — I2cSource: magnetometer + accelerometer over /dev/i2c-N.
#include "hardware/i2c_source.h"

#include <time.h>

#include <cstdio>
#include <utility>

#include "hardware/chip_driver.h"
#include "hardware/chip_registry.h"
#include "hardware/i2c_device.h"

namespace compassd {
namespace {

int64_t MonotonicNow_us() noexcept {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<int64_t>(now.tv_sec) * 1000000 + now.tv_nsec / 1000;
}

// One chip of the pair: its driver, address and (while open) device.
struct ChipSlot {
  std::unique_ptr<ChipDriver> driver;
  unsigned address = 0;
  std::unique_ptr<SmbusDevice> device;
};

class I2cSource final : public SensorSource {
 public:
  I2cSource(std::string bus, ChipSlot mag, ChipSlot accel, SmbusOpener opener)
      : bus_(std::move(bus)), mag_(std::move(mag)), accel_(std::move(accel)),
        opener_(std::move(opener)) {
    identity_.source = "i2c";
    identity_.mag_device = bus_ + "@" + FormatI2cAddress(mag_.address);
    identity_.mag_chip = std::string(mag_.driver->spec().name);
    identity_.accel_device = bus_ + "@" + FormatI2cAddress(accel_.address);
    identity_.accel_chip = std::string(accel_.driver->spec().name);
  }

  bool Open(std::string* error) override {
    Close();
    for (ChipSlot* slot : {&mag_, &accel_}) {
      std::string why;
      slot->device = opener_(bus_, slot->address, &why);
      if (slot->device == nullptr) {
        *error = "i2c " + std::string(ToString(slot->driver->spec().kind)) + " " +
                 std::string(slot->driver->spec().part) + ": " + why;
        Close();
        return false;
      }
      if (!slot->driver->Initialize(*slot->device, error)) {
        Close();
        return false;
      }
    }
    have_accel_ = false;
    return true;
  }

  void Close() noexcept override {
    mag_.device.reset();
    accel_.device.reset();
  }

  ReadResult Read(ImuSample* sample) noexcept override {
    if (mag_.device == nullptr || accel_.device == nullptr) {
      return ReadResult{ReadStatus::kError, ENODEV, "i2c: source is not open"};
    }
    const int64_t utime = MonotonicNow_us();
    Eigen::Vector3d accel_mps2;
    const ReadResult accel = accel_.driver->Read(*accel_.device, &accel_mps2);
    if (accel.status == ReadStatus::kOk) {
      last_accel_mps2_ = accel_mps2;
      have_accel_ = true;
    } else if (accel.status != ReadStatus::kNotReady) {
      return accel;
    }
    Eigen::Vector3d mag_uT;
    const ReadResult mag = mag_.driver->Read(*mag_.device, &mag_uT);
    if (mag.status != ReadStatus::kOk) return mag;
    if (!have_accel_) return ReadResult{ReadStatus::kNotReady, 0, nullptr};
    sample->utime = utime;
    sample->mag_device_uT = mag_uT;
    sample->accel_device_mps2 = last_accel_mps2_;
    return ReadResult{ReadStatus::kOk, 0, nullptr};
  }

  // A triggered (single-measurement) magnetometer follows the loop's rate.
  double nominal_rate_hz() const noexcept override {
    return mag_.driver->spec().trigger_after_read ? 0.0 : mag_.driver->rate().hz;
  }
  const SensorIdentity& identity() const noexcept override { return identity_; }

 private:
  std::string bus_;
  ChipSlot mag_;
  ChipSlot accel_;
  SmbusOpener opener_;
  SensorIdentity identity_;
  Eigen::Vector3d last_accel_mps2_ = Eigen::Vector3d::Zero();
  bool have_accel_ = false;
};

// Looks up and validates one chip of the pair.
bool MakeSlot(SensorKind kind, const std::string& chip, int address, double range,
              double rate_hz, ChipSlot* slot, std::string* error) {
  const std::string key = kind == SensorKind::kMagnetometer ? "magnetometer" : "accelerometer";
  const ChipSpec* spec = FindChipSpec(chip);
  if (spec == nullptr || spec->kind != kind) {
    *error = "[sensor.i2c] " + key + "_chip = \"" + chip + "\" is not a known " + key +
             (spec != nullptr ? " (it is a " + std::string(ToString(spec->kind)) + ")" : "") +
             "; choose one of: " + ListChipNames(kind);
    return false;
  }
  if (address != 0 && (address < 0x03 || address > 0x77)) {
    char text[16];
    std::snprintf(text, sizeof text, "%d", address);
    *error = "[sensor.i2c] " + key + "_address = " + text +
             " is not a 7-bit I2C address (0x03..0x77, or 0 for the " + std::string(spec->part) +
             "'s usual " + FormatI2cAddress(spec->default_address) + ")";
    return false;
  }
  std::string why;
  slot->driver = ChipDriver::Create(*spec, range, rate_hz, &why);
  if (slot->driver == nullptr) {
    *error = "[sensor.i2c] " + why;
    return false;
  }
  slot->address = address != 0 ? static_cast<unsigned>(address) : spec->default_address;
  return true;
}

}  // namespace

std::unique_ptr<SensorSource> MakeI2cSource(const I2cSourceOptions& options, SmbusOpener opener,
                                            std::string* error) {
  if (options.bus.empty()) {
    *error = "[sensor.i2c] bus is empty; set it to the i2c-dev node, e.g. \"/dev/i2c-1\"";
    return nullptr;
  }
  ChipSlot mag, accel;
  if (!MakeSlot(SensorKind::kMagnetometer, options.magnetometer_chip, options.magnetometer_address,
                options.magnetometer_range_uT, options.magnetometer_rate_hz, &mag, error) ||
      !MakeSlot(SensorKind::kAccelerometer, options.accelerometer_chip,
                options.accelerometer_address, options.accelerometer_range_g,
                options.accelerometer_rate_hz, &accel, error)) {
    return nullptr;
  }
  if (mag.address == accel.address) {
    *error = "[sensor.i2c] the magnetometer and the accelerometer are both at " +
             FormatI2cAddress(mag.address) + " on " + options.bus +
             "; two chips cannot share an address — set magnetometer_address or "
             "accelerometer_address";
    return nullptr;
  }
  return std::make_unique<I2cSource>(options.bus, std::move(mag), std::move(accel),
                                     std::move(opener));
}

std::unique_ptr<SensorSource> MakeI2cSource(const I2cSourceOptions& options, std::string* error) {
  return MakeI2cSource(
      options,
      [](const std::string& bus, unsigned address, std::string* why) -> std::unique_ptr<SmbusDevice> {
        return I2cDevice::Open(bus, address, why);
      },
      error);
}

}  // namespace compassd
