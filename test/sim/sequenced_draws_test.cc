// The simulator's random vectors are drawn in one fixed order on every
// target (src/sim/sequenced_draws.h). Before, the components of a magnet's
// direction were a constructor's three Normal() arguments, which GCC
// evaluates right to left on x86-64 and left to right on ARM: seed 20's
// first magnet came from (0.063, -0.986, 0.157) on x86-64 and from
// (0.157, -0.986, 0.063) on arm64 and armhf, and the handheld calibration
// tests and compass-bench's paper table differed between the targets from
// that sample on. The cross builds run this test under QEMU (.ci/cross-test).
#include "sim/sequenced_draws.h"

#include <gtest/gtest.h>

#include "sim/handheld_simulator.h"

namespace compassd {
namespace {

TEST(SequencedDrawsTest, DrawsZThenYThenX) {
  double next = 0.0;
  const Eigen::Vector3d v = DrawVector3([&next] { return next += 1.0; });
  EXPECT_EQ(v, Eigen::Vector3d(3.0, 2.0, 1.0));
}

// The direction of seed 20's first passing magnet (2 a minute), recovered
// from the truth: the disturbance in the world frame is q · field_device −
// Earth's field. The expected values are x86-64's (the stream every figure
// was documented from). Normal() goes through libm's log, which differs from
// x86-64's in the last bit for a few arguments on armhf: 1e-9 is far above
// that and far below a swap of components.
TEST(SequencedDrawsTest, TheFirstMagnetOfSeed20IsTheSameOnEveryTarget) {
  SimDeviceOptions device;
  device.seed = 20;
  HandheldOptions handheld;
  handheld.magnets_per_minute = 2.0;
  HandheldSimulator sim(device, handheld);
  const SimSensorModel sensor(device);
  SimSample s;
  double first_disturbed_s = -1.0;
  Eigen::Vector3d direction_world = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2000; ++i) {
    sim.Next(&s);
    if (!s.truth.disturbed) continue;
    if (first_disturbed_s < 0.0) first_disturbed_s = s.time_s;
    if (s.time_s >= first_disturbed_s + 1.0) {  // the peak of the 2 s bump
      direction_world = (s.truth.q_world_device * s.truth.field_device_uT -
                         sensor.earth_field_world_uT()).normalized();
      break;
    }
  }
  ASSERT_GT(first_disturbed_s, 0.0) << "no magnet in the first 20 s";
  EXPECT_NEAR(first_disturbed_s, 6.07, 1e-9);
  const Eigen::Vector3d expected(0x1.00960ff519afap-4, -0x1.f8a79a862f7dcp-1,
                                 0x1.40f8d2310ed14p-3);
  EXPECT_LT((direction_world - expected).norm(), 1e-9)
      << "direction " << direction_world.transpose() << ", x86-64's " << expected.transpose();
}

}  // namespace
}  // namespace compassd
