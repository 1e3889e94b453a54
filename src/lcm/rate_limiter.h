// compassd — per-channel publish rate limiting.
//
// The realtime loop hands over one heading record per sample (100 Hz) and
// calibration/status snapshots at roughly their configured rates; each LCM
// channel has its own maximum rate ([lcm] heading_rate_hz, ...). A
// RateLimiter decides, from the message's own time stamp (µs), whether a
// message goes out:
//
//   * rate_hz == 0: every message passes.
//   * Otherwise a schedule of due times t_k = t_0 + k·T (T = 1/rate_hz) is
//     kept; a message passes if its time is not earlier than the next due
//     time minus a tolerance of T/10, and the due time then advances by T.
//     Advancing the schedule (rather than restarting it at the message's
//     time) keeps the average rate at rate_hz even when the input rate is not
//     a multiple of it (95.24 Hz samples → 10.00 Hz, not 9.5 or 10.6), and
//     the tolerance lets an upstream producer that already runs at rate_hz
//     through with its jitter instead of dropping every other message.
//   * If the input falls more than one period behind the schedule (a gap,
//     a pause), the schedule restarts at the next message: no burst.
//   * Time going backwards (a replay restarting at its beginning) restarts
//     the schedule.
//
// Using message time, not the wall clock, makes the limiter deterministic
// (testable, and correct for fast replays). Allocation-free, noexcept; one
// thread.
#ifndef COMPASSD_LCM_RATE_LIMITER_H_
#define COMPASSD_LCM_RATE_LIMITER_H_

#include <cstdint>

namespace compassd {

class RateLimiter {
 public:
  // rate_hz: maximum average rate, Hz; 0 = unlimited. Negative or non-finite
  // values are treated as 0 (the config loader rejects them earlier).
  explicit RateLimiter(double rate_hz = 0.0) noexcept;

  // True if a message stamped utime (µs) should be published now.
  bool Admit(int64_t utime) noexcept;

  void Restart() noexcept { started_ = false; }
  int64_t period_us() const noexcept { return period_us_; }

 private:
  int64_t period_us_ = 0;
  int64_t tolerance_us_ = 0;
  int64_t next_due_us_ = 0;
  int64_t last_utime_ = 0;
  bool started_ = false;
};

}  // namespace compassd

#endif  // COMPASSD_LCM_RATE_LIMITER_H_
