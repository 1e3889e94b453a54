#include "hardware/iio_channel.h"

#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "hardware/iio_sysfs.h"

namespace compassd {
namespace {

// Chips whose data registers hold a documented overflow code instead of a
// clipped value (HMC5843/5883/5883L/5983 data sheets: -4096 = 0xF000).
std::optional<int64_t> KnownOverflowCode(std::string_view chip, std::string_view type) {
  if (type != "magn") return std::nullopt;
  static constexpr std::string_view kHmc[] = {"hmc5843", "hmc5883", "hmc5883l", "hmc5983"};
  for (const std::string_view name : kHmc) {
    if (chip == name) return -4096;
  }
  return std::nullopt;
}

// "in_magn_x_raw, in_temp_raw" — the raw channels a device offers, for the
// error when the wanted ones are missing.
std::string ListRawChannels(const std::string& device_dir) {
  std::vector<std::string> names;
  if (DIR* dir = ::opendir(device_dir.c_str())) {
    while (const dirent* entry = ::readdir(dir)) {
      const std::string_view name = entry->d_name;
      if (name.size() > 4 && name.substr(name.size() - 4) == "_raw") names.emplace_back(name);
    }
    ::closedir(dir);
  }
  std::sort(names.begin(), names.end());
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ", ") + name;
  return text.empty() ? "none" : text;
}

// Reads the first of `candidates` that exists into *value; *used = its name.
// Returns false with *error for a present but malformed file; *found=false
// when none exists.
bool ReadFirstDouble(const std::string& device_dir, const std::vector<std::string>& candidates,
                     double* value, bool* found, std::string* used, std::string* error) {
  *found = false;
  for (const std::string& name : candidates) {
    const std::string path = device_dir + "/" + name;
    std::string text;
    int error_number = 0;
    if (!ReadIioAttribute(path, &text, &error_number)) {
      if (error_number == ENOENT) continue;
      *error = "cannot read " + path + ": " + std::strerror(error_number);
      return false;
    }
    if (!ParseIioDouble(text, value)) {
      *error = path + " contains '" + text + "', not a number (a broken driver or a wrong "
               "[sensor.iio] sysfs_root?)";
      return false;
    }
    *found = true;
    *used = name;
    return true;
  }
  return true;
}

}  // namespace

std::string FindIioScanElementsDir(const std::string& device_dir) {
  for (const char* name : {"/scan_elements", "/buffer0"}) {
    const std::string dir = device_dir + name;
    if (IioPathExists(dir)) return dir;
  }
  return {};
}

bool IioHasVectorChannel(const std::string& device_dir, std::string_view type) {
  for (const char* axis : kIioAxisNames) {
    if (!IioPathExists(device_dir + "/in_" + std::string(type) + "_" + axis + "_raw")) return false;
  }
  return true;
}

