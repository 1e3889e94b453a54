#include "daemon/realtime_loop.h"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cmath>

#include "config/config.h"

namespace compassd {
namespace {

constexpr double kMagImplausible_uT = 1.0e4;     // 100 G: beyond any magnetometer's range
constexpr double kAccelImplausible_mps2 = 2.0e3;  // 200 g

int64_t ToMicros(const timespec& t) {
  return static_cast<int64_t>(t.tv_sec) * 1'000'000 + t.tv_nsec / 1000;
}
int64_t ToNanos(const timespec& t) {
  return static_cast<int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}
void AddNanos(timespec* t, int64_t ns) {
  int64_t total = t->tv_nsec + ns;
  t->tv_sec += static_cast<time_t>(total / 1'000'000'000);
  t->tv_nsec = static_cast<long>(total % 1'000'000'000);
}
int64_t MonotonicNanos() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return ToNanos(t);
}
int64_t ProcessCpuNanos() noexcept {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return ToNanos(t);
}
int64_t PeriodUs(double rate_hz) { return static_cast<int64_t>(1e6 / rate_hz); }

}  // namespace

int64_t MonotonicMicros() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return ToMicros(t);
}

LoopSettings LoopSettingsFromConfig(const DaemonConfig& config) {
  LoopSettings s;
  s.rate_hz = config.loop.rate_hz;
  s.event_timeout_ms = config.sensor.data_ready.timeout_ms;
  s.calibration_rate_hz = config.lcm.calibration_rate_hz;
  s.status_rate_hz = config.lcm.status_rate_hz;
  s.stuck_after_s = config.sensor.faults.stuck_after_s;
  s.retry_initial_ms = config.sensor.faults.retry_initial_ms;
  s.retry_max_ms = config.sensor.faults.retry_max_ms;
  s.mag_mount = config.frames.mag_mount_matrix;
  s.accel_mount = config.frames.accel_mount_matrix;
  s.heading = config.heading;
  s.heading_filter = config.heading_filter;
  s.vertical_check = config.vertical_check;
  return s;
}

RealtimeLoop::RealtimeLoop(const LoopSettings& settings, SensorSource* source,
                           Calibrator* calibrator, LoopOutputs* outputs, LoopControl* control)
    : out_(outputs), control_(control) {
  start_us_ = MonotonicMicros();
  last_status_us_ = start_us_;
  cpu_ns_at_last_status_ = ProcessCpuNanos();
  Reconfigure(settings, source, calibrator);
}

void RealtimeLoop::Reconfigure(const LoopSettings& settings, SensorSource* source,
                               Calibrator* calibrator) {
  settings_ = settings;
  source_ = source;
  calibrator_ = calibrator;
  heading_filter_ = HeadingFilter(settings_.heading_filter);
  vertical_check_ = VerticalFieldMonitor(settings_.vertical_check);
  inclination_check_ = InclinationMonitor(settings_.inclination_check);
  period_ns_ = static_cast<int64_t>(1e9 / settings_.rate_hz);
  deadline_valid_ = false;
  have_previous_ = false;
  last_state_ = calibrator_->estimate().state;
  const int64_t now = MonotonicMicros();
  next_calibration_us_ = now;  // first records right away
  next_status_us_ = now + PeriodUs(settings_.status_rate_hz);
}

void RealtimeLoop::Run() noexcept {
  deadline_valid_ = false;
  first_heading_queued_ = false;
  while (!control_->stop.load(std::memory_order_acquire)) {
    Wait();
    if (control_->stop.load(std::memory_order_acquire)) break;
    Step();
  }
}

void RealtimeLoop::Wait() noexcept {
  const bool source_usable =
      control_->source_state.load(std::memory_order_acquire) == static_cast<int>(SourceState::kOk);
  if (source_usable && source_->free_running()) return;
  if (source_usable && source_->event_fd() >= 0) {
    WaitEvent();
  } else {
    WaitTimer();
  }
}

void RealtimeLoop::WaitTimer() noexcept {
  if (!deadline_valid_) {
    clock_gettime(CLOCK_MONOTONIC, &deadline_);
    deadline_valid_ = true;
  }
  AddNanos(&deadline_, period_ns_);
  int rc;
  do {
    rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline_, nullptr);
  } while (rc == EINTR && !control_->stop.load(std::memory_order_relaxed));
  const int64_t late_ns = MonotonicNanos() - ToNanos(deadline_);
  const int64_t late_us = late_ns > 0 ? late_ns / 1000 : 0;
  jitter_period_.Record(late_us);
  jitter_total_.Record(late_us);
  if (late_ns > period_ns_) {
    // Missed at least one whole period: count it and re-anchor rather than
    // firing a burst of catch-up cycles.
    ++overruns_;
    clock_gettime(CLOCK_MONOTONIC, &deadline_);
  }
}

