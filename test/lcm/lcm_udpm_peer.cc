// lcm_udpm_peer — a stand-in daemon for the LCM transport tests and the
// publish-latency benchmark of the thread hand-off (the path the daemon takes
// for transports other than udpm:// and with --watch; over udpm:// the daemon
// publishes from its loop instead: test/bench/daemon_footprint.py --url udpm
// measures that). It reproduces the hand-off exactly:
//
//   producer thread ("loop")  every 1/rate s (absolute-deadline
//                             clock_nanosleep): fills a HeadingRecord with
//                             known values, stamps read_monotonic_us
//                             (CLOCK_MONOTONIC), pushes it into an SpscQueue
//                             and wakes the consumer (atomic notify), like
//                             daemon/realtime_loop.cc;
//   consumer thread           pops and calls LcmPublisher::Publish — which
//                             measures queue → lcm_publish() return latency;
//   command listener          a real CommandListener on the command channel.
//
// Status at 2 Hz, calibration at 1 Hz. Heading i (i = 0 .. count-1) is
//   utime = 1'000'000 + i·10'000 µs, magnetic = (7·i) mod 360 deg,
//   true = magnetic + 2.5 (mod 360), pitch = (i mod 61) − 30, roll = −pitch/2,
//   mag_cal_device_uT = (i mod 50, −20, 40), confidence = (i mod 101)/100,
//   quality good, calibration state (i / 100) mod 4, disturbed = i mod 7 == 0
// so a client can check every field of every message it receives.
// Calibration: offset (152, −87, 231) µT, field 48 µT, calibrated, and a
// learnt soft iron (KnownSoftIron below: W rows (1.0625, 0.015625, 0),
// (0.015625, 0.9375, 0.0078125), (0, 0.0078125, 1), coverage 0.4375,
// deviation 0.09375, 7 fits, 2 adopted, 1 fallback, 123456 ns of fits).
//
// At the end one JSON line on stdout: published counts, commands and the
// latency histogram (p50, p90, p99, p99.9, max, µs). Usage:
//   lcm_udpm_peer --url URL [--count N] [--rate HZ] [--linger S] [--fifo PRIO]
//   lcm_udpm_peer --fingerprints 1     (prints the C++ type fingerprints)
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "compassd/command_t.hpp"
#include "daemon/spsc_queue.h"
#include "daemon/telemetry.h"
#include "lcm/command_listener.h"
#include "lcm/lcm_publisher.h"

namespace compassd {
namespace {

SoftIronStatus KnownSoftIron() {
  SoftIronStatus s;
  s.source = SoftIronSource::kLearnt;
  s.correction << 1.0625, 0.015625, 0.0, 0.015625, 0.9375, 0.0078125, 0.0, 0.0078125, 1.0;
  s.coverage = 0.4375;
  s.deviation = 0.09375;
  s.fits = 7;
  s.adoptions = 2;
  s.fallbacks = 1;
  s.fit_cpu_ns = 123456.0;
  return s;
}

HeadingRecord KnownHeading(int i) {
  HeadingRecord r;
  r.utime = 1000000 + static_cast<int64_t>(i) * 10000;
  r.raw.utime = r.utime;
  r.heading.quality = HeadingQuality::kGood;
  r.heading.magnetic_heading_deg = std::fmod(7.0 * i, 360.0);
  r.heading.true_heading_deg = std::fmod(7.0 * i + 2.5, 360.0);
  r.heading.pitch_deg = static_cast<double>(i % 61) - 30.0;
  r.heading.roll_deg = -r.heading.pitch_deg / 2.0;
  r.heading.inclination_deg = 60.0;
  r.mag_cal_device_uT = Eigen::Vector3d(i % 50, -20.0, 40.0);
  r.calibration_state = static_cast<CalibrationState>((i / 100) % 4);
  r.disturbed = i % 7 == 0;
  r.sensor_ok = true;
  r.confidence = (i % 101) / 100.0;
  return r;
}

int Run(int argc, char** argv) {
  LcmConfig config;
  int count = 500;
  double rate_hz = 100.0;
  double linger_s = 1.0;
  int fifo_priority = 0;  // SCHED_FIFO for both threads (like [realtime]); 0 = off
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--url") config.url = argv[i + 1];
    else if (key == "--count") count = std::atoi(argv[i + 1]);
    else if (key == "--rate") rate_hz = std::atof(argv[i + 1]);
    else if (key == "--linger") linger_s = std::atof(argv[i + 1]);
    else if (key == "--fifo") fifo_priority = std::atoi(argv[i + 1]);
    else if (key == "--fingerprints") {  // the C++ side of the fingerprint check
      std::printf("heading_t 0x%016llx\ncalibration_t 0x%016llx\nstatus_t 0x%016llx\n"
                  "raw_t 0x%016llx\ncommand_t 0x%016llx\n",
                  static_cast<unsigned long long>(heading_t::getHash()),
                  static_cast<unsigned long long>(calibration_t::getHash()),
                  static_cast<unsigned long long>(status_t::getHash()),
                  static_cast<unsigned long long>(raw_t::getHash()),
                  static_cast<unsigned long long>(command_t::getHash()));
      return 0;
    }
    else {
      std::fprintf(stderr, "lcm_udpm_peer: unknown option %s\n", key.c_str());
      return 64;
    }
  }
  config.heading_rate_hz = 0.0;  // every sample
  config.status_rate_hz = 2.0;
  config.calibration_rate_hz = 1.0;

