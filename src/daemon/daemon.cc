#include "daemon/daemon.h"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/signalfd.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/LU>

#include "compassd/calibrator_options.h"
#include "compassd/soft_iron_calibrator.h"
#include "compassd/soft_iron_status.h"
#include "config/config_loader.h"
#include "daemon/persistence.h"
#include "geomag/apply_true_north.h"
#include "daemon/log.h"
#include "daemon/soft_iron_fit_thread.h"
#include "daemon/watch_printer.h"
#include "sources/sensor_factory.h"

#ifdef COMPASSD_HAVE_LCM
#include "daemon/lcm_sink.h"
#include "lcm/command_listener.h"
#else
namespace compassd {
class CommandListener {};  // no command channel without LCM
}  // namespace compassd
#endif

namespace compassd {
namespace {

double MonotonicSeconds() { return 1e-6 * static_cast<double>(MonotonicMicros()); }

std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* format, ...) {
  char buffer[1024];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  return buffer;
}

std::string StateName(CalibrationState state) { return std::string(ToString(state)); }
std::string ModeName(CalibratorMode mode) { return std::string(ToString(mode)); }

// The magnetometer's mount the calibration is expressed under (state file
// format 3, persistence.h).
SensorMount MountOf(const FramesConfig& frames) {
  SensorMount mount;
  mount.use_kernel_mount_matrix = frames.use_kernel_mount_matrix;
  mount.mag_mount_matrix = frames.mag_mount_matrix;
  return mount;
}

// MakeCalibrator, with the soft-iron stage's ellipsoid fits on a thread of
// their own (daemon/soft_iron_fit_thread.h) rather than inline on the
// realtime loop: the results are applied at the same sample counts
// (compassd/soft_iron_calibrator.h). Called with the loop stopped.
std::unique_ptr<Calibrator> MakeLoopCalibrator(const CalibratorOptions& options) {
  std::unique_ptr<Calibrator> calibrator = MakeCalibrator(options);
  if (auto* stage = dynamic_cast<SoftIronCalibrator*>(calibrator.get());
      stage != nullptr && stage->options().enabled && !stage->options().use_known_correction) {
    stage->set_fit_executor(std::make_unique<SoftIronFitThread>());
  }
  return calibrator;
}

bool AnyKeyWithPrefix(const std::vector<std::string>& keys, const std::string& prefix) {
  for (const auto& key : keys) {
    if (key.compare(0, prefix.size(), prefix) == 0) return true;
  }
  return false;
}

}  // namespace

Daemon::Daemon(std::string config_path, const DaemonConfig& config)
    : config_path_(std::move(config_path)), config_(config) {
  control_.supervisor_wake = &supervisor_wake_;
  control_.maintenance_wake = &maintenance_wake_;
}

Daemon::~Daemon() {
  control_.stop = true;
  if (loop_thread_.joinable()) loop_thread_.join();
  StopMaintenance();
  StopPublisher();
}

std::string Daemon::DeviceName() const {
  std::string name = identity_.source;
  if (!identity_.mag_device.empty() && identity_.mag_device != identity_.source) {
    name += " " + identity_.mag_device;
  }
  if (!identity_.mag_chip.empty() && identity_.mag_chip != identity_.source) {
    name += " (" + identity_.mag_chip + ")";
  }
  return name;
}

bool Daemon::Start(std::string* error) {
  SetLogLevel(config_.log.level);
  if (config_.realtime.lock_memory && ::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    LogWarning(Format("[realtime] lock_memory: mlockall failed: %s; running without locked "
                      "memory (grant LimitMEMLOCK=infinity in compassd.service, or "
                      "CAP_IPC_LOCK)",
                      std::strerror(errno)));
  }

  const std::string dir = ResolveStateDirectory(config_.persistence.state_directory);
  CheckStateDirectory(dir);
  state_path_ = dir + "/" + kStateFileName;
  mount_ = MountOf(config_.frames);
  {
    std::lock_guard<std::mutex> lock(policy_mutex_);
    policy_ = SavePolicy(config_.persistence.min_offset_change_uT,
                         config_.persistence.save_interval_s);
  }

  if (!ResolveTrueNorth(config_, state_path_, &effective_, &declination_, error)) return false;

  source_ = MakeSensorSource(config_.sensor, config_.frames, error,
                             [](const std::string& line) { LogInfo(line); });
  if (!source_) return false;
  calibrator_ = MakeLoopCalibrator(effective_.calibration);
  if (!calibrator_) {
    *error = "cannot build the calibrator for [calibration] mode " +
             ModeName(config_.calibration.mode);
    return false;
  }

  std::string open_error;
  const bool opened = source_->Open(&open_error);
  identity_ = source_->identity();
  if (!opened) {
    LogWarning("sensor " + DeviceName() + ": " + open_error +
               "; retrying in the background, heading invalid until it opens (the saved "
               "calibration is loaded then)");
    control_.reopen_not_before_us = MonotonicMicros() + config_.sensor.faults.retry_initial_ms * 1000;
    control_.source_state = static_cast<int>(SourceState::kReopenRequested);
    initial_open_failures_ = 1;
    state_pending_ = true;
  } else {
    LogInfo("sensor " + DeviceName() + " open");
    LoadState();
  }

  outputs_ = std::make_unique<LoopOutputs>();
  loop_ = std::make_unique<RealtimeLoop>(MakeLoopSettings(), source_.get(),
                                         calibrator_.get(), outputs_.get(), &control_);
  StartPublisher();
  StartMaintenance();
  StartCommands();
  StartLoop();
  return true;
}

