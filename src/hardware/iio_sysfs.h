// compassd — small helpers over the IIO sysfs ABI
// (Documentation/ABI/testing/sysfs-bus-iio): reading and writing attributes,
// parsing their values in the C locale, and finding a device by name, label
// or path.
//
// Everything here runs outside the realtime loop (Open()): it allocates and
// builds error strings that name the file, what it contained and the fix.
// The realtime path only uses ParseIioInteger()/ParseIioDouble(), which do
// not allocate (std::from_chars, independent of the process locale).
#ifndef COMPASSD_HARDWARE_IIO_SYSFS_H_
#define COMPASSD_HARDWARE_IIO_SYSFS_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace compassd {

// Default roots; tests and unusual systems override them in IioSourceOptions.
inline constexpr const char* kIioDefaultSysfsRoot = "/sys/bus/iio/devices";
inline constexpr const char* kIioDefaultDevRoot = "/dev";
inline constexpr const char* kIioDefaultConfigfsRoot = "/sys/kernel/config";

// Strips leading/trailing ASCII whitespace (sysfs values end in '\n').
std::string_view TrimIioValue(std::string_view text) noexcept;

// Parses a decimal integer / floating-point number, surrounding whitespace
// allowed, nothing else. C locale ('.' decimal point) regardless of
// setlocale(). No allocation: usable in the realtime loop.
bool ParseIioInteger(std::string_view text, int64_t* value) noexcept;
bool ParseIioDouble(std::string_view text, double* value) noexcept;

// True when `path` exists (any file type, symlinks followed).
bool IioPathExists(const std::string& path);

// Reads a small attribute whole (trailing whitespace stripped). On failure
// returns false and sets *error_number (errno, ENOENT when absent).
bool ReadIioAttribute(const std::string& path, std::string* value, int* error_number);

// Reads an attribute that must exist; on failure *error names the file and
// the errno text.
bool ReadRequiredIioAttribute(const std::string& path, std::string* value, std::string* error);

// Writes `value` to an attribute (one write(2), as sysfs expects). On failure
// *error names the file, the value, the errno text and, for EACCES/EPERM, the
// fix (run as root or add a udev rule).
bool WriteIioAttribute(const std::string& path, std::string_view value, std::string* error);

// Reads a floating-point attribute; *error names the file and the bad text.
bool ReadIioDoubleAttribute(const std::string& path, double* value, std::string* error);

// One entry of the sysfs root: a directory (or symlink to one) named
// iio:deviceN.
struct IioDeviceInfo {
  std::string dir;       // e.g. "/sys/bus/iio/devices/iio:device0"
  std::string dir_name;  // "iio:device0"
  int index = -1;        // N of iio:deviceN
  std::string name;      // the `name` attribute (driver's chip name)
  std::string label;     // the `label` attribute (kernel ≥ 5.8, DT label), may be empty
};

// Lists iio:deviceN entries under `sysfs_root`, sorted by N. Entries whose
// name cannot be read still appear (name empty). Returns false (and *error)
// only when the root itself cannot be read.
bool ListIioDevices(const std::string& sysfs_root, std::vector<IioDeviceInfo>* devices,
                    std::string* error);

// Human-readable list "iio:device0 'mxc4005', iio:device1 'hmc5883l' (label 'compass')"
// or "none" — used in every "not found" message.
std::string DescribeIioDevices(const std::vector<IioDeviceInfo>& devices);

// Finds a device by `selector`:
//   * "" : the first device (lowest N) with in_<channel_type>_x_raw — for
//     boards with one magnetometer; ambiguity is not an error here because the
//     identity (path + chip) persisted with the calibration catches a swap;
//   * an absolute path ("/sys/bus/iio/devices/iio:device3") or a directory
//     name "iio:deviceN" (relative to sysfs_root): that device;
//   * otherwise a `label` or `name` attribute value (label wins; two devices
//     with the same name and no distinguishing label are an error, because
//     the calibration must not be applied to the wrong chip).
// `role` ("magnetometer") and `config_key` ("[sensor.iio] magnetometer") are
// used in the error text, e.g.
//   no IIO device named 'hmc5883l' under /sys/bus/iio/devices (found:
//   iio:device0 'mxc4005'); check [sensor.iio] magnetometer or load the driver
bool FindIioDevice(const std::string& sysfs_root, const std::string& selector,
                   std::string_view channel_type, std::string_view role,
                   std::string_view config_key, IioDeviceInfo* device, std::string* error);

// Parses a `*_available` list: space-separated numbers ("0.75 1.5 3 7.5")
// or an IIO range "[min step max]". Ranges are expanded only as needed by
// ChooseNearestIioValue, so they are returned as {min, step, max} with
// *is_range set.
bool ParseIioAvailable(std::string_view text, std::vector<double>* values, bool* is_range);

// The member of an available list (or range) nearest to `wanted`.
double ChooseNearestIioValue(const std::vector<double>& values, bool is_range, double wanted);

// Formats a number for writing to sysfs in the C locale, shortest form that
// round-trips ("7.5", "100", "0.000917").
std::string FormatIioNumber(double value);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_SYSFS_H_
