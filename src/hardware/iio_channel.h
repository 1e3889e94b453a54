// compassd — a three-axis IIO channel group (in_magn_{x,y,z}, in_accel_{x,y,z}):
// conversion of raw counts to SI units and polled reading of the raw
// attributes.
//
// Conversion (Documentation/ABI/testing/sysfs-bus-iio, in_*_raw):
//   value_SI = (raw + offset) × scale × unit_factor
// where scale comes from in_<type>_<axis>_scale (per axis, ak8975, st_magn)
// or in_<type>_scale (shared, hmc5843, mag3110, bmc150_magn, mxc4005),
// offset likewise from in_<type>_<axis>_offset / in_<type>_offset (optional,
// 0 when absent), and unit_factor turns the ABI unit into compassd's:
//   magn  : ABI Gauss per count, ×100 → µT      (kIioMagnGaussToMicrotesla)
//   accel : ABI m/s² per count,  ×1            (kIioAccelUnitFactor)
//
// Saturation: a raw value at the element's representable limits
// (IioScanType::min_raw/max_raw, from scan_elements/*_type when the device
// has a buffer) or equal to the chip's overflow code (HMC5843 family:
// -4096) means the field or acceleration exceeded the range: the sample is
// rejected, because clipping would bias the calibration.
#ifndef COMPASSD_HARDWARE_IIO_CHANNEL_H_
#define COMPASSD_HARDWARE_IIO_CHANNEL_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "hardware/iio_fd.h"
#include "hardware/iio_scan.h"
#include "sources/sensor_source.h"

namespace compassd {

inline constexpr double kIioMagnGaussToMicrotesla = 100.0;
inline constexpr double kIioAccelUnitFactor = 1.0;

inline constexpr std::array<const char*, 3> kIioAxisNames = {"x", "y", "z"};

// Conversion and validity limits of one axis.
struct IioAxis {
  double offset = 0.0;            // counts, added before scaling
  double scale_si = 1.0;          // SI unit (µT or m/s²) per count, unit factor included
  int64_t min_raw = INT64_MIN;    // raw <= min_raw or >= max_raw: saturated
  int64_t max_raw = INT64_MAX;
  std::optional<int64_t> overflow_raw;  // chip-specific overflow code

  double ToSi(int64_t raw) const noexcept { return (static_cast<double>(raw) + offset) * scale_si; }
  bool Saturated(int64_t raw) const noexcept {
    return raw <= min_raw || raw >= max_raw || (overflow_raw && raw == *overflow_raw);
  }
};

// The three axes of one channel type of one device, as read at Open().
struct IioVectorChannel {
  std::string device_dir;
  std::string type;                 // "magn" or "accel"
  std::array<IioAxis, 3> axes;
  // From scan_elements (buffered mode); absent when the device has no buffer.
  std::array<std::optional<IioScanType>, 3> scan_types;
  std::array<int, 3> scan_indices = {-1, -1, -1};
  std::string scale_source;         // e.g. "in_magn_scale" (for the open report)

  Eigen::Vector3d ToSi(const std::array<int64_t, 3>& raw) const noexcept {
    return {axes[0].ToSi(raw[0]), axes[1].ToSi(raw[1]), axes[2].ToSi(raw[2])};
  }
  bool Saturated(const std::array<int64_t, 3>& raw) const noexcept {
    return axes[0].Saturated(raw[0]) || axes[1].Saturated(raw[1]) || axes[2].Saturated(raw[2]);
  }
};

// The directory holding scan_elements files: <dir>/scan_elements (every
// kernel with buffer support) or <dir>/buffer0 (multi-buffer kernels ≥ 5.11
// without the legacy directory); empty when the device has no buffer.
std::string FindIioScanElementsDir(const std::string& device_dir);

// True when the device exposes in_<type>_x_raw, in_<type>_y_raw, in_<type>_z_raw.
bool IioHasVectorChannel(const std::string& device_dir, std::string_view type);

// Reads scale/offset (and, when present, scan types/indices) of
// in_<type>_{x,y,z}. `chip` is the device's name (selects a known overflow
// code). *error names the missing or malformed file and the fix.
bool LoadIioVectorChannel(const std::string& device_dir, std::string_view type,
                          std::string_view chip, double unit_factor, IioVectorChannel* channel,
                          std::string* error);

// Polled reading: the three in_<type>_<axis>_raw attributes stay open and
// are pread() at offset 0 on every sample (sysfs regenerates the value on a
// read from offset 0). No allocation, no exceptions.
class IioPolledVectorReader {
 public:
  // Opens the raw attributes and an O_PATH handle on the device directory
  // (used to notice a driver unbind, which removes the directory).
  bool Open(const IioVectorChannel& channel, std::string* error);
  void Close() noexcept;
  bool is_open() const noexcept { return raw_fds_[0].valid(); }

  // Reads the three raw values. kError: errno_value and a static `what`
  // (pread failed — ENODEV after unbind, EIO on a bus error; or the device
  // directory disappeared). kRejected: a value that is not an integer.
  ReadResult ReadRaw(std::array<int64_t, 3>* raw) noexcept;

 private:
  std::array<IioFd, 3> raw_fds_;
  IioFd dir_fd_;
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_CHANNEL_H_