bool Daemon::ResolveTrueNorth(const DaemonConfig& config, const std::string& state_path,
                              DaemonConfig* effective, DeclinationRecord* declination,
                              std::string* error) const {
  *effective = config;
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  const double clock_unix_s = static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  // The saved calibration's wall time: the date to fall back on when a board
  // without a real-time clock boots in 1970 (geomag/true_north.h).
  double saved_unix_s = 0.0;
  if (config.true_north.declination_source == DeclinationSource::kWmm) {
    std::FILE* file = std::fopen(state_path.c_str(), "rb");
    if (file != nullptr) {
      std::string text(1 << 16, '\0');
      text.resize(std::fread(text.data(), 1, text.size(), file));
      std::fclose(file);
      PersistedCalibration saved;
      StateFileProblem problem = StateFileProblem::kNone;
      std::string ignored;
      if (ParseStateFile(text, &saved, &problem, &ignored)) saved_unix_s = saved.saved_unix_s;
    }
  }
  TrueNorth resolved;
  if (!ApplyTrueNorth(config.true_north, clock_unix_s, saved_unix_s, &effective->heading,
                      &effective->calibration, &resolved, error)) {
    *error = "[heading] declination_source = \"wmm\": " + *error;
    return false;
  }
  for (const std::string& warning : resolved.warnings) LogWarning(warning);
  LogInfo(resolved.summary);
  declination->declination_deg = resolved.declination_deg;
  declination->source = static_cast<uint8_t>(resolved.source);
  declination->blackout = resolved.blackout;
  declination->model_inclination_deg = resolved.field.inclination_deg;
  return true;
}

LoopSettings Daemon::MakeLoopSettings() const {
  LoopSettings settings = LoopSettingsFromConfig(effective_);
  settings.declination = declination_;
  // The inclination check: with the model and a tolerance (inclination_monitor.h).
  settings.inclination_check.enabled =
      declination_.source == static_cast<uint8_t>(DeclinationSource::kWmm) &&
      effective_.true_north.inclination_tolerance_deg > 0.0;
  settings.inclination_check.model_inclination_deg = declination_.model_inclination_deg;
  if (settings.inclination_check.enabled) {
    settings.inclination_check.tolerance_deg = effective_.true_north.inclination_tolerance_deg;
  }
  return settings;
}

// Warns once, naming the fix, when the calibration cannot be saved in `dir`
// (typical: a normal user runs the daemon from a terminal, /var/lib/compassd
// is root's and $STATE_DIRECTORY is unset). The daemon runs on either way.
void Daemon::CheckStateDirectory(const std::string& dir) {
  save_failure_warned_ = false;
  struct stat st {};
  const char* problem = nullptr;
  int error_number = 0;
  if (::stat(dir.c_str(), &st) != 0) {
    if (::mkdir(dir.c_str(), 0755) != 0) {
      problem = "does not exist and cannot be created";
      error_number = errno;
    }
  } else if (!S_ISDIR(st.st_mode)) {
    problem = "is not a directory";
    error_number = ENOTDIR;
  } else if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    problem = "is not writable";
    error_number = errno;
  }
  if (problem == nullptr) return;
  save_failure_warned_ = true;
  LogWarning(Format("state directory %s %s (%s): running on, but the calibration will not be "
                    "saved or restored across restarts (fix: set [persistence] state_directory "
                    "in %s to a directory this user can write, e.g. \"%s/.local/state/compassd\", "
                    "or set $STATE_DIRECTORY; installed as a service, StateDirectory= in "
                    "compassd.service provides /var/lib/compassd)",
                    dir.c_str(), problem, std::strerror(error_number), config_path_.c_str(),
                    std::getenv("HOME") != nullptr ? std::getenv("HOME") : "$HOME"));
}

void Daemon::LoadState() {
  restored_ = false;
  LoadResult result = LoadCalibrationState(state_path_, identity_, calibrator_.get(), mount_);
  switch (result.outcome) {
    case LoadOutcome::kNoFile:
      LogInfo(result.message);
      break;
    case LoadOutcome::kRestored: {
      restored_ = true;
      const CalibrationSnapshot& s = result.state.snapshot;
      save_sequence_ = result.state.save_sequence;
      const SoftIronStatus soft = SoftIronStatusOf(*calibrator_);
      LogInfo(Format("restored calibration from %s: mode %s, state %s, offset (%.3f, %.3f, "
                     "%.3f) uT, field %.3f uT, confidence %.2f, soft iron %s (deviation "
                     "%.4f), save %llu",
                     state_path_.c_str(), ModeName(s.mode).c_str(), StateName(s.state).c_str(),
                     s.offset_uT.x(), s.offset_uT.y(), s.offset_uT.z(), s.field_uT,
                     s.confidence, std::string(ToString(soft.source)).c_str(), soft.deviation,
                     static_cast<unsigned long long>(save_sequence_.load())));
      if (!result.warning.empty()) LogWarning(result.warning);
      std::lock_guard<std::mutex> lock(policy_mutex_);
      policy_.MarkSaved(calibrator_->Snapshot(), MonotonicSeconds());
      break;
    }
    case LoadOutcome::kQuarantined:
      LogWarning(result.message);
      break;
  }
}