void RealtimeLoop::WaitEvent() noexcept {
  deadline_valid_ = false;
  pollfd pfd{};
  pfd.fd = source_->event_fd();
  pfd.events = source_->event_mask() != 0 ? source_->event_mask() : POLLIN;
  const int64_t before_ns = MonotonicNanos();
  const int rc = poll(&pfd, 1, settings_.event_timeout_ms);
  const int64_t now_us = MonotonicMicros();
  if (rc > 0) {
    source_->AcknowledgeEvent();
    if (in_event_timeout_) {
      PushEvent(LoopEventKind::kEventsResumed, now_us, 0, nullptr, timeout_episode_count_);
      in_event_timeout_ = false;
      timeout_episode_count_ = 0;
    }
    (void)before_ns;
    return;
  }
  if (rc == 0) {
    ++event_timeouts_;
    ++timeout_episode_count_;
    if (!in_event_timeout_) {
      in_event_timeout_ = true;
      PushEvent(LoopEventKind::kEventTimeout, now_us, 0, "no data-ready event", 0);
    }
  }
  // Timeout or poll error: fall through to a polled read.
}

bool RealtimeLoop::Screen(const ImuSample& s, const char** why) noexcept {
  // Stuck time is measured on the sample clock (right for fast replay too).
  const int64_t now_us = s.utime;
  if (!s.mag_device_uT.allFinite() || !s.accel_device_mps2.allFinite()) {
    *why = "non-finite value";
    return false;
  }
  if (s.mag_device_uT.cwiseAbs().maxCoeff() > kMagImplausible_uT ||
      s.accel_device_mps2.cwiseAbs().maxCoeff() > kAccelImplausible_mps2) {
    *why = "saturated or implausible value";
    return false;
  }
  if (settings_.stuck_after_s > 0.0) {
    if (have_previous_ && s.mag_device_uT == previous_.mag_device_uT &&
        s.accel_device_mps2 == previous_.accel_device_mps2) {
      if (static_cast<double>(now_us - identical_since_us_) >= settings_.stuck_after_s * 1e6) {
        *why = "stuck: identical readings";
        return false;
      }
    } else {
      identical_since_us_ = now_us;
    }
  }
  previous_ = s;
  have_previous_ = true;
  return true;
}

void RealtimeLoop::Step() noexcept {
  const int64_t now_us = MonotonicMicros();
  control_->cycles.fetch_add(1, std::memory_order_relaxed);
  if (control_->reset_requested.exchange(false, std::memory_order_acq_rel)) {
    calibrator_->Reset();
    inclination_check_.Reset();  // judges the new calibration afresh
  }
  if (control_->source_state.load(std::memory_order_acquire) !=
      static_cast<int>(SourceState::kOk)) {
    PublishInvalid(now_us);  // the maintenance thread is re-opening the source
    Periodic(now_us);
    return;
  }
  ImuSample sample;
  const ReadResult result = source_->Read(&sample);
  const int64_t read_us = MonotonicMicros();
  switch (result.status) {
    case ReadStatus::kOk: {
      const char* why = nullptr;
      if (!Screen(sample, &why)) {
        OnRejected(why, now_us);
        break;
      }
      Process(sample, now_us, read_us);
      break;
    }
    case ReadStatus::kNotReady:
      break;
    case ReadStatus::kEndOfStream:
      PushEvent(LoopEventKind::kEndOfStream, now_us, 0, result.what, samples_);
      PushSnapshot();
      next_calibration_us_ = now_us;  // the final estimate goes out (Periodic below)
      control_->end_of_stream.store(true, std::memory_order_release);
      control_->stop.store(true, std::memory_order_release);
      Notify(control_->supervisor_wake);
      break;
    case ReadStatus::kError:
      OnReadError(result, now_us);
      break;
    case ReadStatus::kRejected:
      OnRejected(result.what != nullptr ? result.what : "rejected by the source", now_us);
      break;
  }
  Periodic(now_us);
}

