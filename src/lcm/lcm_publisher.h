// compassd — the LCM publisher: telemetry records in, LCM messages out.
//
// The daemon's publisher thread (not the realtime loop) pops records from the
// loop's queue (daemon/telemetry.h) and calls Publish() for each. Per record:
//   1. the channel's RateLimiter ([lcm] *_rate_hz, on the record's utime)
//      decides whether it goes out; a dropped record costs nothing more;
//   2. the record is converted (lcm/lcm_messages.h) and encoded into a buffer
//      owned by the publisher (allocated once; grown only by status_t's
//      version string);
//   3. lcm_publish() sends it; a failure is counted (publish_errors) and
//      logged rate-limited, never thrown: a missing network must not stop
//      the daemon.
//
// Sample-to-publish latency. HeadingRecord::read_monotonic_us is the
// CLOCK_MONOTONIC time (µs) at which the loop queued the record; right after
// lcm_publish() returns the publisher reads CLOCK_MONOTONIC again and records
// the difference in a LatencyHistogram (daemon/latency_histogram.h: 1 µs
// buckets below 100 µs, 10 µs to 1 ms). Its p99 and max since start go out
// in every status_t (publish_latency_p99_us, publish_latency_max_us) and are
// available from publish_latency(). The target is p99 <= 200 µs at 100 Hz.
// Records with read_monotonic_us == 0 are not measured.
//
// Construction (at start-up, outside the loop) opens the URL and validates
// the channel names: it throws std::runtime_error naming the URL and the fix
// (see lcm/lcm_handle.h). Not thread-safe: one thread calls Publish*().
//
// Realtime use (MakeRealtime): a publisher for the loop's headings only, on
// its own udpm:// handle whose send socket is non-blocking. Publish of a
// HeadingRecord and PublishRaw() then never block, allocate (the buffer is
// sized at construction for the largest heading/raw message), throw or log:
// a failed send is only counted. The daemon publishes calibration and status
// through a second, ordinary publisher on its publisher thread, and passes
// the realtime one's statistics along in StatusRecord.
#ifndef COMPASSD_LCM_LCM_PUBLISHER_H_
#define COMPASSD_LCM_LCM_PUBLISHER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "compassd/imu_sample.h"
#include "config/config.h"
#include "daemon/latency_histogram.h"
#include "daemon/telemetry.h"
#include "lcm/command_listener.h"
#include "lcm/lcm_handle.h"
#include "lcm/lcm_messages.h"
#include "lcm/rate_limiter.h"

namespace compassd {

class LcmPublisher {
 public:
  using Logger = std::function<void(const std::string&)>;

  // config: the [lcm] table (url, channels, rates, raw_enabled). version goes
  // into status_t.version. logger: publish errors; default stderr.
  explicit LcmPublisher(const LcmConfig& config, std::string version = DefaultVersion(),
                        Logger logger = {});

  // See the header comment. Returns nullptr and explains in *why_not when
  // the URL's transport cannot publish without blocking (not udpm://).
  // Throws like the constructor when the URL cannot be opened at all.
  static std::unique_ptr<LcmPublisher> MakeRealtime(const LcmConfig& config,
                                                    std::string* why_not);
  LcmPublisher(const LcmPublisher&) = delete;
  LcmPublisher& operator=(const LcmPublisher&) = delete;

  // Each returns true if the message was published, false if the rate
  // limiter held it back or lcm_publish failed (see publish_errors()).
  bool Publish(const HeadingRecord& record);
  bool Publish(const CalibrationRecord& record);
  bool Publish(const StatusRecord& record);
  // No-op (false) unless config.raw_enabled.
  bool PublishRaw(const ImuSample& sample);

  // Command counters to echo in status_t (accepted, rejected, last nonce:
  // how `compassctl reset` knows its command arrived). Without an attached
  // listener, the counters of all CommandListeners of this process are used
  // (ProcessCommandStatistics), so the daemon need not wire them. listener
  // may be null; it must outlive the publisher.
  void AttachCommandListener(const CommandListener* listener) { commands_ = listener; }

  const LatencyHistogram& publish_latency() const { return latency_; }
  // The same samples split in two (diagnosis: scheduling or network stack?):
  // queue wait = queued → Publish() entered; send = Publish() entered →
  // lcm_publish() returned (conversion, encoding, the kernel's sendmsg,
  // which on loopback also delivers to every local subscriber).
  const LatencyHistogram& queue_wait_latency() const { return queue_wait_; }
  const LatencyHistogram& send_latency() const { return send_; }
  uint64_t published_messages() const { return published_; }
  uint64_t publish_errors() const { return errors_; }
  // Continue the message and error counts of a publisher this one replaces
  // (the daemon rebuilds its publishers on a reload; status_t counts them
  // since the process started). Latency percentiles start afresh.
  void ContinueCounts(const HeadingPublishStatistics& previous) noexcept {
    published_ += previous.published;
    errors_ += previous.errors;
    raw_sequence_ += previous.raw_sequence;
  }
  const LcmConfig& config() const { return config_; }
  // The numbers a status_t carries besides the StatusRecord.
  PublisherStatistics statistics() const;
  // Only this publisher's latency and counts (no command counters):
  // allocation-free, what the realtime heading sink reports.
  HeadingPublishStatistics publish_statistics() const noexcept;

  static std::string DefaultVersion();
  // CLOCK_MONOTONIC in µs (the time base of read_monotonic_us).
  static int64_t MonotonicNowUs() noexcept;

 private:
  LcmPublisher(const LcmConfig& config, LcmHandle handle, std::string version, Logger logger,
               bool realtime);

  template <typename Message>
  bool Send(const std::string& channel, const Message& message);
  void LogFailure(const std::string& channel);

  LcmConfig config_;
  std::string version_;
  Logger logger_;
  LcmHandle lcm_;
  RateLimiter heading_limit_;
  RateLimiter calibration_limit_;
  RateLimiter status_limit_;
  std::vector<uint8_t> buffer_;
  LatencyHistogram latency_;
  LatencyHistogram queue_wait_;
  LatencyHistogram send_;
  uint64_t published_ = 0;
  uint64_t errors_ = 0;
  uint64_t raw_sequence_ = 0;  // raw_t.sequence of the next PublishRaw()
  bool realtime_ = false;  // never grows buffer_, never logs (MakeRealtime)
  const CommandListener* commands_ = nullptr;
};

}  // namespace compassd

#endif  // COMPASSD_LCM_LCM_PUBLISHER_H_