bool Daemon::SaveNow(const CalibrationSnapshot& snapshot, const char* why) {
  std::string error;
  const uint64_t sequence = save_sequence_.load() + 1;
  if (SaveCalibrationState(state_path_, identity_, snapshot, &error, sequence, mount_)) {
    save_sequence_ = sequence;
    {
      std::lock_guard<std::mutex> lock(policy_mutex_);
      policy_.MarkSaved(snapshot, MonotonicSeconds());
    }
    LogDebug(Format("saved calibration to %s (%s, save %llu): offset (%.3f, %.3f, %.3f) uT, "
                    "state %s",
                    state_path_.c_str(), why, static_cast<unsigned long long>(sequence),
                    snapshot.offset_uT.x(), snapshot.offset_uT.y(), snapshot.offset_uT.z(),
                    StateName(snapshot.state).c_str()));
    save_failure_warned_ = false;
    return true;
  }
  if (!save_failure_warned_.exchange(true)) {
    LogWarning("cannot save the calibration: " + error +
               " (further failures are logged at debug level until a save succeeds)");
  } else {
    LogDebug("cannot save the calibration: " + error);
  }
  return false;
}

std::unique_ptr<TelemetrySink> Daemon::MakeSink(bool* lcm_ok) {
  *lcm_ok = false;
#ifdef COMPASSD_HAVE_LCM
  std::string error;
  std::unique_ptr<TelemetrySink> sink = MakeLcmSink(config_.lcm, &publish_counts_, &error);
  if (!sink) {
    LogWarning("LCM publishing disabled: " + error);
    sink = std::make_unique<NullTelemetrySink>();
  } else {
    *lcm_ok = true;
  }
#else
  std::unique_ptr<TelemetrySink> sink = std::make_unique<NullTelemetrySink>();
#endif
  if (watch_) sink = std::make_unique<WatchPrinter>(std::move(sink), stdout);
  return sink;
}

// Headings from the loop itself when the transport allows a non-blocking
// send; otherwise (and with --watch, whose printer sits on the publisher
// thread) they go through the publisher thread.
std::unique_ptr<RealtimeHeadingSink> Daemon::MakeHeadingSink() {
#ifdef COMPASSD_HAVE_LCM
  if (watch_) return nullptr;
  std::string why_not;
  std::unique_ptr<RealtimeHeadingSink> sink =
      MakeLcmRealtimeHeadingSink(config_.lcm, &publish_counts_, &why_not);
  if (sink) {
    LogDebug("headings are published from the realtime loop (non-blocking send on " +
             config_.lcm.url + ")");
  } else {
    LogDebug("headings are published by the publisher thread: " + why_not);
  }
  return sink;
#else
  return nullptr;
#endif
}

void Daemon::StartCommands() {
#ifdef COMPASSD_HAVE_LCM
  // [lcm] commands (issue 14): off = no listener; authenticated needs the key.
  if (config_.lcm.commands == CommandPolicy::kOff) {
    LogInfo("commands off (lcm.commands = \"off\"): reset, save and mode are not accepted");
    return;
  }
  CommandAuthOptions auth;
  auth.policy = config_.lcm.commands;
  auth.window_us = static_cast<int64_t>(config_.lcm.command_window_s * 1e6);
  if (auth.policy == CommandPolicy::kAuthenticated) {
    std::string key_file = config_.lcm.command_key_file;
    if (key_file.empty()) {
      const char* credentials = std::getenv("CREDENTIALS_DIRECTORY");
      key_file = credentials != nullptr && *credentials != '\0'
                     ? std::string(credentials) + "/command.key"
                     : std::string(kDefaultCommandKeyFile);
    }
    std::string key_error;
    auth.has_key = ReadCommandKeyFile(key_file, &auth.key, &key_error);
    if (auth.has_key) {
      LogInfo("commands: this host's, and signed ones from the network (key " + key_file + ")");
    } else {
      LogWarning("commands from the network refused (no key): " + key_error +
                 "; commands from this host are accepted");
    }
  }
  try {
    commands_ = std::make_unique<CommandListener>(
        config_.lcm.url, config_.lcm.command_channel,
        [](const std::string& line) { LogInfo(line); },
        [this](const DaemonCommand& command) {
          switch (command.kind) {
            case DaemonCommandKind::kReset:
              control_.reset_requested = true;
              break;
            case DaemonCommandKind::kSave:
              force_save_ = true;
              control_.snapshot_requested = true;  // the loop's snapshot wakes the saver
              break;
            case DaemonCommandKind::kMode:
              mode_request_ = static_cast<int>(command.mode);
              supervisor_wake_.Notify();
              break;
          }
        },
        auth);
    commands_->Start();
  } catch (const std::exception& e) {
    LogWarning(std::string("command channel disabled: ") + e.what());
    commands_.reset();
  }
#endif
}

// ---- loop thread ----------------------------------------------------------

void Daemon::StartLoop() {
  control_.stop = false;
  loop_thread_ = std::thread([this] { LoopThreadMain(); });
}

void Daemon::StopLoop() {
  control_.stop = true;
  if (loop_thread_.joinable()) loop_thread_.join();
}

void Daemon::LoopThreadMain() {
  pthread_setname_np(pthread_self(), "compassd-loop");
  // Set-up (before the loop proper, so logging is still allowed here).
  if (config_.realtime.cpu_affinity >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(config_.realtime.cpu_affinity, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc != 0) {
      LogWarning(Format("[realtime] cpu_affinity = %d: cannot pin the loop thread: %s (is that "
                        "CPU online and allowed by CPUAffinity=?)",
                        config_.realtime.cpu_affinity, std::strerror(rc)));
    }
  }
  if (config_.realtime.sched_fifo_priority > 0) {
    sched_param param{};
    param.sched_priority = config_.realtime.sched_fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    if (rc != 0) {
      LogWarning(Format("[realtime] sched_fifo_priority = %d: cannot switch the loop thread to "
                        "SCHED_FIFO: %s; running with normal scheduling (allow it with "
                        "LimitRTPRIO=%d in compassd.service, CAP_SYS_NICE, or an rtprio limit "
                        "in /etc/security/limits.conf)",
                        param.sched_priority, std::strerror(rc), param.sched_priority));
    } else {
      LogInfo(Format("loop thread runs SCHED_FIFO priority %d", param.sched_priority));
    }
  }
  loop_->Run();
}