void RealtimeLoop::OnReadError(const ReadResult& result, int64_t now_us) noexcept {
  ++sensor_errors_;
  ++fault_reads_;
  if (!in_fault_) {
    in_fault_ = true;
    PushEvent(LoopEventKind::kSensorFault, now_us, result.errno_value,
              result.what != nullptr ? result.what : "read failed", 0);
  }
  int64_t backoff_ms = settings_.retry_initial_ms;
  for (int i = 0; i < backoff_exponent_ && backoff_ms < settings_.retry_max_ms; ++i) backoff_ms *= 2;
  if (backoff_ms > settings_.retry_max_ms) backoff_ms = settings_.retry_max_ms;
  if (backoff_exponent_ < 30) ++backoff_exponent_;
  good_since_us_ = 0;
  control_->reopen_not_before_us.store(now_us + backoff_ms * 1000, std::memory_order_relaxed);
  control_->source_state.store(static_cast<int>(SourceState::kReopenRequested),
                               std::memory_order_release);
  Notify(control_->maintenance_wake);
  PublishInvalid(now_us);
}

void RealtimeLoop::OnRejected(const char* what, int64_t now_us) noexcept {
  ++rejected_;
  ++rejection_count_;
  if (!in_rejection_) {
    in_rejection_ = true;
    PushEvent(LoopEventKind::kSamplesRejected, now_us, 0, what, 0);
  }
  PublishInvalid(now_us);
}