bool LoadIioVectorChannel(const std::string& device_dir, std::string_view type,
                          std::string_view chip, double unit_factor, IioVectorChannel* channel,
                          std::string* error) {
  IioVectorChannel loaded;
  loaded.device_dir = device_dir;
  loaded.type = std::string(type);
  const std::string prefix = "in_" + std::string(type);
  const std::string scan_dir = FindIioScanElementsDir(device_dir);
  for (size_t i = 0; i < 3; ++i) {
    const std::string axis_prefix = prefix + "_" + kIioAxisNames[i];
    if (!IioPathExists(device_dir + "/" + axis_prefix + "_raw")) {
      *error = "IIO device " + device_dir + " ('" + std::string(chip) + "') has no " +
               axis_prefix + "_raw (raw channels: " + ListRawChannels(device_dir) +
               "); it is not a 3-axis " + (type == "magn" ? "magnetometer" : "accelerometer") +
               ": check [sensor.iio]";
      return false;
    }
    IioAxis& axis = loaded.axes[i];
    bool found = false;
    std::string used;
    double scale = 0.0;
    if (!ReadFirstDouble(device_dir, {axis_prefix + "_scale", prefix + "_scale"}, &scale, &found,
                         &used, error)) {
      return false;
    }
    if (!found) {
      *error = "IIO device " + device_dir + " ('" + std::string(chip) + "') has neither " +
               axis_prefix + "_scale nor " + prefix +
               "_scale; compassd needs the scale to convert counts to SI units (update the "
               "kernel driver)";
      return false;
    }
    if (!(scale > 0.0)) {
      *error = device_dir + "/" + used + " is " + FormatIioNumber(scale) +
               "; a scale must be positive";
      return false;
    }
    loaded.scale_source = used;
    axis.scale_si = scale * unit_factor;
    double offset = 0.0;
    if (!ReadFirstDouble(device_dir, {axis_prefix + "_offset", prefix + "_offset"}, &offset,
                         &found, &used, error)) {
      return false;
    }
    axis.offset = found ? offset : 0.0;
    axis.overflow_raw = KnownOverflowCode(chip, type);

    if (!scan_dir.empty()) {
      const std::string type_path = scan_dir + "/" + axis_prefix + "_type";
      const std::string index_path = scan_dir + "/" + axis_prefix + "_index";
      std::string type_text, index_text;
      int error_number = 0;
      if (ReadIioAttribute(type_path, &type_text, &error_number)) {
        IioScanType scan_type;
        std::string parse_error;
        if (!ParseIioScanType(type_text, &scan_type, &parse_error)) {
          *error = type_path + ": " + parse_error;
          return false;
        }
        int64_t index = -1;
        if (!ReadRequiredIioAttribute(index_path, &index_text, error)) return false;
        if (!ParseIioInteger(index_text, &index) || index < 0 || index > 1023) {
          *error = index_path + " contains '" + index_text + "', not a scan index";
          return false;
        }
        loaded.scan_types[i] = scan_type;
        loaded.scan_indices[i] = static_cast<int>(index);
        axis.min_raw = scan_type.min_raw();
        axis.max_raw = scan_type.max_raw();
      }
    }
  }
  *channel = std::move(loaded);
  return true;
}

bool IioPolledVectorReader::Open(const IioVectorChannel& channel, std::string* error) {
  Close();
  IioFd dir_fd(::open(channel.device_dir.c_str(), O_PATH | O_DIRECTORY | O_CLOEXEC));
  if (!dir_fd) {
    *error = "cannot open " + channel.device_dir + ": " + std::strerror(errno);
    return false;
  }
  std::array<IioFd, 3> fds;
  for (size_t i = 0; i < 3; ++i) {
    const std::string path =
        channel.device_dir + "/in_" + channel.type + "_" + kIioAxisNames[i] + "_raw";
    fds[i].reset(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
    if (!fds[i]) {
      *error = "cannot open " + path + ": " + std::strerror(errno);
      if (errno == EACCES) *error += " (run compassd as root or add a udev rule)";
      return false;
    }
  }
  raw_fds_ = std::move(fds);
  dir_fd_ = std::move(dir_fd);
  return true;
}

void IioPolledVectorReader::Close() noexcept {
  for (IioFd& fd : raw_fds_) fd.reset();
  dir_fd_.reset();
}

ReadResult IioPolledVectorReader::ReadRaw(std::array<int64_t, 3>* raw) noexcept {
  if (!is_open()) return {ReadStatus::kError, EBADF, "IIO channel is not open"};
  // A driver unbind removes the device directory; on tmpfs test trees (and
  // before the kernel fails the open attributes) this is how we notice.
  if (::faccessat(dir_fd_.get(), "name", F_OK, 0) != 0) {
    return {ReadStatus::kError, ENODEV, "IIO device directory vanished (driver unbound?)"};
  }
  for (size_t i = 0; i < 3; ++i) {
    char buffer[32];
    ssize_t n;
    do {
      n = ::pread(raw_fds_[i].get(), buffer, sizeof(buffer), 0);
    } while (n < 0 && errno == EINTR);
    if (n < 0) return {ReadStatus::kError, errno, "pread of an IIO *_raw attribute failed"};
    if (n == 0) return {ReadStatus::kError, ENODATA, "IIO *_raw attribute read back empty"};
    if (!ParseIioInteger(std::string_view(buffer, static_cast<size_t>(n)), &(*raw)[i])) {
      return {ReadStatus::kRejected, 0, "IIO *_raw attribute is not an integer"};
    }
  }
  return {ReadStatus::kOk, 0, nullptr};
}

}  // namespace compassd