// ---- publisher thread -------------------------------------------------------

void Daemon::StartPublisher() {
  bool lcm_ok = false;
  sink_.reset();  // the old sink first: it hands its counts to publish_counts_ (lcm_sink.h)
  sink_ = MakeSink(&lcm_ok);
  // (The loop is stopped here: the estimate can be read.)
  publisher_soft_iron_ = calibrator_->estimate().soft_iron_correction;
  heading_sink_ = lcm_ok ? MakeHeadingSink() : nullptr;
  loop_->set_heading_sink(heading_sink_.get());  // the loop is not running here
  publisher_stop_ = false;
  publisher_thread_ = std::thread([this] { PublisherMain(); });
}

void Daemon::StopPublisher() {
  if (!publisher_thread_.joinable()) return;
  publisher_stop_ = true;
  outputs_->publisher_wake.fetch_add(1);
  outputs_->publisher_wake.notify_all();
  publisher_thread_.join();
  loop_->set_heading_sink(nullptr);  // the loop is stopped whenever the publisher is
  heading_sink_.reset();
}

void Daemon::PublisherMain() {
  pthread_setname_np(pthread_self(), "compassd-pub");
  static bool first_heading_logged = false;  // once per process
  const std::string device = DeviceName();
  double last_cost_log_s = MonotonicSeconds();
  double cost_sum_ns = 0.0;
  uint64_t late_fits_logged = 0;  // the soft-iron stage's late fits warned about
  int cost_periods = 0;
  CalibrationState last_state = calibrator_->estimate().state;
  // W of the latest calibration record: the first-heading log's offset is
  // raw − W⁻¹ · corrected.
  Eigen::Matrix3d soft_iron = publisher_soft_iron_;
  uint64_t next_send_error_warning = 1;  // loop send errors: warn at 1, 10, 100, ...
  for (;;) {
    const uint32_t seen = outputs_->publisher_wake.load(std::memory_order_acquire);
    LoopEvent event;
    while (outputs_->events.TryPop(&event)) {
      switch (event.kind) {
        case LoopEventKind::kFirstSample:
          LogDebug("first sample from " + device);
          break;
        case LoopEventKind::kSensorFault:
          LogWarning(Format("sensor %s: %s: %s; heading invalid, re-opening with backoff "
                            "(%d ms doubling to %d ms); the calibration is kept",
                            device.c_str(), event.what ? event.what : "read failed",
                            event.errno_value ? std::strerror(event.errno_value) : "error",
                            config_.sensor.faults.retry_initial_ms,
                            config_.sensor.faults.retry_max_ms));
          break;
        case LoopEventKind::kSensorRecovered:
          LogInfo(Format("sensor %s recovered after %llu failed reads", device.c_str(),
                         static_cast<unsigned long long>(event.count)));
          break;
        case LoopEventKind::kSamplesRejected:
          LogWarning(Format("sensor %s: rejecting samples: %s", device.c_str(),
                            event.what ? event.what : "unusable"));
          break;
        case LoopEventKind::kRejectionEnded:
          LogInfo(Format("sensor %s: good samples again after %llu rejected", device.c_str(),
                         static_cast<unsigned long long>(event.count)));
          break;
        case LoopEventKind::kEventTimeout:
          LogWarning(Format("sensor %s: no data-ready event within %d ms; polling on the timer "
                            "until events resume (check the [sensor.data_ready] line and wiring)",
                            device.c_str(), config_.sensor.data_ready.timeout_ms));
          break;
        case LoopEventKind::kEventsResumed:
          LogInfo(Format("sensor %s: data-ready events resumed after %llu time-outs",
                         device.c_str(), static_cast<unsigned long long>(event.count)));
          break;
        case LoopEventKind::kEndOfStream:
          LogInfo(Format("sensor %s: %s after %llu samples", device.c_str(),
                         event.what ? event.what : "end of stream",
                         static_cast<unsigned long long>(event.count)));
          break;
        case LoopEventKind::kQueueOverflow:
          LogWarning(Format("publisher too slow: heading records dropped (%llu so far)",
                            static_cast<unsigned long long>(event.count)));
          break;
        case LoopEventKind::kInclinationContradicts:
          LogWarning(Format("inclination check: the calibrated field's dip, %.1f° averaged, "
                            "contradicts the World Magnetic Model's %.1f° here (allowed ±%.1f°): "
                            "a magnetised enclosure or nearby steel, a wrong [frames] mount "
                            "matrix, or a wrong [heading] latitude/longitude; headings may be "
                            "wrong. The calibration is kept as it is",
                            event.value, event.value2, event.value3));
          break;
        case LoopEventKind::kInclinationAgrees:
          LogInfo(Format("inclination check: the calibrated field's dip, %.1f° averaged, agrees "
                         "with the World Magnetic Model's %.1f° here (allowed ±%.1f°)",
                         event.value, event.value2, event.value3));
          break;
      }
    }
    HeadingRecord record;
    while (outputs_->headings.TryPop(&record)) {
      if (!record.published_in_loop) sink_->PublishHeading(record);
      if (!first_heading_logged && record.sensor_ok) {
        first_heading_logged = true;
        const Eigen::Vector3d offset =
            record.raw.mag_device_uT - soft_iron.inverse() * record.mag_cal_device_uT;
        LogInfo(Format("first heading %.1f deg (%s), calibration %s, offset (%.3f, %.3f, %.3f) "
                       "uT%s",
                       record.heading.magnetic_heading_deg,
                       record.heading.valid() ? "valid" : "invalid",
                       StateName(record.calibration_state).c_str(), offset.x(), offset.y(),
                       offset.z(), restored_ ? ", restored from the state file" : ""));
      }
    }
    CalibrationRecord calibration;
    while (outputs_->calibrations.TryPop(&calibration)) {
      sink_->PublishCalibration(calibration);
      soft_iron = calibration.estimate.soft_iron_correction;
      // (A rebuilt calibrator counts from 0 again.)
      if (calibration.soft_iron.late_fits < late_fits_logged)
        late_fits_logged = calibration.soft_iron.late_fits;
      if (calibration.soft_iron.late_fits > late_fits_logged) {
        // The fit thread did not deliver by the apply count: this run's
        // soft-iron numbers now depend on thread timing (a replay would
        // apply that fit earlier).
        LogWarning(Format("soft iron: %llu ellipsoid fit(s) were not ready %.0f ms after "
                          "they were due and were applied late (the fit thread did not get "
                          "the CPU in time)",
                          static_cast<unsigned long long>(calibration.soft_iron.late_fits -
                                                          late_fits_logged),
                          1e3 * SoftIronCalibrator::kFitDelayS));
        late_fits_logged = calibration.soft_iron.late_fits;
      }
      if (calibration.estimate.state != last_state) {
        const auto& e = calibration.estimate;
        LogInfo(Format("calibration %s -> %s: offset (%.2f, %.2f, %.2f) uT, field %.2f uT, "
                       "confidence %.2f",
                       StateName(last_state).c_str(), StateName(e.state).c_str(),
                       e.offset_uT.x(), e.offset_uT.y(), e.offset_uT.z(), e.field_uT,
                       e.confidence));
        last_state = e.state;
      }
      cost_sum_ns += calibration.update_ns_per_sample;
      ++cost_periods;
      const double now_s = MonotonicSeconds();
      if (config_.log.cpu_cost_interval_s > 0 &&
          now_s - last_cost_log_s >= config_.log.cpu_cost_interval_s) {
        std::string line = Format("calibrator cpu cost (%s): %.0f ns per sample (mean of the "
                                  "last %.0f s)",
                                  ModeName(calibration.mode).c_str(),
                                  cost_periods ? cost_sum_ns / cost_periods : 0.0,
                                  now_s - last_cost_log_s);
        if (calibration.mode == CalibratorMode::kBuffered) {
          line += Format(", %llu fits, last fit %.0f us, mean fit %.0f us",
                         static_cast<unsigned long long>(calibration.cost.fits),
                         1e-3 * calibration.cost.last_fit_cpu_ns,
                         calibration.cost.fits
                             ? 1e-3 * calibration.cost.total_fit_cpu_ns /
                                   static_cast<double>(calibration.cost.fits)
                             : 0.0);
        }
        const SoftIronStatus& soft = calibration.soft_iron;
        if (soft.source != SoftIronSource::kOff) {
          line += Format(", soft iron %s: %llu ellipsoid fits, mean fit %.0f us",
                         std::string(ToString(soft.source)).c_str(),
                         static_cast<unsigned long long>(soft.fits),
                         soft.fits ? 1e-3 * soft.fit_cpu_ns / static_cast<double>(soft.fits)
                                   : 0.0);
          if (soft.late_fits > 0)
            line += Format(", %llu late", static_cast<unsigned long long>(soft.late_fits));
        }
        LogInfo(line);
        last_cost_log_s = now_s;
        cost_sum_ns = 0.0;
        cost_periods = 0;
      }
    }
    StatusRecord status;
    while (outputs_->statuses.TryPop(&status)) {
      sink_->PublishStatus(status);
      const uint64_t send_errors = status.heading_publish.errors;
      if (status.headings_published_in_loop && send_errors >= next_send_error_warning) {
        LogWarning(Format("LCM: %llu heading messages could not be sent on %s so far (the "
                          "socket buffer was full or the network is down); they were dropped "
                          "so the loop never waits",
                          static_cast<unsigned long long>(send_errors),
                          config_.lcm.url.c_str()));
        // Next warning at ten times as many (a flapping link cannot flood the log).
        next_send_error_warning = send_errors * 10;
      }
      std::string text;
      if (!status.sensor_ok) {
        text = "STATUS=sensor " + device + " failing; heading invalid";
      } else if (status.have_heading && status.heading.valid()) {
        text = Format("STATUS=heading %.1f deg, calibration %s, %.0f Hz, jitter p99 %.0f us",
                      status.heading.magnetic_heading_deg,
                      StateName(status.calibration_state).c_str(), status.loop_rate_hz,
                      status.loop_jitter_p99_us);
      } else {
        text = Format("STATUS=heading invalid, calibration %s, %.0f Hz",
                      StateName(status.calibration_state).c_str(), status.loop_rate_hz);
      }
      notifier_.Notify(text);
    }
    if (publisher_stop_.load(std::memory_order_acquire)) {
      if (outputs_->headings.empty() && outputs_->events.empty()) break;
      continue;
    }
    outputs_->publisher_wake.wait(seen, std::memory_order_acquire);
  }
}

