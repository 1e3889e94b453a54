// compassd — the realtime loop: sample, screen, calibrate, solve, hand off.
//
// One thread runs RealtimeLoop::Run(). Each cycle it
//   1. waits: to an absolute deadline (clock_nanosleep(CLOCK_MONOTONIC,
//      TIMER_ABSTIME), deadline += period, so errors never accumulate), or,
//      for an event-driven source, poll()s its event_fd() with a timeout of
//      event_timeout_ms; a timeout falls back to reading anyway (timer
//      polling) and is counted and reported once per episode;
//   2. reads one sample (SensorSource::Read, the only blocking I/O);
//   3. screens it: non-finite, implausible (|B| component > 10 mT,
//      |a| component > 2000 m/s², i.e. a saturated/garbage register) or stuck
//      (bit-identical readings for stuck_after_s) samples are rejected;
//   4. maps it to the device frame (v_device = M · v_sensor, [frames]);
//   5. the vertical field check ([calibration.vertical_check],
//      compassd/vertical_field_monitor.h: a field change while the tilt
//      holds is not fitted and marks the heading disturbed), then
//      Calibrator::AddSample (timed with CLOCK_MONOTONIC, alone: the
//      calibrator's per-sample cost), estimate().Correct(), SolveHeading(),
//      then the heading filter
//      ([heading.filter], compassd/heading_filter.h: the published heading
//      is the filtered one; reset whenever a sample is missing or invalid);
//   6. publishes the HeadingRecord: through the RealtimeHeadingSink when
//      the daemon attached one (set_heading_sink: a non-blocking LCM send
//      on this thread, no hand-off), otherwise by pushing it into a bounded
//      lock-free SPSC queue and waking the publisher thread (a futex via
//      std::atomic::notify_one); calibration and status records and
//      calibration snapshots (for the saver) at their rates, through queues.
//
// Sample-to-publish latency starts when Read() returns
// (HeadingRecord::read_monotonic_us). Other threads are woken only for what
// concerns them: the publisher for queued records, the maintenance thread
// (LoopControl::maintenance_wake) for a snapshot or a source to re-open, the
// supervisor (LoopControl::supervisor_wake) for the first sample and the end
// of a replay.
//
// Realtime rules (tested with a counting allocator): after construction no
// step allocates, throws, logs or encodes; every report to the outside world
// is a plain record in a queue (LoopEvent for things worth a log line) and
// the non-realtime threads turn them into log lines, LCM messages, files.
//
// Sensor faults: a kError read makes the loop publish invalid headings
// (sensor_ok = false) and hand the source to the maintenance thread
// (source_state = kReopenRequested, reopen_not_before_us = now + backoff,
// backoff doubling from retry_initial_ms to retry_max_ms and reset after
// one second of good reads). The loop does not touch the source until the
// maintenance thread stores kOk again. The calibration is kept throughout.
// One kSensorFault event per episode and one kSensorRecovered when it ends.
#ifndef COMPASSD_DAEMON_REALTIME_LOOP_H_
#define COMPASSD_DAEMON_REALTIME_LOOP_H_

#include <atomic>
#include <cstdint>

#include <Eigen/Core>

#include "compassd/calibrator.h"
#include "compassd/heading_filter.h"
#include "compassd/heading_solver.h"
#include "compassd/inclination_monitor.h"
#include "compassd/vertical_field_monitor.h"
#include "daemon/latency_histogram.h"
#include "daemon/spsc_queue.h"
#include "daemon/telemetry.h"
#include "daemon/telemetry_sink.h"
#include "daemon/wakeup.h"
#include "sources/sensor_source.h"

