// The realtime loop driven by real parts: the replay source over a small CSV
// written by the test (samples from compassd_sim's handheld stream), the real
// RLS calibrator and heading solver.
#include "daemon/realtime_loop.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/LU>

#include "compassd/calibrator_options.h"
#include "compassd/soft_iron_status.h"
#include "sim/handheld_simulator.h"
#include "counting_allocator.h"
#include "sources/replay_source.h"
#include "sources/sim_source.h"

#ifdef COMPASSD_HAVE_LCM
#include "config/config.h"
#include "daemon/lcm_sink.h"
#endif

namespace compassd {
namespace {

struct Truth {
  double heading_deg;
  Eigen::Vector3d offset_uT;
};

// Writes `count` handheld samples (plus `stuck` copies of one sample in the
// middle, if any) to a CSV file and returns the truth per row.
std::vector<Truth> WriteRecording(const std::string& path, int count, int stuck_at = -1,
                                  int stuck_rows = 0) {
  SimDeviceOptions device;
  device.hard_iron_offset_uT = Eigen::Vector3d(30.0, -20.0, 50.0);
  HandheldOptions handheld;
  handheld.magnets_per_minute = 0.0;
  HandheldSimulator sim(device, handheld);
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fprintf(f, "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n");
  std::vector<Truth> truth;
  double t = 0.0;
  SimSample s;
  for (int i = 0; i < count; ++i) {
    if (i != stuck_at || stuck_rows == 0) sim.Next(&s);
    const int copies = i == stuck_at ? stuck_rows : 1;
    for (int k = 0; k < copies; ++k) {
      std::fprintf(f, "%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", t, s.imu.mag_device_uT.x(),
                   s.imu.mag_device_uT.y(), s.imu.mag_device_uT.z(), s.imu.accel_device_mps2.x(),
                   s.imu.accel_device_mps2.y(), s.imu.accel_device_mps2.z());
      truth.push_back({s.truth.heading_deg, s.truth.offset_uT});
      t += 0.01;
    }
  }
  std::fclose(f);
  return truth;
}

double AngleError(double a, double b) {
  double d = std::fmod(std::fabs(a - b), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

class RealtimeLoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/compassd-loop-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
    csv_ = dir_ + "/rec.csv";
  }
  void TearDown() override {
    std::string command = "rm -rf '" + dir_ + "'";
    ASSERT_EQ(std::system(command.c_str()), 0);
  }
  void Drain() {
    HeadingRecord h;
    while (outputs_.headings.TryPop(&h)) headings_.push_back(h);
    CalibrationRecord c;
    while (outputs_.calibrations.TryPop(&c)) {
      ++calibration_records_;
      last_calibration_ = c;
    }
    StatusRecord s;
    while (outputs_.statuses.TryPop(&s)) statuses_.push_back(s);
    LoopEvent e;
    while (outputs_.events.TryPop(&e)) events_.push_back(e);
    CalibrationSnapshot snap;
    while (outputs_.snapshots.TryPop(&snap)) ++snapshots_;
  }
  // The recording at csv_ (WriteRecording first), replayed as fast as the
  // loop steps.
  ReplaySensorConfig FastReplay() const {
    ReplaySensorConfig config;
    config.file = csv_;
    config.pace = ReplayPace::kFast;
    return config;
  }
  static ::testing::AssertionResult Opens(SensorSource* source) {
    std::string error;
    if (source->Open(&error)) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << error;
  }
  void StepAndDrain(RealtimeLoop* loop, int steps) {
    for (int i = 0; i < steps; ++i) {
      loop->Step();
      Drain();
    }
  }
  int CountEvents(LoopEventKind kind) const {
    int n = 0;
    for (const auto& e : events_) n += e.kind == kind;
    return n;
  }

  std::string dir_, csv_;
  LoopOutputs outputs_;
  LoopControl control_;
  std::vector<HeadingRecord> headings_;
  std::vector<StatusRecord> statuses_;
  std::vector<LoopEvent> events_;
  int calibration_records_ = 0;
  CalibrationRecord last_calibration_;
  int snapshots_ = 0;
};

// The calibration records carry the soft-iron status of the running
// calibrator (calibration_t's soft_iron_* fields, issue 10): off for the
// sphere, known with its W for a configured correction.
TEST_F(RealtimeLoopTest, CalibrationRecordsCarryTheSoftIronStatus) {
  WriteRecording(csv_, 300);
  for (const bool known : {false, true}) {
    ReplaySource source(FastReplay());
    ASSERT_TRUE(Opens(&source));
    CalibratorOptions options;
    Eigen::Matrix3d w;
    w << 1.02, 0.01, 0.0, 0.01, 0.99, 0.0, 0.0, 0.0, 1.0;
    w /= std::cbrt(w.determinant());
    options.soft_iron.use_known_correction = known;
    options.soft_iron.known_correction = w;
    auto calibrator = MakeCalibrator(options);
    RealtimeLoop loop(LoopSettings{}, &source, calibrator.get(), &outputs_, &control_);
    calibration_records_ = 0;
    StepAndDrain(&loop, 50);
    ASSERT_GE(calibration_records_, 1);
    const SoftIronStatus& status = last_calibration_.soft_iron;
    EXPECT_EQ(status.source, known ? SoftIronSource::kKnown : SoftIronSource::kOff);
    EXPECT_LT((status.correction - (known ? w : Eigen::Matrix3d::Identity())).norm(), 1e-12);
    EXPECT_LT((last_calibration_.estimate.soft_iron_correction - status.correction).norm(), 1e-12);
    if (known) {
      EXPECT_GT(status.deviation, 0.01);
    }
  }
}

TEST_F(RealtimeLoopTest, ReplayCalibratesAndPublishesEverySample) {
  const std::vector<Truth> truth = WriteRecording(csv_, 9000);
  ReplaySource source(FastReplay());
  ASSERT_TRUE(Opens(&source));
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  RealtimeLoop loop(LoopSettings{}, &source, calibrator.get(), &outputs_, &control_);
  int steps = 0;
  while (!control_.stop.load() && steps < 20000) {
    loop.Step();
    Drain();
    ++steps;
  }
  EXPECT_TRUE(control_.end_of_stream.load());
  EXPECT_EQ(CountEvents(LoopEventKind::kEndOfStream), 1);
  EXPECT_EQ(CountEvents(LoopEventKind::kFirstSample), 1);
  ASSERT_EQ(headings_.size(), truth.size()) << "one record per sample, none lost";
  EXPECT_EQ(control_.samples.load(), truth.size());
  EXPECT_GE(calibration_records_, 1);
  EXPECT_GE(snapshots_, 1) << "the saver gets the final snapshot at the end of the stream";

  const CalibrationEstimate& e = calibrator->estimate();
  EXPECT_EQ(e.state, CalibrationState::kCalibrated);
  EXPECT_LT((e.offset_uT - truth.back().offset_uT).norm(), 2.0)
      << "estimated " << e.offset_uT.transpose();

  // Headings over the last third (calibrated) follow the truth.
  double error_sum = 0.0;
  int valid = 0;
  for (std::size_t i = truth.size() * 2 / 3; i < truth.size(); ++i) {
    ASSERT_EQ(headings_[i].utime, static_cast<int64_t>(std::llround(i * 0.01 * 1e6)));
    if (!headings_[i].heading.valid()) continue;
    error_sum += AngleError(headings_[i].heading.magnetic_heading_deg, truth[i].heading_deg);
    ++valid;
  }
  ASSERT_GT(valid, static_cast<int>(truth.size() / 4));
  EXPECT_LT(error_sum / valid, 5.0) << "mean heading error, degrees";
}

TEST_F(RealtimeLoopTest, MountMatrixMapsSensorToDeviceFrame) {
  WriteRecording(csv_, 10);
  ReplaySource source(FastReplay());
  ASSERT_TRUE(Opens(&source));
  ReplaySource reference(FastReplay());
  ASSERT_TRUE(Opens(&reference));
  LoopSettings settings;
  settings.mag_mount << 0, -1, 0, 1, 0, 0, 0, 0, 1;  // sensor rotated 90° about Z
  settings.accel_mount << 0, 1, 0, -1, 0, 0, 0, 0, -1;
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  RealtimeLoop loop(settings, &source, calibrator.get(), &outputs_, &control_);
  loop.Step();
  Drain();
  ImuSample expected;
  ASSERT_EQ(reference.Read(&expected).status, ReadStatus::kOk);
  ASSERT_EQ(headings_.size(), 1u);
  EXPECT_TRUE(headings_[0].raw.mag_device_uT.isApprox(settings.mag_mount * expected.mag_device_uT));
  EXPECT_TRUE(headings_[0].raw.accel_device_mps2.isApprox(settings.accel_mount *
                                                          expected.accel_device_mps2));
}

TEST_F(RealtimeLoopTest, StuckSensorIsRejectedOnceAnEpisode) {
  // 2 s of motion, then one sample repeated for 3 s, then motion again.
  WriteRecording(csv_, 400, /*stuck_at=*/200, /*stuck_rows=*/300);
  ReplaySource source(FastReplay());
  ASSERT_TRUE(Opens(&source));
  LoopSettings settings;
  settings.stuck_after_s = 1.0;
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  RealtimeLoop loop(settings, &source, calibrator.get(), &outputs_, &control_);
  while (!control_.stop.load()) {
    loop.Step();
    Drain();
  }
  // The stuck run lasts 2.99 s of sample time; the first 1 s is tolerated.
  int rejected = 0;
  for (const auto& h : headings_) rejected += !h.sensor_ok;
  EXPECT_NEAR(rejected, 199, 2);
  EXPECT_EQ(CountEvents(LoopEventKind::kSamplesRejected), 1);
  EXPECT_EQ(CountEvents(LoopEventKind::kRejectionEnded), 1);
  for (const auto& e : events_) {
    if (e.kind == LoopEventKind::kSamplesRejected) {
      EXPECT_STREQ(e.what, "stuck: identical readings");
    }
  }
}

TEST_F(RealtimeLoopTest, FieldChangeAtRestIsNotFittedAndMarksHeadingsDisturbed) {
  // A resting device, then a magnet pass (60 µT, mostly vertical, 1 s),
  // then rest: with [calibration.vertical_check] on (the default) the pass
  // is flagged before the calibrator sees it; off, the calibrator fits it.
  std::vector<double> magnet_uT(300, 0.0);
  {
    std::FILE* f = std::fopen(csv_.c_str(), "w");
    std::fprintf(f, "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n");
    for (int i = 0; i < 300; ++i) {
      const double t = 0.01 * i;
      const double wobble = (i % 3 - 1) * 0.2;  // noise: not "stuck"
      const double local = t - 1.0;
      const double magnet =
          local > 0.0 && local < 1.0 ? 30.0 * (1.0 - std::cos(2.0 * M_PI * local)) : 0.0;
      magnet_uT[static_cast<size_t>(i)] = magnet;
      std::fprintf(f, "%.2f,%.3f,%.3f,%.3f,0.01,0.02,9.81\n", t, 50.0 + wobble + 0.2 * magnet,
                   -10.0 - wobble, 20.0 + wobble + magnet);
    }
    std::fclose(f);
  }
  for (const bool enabled : {true, false}) {
    SCOPED_TRACE(enabled ? "vertical check on" : "vertical check off");
    headings_.clear();
    ReplaySource source(FastReplay());
    ASSERT_TRUE(Opens(&source));
    LoopSettings settings;
    settings.vertical_check.enabled = enabled;
    auto calibrator = MakeCalibrator(CalibratorOptions{});
    control_.stop.store(false);
    RealtimeLoop loop(settings, &source, calibrator.get(), &outputs_, &control_);
    while (!control_.stop.load()) {
      loop.Step();
      Drain();
    }
    ASSERT_EQ(headings_.size(), 300u);
    // Strong: the vertical change well above change_uT (4 µT); weak: well
    // below it; in between, either verdict is right.
    int strong = 0, disturbed_strong = 0, disturbed_weak = 0;
    for (size_t i = 0; i < headings_.size(); ++i) {
      if (magnet_uT[i] > 5.0) ++strong, disturbed_strong += headings_[i].disturbed;
      if (magnet_uT[i] < 3.0) disturbed_weak += headings_[i].disturbed;
    }
    const uint64_t accepted = calibrator->Snapshot().accepted_samples;
    if (enabled) {
      EXPECT_GT(strong, 70);
      EXPECT_EQ(disturbed_strong, strong) << "every sample of the strong part of the pass";
      EXPECT_EQ(disturbed_weak, 0);
      EXPECT_LE(accepted, 5u) << "the rest gives little new, the pass is not fitted";
    } else {
      EXPECT_EQ(disturbed_strong, 0) << "no sphere yet: nothing to judge the pass against";
      EXPECT_GT(accepted, 10u) << "the plain calibrator fits the magnet's arc";
    }
  }
}

TEST_F(RealtimeLoopTest, ReadFailureKeepsCalibrationAndRecovers) {
  WriteRecording(csv_, 6000);
  ReplaySource source(FastReplay());
  ASSERT_TRUE(Opens(&source));
  LoopSettings settings;
  settings.retry_initial_ms = 100;
  settings.retry_max_ms = 400;
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  RealtimeLoop loop(settings, &source, calibrator.get(), &outputs_, &control_);
  StepAndDrain(&loop, 5000);
  const Eigen::Vector3d offset_before = calibrator->estimate().offset_uT;
  ASSERT_EQ(calibrator->estimate().state, CalibrationState::kCalibrated);

  // The device vanishes: every read fails until re-opened.
  source.Close();
  headings_.clear();
  int64_t previous_not_before = 0;
  for (int episode_read = 0; episode_read < 4; ++episode_read) {
    const int64_t before_us = MonotonicMicros();
    loop.Step();
    EXPECT_EQ(control_.source_state.load(), static_cast<int>(SourceState::kReopenRequested));
    const int64_t delay_ms = (control_.reopen_not_before_us.load() - before_us) / 1000;
    EXPECT_GE(delay_ms, std::min(400, 100 << episode_read) - 1) << "exponential, capped";
    EXPECT_LE(delay_ms, std::min(400, 100 << episode_read) + 50);
    EXPECT_GE(control_.reopen_not_before_us.load(), previous_not_before);
    previous_not_before = control_.reopen_not_before_us.load();
    // While the maintenance side holds the source, the loop does not touch it.
    loop.Step();
    // "Re-open" fails: the source is still closed; hand it back.
    control_.source_state.store(static_cast<int>(SourceState::kOk));
  }
  Drain();
  EXPECT_EQ(CountEvents(LoopEventKind::kSensorFault), 1) << "logged once per episode";
  ASSERT_FALSE(headings_.empty());
  for (const auto& h : headings_) {
    EXPECT_FALSE(h.sensor_ok);
    EXPECT_FALSE(h.heading.valid()) << "heading invalid while the sensor fails";
  }
  EXPECT_EQ(calibrator->estimate().offset_uT, offset_before) << "calibration kept";

  ASSERT_TRUE(Opens(&source));  // what the maintenance thread does
  headings_.clear();
  loop.Step();
  Drain();
  EXPECT_EQ(CountEvents(LoopEventKind::kSensorRecovered), 1);
  ASSERT_EQ(headings_.size(), 1u);
  EXPECT_TRUE(headings_[0].sensor_ok);
  EXPECT_EQ(headings_[0].calibration_state, CalibrationState::kCalibrated);
}

// Each heading record carries the heading filter's view of its sample: the
// per-sample heading, the turn rate and the published heading's σ.
TEST_F(RealtimeLoopTest, HeadingRecordsCarryTheFilterView) {
  WriteRecording(csv_, 3000);
  for (const bool filter_on : {true, false}) {
    ReplaySource source(FastReplay());
    ASSERT_TRUE(Opens(&source));
    LoopSettings settings;
    settings.heading_filter.enabled = filter_on;
    auto calibrator = MakeCalibrator(CalibratorOptions{});
    RealtimeLoop loop(settings, &source, calibrator.get(), &outputs_, &control_);
    headings_.clear();
    StepAndDrain(&loop, 3000);
    int valid = 0, differing = 0, turning = 0;
    for (const HeadingRecord& h : headings_) {
      if (!h.heading.valid()) continue;
      ++valid;
      EXPECT_TRUE(std::isfinite(h.heading_sigma_deg) && h.heading_sigma_deg > 0.0);
      EXPECT_GE(h.magnetic_heading_raw_deg, 0.0);
      EXPECT_LT(h.magnetic_heading_raw_deg, 360.0);
      differing += AngleError(h.magnetic_heading_raw_deg, h.heading.magnetic_heading_deg) > 1e-9;
      turning += h.heading_rate_dps != 0.0;
    }
    ASSERT_GT(valid, 2000) << "filter " << filter_on;
    if (filter_on) {
      EXPECT_GT(differing, valid / 2) << "the published heading is the filtered one";
      EXPECT_GT(turning, valid / 2) << "the recording turns: the filter estimates a rate";
    } else {
      EXPECT_EQ(differing, 0) << "filter off: the per-sample heading is published";
      EXPECT_EQ(turning, 0);
    }
  }
}

TEST_F(RealtimeLoopTest, ResetRequestForgetsTheCalibration) {
  WriteRecording(csv_, 6000);
  ReplaySource source(FastReplay());
  ASSERT_TRUE(Opens(&source));
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  RealtimeLoop loop(LoopSettings{}, &source, calibrator.get(), &outputs_, &control_);
  StepAndDrain(&loop, 5000);
  ASSERT_EQ(calibrator->estimate().state, CalibrationState::kCalibrated);
  control_.reset_requested = true;
  loop.Step();
  EXPECT_NE(calibrator->estimate().state, CalibrationState::kCalibrated);
  EXPECT_FALSE(control_.reset_requested.load());
}

// The per-sample path (read, screen, mount, AddSample, SolveHeading, queue
// push, calibration/status records, snapshots, the fault path) performs no
// heap allocation.
TEST_F(RealtimeLoopTest, PerSamplePathDoesNotAllocate) {
  WriteRecording(csv_, 3000);
  ReplaySource replay(FastReplay());
  ASSERT_TRUE(Opens(&replay));
  SimSensorConfig sim_config;
  SimSource sim(sim_config);
  ASSERT_TRUE(Opens(&sim));

  for (CalibratorMode mode : {CalibratorMode::kRls, CalibratorMode::kBuffered}) {
    for (SensorSource* source : {static_cast<SensorSource*>(&replay),
                                 static_cast<SensorSource*>(&sim)}) {
      CalibratorOptions options;
      options.mode = mode;
      auto calibrator = MakeCalibrator(options);
      LoopOutputs outputs;
      LoopControl control;
      LoopSettings settings;
      settings.calibration_rate_hz = 1e5;  // records every cycle: exercise that path too
      settings.status_rate_hz = 1e5;
      RealtimeLoop loop(settings, source, calibrator.get(), &outputs, &control);
      HeadingRecord h;
      CalibrationRecord c;
      StatusRecord s;
      LoopEvent e;
      CalibrationSnapshot snap;
      auto drain = [&] {
        while (outputs.headings.TryPop(&h)) {}
        while (outputs.calibrations.TryPop(&c)) {}
        while (outputs.statuses.TryPop(&s)) {}
        while (outputs.events.TryPop(&e)) {}
        while (outputs.snapshots.TryPop(&snap)) {}
      };
      for (int i = 0; i < 50; ++i) {
        loop.Step();
        drain();
      }
      const uint64_t allocations_before = testing::HeapAllocationCount();
      for (int i = 0; i < 1200; ++i) {
        loop.Step();
        drain();
      }
      control.reset_requested = true;
      loop.Step();
      source->Close();  // the fault path
      loop.Step();
      loop.Step();
      EXPECT_EQ(testing::HeapAllocationCount() - allocations_before, 0u)
          << "mode " << static_cast<int>(mode) << ", source " << source->identity().source;
      ASSERT_TRUE(Opens(source));
    }
    replay.Close();
    ASSERT_TRUE(Opens(&replay));
  }
}

// A RealtimeHeadingSink that keeps what it is given (the loop's side of the
// contract; the LCM implementation is exercised below and end to end by the
// integration tests).
class RecordingHeadingSink final : public RealtimeHeadingSink {
 public:
  void PublishHeading(const HeadingRecord& record) noexcept override {
    if (records.size() < records.capacity()) records.push_back(record);
    ++count;
  }
  HeadingPublishStatistics statistics() const noexcept override {
    HeadingPublishStatistics s;
    s.published = count;
    s.latency_p99_us = 12.0;
    s.latency_max_us = 34.0;
    s.errors = 5;
    return s;
  }
  std::vector<HeadingRecord> records;
  uint64_t count = 0;
};

TEST_F(RealtimeLoopTest, HeadingsGoToTheRealtimeSinkInsteadOfTheQueue) {
  SimSensorConfig sim_config;
  SimSource source(sim_config);  // paced like a sensor (not free-running)
  ASSERT_TRUE(Opens(&source));
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  LoopSettings settings;
  settings.status_rate_hz = 1e5;  // a status record every cycle
  RealtimeLoop loop(settings, &source, calibrator.get(), &outputs_, &control_);
  RecordingHeadingSink sink;
  sink.records.reserve(1000);
  loop.set_heading_sink(&sink);
  Wakeup maintenance;
  control_.maintenance_wake = &maintenance;
  for (int i = 0; i < 500; ++i) {
    loop.Step();
    Drain();
  }
  EXPECT_EQ(sink.count, control_.samples.load()) << "every sample published from the loop";
  ASSERT_GE(sink.records.size(), 100u);
  for (std::size_t i = 0; i < sink.records.size(); ++i) {
    EXPECT_GT(sink.records[i].read_monotonic_us, 0) << "latency measured from the read";
    if (i > 0) {
      EXPECT_GE(sink.records[i].utime, sink.records[i - 1].utime);
    }
  }
  // The queue saw only the first heading, flagged so it is not published twice.
  ASSERT_EQ(headings_.size(), 1u);
  EXPECT_TRUE(headings_[0].published_in_loop);
  EXPECT_EQ(headings_[0].utime, sink.records[0].utime);
  // Status records carry the latest heading and the sink's statistics.
  ASSERT_FALSE(statuses_.empty());
  const StatusRecord& last = statuses_.back();
  EXPECT_TRUE(last.headings_published_in_loop);
  EXPECT_TRUE(last.have_heading);
  bool recent = false;  // statuses come at most every 10 µs: one of the last few headings
  for (std::size_t i = sink.records.size() - 10; i < sink.records.size(); ++i) {
    recent = recent ||
             last.heading.magnetic_heading_deg == sink.records[i].heading.magnetic_heading_deg;
  }
  EXPECT_TRUE(recent);
  EXPECT_EQ(last.heading_publish.errors, 5u);
  EXPECT_EQ(last.heading_publish.latency_max_us, 34.0);
  EXPECT_TRUE(maintenance.Consume()) << "snapshots for the saver wake the maintenance thread";
  // A fast replay keeps the queue's lossless hand-off, sink or not.
  {
    WriteRecording(csv_, 50);
    ReplaySource replay(FastReplay());
    ASSERT_TRUE(Opens(&replay));
    LoopOutputs outputs;
    LoopControl control;
    RealtimeLoop fast(LoopSettings{}, &replay, calibrator.get(), &outputs, &control);
    RecordingHeadingSink unused;
    fast.set_heading_sink(&unused);
    int queued = 0;
    HeadingRecord h;
    for (int i = 0; i < 60 && !control.stop.load(); ++i) {
      fast.Step();
      while (outputs.headings.TryPop(&h)) queued += !h.published_in_loop;
    }
    EXPECT_EQ(queued, 50);
    EXPECT_EQ(unused.count, 0u);
    CalibrationRecord c;
    int calibrations = 0;
    while (outputs.calibrations.TryPop(&c)) ++calibrations;
    EXPECT_GE(calibrations, 2) << "one at the start, the final one at the end of the stream";
  }
  // Back to the queue when the sink is detached.
  loop.set_heading_sink(nullptr);
  headings_.clear();
  loop.Step();
  Drain();
  ASSERT_EQ(headings_.size(), 1u);
  EXPECT_FALSE(headings_[0].published_in_loop);
}

#ifdef COMPASSD_HAVE_LCM
// The real LCM sink on the loop thread: heading_t over udpm:// through the
// non-blocking socket, without a heap allocation per sample.
TEST_F(RealtimeLoopTest, LcmHeadingSinkPathDoesNotAllocate) {
  LcmConfig lcm;
  lcm.url = "udpm://239.255.76.67:7699?ttl=0";  // not the default port: no listener
  lcm.raw_enabled = true;
  std::string why_not;
  std::unique_ptr<RealtimeHeadingSink> sink = MakeLcmRealtimeHeadingSink(lcm, nullptr, &why_not);
  if (!sink) GTEST_SKIP() << "udpm:// unavailable on this host: " << why_not;
  SimSensorConfig sim_config;
  SimSource sim(sim_config);
  ASSERT_TRUE(Opens(&sim));
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  LoopSettings settings;
  settings.status_rate_hz = 1e5;
  RealtimeLoop loop(settings, &sim, calibrator.get(), &outputs_, &control_);
  loop.set_heading_sink(sink.get());
  for (int i = 0; i < 50; ++i) {
    loop.Step();
    Drain();
  }
  statuses_.clear();
  const uint64_t allocations_before = testing::HeapAllocationCount();
  for (int i = 0; i < 1000; ++i) loop.Step();
  const uint64_t allocations = testing::HeapAllocationCount() - allocations_before;
  EXPECT_EQ(allocations, 0u);
  Drain();
  statuses_.clear();
  while (statuses_.empty()) {  // a status with the statistics up to now
    loop.Step();
    Drain();
  }
  ASSERT_FALSE(statuses_.empty());
  const HeadingPublishStatistics& stats = statuses_.back().heading_publish;
  EXPECT_EQ(stats.published + stats.errors, 2u * control_.samples.load())
      << "heading_t and raw_t per sample";
  EXPECT_GT(control_.samples.load(), 0u);
  EXPECT_GT(stats.published, 0u);
  EXPECT_GT(stats.latency_max_us, 0.0);
}
#endif

TEST_F(RealtimeLoopTest, RunPacesOnTheTimerAndStops) {
  SimSensorConfig sim_config;
  SimSource sim(sim_config);
  ASSERT_TRUE(Opens(&sim));
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  LoopSettings settings;
  settings.rate_hz = 200.0;
  settings.status_rate_hz = 10.0;
  RealtimeLoop loop(settings, &sim, calibrator.get(), &outputs_, &control_);
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    while (!done.load()) {
      Drain();
      usleep(1000);
    }
  });
  std::thread runner([&] { loop.Run(); });
  usleep(500'000);
  control_.stop = true;
  runner.join();
  done = true;
  consumer.join();
  Drain();
  EXPECT_GT(control_.samples.load(), 10u);
  EXPECT_EQ(headings_.size(), control_.samples.load());
  EXPECT_GT(loop.jitter_since_start().total(), 10u) << "every wake-up is recorded";
  ASSERT_FALSE(statuses_.empty());
  EXPECT_GT(statuses_.back().samples, 0u);
  EXPECT_GT(loop.mean_update_ns(), 0.0) << "AddSample cost is measured";
}

}  // namespace
}  // namespace compassd