// ---- maintenance thread -------------------------------------------------------

void Daemon::StartMaintenance() {
  maintenance_stop_ = false;
  maintenance_thread_ = std::thread([this] { MaintenanceMain(); });
}

void Daemon::StopMaintenance() {
  maintenance_stop_ = true;
  maintenance_wake_.Notify();
  if (maintenance_thread_.joinable()) maintenance_thread_.join();
}

void Daemon::MaintenanceMain() {
  pthread_setname_np(pthread_self(), "compassd-maint");
  CalibrationSnapshot latest;
  bool have_latest = false;
  int open_failures = initial_open_failures_.exchange(0);
  while (!maintenance_stop_.load(std::memory_order_acquire)) {
    CalibrationSnapshot snapshot;
    while (outputs_->snapshots.TryPop(&snapshot)) {
      latest = snapshot;
      have_latest = true;
    }
    if (have_latest && !state_pending_.load()) {
      bool save = force_save_.exchange(false);
      const char* why = save ? "requested" : "changed";
      if (!save) {
        std::lock_guard<std::mutex> lock(policy_mutex_);
        save = policy_.ShouldSave(latest, MonotonicSeconds());
      }
      if (save) {
        SaveNow(latest, why);
        have_latest = false;
      }
    }
    if (control_.source_state.load(std::memory_order_acquire) ==
            static_cast<int>(SourceState::kReopenRequested) &&
        !opened_pending_.load() && MonotonicMicros() >= control_.reopen_not_before_us.load()) {
      std::lock_guard<std::mutex> lock(source_mutex_);
      source_->Close();
      std::string error;
      if (source_->Open(&error)) {
        if (open_failures > 0) {
          LogInfo(Format("sensor %s re-opened after %d failed attempts", DeviceName().c_str(),
                         open_failures));
        }
        open_failures = 0;
        if (state_pending_.load()) {
          opened_pending_ = true;  // the control thread loads the state, then resumes
          supervisor_wake_.Notify();
        } else {
          control_.source_state.store(static_cast<int>(SourceState::kOk),
                                      std::memory_order_release);
        }
      } else {
        if (open_failures == 0) LogWarning("sensor " + DeviceName() + ": " + error);
        ++open_failures;
        int64_t backoff_ms = config_.sensor.faults.retry_initial_ms;
        for (int i = 0; i < open_failures && backoff_ms < config_.sensor.faults.retry_max_ms; ++i) {
          backoff_ms *= 2;
        }
        if (backoff_ms > config_.sensor.faults.retry_max_ms) {
          backoff_ms = config_.sensor.faults.retry_max_ms;
        }
        control_.reopen_not_before_us = MonotonicMicros() + backoff_ms * 1000;
      }
    }
    // Sleep until notified (a snapshot, a save request, a source to re-open,
    // stop) or the re-open back-off ends; at most 1 s, so a save the
    // interval held back is retried even without news.
    int64_t timeout_ms = 1000;
    if (control_.source_state.load(std::memory_order_acquire) ==
            static_cast<int>(SourceState::kReopenRequested) &&
        !opened_pending_.load()) {
      const int64_t wait_us = control_.reopen_not_before_us.load() - MonotonicMicros();
      timeout_ms = std::clamp<int64_t>((wait_us + 999) / 1000, 0, timeout_ms);
    }
    maintenance_wake_.Wait(static_cast<int>(timeout_ms));
  }
}