namespace compassd {

struct DaemonConfig;

// What the loop needs from the config, resolved once outside the loop.
struct LoopSettings {
  double rate_hz = 100.0;                 // timer-driven cycle rate
  int event_timeout_ms = 100;             // event-driven: poll timeout before falling back
  double calibration_rate_hz = 1.0;       // CalibrationRecord (and saver snapshot) rate
  double status_rate_hz = 1.0;            // StatusRecord rate
  double stuck_after_s = 2.0;             // 0 = off
  int retry_initial_ms = 100;
  int retry_max_ms = 5000;
  Eigen::Matrix3d mag_mount = Eigen::Matrix3d::Identity();    // v_device = M · v_sensor
  Eigen::Matrix3d accel_mount = Eigen::Matrix3d::Identity();
  HeadingOptions heading;
  HeadingFilterOptions heading_filter;
  VerticalFieldMonitorOptions vertical_check;
  // The resolved declination (already in heading.declination_deg) and its
  // source, copied into every record; set by the daemon (geomag/true_north.h).
  DeclinationRecord declination;
  // The calibrated field's dip against the model's (set by the daemon with
  // the declination; compassd/inclination_monitor.h). Off by default.
  InclinationMonitorOptions inclination_check;
};

LoopSettings LoopSettingsFromConfig(const DaemonConfig& config);

// Things worth a log line, produced by the loop, logged elsewhere.
enum class LoopEventKind : uint8_t {
  kFirstSample = 0,
  kSensorFault = 1,         // a read failed: errno_value, what
  kSensorRecovered = 2,     // good reads again: count = failed reads in the episode
  kSamplesRejected = 3,     // a rejection episode began: what
  kRejectionEnded = 4,      // count = rejected samples in the episode
  kEventTimeout = 5,        // event-driven wake-up timed out: polling instead
  kEventsResumed = 6,       // count = timeouts in the episode
  kEndOfStream = 7,         // a finite source ended: the daemon stops
  kQueueOverflow = 8,       // first heading record dropped since the last report: count = drops
  // The inclination check changed its verdict: value = measured dip,
  // value2 = the model's, value3 = allowed error, degrees.
  kInclinationContradicts = 9,
  kInclinationAgrees = 10,
};

struct LoopEvent {
  LoopEventKind kind = LoopEventKind::kFirstSample;
  int64_t monotonic_us = 0;
  int errno_value = 0;
  const char* what = nullptr;  // static string
  uint64_t count = 0;
  double value = 0.0, value2 = 0.0, value3 = 0.0;  // kind-specific numbers (see the kinds)
};

// Queues from the loop (the one producer of each) to the other threads.
struct LoopOutputs {
  SpscQueue<HeadingRecord, 512> headings;        // → publisher
  SpscQueue<CalibrationRecord, 16> calibrations; // → publisher
  SpscQueue<StatusRecord, 16> statuses;          // → publisher
  SpscQueue<LoopEvent, 64> events;               // → publisher (logs them)
  SpscQueue<CalibrationSnapshot, 8> snapshots;   // → maintenance (saver)
  std::atomic<uint32_t> publisher_wake{0};       // bumped + notified after each push
};

enum class SourceState : int { kOk = 0, kReopenRequested = 1 };

// Shared between the loop and the non-realtime threads (all lock-free).
struct LoopControl {
  std::atomic<bool> stop{false};
  std::atomic<bool> reset_requested{false};     // Calibrator::Reset at the next cycle
  std::atomic<bool> snapshot_requested{false};  // push a snapshot at the next cycle
  std::atomic<int> source_state{static_cast<int>(SourceState::kOk)};
  std::atomic<int64_t> reopen_not_before_us{0};  // CLOCK_MONOTONIC µs
  std::atomic<bool> end_of_stream{false};
  // Progress, read by the watchdog supervisor.
  std::atomic<uint64_t> cycles{0};
  std::atomic<uint64_t> samples{0};
  // Woken (if set) when the loop has news for them; see the header comment.
  Wakeup* supervisor_wake = nullptr;
  Wakeup* maintenance_wake = nullptr;
};

int64_t MonotonicMicros() noexcept;

class RealtimeLoop {
 public:
  // Nothing is owned; all must outlive the loop. Allocation-free afterwards.
  RealtimeLoop(const LoopSettings& settings, SensorSource* source, Calibrator* calibrator,
               LoopOutputs* outputs, LoopControl* control);

  // Swaps parts while the loop is not running (reload).
  void Reconfigure(const LoopSettings& settings, SensorSource* source, Calibrator* calibrator);