  CommandListener commands(config.url, config.command_channel,
                           [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
  commands.Start();
  LcmPublisher publisher(config, "peer-1.0", [](const std::string& line) {
    std::fprintf(stderr, "%s\n", line.c_str());
  });
  publisher.AttachCommandListener(&commands);

  SpscQueue<HeadingRecord, 512> queue;
  std::atomic<uint32_t> wake{0};
  std::atomic<bool> done{false};
  uint64_t dropped = 0;

  auto make_realtime = [&](int priority) {
    if (priority <= 0) return;
    sched_param param{};
    param.sched_priority = priority;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) != 0) {
      std::fprintf(stderr, "lcm_udpm_peer: SCHED_FIFO %d refused\n", priority);
    }
  };
  make_realtime(fifo_priority > 1 ? fifo_priority - 1 : fifo_priority);  // consumer (this thread)
  std::thread producer([&] {
    make_realtime(fifo_priority);
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    const long period_ns = static_cast<long>(1e9 / rate_hz);
    for (int i = 0; i < count; ++i) {
      next.tv_nsec += period_ns;
      while (next.tv_nsec >= 1000000000L) {
        next.tv_nsec -= 1000000000L;
        ++next.tv_sec;
      }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
      HeadingRecord r = KnownHeading(i);
      r.read_monotonic_us = LcmPublisher::MonotonicNowUs();
      if (!queue.TryPush(r)) ++dropped;
      wake.fetch_add(1, std::memory_order_release);
      wake.notify_one();
    }
    done = true;
    wake.fetch_add(1, std::memory_order_release);
    wake.notify_one();
  });

  const int64_t start_us = LcmPublisher::MonotonicNowUs();
  uint64_t headings = 0;
  int64_t last_utime = 0;
  for (;;) {
    const uint32_t seen = wake.load(std::memory_order_acquire);
    HeadingRecord r;
    while (queue.TryPop(&r)) {
      headings += publisher.Publish(r) ? 1 : 0;
      last_utime = r.utime;
      CalibrationRecord c;
      c.utime = r.utime;
      c.estimate.offset_uT = Eigen::Vector3d(152.0, -87.0, 231.0);
      c.estimate.field_uT = 48.0;
      c.estimate.state = CalibrationState::kCalibrated;
      c.soft_iron = KnownSoftIron();
      c.estimate.soft_iron_correction = c.soft_iron.correction;
      publisher.Publish(c);
      StatusRecord s;
      s.utime = r.utime;
      s.loop_rate_hz = rate_hz;
      s.samples = headings;
      s.sensor_ok = true;
      s.uptime_s = 1e-6 * static_cast<double>(LcmPublisher::MonotonicNowUs() - start_us);
      publisher.Publish(s);
    }
    if (done.load() && queue.empty()) break;
    wake.wait(seen, std::memory_order_acquire);
  }
  producer.join();
  // Keep answering status (with the command echo) for a while.
  const int64_t linger_end = LcmPublisher::MonotonicNowUs() + static_cast<int64_t>(linger_s * 1e6);
  while (LcmPublisher::MonotonicNowUs() < linger_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    last_utime += 100000;
    StatusRecord s;
    s.utime = last_utime;
    s.loop_rate_hz = rate_hz;
    s.samples = headings;
    s.sensor_ok = true;
    publisher.Publish(s);
  }
  commands.Stop();
  const LatencyHistogram& h = publisher.publish_latency();
  std::printf(
      "{\"headings\":%llu,\"dropped\":%llu,\"published\":%llu,\"publish_errors\":%llu,"
      "\"commands_accepted\":%llu,\"commands_rejected\":%llu,\"last_nonce\":%lld,"
      "\"latency_samples\":%llu,\"latency_p50_us\":%.0f,\"latency_p90_us\":%.0f,"
      "\"latency_p99_us\":%.0f,\"latency_p999_us\":%.0f,\"latency_max_us\":%lld,"
      "\"queue_wait_p50_us\":%.0f,\"queue_wait_p99_us\":%.0f,\"send_p50_us\":%.0f,"
      "\"send_p99_us\":%.0f}\n",
      static_cast<unsigned long long>(headings), static_cast<unsigned long long>(dropped),
      static_cast<unsigned long long>(publisher.published_messages()),
      static_cast<unsigned long long>(publisher.publish_errors()),
      static_cast<unsigned long long>(commands.accepted()),
      static_cast<unsigned long long>(commands.rejected()),
      static_cast<long long>(commands.last_nonce()),
      static_cast<unsigned long long>(h.total()), h.Percentile(0.5), h.Percentile(0.9),
      h.Percentile(0.99), h.Percentile(0.999), static_cast<long long>(h.max_us()),
      publisher.queue_wait_latency().Percentile(0.5), publisher.queue_wait_latency().Percentile(0.99),
      publisher.send_latency().Percentile(0.5), publisher.send_latency().Percentile(0.99));
  return 0;
}

}  // namespace
}  // namespace compassd

int main(int argc, char** argv) {
  try {
    return compassd::Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcm_udpm_peer: %s\n", e.what());
    return 69;
  }
}
