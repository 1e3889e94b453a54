#include "hardware/iio_buffer.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "hardware/iio_channel.h"
#include "hardware/iio_sysfs.h"

namespace compassd {
namespace {

struct TriggerInfo {
  std::string dir;
  std::string dir_name;  // triggerM
  std::string name;
};

std::vector<TriggerInfo> ListTriggers(const std::string& sysfs_root) {
  std::vector<TriggerInfo> triggers;
  if (DIR* dir = ::opendir(sysfs_root.c_str())) {
    while (const dirent* entry = ::readdir(dir)) {
      const std::string dir_name = entry->d_name;
      if (dir_name.rfind("trigger", 0) != 0) continue;
      TriggerInfo info{sysfs_root + "/" + dir_name, dir_name, {}};
      int error_number = 0;
      if (!ReadIioAttribute(info.dir + "/name", &info.name, &error_number)) continue;
      triggers.push_back(std::move(info));
    }
    ::closedir(dir);
  }
  std::sort(triggers.begin(), triggers.end(),
            [](const TriggerInfo& a, const TriggerInfo& b) { return a.dir_name < b.dir_name; });
  return triggers;
}

std::string DescribeTriggers(const std::vector<TriggerInfo>& triggers) {
  std::string text;
  for (const TriggerInfo& trigger : triggers) {
    text += (text.empty() ? "" : ", ") + trigger.dir_name + " '" + trigger.name + "'";
  }
  return text.empty() ? "none" : text;
}

const TriggerInfo* FindTrigger(const std::vector<TriggerInfo>& triggers, const std::string& name) {
  for (const TriggerInfo& trigger : triggers) {
    if (trigger.name == name) return &trigger;
  }
  return nullptr;
}

bool EndsWith(std::string_view text, std::string_view suffix) {
  return text.size() >= suffix.size() && text.substr(text.size() - suffix.size()) == suffix;
}

}  // namespace

bool ReclaimStaleIioBuffer(const std::string& device_dir, const std::string& chip,
                           const std::string& dev_path, std::vector<std::string>* notes,
                           std::string* error) {
  std::string buffer_dir;
  for (const char* name : {"/buffer", "/buffer0"}) {
    if (IioPathExists(device_dir + name + "/enable")) {
      buffer_dir = device_dir + name;
      break;
    }
  }
  if (buffer_dir.empty()) return true;
  std::string text;
  if (!ReadRequiredIioAttribute(buffer_dir + "/enable", &text, error)) return false;
  if (TrimIioValue(text) == "0") return true;
  // The kernel lets one process open /dev/iio:deviceN at a time (EBUSY for
  // the next): if we can open it, nobody is reading the buffer.
  IioFd probe(::open(dev_path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC));
  if (!probe) {
    const int error_number = errno;
    *error = "the buffer of IIO device " + device_dir + " ('" + chip + "') is enabled (" +
             buffer_dir + "/enable = 1) and " + dev_path + " cannot be opened (" +
             std::strerror(error_number) + ")";
    *error += error_number == EBUSY
                  ? ": another program (iio-sensor-proxy?) is reading it; stop that program"
                  : "; if no other program uses the device, write 0 to " + buffer_dir + "/enable";
    return false;
  }
  probe.reset();
  if (!WriteIioAttribute(buffer_dir + "/enable", "0", error)) return false;
  notes->push_back(buffer_dir + "/enable was 1 with nobody reading " + dev_path +
                   " (a killed program's leftover): disabled it");
  return true;
}

bool IioBufferSession::Open(const IioBufferOptions& options, std::vector<std::string>* notes,
                            std::string* error) {
  Close();
  device_dir_ = options.device_dir;
  const std::string scan_dir = FindIioScanElementsDir(options.device_dir);
  buffer_dir_.clear();
  for (const char* name : {"/buffer", "/buffer0"}) {
    if (IioPathExists(options.device_dir + name + "/enable")) {
      buffer_dir_ = options.device_dir + name;
      break;
    }
  }
  if (scan_dir.empty() || buffer_dir_.empty()) {
    *error = "IIO device " + options.device_dir + " ('" + options.chip +
             "') has no buffer (no scan_elements or buffer/enable); set [sensor.iio] mode = "
             "\"polled\" or enable the driver's triggered buffer";
    return false;
  }
  auto fail = [this](std::string* out, const std::string& message) {
    *out = message;
    Close();
    return false;
  };

  // 1. Buffer must be free; select exactly our channels (+ timestamp).
  if (!ReclaimStaleIioBuffer(options.device_dir, options.chip,
                             options.dev_root + "/" + options.device_dir_name, notes, error)) {
    return fail(error, *error);
  }
  std::vector<std::string> enable_names;
  if (DIR* dir = ::opendir(scan_dir.c_str())) {
    while (const dirent* entry = ::readdir(dir)) {
      const std::string name = entry->d_name;
      if (EndsWith(name, "_en")) enable_names.push_back(name);
    }
    ::closedir(dir);
  }
  std::sort(enable_names.begin(), enable_names.end());
  const bool has_timestamp =
      std::find(enable_names.begin(), enable_names.end(), "in_timestamp_en") != enable_names.end();
  for (const std::string& name : enable_names) {
    const std::string base = name.substr(0, name.size() - 3);
    const bool wanted =
        base == "in_timestamp" ||
        std::any_of(options.channels.begin(), options.channels.end(),
                    [&](const IioBufferOptions::Channel& c) { return c.base_name == base; });
    if (!WriteIioAttribute(scan_dir + "/" + name, wanted ? "1" : "0", error)) {
      return fail(error, *error);
    }
  }
  layout_ = IioScanLayout();
  channel_handles_.clear();
  for (const IioBufferOptions::Channel& channel : options.channels) {
    if (std::find(enable_names.begin(), enable_names.end(), channel.base_name + "_en") ==
        enable_names.end()) {
      return fail(error, "IIO device " + options.device_dir + " has no " + scan_dir + "/" +
                             channel.base_name + "_en: the channel cannot be buffered");
    }
    if (channel.type.repeat != 1) {
      return fail(error, scan_dir + "/" + channel.base_name + "_type has repeat " +
                             std::to_string(channel.type.repeat) +
                             "; compassd expects one value per axis channel");
    }
    channel_handles_.push_back(layout_.Add(channel.index, channel.type));
  }

  // 2. Timestamps on CLOCK_MONOTONIC.
  timestamp_handle_ = -1;
  if (has_timestamp) {
    bool monotonic = false;
    const std::string clock_path = options.device_dir + "/current_timestamp_clock";
    if (IioPathExists(clock_path)) {
      if (!WriteIioAttribute(clock_path, "monotonic\n", error)) return fail(error, *error);
      monotonic = true;
    } else {
      notes->push_back(options.device_dir +
                       ": no current_timestamp_clock (old kernel); samples are stamped with "
                       "CLOCK_MONOTONIC when read");
    }
    std::string type_text, index_text;
    IioScanType ts_type;
    int64_t ts_index = -1;
    if (!ReadRequiredIioAttribute(scan_dir + "/in_timestamp_type", &type_text, error) ||
        !ReadRequiredIioAttribute(scan_dir + "/in_timestamp_index", &index_text, error)) {
      return fail(error, *error);
    }
    std::string parse_error;
    if (!ParseIioScanType(type_text, &ts_type, &parse_error)) {
      return fail(error, scan_dir + "/in_timestamp_type: " + parse_error);
    }
    if (!ParseIioInteger(index_text, &ts_index) || ts_index < 0) {
      return fail(error, scan_dir + "/in_timestamp_index contains '" + index_text +
                             "', not a scan index");
    }
    const int handle = layout_.Add(static_cast<int>(ts_index), ts_type);
    if (monotonic) timestamp_handle_ = handle;
  } else {
    notes->push_back(options.device_dir +
                     ": scans carry no timestamp; samples are stamped with CLOCK_MONOTONIC when "
                     "read");
  }
  std::string layout_error;
  if (!layout_.Finalize(&layout_error)) {
    return fail(error, "IIO device " + options.device_dir + ": " + layout_error);
  }

  // 3. Trigger.
  if (IioPathExists(options.device_dir + "/trigger/current_trigger")) {
    if (!SelectTrigger(options, notes, error)) return fail(error, *error);
  } else if (!options.trigger.empty()) {
    return fail(error, "IIO device " + options.device_dir + " ('" + options.chip +
                           "') has no trigger/current_trigger (its buffer is fed by the "
                           "hardware); remove [sensor.iio] trigger");
  }

  // 4. Buffer size, watermark, enable.
  if (!WriteIioAttribute(buffer_dir_ + "/length", std::to_string(options.buffer_length), error)) {
    return fail(error, *error + " (check [sensor.iio] buffer_length)");
  }
  if (IioPathExists(buffer_dir_ + "/watermark")) {
    if (!WriteIioAttribute(buffer_dir_ + "/watermark", std::to_string(options.watermark),
                           error)) {
      return fail(error, *error + " (check [sensor.iio] watermark <= buffer_length)");
    }
  }
  if (!WriteIioAttribute(buffer_dir_ + "/enable", "1", error)) {
    return fail(error, *error + " (the driver refused the channel/trigger selection)");
  }
  buffer_enabled_ = true;

  // 5. The character device.
  dev_path_ = options.dev_root + "/" + options.device_dir_name;
  fd_.reset(::open(dev_path_.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC));
  if (!fd_) {
    const int error_number = errno;
    std::string message = "cannot open " + dev_path_ + ": " + std::strerror(error_number);
    if (error_number == EACCES) message += " (run compassd as root or add a udev rule)";
    if (error_number == EBUSY) message += " (another program has it open)";
    return fail(error, message);
  }
  return true;
}

bool IioBufferSession::SelectTrigger(const IioBufferOptions& options,
                                     std::vector<std::string>* notes, std::string* error) {
  const std::string current_path = options.device_dir + "/trigger/current_trigger";
  std::string current;
  if (!ReadRequiredIioAttribute(current_path, &current, error)) return false;
  std::string wanted;
  const std::string_view spec = options.trigger;
  bool set_frequency = false;
  if (spec.empty()) {
    if (!current.empty()) {
      trigger_name_ = current;
      notes->push_back(options.device_dir + ": keeping trigger '" + current + "'");
      return true;
    }
    // The device's own trigger: drivers name it "<name>-dev<N>" (bmc150_magn,
    // mxc4005, st_sensors, ...) or "<name>-<something><N>" (rm3100: -drdy).
    const std::vector<TriggerInfo> triggers = ListTriggers(options.sysfs_root);
    const std::string index = options.device_dir_name.substr(options.device_dir_name.find_first_of("0123456789"));
    const TriggerInfo* own = FindTrigger(triggers, options.chip + "-dev" + index);
    if (own == nullptr) {
      for (const TriggerInfo& trigger : triggers) {
        if (trigger.name.rfind(options.chip + "-", 0) == 0 && EndsWith(trigger.name, index)) {
          own = &trigger;
          break;
        }
      }
    }
    if (own == nullptr) {
      *error = "IIO device " + options.device_dir + " ('" + options.chip +
               "') has no trigger of its own (triggers under " + options.sysfs_root + ": " +
               DescribeTriggers(triggers) +
               "); set [sensor.iio] trigger = \"hrtimer:compassd\" (needs the iio-trig-hrtimer "
               "module and configfs) or the name of an existing trigger";
      return false;
    }
    wanted = own->name;
  } else if (spec.rfind("hrtimer:", 0) == 0) {
    wanted = std::string(spec.substr(8));
    if (wanted.empty() || wanted.find('/') != std::string::npos) {
      *error = "[sensor.iio] trigger '" + options.trigger +
               "': an hrtimer trigger needs a plain name, e.g. \"hrtimer:compassd\"";
      return false;
    }
    const std::string type_dir = options.configfs_root + "/iio/triggers/hrtimer";
    if (!IioPathExists(type_dir)) {
      *error = "cannot create hrtimer trigger '" + wanted + "': " + type_dir +
               " does not exist (load the module: modprobe iio-trig-hrtimer; mount configfs: "
               "mount -t configfs none " + options.configfs_root + ")";
      return false;
    }
    const std::string instance_dir = type_dir + "/" + wanted;
    if (::mkdir(instance_dir.c_str(), 0755) == 0) {
      created_hrtimer_dir_ = instance_dir;
      notes->push_back("created hrtimer trigger " + instance_dir);
    } else if (errno != EEXIST) {
      *error = "cannot create hrtimer trigger " + instance_dir + ": " + std::strerror(errno);
      return false;
    }
    set_frequency = true;
  } else {
    wanted = options.trigger;
    set_frequency = true;
  }

  const std::vector<TriggerInfo> triggers = ListTriggers(options.sysfs_root);
  const TriggerInfo* trigger = FindTrigger(triggers, wanted);
  if (trigger == nullptr) {
    *error = "no IIO trigger named '" + wanted + "' under " + options.sysfs_root +
             " (found: " + DescribeTriggers(triggers) + "); check [sensor.iio] trigger";
    return false;
  }
  const std::string frequency_path = trigger->dir + "/sampling_frequency";
  if (set_frequency && options.trigger_frequency_hz > 0 && IioPathExists(frequency_path)) {
    if (!WriteIioAttribute(frequency_path, FormatIioNumber(options.trigger_frequency_hz),
                           error)) {
      return false;
    }
  }
  if (IioPathExists(frequency_path)) {
    double frequency = 0;
    if (ReadIioDoubleAttribute(frequency_path, &frequency, error)) trigger_frequency_hz_ = frequency;
  }
  if (current != wanted) {
    if (!WriteIioAttribute(current_path, wanted, error)) return false;
    trigger_attached_ = true;
  }
  trigger_name_ = wanted;
  notes->push_back(options.device_dir + ": trigger '" + wanted + "'" +
                   (trigger_frequency_hz_ > 0
                        ? " at " + FormatIioNumber(trigger_frequency_hz_) + " Hz"
                        : std::string()));
  return true;
}

void IioBufferSession::Close() noexcept {
  fd_.reset();
  // Teardown must not throw: string building may, so guard it.
  try {
    std::string ignored;
    if (buffer_enabled_) WriteIioAttribute(buffer_dir_ + "/enable", "0", &ignored);
    if (trigger_attached_) {
      WriteIioAttribute(device_dir_ + "/trigger/current_trigger", "\n", &ignored);
    }
    if (!created_hrtimer_dir_.empty()) ::rmdir(created_hrtimer_dir_.c_str());
  } catch (...) {
  }
  buffer_enabled_ = false;
  trigger_attached_ = false;
  created_hrtimer_dir_.clear();
  trigger_frequency_hz_ = 0.0;
}

}  // namespace compassd
