#include "lcm/rate_limiter.h"

#include <cmath>

namespace compassd {

RateLimiter::RateLimiter(double rate_hz) noexcept {
  if (std::isfinite(rate_hz) && rate_hz > 0.0) {
    period_us_ = static_cast<int64_t>(std::llround(1e6 / rate_hz));
    if (period_us_ < 1) period_us_ = 1;
    tolerance_us_ = period_us_ / 10;
  }
}

bool RateLimiter::Admit(int64_t utime) noexcept {
  if (period_us_ == 0) return true;
  if (!started_ || utime < last_utime_ || utime > next_due_us_ + period_us_) {
    // First message, time went backwards, or more than a period behind the
    // schedule: start a fresh schedule at this message.
    started_ = true;
    last_utime_ = utime;
    next_due_us_ = utime + period_us_;
    return true;
  }
  last_utime_ = utime;
  if (utime < next_due_us_ - tolerance_us_) return false;
  next_due_us_ += period_us_;
  return true;
}

}  // namespace compassd
