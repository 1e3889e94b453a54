#include "daemon/spsc_queue.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

#include "daemon/latency_histogram.h"

namespace compassd {
namespace {

TEST(SpscQueueTest, FifoOrderAndCapacity) {
  SpscQueue<int, 4> queue;
  EXPECT_TRUE(queue.empty());
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(queue.TryPush(i));
  EXPECT_FALSE(queue.TryPush(99)) << "a full queue must refuse, not overwrite";
  EXPECT_EQ(queue.size(), 4u);
  int value = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(queue.TryPop(&value));
    EXPECT_EQ(value, i);
  }
  EXPECT_FALSE(queue.TryPop(&value));
  EXPECT_EQ(value, 3) << "a failed pop leaves the output untouched";
}

TEST(SpscQueueTest, WrapsAroundManyTimes) {
  SpscQueue<uint64_t, 8> queue;
  uint64_t next_pop = 0;
  for (uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(queue.TryPush(i));
    if (i % 3 != 0) {
      uint64_t v = 0;
      ASSERT_TRUE(queue.TryPop(&v));
      EXPECT_EQ(v, next_pop++);
    }
    while (queue.size() > 6) {
      uint64_t v = 0;
      ASSERT_TRUE(queue.TryPop(&v));
      EXPECT_EQ(v, next_pop++);
    }
  }
}

// Two threads, a small ring (so it is full and empty all the time): every
// value arrives exactly once, in order — no loss, no duplicate.
TEST(SpscQueueTest, TwoThreadStressNoLossNoDuplicate) {
  struct Item {
    uint64_t sequence;
    uint64_t check;  // a torn copy would break sequence ^ check == key
  };
  constexpr uint64_t kItems = 300'000;
  constexpr uint64_t kKey = 0x9e3779b97f4a7c15ull;
  SpscQueue<Item, 16> queue;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kItems;) {
      if (queue.TryPush(Item{i, i ^ kKey})) ++i;
    }
  });
  std::vector<uint8_t> seen(kItems, 0);
  uint64_t expected = 0;
  uint64_t out_of_order = 0, torn = 0, duplicates = 0;
  while (expected < kItems) {
    Item item{};
    if (!queue.TryPop(&item)) continue;
    if ((item.sequence ^ item.check) != kKey) ++torn;
    if (item.sequence >= kItems) {
      ++torn;
      continue;
    }
    if (seen[item.sequence]++) ++duplicates;
    if (item.sequence != expected) ++out_of_order;
    expected = item.sequence + 1;
  }
  producer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(duplicates, 0u);
  EXPECT_EQ(out_of_order, 0u);
  uint64_t missing = 0;
  for (uint8_t s : seen) missing += s == 0;
  EXPECT_EQ(missing, 0u);
  Item extra{};
  EXPECT_FALSE(queue.TryPop(&extra));
}

TEST(LatencyHistogramTest, PercentilesAreBucketUpperEdges) {
  LatencyHistogram h;
  EXPECT_EQ(h.Percentile(0.99), 0.0);
  for (int i = 0; i < 99; ++i) h.Record(5);
  h.Record(2500);
  EXPECT_EQ(h.total(), 100u);
  EXPECT_EQ(h.Percentile(0.5), 6.0);    // bucket [5, 6)
  EXPECT_EQ(h.Percentile(0.99), 6.0);
  EXPECT_EQ(h.Percentile(1.0), 2600.0);  // bucket [2500, 2600)
  EXPECT_EQ(h.max_us(), 2500);
  h.Record(5'000'000);
  EXPECT_EQ(h.Percentile(1.0), 5'000'000.0) << "overflow bucket reports the max";
  h.Clear();
  EXPECT_EQ(h.total(), 0u);
}

TEST(LatencyHistogramTest, BucketsAreContiguous) {
  int previous = -1;
  for (int64_t us = 0; us < 120'000; ++us) {
    const int b = LatencyHistogram::BucketOf(us);
    ASSERT_TRUE(b == previous || b == previous + 1) << us;
    ASSERT_LT(us, LatencyHistogram::UpperEdge(b) + (b == LatencyHistogram::kBuckets - 1 ? us : 0));
    previous = b;
  }
  EXPECT_EQ(previous, LatencyHistogram::kBuckets - 1);
}

}  // namespace
}  // namespace compassd
