// compassd — the process: threads, start-up, signals, reload, shutdown.
//
// Threads (only the first is realtime):
//   loop         RealtimeLoop::Run(), optionally SCHED_FIFO / pinned. Over
//                udpm:// it also publishes the headings itself, through a
//                non-blocking send (RealtimeHeadingSink, lcm_sink.h).
//   publisher    drains the loop's queues into the TelemetrySink (LCM):
//                calibration and status (and headings when the loop does not
//                publish them: other transports, --watch), turns LoopEvents
//                into log lines, sends STATUS= lines, logs the calibrator's
//                CPU cost every [log] cpu_cost_interval_s.
//   maintenance  saves the calibration (SavePolicy: meaningful change, not
//                more often than save_interval_s) and re-opens a failing
//                source with exponential backoff.
//   fit          only with the soft-iron stage learning: computes its
//                ellipsoid fits off the loop, which hands them over and
//                applies their results at fixed sample counts
//                (daemon/soft_iron_fit_thread.h); one per calibrator.
//   control      (the main thread) signalfd for SIGTERM/SIGINT/SIGHUP,
//                READY=1 after the first sample, WATCHDOG=1 only while the
//                loop's cycle counter advances, reload, shutdown.
//
// Idle threads sleep until they have something to do (daemon/wakeup.h): the
// publisher on a futex the loop bumps when it queues a record, maintenance
// and control on eventfds with a timeout taken from their next deadline
// (a re-open back-off, the watchdog pet). At 100 Hz the daemon's threads wake
// about 100 times a second in total (the loop) plus a few times for the
// 1 Hz records, instead of ~300.
//
// Start-up: source built and opened, calibrator built, saved calibration
// loaded (if it belongs to this sensor and validates) BEFORE the loop runs,
// so the first published heading already uses the saved offset.
//
// Shutdown (SIGTERM/SIGINT, or end of a replay): the loop finishes its
// cycle, the final snapshot is saved if it differs from the saved one, exit
// status 0.
//
// Reload (SIGHUP): the file is loaded again; if invalid, its errors are
// logged and the running configuration kept. If valid, the loop is paused
// (at most one cycle), the source is rebuilt only if a [sensor] key changed,
// the calibrator only if a [calibration] key changed (resuming from the old
// estimate when the mode is unchanged), and the loop resumes.
#ifndef COMPASSD_DAEMON_DAEMON_H_
#define COMPASSD_DAEMON_DAEMON_H_

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "compassd/calibrator.h"
#include "config/config.h"
#include "daemon/persistence.h"
#include "daemon/realtime_loop.h"
#include "daemon/sd_notify.h"
#include "daemon/telemetry_sink.h"
#include "daemon/wakeup.h"
#include "sources/sensor_source.h"

namespace compassd {

class CommandListener;

class Daemon {
 public:
  Daemon(std::string config_path, const DaemonConfig& config);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Runs until a termination signal or the end of a finite source. Returns
  // the process exit status.
  int Run();

  // `compassd --watch`: also print about two heading lines a second to
  // stdout (WatchPrinter around the sink, on the publisher thread). Call
  // before Run().
  void set_watch(bool watch) { watch_ = watch; }

 private:
  bool Start(std::string* error);
  void StartLoop();
  void StopLoop();
  void StartPublisher();
  void StopPublisher();
  void StartMaintenance();
  void StopMaintenance();
  void LoopThreadMain();
  void PublisherMain();
  void MaintenanceMain();
  void ControlLoop(int signal_fd);
  void Reload();
  void SwitchMode(CalibratorMode mode);
  void LoadState();
  bool SaveNow(const CalibrationSnapshot& snapshot, const char* why);  // true: saved
  void Shutdown();
  std::unique_ptr<TelemetrySink> MakeSink(bool* lcm_ok);
  std::unique_ptr<RealtimeHeadingSink> MakeHeadingSink();
  void StartCommands();
  std::string DeviceName() const;
  // [heading] declination_source: resolves the declination for `config`
  // (geomag/apply_true_north.h; the clock, else the saved calibration's
  // date) into *effective (config with the declination and the model's field
  // range applied) and *declination, logging the summary and any warning.
  bool ResolveTrueNorth(const DaemonConfig& config, const std::string& state_path,
                        DaemonConfig* effective, DeclinationRecord* declination,
                        std::string* error) const;
  LoopSettings MakeLoopSettings() const;  // LoopSettingsFromConfig(effective_) + declination_

  std::string config_path_;
  DaemonConfig config_;
  // config_ as run: [heading] declination_deg and the calibrators' field
  // range after ResolveTrueNorth (config_ stays as written, for reload's diff).
  DaemonConfig effective_;
  DeclinationRecord declination_;
  std::string state_path_;
  bool watch_ = false;
  // A failed save is warned about once (with the fix), then logged at debug
  // level until a save succeeds again; also set when the state directory is
  // found unusable at start.
  std::atomic<bool> save_failure_warned_{false};
  // The state file's save_sequence of the last save or restore (persistence.h).
  std::atomic<uint64_t> save_sequence_{0};
  void CheckStateDirectory(const std::string& dir);

  std::unique_ptr<SensorSource> source_;
  std::mutex source_mutex_;  // held by whoever re-opens / replaces the source
  SensorIdentity identity_;  // copy for the non-realtime threads
  // [frames] of the running calibration: the state file records it (format
  // 3) and a file of another mount is not applied (persistence.h).
  SensorMount mount_;
  // The soft-iron correction when the publisher thread starts (read with the
  // loop stopped), for its first-heading log line.
  Eigen::Matrix3d publisher_soft_iron_ = Eigen::Matrix3d::Identity();
  std::unique_ptr<Calibrator> calibrator_;
  std::unique_ptr<LoopOutputs> outputs_;
  LoopControl control_;
  std::unique_ptr<RealtimeLoop> loop_;
  // The sinks' message and error counts across reloads (status_t counts
  // since start); declared before the sinks, which write to it when destroyed.
  RetainedPublishCounts publish_counts_;
  std::unique_ptr<TelemetrySink> sink_;
  std::unique_ptr<RealtimeHeadingSink> heading_sink_;  // null: headings via the publisher
  Wakeup supervisor_wake_;   // control thread
  Wakeup maintenance_wake_;  // maintenance thread
  std::unique_ptr<CommandListener> commands_;
  SdNotifier notifier_;

  std::thread loop_thread_;
  std::thread publisher_thread_;
  std::thread maintenance_thread_;
  std::atomic<bool> publisher_stop_{false};
  std::atomic<bool> maintenance_stop_{false};
  std::atomic<bool> force_save_{false};
  std::atomic<int> mode_request_{-1};

  std::mutex policy_mutex_;  // maintenance thread vs. control thread
  SavePolicy policy_{0.5, 60.0};
  bool restored_ = false;
  // The source failed to open at start (or after a reload): its identity
  // may be incomplete, so the saved calibration is loaded only once it opens
  // (by the control thread, with the loop paused).
  std::atomic<bool> state_pending_{false};
  std::atomic<bool> opened_pending_{false};
  std::atomic<int> initial_open_failures_{0};
  void OnFirstOpen();
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_DAEMON_H_
