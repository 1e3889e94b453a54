// compassd — fixed-size histogram of wake-up lateness (loop jitter).
//
// The realtime loop records, every cycle, how late it woke up relative to its
// absolute deadline (µs). Storage is a fixed array (no allocation, O(1)
// Record()): 1 µs buckets below 100 µs, 10 µs buckets up to 1 ms, 100 µs
// buckets up to 10 ms, 1 ms buckets up to 100 ms, one overflow bucket. A
// percentile is the upper edge of the bucket holding it, so it over-states
// the true value by at most one bucket width (1 µs .. 1 ms).
#ifndef COMPASSD_DAEMON_LATENCY_HISTOGRAM_H_
#define COMPASSD_DAEMON_LATENCY_HISTOGRAM_H_

#include <array>
#include <cstdint>

namespace compassd {

class LatencyHistogram {
 public:
  static constexpr int kBuckets = 100 + 90 + 90 + 90 + 1;

  void Record(int64_t value_us) noexcept {
    ++counts_[BucketOf(value_us)];
    ++total_;
    if (value_us > max_us_) max_us_ = value_us;
  }

  void Clear() noexcept {
    counts_.fill(0);
    total_ = 0;
    max_us_ = 0;
  }

  uint64_t total() const noexcept { return total_; }
  int64_t max_us() const noexcept { return max_us_; }

  // Upper edge (µs) of the bucket containing the q-quantile (q in [0, 1]);
  // 0 when empty. For the overflow bucket, the largest recorded value.
  double Percentile(double q) const noexcept {
    if (total_ == 0) return 0.0;
    const double rank = q * static_cast<double>(total_);
    uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += counts_[static_cast<unsigned>(i)];
      if (static_cast<double>(seen) >= rank && seen > 0) {
        if (i == kBuckets - 1) return static_cast<double>(max_us_);
        return static_cast<double>(UpperEdge(i));
      }
    }
    return static_cast<double>(max_us_);
  }

  static int BucketOf(int64_t us) noexcept {
    if (us < 0) us = 0;
    if (us < 100) return static_cast<int>(us);
    if (us < 1000) return 100 + static_cast<int>((us - 100) / 10);
    if (us < 10000) return 190 + static_cast<int>((us - 1000) / 100);
    if (us < 100000) return 280 + static_cast<int>((us - 10000) / 1000);
    return kBuckets - 1;
  }
  static int64_t UpperEdge(int bucket) noexcept {
    if (bucket < 100) return bucket + 1;
    if (bucket < 190) return 100 + (bucket - 100 + 1) * 10;
    if (bucket < 280) return 1000 + (bucket - 190 + 1) * 100;
    return 10000 + (bucket - 280 + 1) * 1000;
  }

 private:
  std::array<uint64_t, kBuckets> counts_{};
  uint64_t total_ = 0;
  int64_t max_us_ = 0;
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_LATENCY_HISTOGRAM_H_
