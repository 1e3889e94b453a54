// HandheldSimulator::Next() runs in the daemon's realtime loop: it must not
// allocate. test/counting_allocator.h counts every global operator new.
#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>

#include "counting_allocator.h"
#include "sim/handheld_simulator.h"

namespace compassd {
namespace {

TEST(HandheldAllocationTest, NextNeverAllocates) {
  HandheldOptions handheld;
  handheld.magnets_per_minute = 6;  // exercise magnet scheduling too
  HandheldSimulator sim(SimDeviceOptions{}, handheld);
  SimSample sample;
  const uint64_t before = testing::HeapAllocationCount();
  double checksum = 0;
  for (int i = 0; i < 100 * 600; ++i) {  // ten minutes: many moves and magnets
    sim.Next(&sample);
    checksum += sample.imu.mag_device_uT.x();
  }
  sim.Reset();
  sim.Next(&sample);
  const uint64_t after = testing::HeapAllocationCount();
  EXPECT_EQ(after - before, 0u);
  EXPECT_TRUE(std::isfinite(checksum));
}

}  // namespace
}  // namespace compassd