  // Headings go to sink on the loop thread instead of the queue (null: the
  // queue), except from a free-running source (fast replay), which keeps the
  // queue's lossless hand-off. Not owned; set only while the loop is not
  // running. The first heading of each Run() is also queued
  // (published_in_loop = true) so the publisher thread can log it.
  void set_heading_sink(RealtimeHeadingSink* sink) noexcept { heading_sink_ = sink; }

  // Runs cycles until control->stop. Call from the realtime thread.
  void Run() noexcept;

  // One cycle without the wait (tests drive the loop with this).
  void Step() noexcept;

  // Pushes the calibrator's snapshot to the saver now (also used at exit).
  void PushSnapshot() noexcept;

  uint64_t overruns() const noexcept { return overruns_; }
  uint64_t heading_drops() const noexcept { return heading_drops_; }
  uint64_t event_timeouts() const noexcept { return event_timeouts_; }
  const LatencyHistogram& jitter_since_start() const noexcept { return jitter_total_; }
  double mean_update_ns() const noexcept {
    return update_count_total_ ? update_ns_total_ / static_cast<double>(update_count_total_) : 0.0;
  }

 private:
  void Wait() noexcept;
  void WaitTimer() noexcept;
  void WaitEvent() noexcept;
  bool Screen(const ImuSample& sample, const char** why) noexcept;
  void Process(const ImuSample& sensor_sample, int64_t now_us, int64_t read_us) noexcept;
  void PublishInvalid(int64_t now_us) noexcept;
  void PushHeading(const HeadingRecord& record) noexcept;
  void PushEvent(LoopEventKind kind, int64_t now_us, int errno_value, const char* what,
                 uint64_t count) noexcept;
  void OnReadError(const ReadResult& result, int64_t now_us) noexcept;
  void OnRejected(const char* what, int64_t now_us) noexcept;
  void Periodic(int64_t now_us) noexcept;
  void WakePublisher() noexcept;
  static void Notify(Wakeup* wakeup) noexcept {
    if (wakeup != nullptr) wakeup->Notify();
  }

  LoopSettings settings_;
  SensorSource* source_;
  Calibrator* calibrator_;
  LoopOutputs* out_;
  LoopControl* control_;
  RealtimeHeadingSink* heading_sink_ = nullptr;
  bool first_heading_queued_ = false;  // this Run(), when publishing in the loop
  bool have_heading_ = false;
  HeadingSolution last_heading_;
  HeadingFilter heading_filter_;
  VerticalFieldMonitor vertical_check_;
  InclinationMonitor inclination_check_;

  int64_t period_ns_ = 10'000'000;
  timespec deadline_{};
  bool deadline_valid_ = false;
  int64_t start_us_ = 0;

  // Screening.
  bool have_previous_ = false;
  ImuSample previous_;
  int64_t identical_since_us_ = 0;

  // Fault handling.
  bool in_fault_ = false;
  uint64_t fault_reads_ = 0;
  int backoff_exponent_ = 0;
  int64_t good_since_us_ = 0;
  bool in_rejection_ = false;
  uint64_t rejection_count_ = 0;
  bool in_event_timeout_ = false;
  uint64_t timeout_episode_count_ = 0;

  // Counters (since start).
  uint64_t samples_ = 0;
  uint64_t sensor_errors_ = 0;
  uint64_t rejected_ = 0;
  uint64_t overruns_ = 0;
  uint64_t heading_drops_ = 0;
  uint64_t unreported_drops_ = 0;
  uint64_t event_timeouts_ = 0;
  bool first_sample_reported_ = false;

  // Per-period statistics.
  LatencyHistogram jitter_period_;
  LatencyHistogram jitter_total_;
  double update_ns_period_ = 0.0;
  uint64_t update_count_period_ = 0;
  double update_ns_total_ = 0.0;
  uint64_t update_count_total_ = 0;
  int64_t next_calibration_us_ = 0;
  int64_t next_status_us_ = 0;
  int64_t last_status_us_ = 0;
  uint64_t samples_at_last_status_ = 0;
  int64_t cpu_ns_at_last_status_ = 0;
  CalibrationState last_state_ = CalibrationState::kUncalibrated;
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_REALTIME_LOOP_H_
