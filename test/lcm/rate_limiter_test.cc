#include "lcm/rate_limiter.h"

#include <cmath>
#include <cstdint>

#include <gtest/gtest.h>

namespace compassd {
namespace {

// Counts admitted messages of a stream at input_hz during duration_s, and
// checks that no two admitted messages are closer than 0.9 periods (the
// schedule's early tolerance is a tenth of a period).
int CountAdmitted(double limit_hz, double input_hz, double duration_s, int64_t start_us = 0,
                  double jitter_us = 0.0) {
  RateLimiter limiter(limit_hz);
  int admitted = 0;
  int64_t last_admitted = INT64_MIN;
  const int n = static_cast<int>(std::llround(duration_s * input_hz));
  for (int i = 0; i < n; ++i) {
    const double wobble = jitter_us * ((i % 2) ? 1.0 : -1.0);
    const auto t = start_us + static_cast<int64_t>(std::llround(i * 1e6 / input_hz + wobble));
    if (limiter.Admit(t)) {
      ++admitted;
      if (last_admitted != INT64_MIN && limit_hz > 0 && std::isfinite(limit_hz)) {
        EXPECT_GE(static_cast<double>(t - last_admitted), 0.9e6 / limit_hz - 2 * jitter_us)
            << "at " << t;
      }
      last_admitted = t;
    }
  }
  return admitted;
}

TEST(RateLimiter, ZeroRateAdmitsEverything) {
  EXPECT_EQ(CountAdmitted(0.0, 100.0, 10.0), 1000);
}

TEST(RateLimiter, NegativeOrNonFiniteRateMeansUnlimited) {
  EXPECT_EQ(CountAdmitted(-5.0, 100.0, 1.0), 100);
  EXPECT_EQ(CountAdmitted(std::nan(""), 100.0, 1.0), 100);
}

TEST(RateLimiter, DividesAnIntegerMultiple) {
  // 10 s of input hold 10·rate periods; the schedule's phase may add one.
  EXPECT_NEAR(CountAdmitted(10.0, 100.0, 10.0), 100, 1);
  EXPECT_NEAR(CountAdmitted(1.0, 100.0, 10.0), 10, 1);
}

TEST(RateLimiter, KeepsTheAverageForANonMultipleInputRate) {
  // The BROAD recordings run at 95.24 Hz: 10 Hz must stay 10 Hz, not 9.5.
  const int admitted = CountAdmitted(10.0, 95.24, 60.0);
  EXPECT_NEAR(admitted, 600, 1);
}

TEST(RateLimiter, LetsAJitteryProducerAtTheSameRateThrough) {
  // A 1 Hz status producer whose timestamps wobble by ±5 ms must not lose
  // every other message to a 1 Hz limit.
  EXPECT_EQ(CountAdmitted(1.0, 1.0, 30.0, 1000000, 5000.0), 30);
}

TEST(RateLimiter, SlowerInputPassesUnchanged) {
  EXPECT_EQ(CountAdmitted(10.0, 2.0, 10.0), 20);
}

TEST(RateLimiter, NoBurstAfterAGap) {
  RateLimiter limiter(10.0);
  EXPECT_TRUE(limiter.Admit(0));
  EXPECT_FALSE(limiter.Admit(50000));
  // 5 s of silence, then 100 Hz again: one message per 100 ms, no catch-up.
  int admitted = 0;
  for (int i = 0; i < 100; ++i) admitted += limiter.Admit(5000000 + i * 10000) ? 1 : 0;
  EXPECT_NEAR(admitted, 10, 1);
}

TEST(RateLimiter, TimeGoingBackwardsRestarts) {
  RateLimiter limiter(1.0);
  EXPECT_TRUE(limiter.Admit(10000000));
  EXPECT_FALSE(limiter.Admit(10500000));
  EXPECT_TRUE(limiter.Admit(0));  // replay looped
  EXPECT_FALSE(limiter.Admit(500000));
  EXPECT_TRUE(limiter.Admit(1000000));
}

}  // namespace
}  // namespace compassd