// ---- control (main) thread -------------------------------------------------------

int Daemon::Run() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  // Blocked in every thread (inherited), delivered through the signalfd.
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  const int signal_fd = signalfd(-1, &signals, SFD_CLOEXEC | SFD_NONBLOCK);
  if (signal_fd < 0) {
    LogError(Format("signalfd: %s", std::strerror(errno)));
    return 1;
  }
  std::string error;
  if (!Start(&error)) {
    LogError(error);
    ::close(signal_fd);
    return 1;
  }
  ControlLoop(signal_fd);
  ::close(signal_fd);
  Shutdown();
  return 0;
}

void Daemon::ControlLoop(int signal_fd) {
  bool ready_sent = false;
  bool waiting_for_sensor = false;  // READY=1 sent before the sensor opened
  const uint64_t watchdog_usec = notifier_.watchdog_usec();
  const int64_t pet_interval_us =
      watchdog_usec > 0 ? static_cast<int64_t>(watchdog_usec / 2) : 0;
  // The first check one pet interval after start: checked at once, the
  // loop thread (just started) had not cycled yet and every start logged a
  // false "made no progress" error.
  int64_t next_pet_us = MonotonicMicros() + pet_interval_us;
  uint64_t cycles_at_last_pet = control_.cycles.load();
  bool stall_logged = false;
  if (watchdog_usec > 0) {
    LogInfo(Format("systemd watchdog: %.1f s; petting every %.1f s while the loop runs",
                   1e-6 * static_cast<double>(watchdog_usec),
                   1e-6 * static_cast<double>(pet_interval_us)));
  }
  for (;;) {
    // Sleep until a signal, news from another thread (supervisor_wake_) or
    // the next watchdog check.
    int timeout_ms = -1;
    if (pet_interval_us > 0) {
      const int64_t wait_us = next_pet_us - MonotonicMicros();
      timeout_ms = static_cast<int>(std::clamp<int64_t>((wait_us + 999) / 1000, 0, 60'000));
    }
    pollfd fds[2] = {{signal_fd, POLLIN, 0}, {supervisor_wake_.fd(), POLLIN, 0}};
    const int rc = ::poll(fds, 2, timeout_ms);
    if (rc > 0 && (fds[1].revents & POLLIN) != 0) supervisor_wake_.Consume();
    if (rc > 0 && (fds[0].revents & POLLIN) != 0) {
      signalfd_siginfo info{};
      bool terminate = false;
      while (::read(signal_fd, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
        if (info.ssi_signo == SIGHUP) {
          Reload();
        } else {
          LogInfo(Format("received %s: saving and exiting", strsignal(static_cast<int>(info.ssi_signo))));
          terminate = true;
        }
      }
      if (terminate) return;
    }
    if (control_.end_of_stream.load(std::memory_order_acquire)) return;
    // opened_pending_ is cleared only after OnFirstOpen() set the source
    // state to kOk: cleared before, the maintenance thread saw the source
    // still "to re-open", opened it a second time and the state was loaded
    // twice.
    if (opened_pending_.load()) {
      OnFirstOpen();
      opened_pending_ = false;
    }
    const int mode = mode_request_.exchange(-1);
    if (mode >= 0) SwitchMode(static_cast<CalibratorMode>(mode));
    if (!ready_sent && control_.samples.load(std::memory_order_acquire) > 0) {
      ready_sent = true;
      notifier_.Notify("READY=1\nSTATUS=running");
      LogInfo("ready: first sample processed");
    } else if (!ready_sent && state_pending_.load() &&
               control_.cycles.load(std::memory_order_acquire) > 0) {
      // No sensor at start (the packaged config's IIO auto-detection on a
      // device whose driver is not loaded yet, a sensor not plugged in): the
      // daemon is up and its loop publishes heading invalid, so it tells
      // systemd it is ready (a unit that waited for the sensor would fail
      // its start timeout and be restarted in a loop) and says what it waits
      // for; the maintenance thread keeps trying to open the sensor.
      ready_sent = true;
      waiting_for_sensor = true;
      notifier_.Notify("READY=1\nSTATUS=waiting for sensor " + DeviceName() +
                       " (heading invalid)");
      LogInfo(Format("ready: waiting for sensor %s: heading invalid until it appears (trying "
                     "to open it every %.1f s at most)", DeviceName().c_str(),
                     1e-3 * static_cast<double>(config_.sensor.faults.retry_max_ms)));
    }
    if (waiting_for_sensor && control_.samples.load(std::memory_order_acquire) > 0) {
      waiting_for_sensor = false;
      notifier_.Notify("STATUS=running");
      LogInfo("sensor " + DeviceName() + " appeared: first sample processed");
    }
    if (pet_interval_us > 0 && MonotonicMicros() >= next_pet_us) {
      const uint64_t cycles = control_.cycles.load(std::memory_order_acquire);
      if (cycles != cycles_at_last_pet) {
        notifier_.Notify("WATCHDOG=1");
        cycles_at_last_pet = cycles;
        next_pet_us = MonotonicMicros() + pet_interval_us;
        stall_logged = false;
      } else {
        // No progress: no pet; look again soon (systemd restarts us if it lasts).
        next_pet_us = MonotonicMicros() + pet_interval_us / 10;
        if (!stall_logged) {
          stall_logged = true;
          LogError("the realtime loop made no progress for " +
                   Format("%.1f s", 1e-6 * static_cast<double>(pet_interval_us)) +
                   " (sensor " + DeviceName() + " read blocked?); not petting the watchdog");
        }
      }
    }
  }
}

void Daemon::OnFirstOpen() {
  StopLoop();
  StopPublisher();
  identity_ = source_->identity();
  LogInfo("sensor " + DeviceName() + " open");
  LoadState();
  state_pending_ = false;
  control_.source_state.store(static_cast<int>(SourceState::kOk), std::memory_order_release);
  StartPublisher();
  StartLoop();
}

void Daemon::SwitchMode(CalibratorMode mode) {
  if (mode == calibrator_->mode()) return;
  StopLoop();
  CalibratorOptions options = effective_.calibration;
  options.mode = mode;
  calibrator_ = MakeLoopCalibrator(options);
  config_.calibration.mode = mode;
  effective_.calibration.mode = mode;
  loop_->Reconfigure(MakeLoopSettings(), source_.get(), calibrator_.get());
  LogInfo("calibrator switched to " + ModeName(mode) + " by command; starting a fresh calibration");
  StartLoop();
}

void Daemon::Reload() {
  notifier_.Notify("RELOADING=1");
  DaemonConfig fresh;
  std::string error;
  if (!LoadConfigFile(config_path_, &fresh, &error)) {
    LogError("reload: " + config_path_ + " is invalid; keeping the running configuration:");
    std::size_t pos = 0;
    while (pos < error.size()) {
      const std::size_t nl = error.find('\n', pos);
      const std::string line = error.substr(pos, nl == std::string::npos ? nl : nl - pos);
      if (!line.empty()) LogError("  " + line);
      if (nl == std::string::npos) break;
      pos = nl + 1;
    }
    notifier_.Notify("READY=1");
    return;
  }
  const std::vector<std::string> changed = ChangedKeys(config_, fresh);
  if (changed.empty()) {
    LogInfo("reload: " + config_path_ + " unchanged");
    notifier_.Notify("READY=1");
    return;
  }
  for (const auto& line : changed) LogInfo("reload: " + line);
  DaemonConfig fresh_effective;
  DeclinationRecord fresh_declination;
  if (!ResolveTrueNorth(fresh, state_path_, &fresh_effective, &fresh_declination, &error)) {
    LogError("reload: " + config_path_ + ": " + error + "; keeping the running configuration");
    notifier_.Notify("READY=1");
    return;
  }
  const bool sensor_changed = AnyKeyWithPrefix(changed, "sensor.") ||
                              AnyKeyWithPrefix(changed, "frames.use_kernel_mount_matrix");
  // The model's field range ([heading] declination_source = "wmm") is part of
  // the calibrators' options too.
  const bool calibration_changed =
      AnyKeyWithPrefix(changed, "calibration.") ||
      fresh_effective.calibration.rls.field_min_uT != effective_.calibration.rls.field_min_uT ||
      fresh_effective.calibration.rls.field_max_uT != effective_.calibration.rls.field_max_uT ||
      fresh_effective.calibration.buffered.field_min_uT !=
          effective_.calibration.buffered.field_min_uT ||
      fresh_effective.calibration.buffered.field_max_uT !=
          effective_.calibration.buffered.field_max_uT;
  const bool lcm_changed = AnyKeyWithPrefix(changed, "lcm.");
  const bool restart_publisher = lcm_changed || sensor_changed || AnyKeyWithPrefix(changed, "log.");

  std::unique_ptr<SensorSource> new_source;
  if (sensor_changed) {
    new_source = MakeSensorSource(fresh.sensor, fresh.frames, &error,
                                  [](const std::string& line) { LogInfo(line); });
    if (!new_source) {
      LogError("reload: " + error + "; keeping the running configuration");
      notifier_.Notify("READY=1");
      return;
    }
  }

  // The saver first, while the loop still runs: a save in flight (its
  // fsync, seconds on a busy disk) is waited for outside the loop's pause
  // (daemon_soak measures the pause as the daemon's share of a heading gap).
  StopMaintenance();
  StopLoop();
  if (restart_publisher) StopPublisher();
  if (lcm_changed) {
#ifdef COMPASSD_HAVE_LCM
    if (commands_) commands_->Stop();
    commands_.reset();
#endif
  }
  // Drain what the stopped loop left for the saver.
  const CalibrationSnapshot before = calibrator_->Snapshot();
  config_ = fresh;
  effective_ = fresh_effective;
  declination_ = fresh_declination;
  SetLogLevel(config_.log.level);
  {
    std::lock_guard<std::mutex> lock(policy_mutex_);
    SavePolicy policy(config_.persistence.min_offset_change_uT,
                      config_.persistence.save_interval_s);
    policy_ = policy;
  }
  const std::string dir = ResolveStateDirectory(config_.persistence.state_directory);
  const std::string new_state_path = dir + "/" + kStateFileName;

  bool identity_changed = false;
  if (new_source) {
    std::lock_guard<std::mutex> lock(source_mutex_);
    source_->Close();
    source_ = std::move(new_source);
    std::string open_error;
    const bool opened = source_->Open(&open_error);
    identity_changed = !opened || !(source_->identity() == identity_);
    if (identity_changed) SaveNow(before, "sensor changed");
    identity_ = source_->identity();
    if (!opened) state_pending_ = true;
    if (opened) {
      control_.source_state = static_cast<int>(SourceState::kOk);
      LogInfo("reload: sensor " + DeviceName() + " open");
    } else {
      LogWarning("reload: sensor " + DeviceName() + ": " + open_error + "; retrying in the background");
      control_.reopen_not_before_us = MonotonicMicros() + config_.sensor.faults.retry_initial_ms * 1000;
      control_.source_state = static_cast<int>(SourceState::kReopenRequested);
    }
  }
  if (new_state_path != state_path_) CheckStateDirectory(dir);
  state_path_ = new_state_path;
  // The offset and the soft-iron correction are device-frame quantities: a
  // new magnetometer mount invalidates them (the state file records the
  // mount, so the old file is not applied under the new one either).
  const SensorMount new_mount = MountOf(config_.frames);
  const bool mount_changed = !new_mount.SameAs(mount_);
  mount_ = new_mount;
  if (mount_changed && !identity_changed) {
    calibrator_ = MakeLoopCalibrator(effective_.calibration);
    LogInfo("reload: [frames] magnetometer mount changed: the calibration (offset, soft iron) "
            "was in the old device frame; starting a fresh calibration");
  } else if (calibration_changed || identity_changed) {
    calibrator_ = MakeLoopCalibrator(effective_.calibration);
    if (identity_changed) {
      if (!state_pending_) LoadState();
    } else {
      std::string restore_error;
      if (calibrator_->Restore(before, &restore_error)) {
        LogInfo("reload: calibrator rebuilt, keeping the current estimate");
      } else {
        LogInfo("reload: calibrator rebuilt; the current estimate does not carry over (" +
                restore_error + "): starting a fresh calibration");
      }
    }
  }
  loop_->Reconfigure(MakeLoopSettings(), source_.get(), calibrator_.get());
  if (restart_publisher) StartPublisher();
  if (lcm_changed) StartCommands();
  StartMaintenance();
  StartLoop();
  LogInfo("reload: " + config_path_ + " applied");
  notifier_.Notify("READY=1");
}

void Daemon::Shutdown() {
  notifier_.Notify("STOPPING=1");
  StopLoop();
#ifdef COMPASSD_HAVE_LCM
  if (commands_) commands_->Stop();
#endif
  StopMaintenance();
  const CalibrationSnapshot final_snapshot = calibrator_->Snapshot();
  bool differs;
  {
    std::lock_guard<std::mutex> lock(policy_mutex_);
    differs = policy_.Differs(final_snapshot);
  }
  if (differs && !state_pending_ && SaveNow(final_snapshot, "shutdown")) {
    LogInfo(Format("saved calibration to %s: state %s, offset (%.3f, %.3f, %.3f) uT",
                   state_path_.c_str(), StateName(final_snapshot.state).c_str(),
                   final_snapshot.offset_uT.x(), final_snapshot.offset_uT.y(),
                   final_snapshot.offset_uT.z()));
  }
  StopPublisher();
  LogInfo("stopped");
}

}  // namespace compassd
