// HandheldSimulator::Next() runs in the daemon's realtime loop: it must not
// allocate. This binary counts every global operator new.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "sim/handheld_simulator.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// The replacements below are a matched malloc/free pair; GCC (with
// -fsanitize) cannot see that through gtest's inlined factories and warns.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace compassd {
namespace {

TEST(HandheldAllocationTest, NextNeverAllocates) {
  HandheldOptions handheld;
  handheld.magnets_per_minute = 6;  // exercise magnet scheduling too
  HandheldSimulator sim(SimDeviceOptions{}, handheld);
  SimSample sample;
  const long before = g_allocations.load();
  double checksum = 0;
  for (int i = 0; i < 100 * 600; ++i) {  // ten minutes: many moves and magnets
    sim.Next(&sample);
    checksum += sample.imu.mag_device_uT.x();
  }
  sim.Reset();
  sim.Next(&sample);
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_TRUE(std::isfinite(checksum));
}

}  // namespace
}  // namespace compassd
