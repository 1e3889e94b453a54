#include "hardware/iio_source.h"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string_view>

#include "hardware/iio_mount_matrix.h"

namespace compassd {
namespace {

int64_t MonotonicNowNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string RealPathOr(const std::string& path) {
  char* resolved = ::realpath(path.c_str(), nullptr);
  if (resolved == nullptr) return path;
  std::string result(resolved);
  std::free(resolved);
  return result;
}

// The identity of an IIO device that survives re-numbering: sysfs lists
// iio:deviceN as a symlink into /sys/devices/<bus path>/<client>/iio:deviceN,
// and N depends on probe order (async probing, re-binds), while the parent
// (e.g. /sys/devices/platform/soc/fe804000.i2c/i2c-1/1-001e) is where the chip
// is wired. A plain directory (not a symlink) is its own identity.
std::string StableDevicePath(const std::string& dir) {
  const std::string resolved = RealPathOr(dir);
  if (resolved == dir) return dir;
  const size_t slash = resolved.find_last_of('/');
  return slash == std::string::npos || slash == 0 ? resolved : resolved.substr(0, slash);
}

// Kernel drivers whose in_magn_scale is known not to be in the ABI's unit
// (Gauss per count), keyed by the device's `name` attribute; see the header.
struct IioMagnScaleQuirk {
  std::string_view chip;
  double factor;              // ABI value = kernel value × factor
  std::string_view what;      // for the open report
};

// drivers/iio/magnetometer/hmc5843_core.c (Linux 6.1 source; the same
// tables are in Debian's 6.12 module): regval_to_nanoscale[] = 10^7/gain,
// returned as IIO_VAL_INT_PLUS_NANO, i.e. 0.01/gain, where the data sheet
// gives 1/gain G per count (gain in LSB/G): the kernel's number is 1/100 of
// the ABI's Gauss per count (equivalently, it is in units of 100 G).
constexpr std::string_view kHmc5843Family =
    "kernel in_magn_scale is 1/100 of Gauss per count (hmc5843_core.c: 10^7/gain nano, "
    "data sheet 1/gain G)";
constexpr IioMagnScaleQuirk kIioMagnScaleQuirks[] = {
    {"hmc5843", 100.0, kHmc5843Family},
    {"hmc5883", 100.0, kHmc5843Family},
    {"hmc5883l", 100.0, kHmc5843Family},
    {"hmc5983", 100.0, kHmc5843Family},
};

const IioMagnScaleQuirk* FindIioMagnScaleQuirk(std::string_view chip) {
  for (const IioMagnScaleQuirk& quirk : kIioMagnScaleQuirks) {
    if (quirk.chip == chip) return &quirk;
  }
  return nullptr;
}

// A scale in Gauss per count as the kernel prints it (fixed point, 10
// decimals, trailing zeros dropped): "0.000009174", not "9.174e-06".
std::string FormatGaussPerCount(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.10f", value);
  std::string text(buffer);
  while (text.size() > 1 && text.back() == '0') text.pop_back();
  if (text.back() == '.') text.pop_back();
  return text;
}

std::string Describe(const IioDeviceInfo& device) {
  return device.dir_name + " '" + device.name + "'" +
         (device.label.empty() ? std::string() : " (label '" + device.label + "')");
}

}  // namespace

std::string IioSourceOptions::Validate() const {
  if (!(sampling_frequency_hz >= 0.0) || !std::isfinite(sampling_frequency_hz)) {
    return "[sensor.iio] sampling_frequency_hz must be >= 0 (0 keeps the device's rate)";
  }
  if (buffer_length < 1 || buffer_length > 65536) {
    return "[sensor.iio] buffer_length must be between 1 and 65536 scans";
  }
  if (watermark < 1 || watermark > buffer_length) {
    return "[sensor.iio] watermark must be between 1 and buffer_length (" +
           std::to_string(buffer_length) + ")";
  }
  if (!(buffer_timeout_s >= 0.0) || !std::isfinite(buffer_timeout_s)) {
    return "[sensor.iio] buffer_timeout_s must be >= 0";
  }
  if (!(magnetometer_scale_override_G >= 0.0 && magnetometer_scale_override_G <= 1.0)) {
    return "[sensor.iio] magnetometer_scale_override must be in [0, 1] gauss per count (0 = the "
           "driver's in_magn_scale)";
  }
  if (sysfs_root.empty() || dev_root.empty() || configfs_root.empty()) {
    return "[sensor.iio] sysfs_root, dev_root and configfs_root must not be empty";
  }
  return {};
}

IioSource::IioSource(IioSourceOptions options) : options_(std::move(options)) {
  identity_.source = "iio";
}

IioSource::~IioSource() { Close(); }

bool IioSource::Open(std::string* error) {
  Close();
  if (!OpenLocked(error)) {
    Close();
    return false;
  }
  open_ = true;
  if (options_.log) {
    for (const std::string& note : notes_) options_.log(note);
  }
  return true;
}

bool IioSource::ConfigureRate(const IioDeviceInfo& device, std::string_view type,
                              bool already_set, std::string* error) {
  const std::string typed = "in_" + std::string(type) + "_sampling_frequency";
  std::string attribute;
  for (const std::string& name : {typed, std::string("sampling_frequency")}) {
    if (IioPathExists(device.dir + "/" + name)) {
      attribute = name;
      break;
    }
  }
  const bool is_magn = type == "magn";
  if (attribute.empty()) {
    if (options_.sampling_frequency_hz > 0 && is_magn) {
      notes_.push_back(Describe(device) +
                       ": no sampling_frequency attribute; the rate is set by the loop (each "
                       "polled read starts a conversion) or the trigger");
    }
    return true;
  }
  if (already_set && attribute == "sampling_frequency") return true;
  const std::string path = device.dir + "/" + attribute;
  if (options_.sampling_frequency_hz > 0) {
    double chosen = options_.sampling_frequency_hz;
    std::string available_text;
    std::string available_file;
    for (const std::string& name : {path + "_available", device.dir + "/sampling_frequency_available",
                                    device.dir + "/" + typed + "_available"}) {
      int error_number = 0;
      if (ReadIioAttribute(name, &available_text, &error_number)) {
        available_file = name;
        break;
      }
    }
    if (!available_file.empty()) {
      std::vector<double> values;
      bool is_range = false;
      if (!ParseIioAvailable(available_text, &values, &is_range)) {
        *error = available_file + " contains '" + available_text +
                 "', not a list of frequencies";
        return false;
      }
      chosen = ChooseNearestIioValue(values, is_range, options_.sampling_frequency_hz);
    }
    if (!WriteIioAttribute(path, FormatIioNumber(chosen), error)) {
      *error += " (check [sensor.iio] sampling_frequency_hz)";
      return false;
    }
    double actual = 0.0;
    if (!ReadIioDoubleAttribute(path, &actual, error)) return false;
    notes_.push_back(Describe(device) + ": " + attribute + " = " + FormatIioNumber(actual) +
                     " Hz (asked " + FormatIioNumber(options_.sampling_frequency_hz) + " Hz" +
                     (available_file.empty() ? std::string()
                                             : "; available: " + available_text) +
                     ")");
    if (is_magn) nominal_rate_hz_ = actual;
    return true;
  }
  double current = 0.0;
  if (is_magn && ReadIioDoubleAttribute(path, &current, error)) {
    nominal_rate_hz_ = current;
    notes_.push_back(Describe(device) + ": " + attribute + " = " + FormatIioNumber(current) +
                     " Hz (left as is)");
  }
  return true;
}

bool IioSource::OpenLocked(std::string* error) {
  notes_.clear();
  nominal_rate_hz_ = 0.0;
  IioDeviceInfo mag_device;
  if (!FindIioDevice(options_.sysfs_root, options_.magnetometer, "magn", "magnetometer",
                     "[sensor.iio] magnetometer", &mag_device, error)) {
    return false;
  }
  IioDeviceInfo accel_device = mag_device;
  if (!(options_.accelerometer.empty() && IioHasVectorChannel(mag_device.dir, "accel")) &&
      !FindIioDevice(options_.sysfs_root, options_.accelerometer, "accel", "accelerometer",
                     "[sensor.iio] accelerometer", &accel_device, error)) {
    return false;
  }
  const bool same_device = RealPathOr(mag_device.dir) == RealPathOr(accel_device.dir);

  if (!LoadIioVectorChannel(mag_device.dir, "magn", mag_device.name, kIioMagnGaussToMicrotesla,
                            &mag_, error) ||
      !LoadIioVectorChannel(accel_device.dir, "accel", accel_device.name, kIioAccelUnitFactor,
                            &accel_, error)) {
    return false;
  }
  notes_.push_back("magnetometer " + mag_device.dir + " '" + mag_device.name + "', scale from " +
                   mag_.scale_source);
  if (options_.magnetometer_scale_override_G > 0) {
    for (IioAxis& axis : mag_.axes) {
      axis.scale_si = options_.magnetometer_scale_override_G * kIioMagnGaussToMicrotesla;
    }
    notes_.push_back("magnetometer scale " +
                     FormatGaussPerCount(options_.magnetometer_scale_override_G) +
                     " G per count from [sensor.iio] magnetometer_scale_override (driver's " +
                     mag_.scale_source + " ignored)");
  } else if (const IioMagnScaleQuirk* quirk = FindIioMagnScaleQuirk(mag_device.name)) {
    const double kernel_scale_G = mag_.axes[0].scale_si / kIioMagnGaussToMicrotesla;
    for (IioAxis& axis : mag_.axes) axis.scale_si *= quirk->factor;
    notes_.push_back(std::string(quirk->chip) + ": " + std::string(quirk->what) + " (" +
                     FormatGaussPerCount(kernel_scale_G) + "); corrected ×" +
                     FormatIioNumber(quirk->factor) + " to " +
                     FormatGaussPerCount(kernel_scale_G * quirk->factor) + " G per count");
  }
  notes_.push_back("accelerometer " + accel_device.dir + " '" + accel_device.name +
                   "', scale from " + accel_.scale_source);

  // Kernel mount matrices (identity when absent or not wanted).
  struct MatrixJob {
    const IioDeviceInfo* device;
    const char* type;
    Eigen::Matrix3d* out;
  };
  for (const MatrixJob& job : {MatrixJob{&mag_device, "magn", &R_device_mag_},
                               MatrixJob{&accel_device, "accel", &R_device_accel_}}) {
    if (!options_.use_kernel_mount_matrix) {
      *job.out = Eigen::Matrix3d::Identity();
      notes_.push_back(std::string(job.type) +
                       " kernel mount matrix ignored ([frames] use_kernel_mount_matrix = false)");
      continue;
    }
    std::string attribute;
    if (!ReadIioMountMatrix(job.device->dir, job.type, job.out, &attribute, error)) return false;
    notes_.push_back(std::string(job.type) + " mount matrix " + FormatIioMountMatrix(*job.out) +
                     (attribute.empty() ? " (none in sysfs: identity)" : " from " + attribute));
  }

  if (!ConfigureRate(mag_device, "magn", false, error) ||
      !ConfigureRate(accel_device, "accel", same_device, error)) {
    return false;
  }

  accel_in_scan_ = false;
  if (options_.mode == IioReadMode::kPolled) {
    // An enabled buffer makes the drivers answer raw reads with EBUSY.
    for (const IioDeviceInfo* device : {&mag_device, &accel_device}) {
      if (!ReclaimStaleIioBuffer(device->dir, device->name,
                                 options_.dev_root + "/" + device->dir_name, &notes_, error)) {
        *error += " (in polled mode its raw attributes would fail with EBUSY)";
        return false;
      }
    }
    if (!mag_reader_.Open(mag_, error) || !accel_reader_.Open(accel_, error)) return false;
  } else {
    IioBufferOptions buffer_options;
    buffer_options.device_dir = mag_device.dir;
    buffer_options.device_dir_name = mag_device.dir_name;
    buffer_options.chip = mag_device.name;
    buffer_options.sysfs_root = options_.sysfs_root;
    buffer_options.dev_root = options_.dev_root;
    buffer_options.configfs_root = options_.configfs_root;
    buffer_options.trigger = options_.trigger;
    buffer_options.trigger_frequency_hz = options_.sampling_frequency_hz;
    buffer_options.buffer_length = options_.buffer_length;
    buffer_options.watermark = options_.watermark;
    accel_in_scan_ = same_device;
    if (FindIioScanElementsDir(mag_device.dir).empty()) {
      *error = "IIO device " + mag_device.dir + " ('" + mag_device.name +
               "') has no buffer (no scan_elements or buffer/enable); set [sensor.iio] mode = "
               "\"polled\" or enable the driver's triggered buffer";
      return false;
    }
    for (const IioVectorChannel* channel : {&mag_, &accel_}) {
      if (channel == &accel_ && !accel_in_scan_) break;
      for (size_t i = 0; i < 3; ++i) {
        const std::string base = "in_" + channel->type + "_" + kIioAxisNames[i];
        if (!channel->scan_types[i].has_value()) {
          *error = "IIO device " + channel->device_dir + " has no scan_elements/" + base +
                   "_type: the channel cannot be buffered; use [sensor.iio] mode = \"polled\"";
          return false;
        }
        buffer_options.channels.push_back({base, *channel->scan_types[i], channel->scan_indices[i]});
      }
    }
    if (!buffer_.Open(buffer_options, &notes_, error)) return false;
    if (!accel_in_scan_ && !accel_reader_.Open(accel_, error)) return false;
    if (!accel_in_scan_) {
      notes_.push_back("buffered magnetometer + polled accelerometer (separate devices)");
    }
    scan_.assign(buffer_.scan_bytes(), 0);
    if (buffer_.trigger_frequency_hz() > 0) nominal_rate_hz_ = buffer_.trigger_frequency_hz();
    double timeout_s = options_.buffer_timeout_s;
    if (timeout_s <= 0) {
      timeout_s = nominal_rate_hz_ > 0 ? std::max(1.0, 10.0 / nominal_rate_hz_) : 1.0;
    }
    buffer_timeout_ns_ = static_cast<int64_t>(timeout_s * 1e9);
    last_scan_ns_ = MonotonicNowNs();
    notes_.push_back("buffered: " + buffer_.dev_path() + ", scan " +
                     std::to_string(buffer_.scan_bytes()) + " bytes, timestamp " +
                     (buffer_.timestamp_handle() >= 0 ? "kernel CLOCK_MONOTONIC"
                                                      : "taken at read"));
  }

  identity_.source = "iio";
  identity_.mag_device = StableDevicePath(mag_device.dir);
  identity_.mag_chip = mag_device.name;
  identity_.accel_device = StableDevicePath(accel_device.dir);
  identity_.accel_chip = accel_device.name;
  return true;
}

void IioSource::Close() noexcept {
  open_ = false;
  buffer_.Close();
  mag_reader_.Close();
  accel_reader_.Close();
}

int IioSource::event_fd() const noexcept {
  return open_ && options_.mode == IioReadMode::kBuffered ? buffer_.fd() : -1;
}

short IioSource::event_mask() const noexcept {
  return options_.mode == IioReadMode::kBuffered ? POLLIN : 0;
}

ReadResult IioSource::Read(ImuSample* sample) noexcept {
  if (!open_) return {ReadStatus::kError, EBADF, "IIO source is not open"};
  return options_.mode == IioReadMode::kPolled ? ReadPolled(sample) : ReadBuffered(sample);
}

ReadResult IioSource::ReadPolled(ImuSample* sample) noexcept {
  std::array<int64_t, 3> mag_raw{};
  std::array<int64_t, 3> accel_raw{};
  ReadResult result = mag_reader_.ReadRaw(&mag_raw);
  if (result.status != ReadStatus::kOk) return result;
  result = accel_reader_.ReadRaw(&accel_raw);
  if (result.status != ReadStatus::kOk) return result;
  return Finish(mag_raw, accel_raw, MonotonicNowNs() / 1000, sample);
}

ReadResult IioSource::ReadBuffered(ImuSample* sample) noexcept {
  const ssize_t n = ::read(buffer_.fd(), scan_.data(), scan_.size());
  if (n < 0) {
    const int error_number = errno;
    if (error_number == EAGAIN || error_number == EINTR) {
      if (MonotonicNowNs() - last_scan_ns_ > buffer_timeout_ns_) {
        return {ReadStatus::kError, ETIMEDOUT,
                "no scan from the IIO buffer within the timeout (trigger stopped?)"};
      }
      return {ReadStatus::kNotReady, 0, nullptr};
    }
    return {ReadStatus::kError, error_number, "read of /dev/iio:deviceN failed"};
  }
  if (n == 0) {
    return {ReadStatus::kError, ENODEV, "IIO buffer reached end of file (device removed?)"};
  }
  if (static_cast<size_t>(n) != scan_.size()) {
    return {ReadStatus::kError, EIO, "short read from the IIO buffer (partial scan)"};
  }
  last_scan_ns_ = MonotonicNowNs();
  const IioScanLayout& layout = buffer_.layout();
  std::array<int64_t, 3> mag_raw{};
  std::array<int64_t, 3> accel_raw{};
  for (size_t i = 0; i < 3; ++i) {
    const int handle = buffer_.channel_handle(i);
    mag_raw[i] = DecodeIioScanElement(scan_.data() + layout.offset(handle), layout.type(handle));
  }
  if (accel_in_scan_) {
    for (size_t i = 0; i < 3; ++i) {
      const int handle = buffer_.channel_handle(3 + i);
      accel_raw[i] =
          DecodeIioScanElement(scan_.data() + layout.offset(handle), layout.type(handle));
    }
  } else {
    const ReadResult result = accel_reader_.ReadRaw(&accel_raw);
    if (result.status != ReadStatus::kOk) return result;
  }
  int64_t utime = last_scan_ns_ / 1000;
  if (const int ts = buffer_.timestamp_handle(); ts >= 0) {
    utime = DecodeIioScanElement(scan_.data() + layout.offset(ts), layout.type(ts)) / 1000;
  }
  return Finish(mag_raw, accel_raw, utime, sample);
}

ReadResult IioSource::Finish(const std::array<int64_t, 3>& mag_raw,
                             const std::array<int64_t, 3>& accel_raw, int64_t utime,
                             ImuSample* sample) noexcept {
  if (mag_.Saturated(mag_raw)) {
    return {ReadStatus::kRejected, 0, "magnetometer saturated (raw value at the channel's limit)"};
  }
  if (accel_.Saturated(accel_raw)) {
    return {ReadStatus::kRejected, 0,
            "accelerometer saturated (raw value at the channel's limit)"};
  }
  const Eigen::Vector3d mag_device_uT = R_device_mag_ * mag_.ToSi(mag_raw);
  const Eigen::Vector3d accel_device_mps2 = R_device_accel_ * accel_.ToSi(accel_raw);
  if (!mag_device_uT.allFinite() || !accel_device_mps2.allFinite()) {
    return {ReadStatus::kRejected, 0, "non-finite IIO value"};
  }
  sample->utime = utime;
  sample->mag_device_uT = mag_device_uT;
  sample->accel_device_mps2 = accel_device_mps2;
  return {ReadStatus::kOk, 0, nullptr};
}

std::unique_ptr<SensorSource> MakeIioSource(const IioSourceOptions& options, std::string* error) {
  const std::string problem = options.Validate();
  if (!problem.empty()) {
    *error = problem;
    return nullptr;
  }
  return std::make_unique<IioSource>(options);
}

}  // namespace compassd