void RealtimeLoop::Process(const ImuSample& sensor_sample, int64_t now_us,
                           int64_t read_us) noexcept {
  if (in_fault_) {
    PushEvent(LoopEventKind::kSensorRecovered, now_us, 0, nullptr, fault_reads_);
    in_fault_ = false;
    fault_reads_ = 0;
  }
  if (in_rejection_) {
    PushEvent(LoopEventKind::kRejectionEnded, now_us, 0, nullptr, rejection_count_);
    in_rejection_ = false;
    rejection_count_ = 0;
  }
  if (good_since_us_ == 0) good_since_us_ = now_us;
  if (backoff_exponent_ != 0 && now_us - good_since_us_ > 1'000'000) backoff_exponent_ = 0;

  HeadingRecord record;
  record.utime = sensor_sample.utime;
  record.read_monotonic_us = read_us;
  record.raw.utime = sensor_sample.utime;
  record.raw.mag_device_uT.noalias() = settings_.mag_mount * sensor_sample.mag_device_uT;
  record.raw.accel_device_mps2.noalias() = settings_.accel_mount * sensor_sample.accel_device_mps2;

  // The vertical check first; only the calibrator's own update is timed
  // (its per-sample cost, the paper's comparison), and a sample the check
  // keeps out costs the calibrator nothing.
  const double time_s = 1e-6 * static_cast<double>(sensor_sample.utime);
  SampleVerdict verdict = kKeptOutByVerticalCheck;
  if (!vertical_check_.Update(time_s, record.raw.mag_device_uT, record.raw.accel_device_mps2)) {
    const int64_t t0 = MonotonicNanos();
    verdict = calibrator_->AddSample(time_s, record.raw.mag_device_uT);
    const int64_t t1 = MonotonicNanos();
    update_ns_period_ += static_cast<double>(t1 - t0);
    ++update_count_period_;
    update_ns_total_ += static_cast<double>(t1 - t0);
    ++update_count_total_;
  }

  const CalibrationEstimate& estimate = calibrator_->estimate();
  record.mag_cal_device_uT = estimate.Correct(record.raw.mag_device_uT);
  const HeadingSolution raw_heading =
      SolveHeading(record.mag_cal_device_uT, record.raw.accel_device_mps2, settings_.heading);
  const FilteredHeading filtered =
      heading_filter_.Update(1e-6 * static_cast<double>(sensor_sample.utime), raw_heading,
                             record.mag_cal_device_uT, record.raw.accel_device_mps2);
  record.heading = WithFilteredHeading(raw_heading, filtered);
  record.magnetic_heading_raw_deg = raw_heading.magnetic_heading_deg;
  record.heading_rate_dps = filtered.heading_rate_dps;
  record.heading_sigma_deg = filtered.heading_sigma_deg;
  record.calibration_state = estimate.state;
  record.disturbed = verdict.disturbed;
  record.sensor_ok = true;
  record.confidence = estimate.confidence;
  record.declination = settings_.declination;
  // The calibrated field's dip against the model's: observes only.
  if (inclination_check_.Update(time_s, raw_heading, estimate, verdict.disturbed)) {
    LoopEvent event;
    event.kind = inclination_check_.state() == InclinationCheckState::kContradicts
                     ? LoopEventKind::kInclinationContradicts
                     : LoopEventKind::kInclinationAgrees;
    event.monotonic_us = now_us;
    event.value = inclination_check_.mean_inclination_deg();
    event.value2 = settings_.inclination_check.model_inclination_deg;
    event.value3 = inclination_check_.allowed_deg();
    (void)out_->events.TryPush(event);
  }
  have_heading_ = true;
  last_heading_ = record.heading;
  ++samples_;
  control_->samples.store(samples_, std::memory_order_release);
  if (!first_sample_reported_) {
    first_sample_reported_ = true;
    PushEvent(LoopEventKind::kFirstSample, now_us, 0, nullptr, 0);
    Notify(control_->supervisor_wake);
  }
  PushHeading(record);
  if (estimate.state != last_state_) {
    last_state_ = estimate.state;
    next_calibration_us_ = now_us;  // publish state changes promptly
    control_->snapshot_requested.store(true, std::memory_order_relaxed);
  }
}

void RealtimeLoop::PublishInvalid(int64_t now_us) noexcept {
  HeadingRecord record;
  record.utime = now_us;
  record.raw.utime = now_us;
  record.calibration_state = calibrator_->estimate().state;
  record.confidence = calibrator_->estimate().confidence;
  record.sensor_ok = false;
  record.declination = settings_.declination;
  have_heading_ = false;
  heading_filter_.Reset();  // the next good sample starts afresh
  vertical_check_.Reset();  // and so does the vertical check's anchor
  PushHeading(record);
}

void RealtimeLoop::PushHeading(const HeadingRecord& record) noexcept {
  // A free-running source (a replay as fast as possible) keeps the lossless
  // hand-off: it waits for the publisher instead of outrunning the network.
  if (heading_sink_ != nullptr && !source_->free_running()) {
    heading_sink_->PublishHeading(record);
    if (!first_heading_queued_ && record.sensor_ok) {
      // Only for the publisher's "first heading" log line.
      HeadingRecord copy = record;
      copy.published_in_loop = true;
      if (out_->headings.TryPush(copy)) {
        first_heading_queued_ = true;
        WakePublisher();
      }
    }
    return;
  }
  if (!out_->headings.TryPush(record)) {
    if (source_->free_running()) {
      // Replay as fast as possible: wait for the publisher, drop nothing.
      WakePublisher();
      const timespec pause{0, 200'000};
      while (!out_->headings.TryPush(record)) {
        if (control_->stop.load(std::memory_order_relaxed)) return;
        clock_nanosleep(CLOCK_MONOTONIC, 0, &pause, nullptr);
      }
    } else {
      ++heading_drops_;
      if (unreported_drops_++ == 0) {
        PushEvent(LoopEventKind::kQueueOverflow, MonotonicMicros(), 0, nullptr, heading_drops_);
      }
      return;
    }
  }
  WakePublisher();
}

void RealtimeLoop::PushEvent(LoopEventKind kind, int64_t now_us, int errno_value,
                             const char* what, uint64_t count) noexcept {
  LoopEvent event;
  event.kind = kind;
  event.monotonic_us = now_us;
  event.errno_value = errno_value;
  event.what = what;
  event.count = count;
  (void)out_->events.TryPush(event);  // full: the event is lost, counters still tell
  WakePublisher();
}

void RealtimeLoop::PushSnapshot() noexcept {
  (void)out_->snapshots.TryPush(calibrator_->Snapshot());
  Notify(control_->maintenance_wake);
}

void RealtimeLoop::WakePublisher() noexcept {
  out_->publisher_wake.fetch_add(1, std::memory_order_release);
  out_->publisher_wake.notify_one();
}

void RealtimeLoop::Periodic(int64_t now_us) noexcept {
  if (control_->snapshot_requested.exchange(false, std::memory_order_acq_rel)) PushSnapshot();
  if (now_us >= next_calibration_us_) {
    next_calibration_us_ = now_us + PeriodUs(settings_.calibration_rate_hz);
    CalibrationRecord record;
    record.utime = now_us;
    record.mode = calibrator_->mode();
    record.estimate = calibrator_->estimate();
    record.cost = calibrator_->cost();
    record.soft_iron = SoftIronStatusOf(*calibrator_);
    record.update_ns_per_sample =
        update_count_period_ ? update_ns_period_ / static_cast<double>(update_count_period_) : 0.0;
    update_ns_period_ = 0.0;
    update_count_period_ = 0;
    (void)out_->calibrations.TryPush(record);
    PushSnapshot();
    WakePublisher();
  }
  if (now_us >= next_status_us_) {
    next_status_us_ = now_us + PeriodUs(settings_.status_rate_hz);
    const double dt_s = 1e-6 * static_cast<double>(now_us - last_status_us_);
    const int64_t cpu_ns = ProcessCpuNanos();
    StatusRecord status;
    status.utime = now_us;
    status.loop_rate_hz =
        dt_s > 0 ? static_cast<double>(samples_ - samples_at_last_status_) / dt_s : 0.0;
    status.loop_jitter_p99_us = jitter_period_.Percentile(0.99);
    status.overruns = overruns_;
    status.samples = samples_;
    status.sensor_errors = sensor_errors_;
    status.rejected_samples = rejected_;
    status.sensor_ok = !in_fault_ && !in_rejection_ &&
                       control_->source_state.load(std::memory_order_relaxed) ==
                           static_cast<int>(SourceState::kOk);
    status.uptime_s = 1e-6 * static_cast<double>(now_us - start_us_);
    status.cpu_percent =
        dt_s > 0 ? 100.0 * 1e-9 * static_cast<double>(cpu_ns - cpu_ns_at_last_status_) / dt_s : 0.0;
    status.have_heading = have_heading_;
    status.heading = last_heading_;
    status.calibration_state = calibrator_->estimate().state;
    status.declination = settings_.declination;
    status.inclination.state = static_cast<uint8_t>(inclination_check_.state());
    status.inclination.measured_deg = inclination_check_.mean_inclination_deg();
    status.inclination.model_deg = settings_.inclination_check.model_inclination_deg;
    status.inclination.allowed_deg = inclination_check_.allowed_deg();
    if (heading_sink_ != nullptr) {
      status.headings_published_in_loop = true;
      status.heading_publish = heading_sink_->statistics();
    }
    (void)out_->statuses.TryPush(status);
    jitter_period_.Clear();
    last_status_us_ = now_us;
    samples_at_last_status_ = samples_;
    cpu_ns_at_last_status_ = cpu_ns;
    unreported_drops_ = 0;
    WakePublisher();
  }
}

}  // namespace compassd
