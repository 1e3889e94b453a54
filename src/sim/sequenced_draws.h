// compassd — random vectors drawn in one fixed order on every target.
//
// C++ leaves the order in which a call's arguments are evaluated
// unspecified, so `Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal())`
// draws its components in an order the compiler picks per target: GCC
// evaluates them right to left on x86-64 (z gets the first draw) and left
// to right on aarch64 and armhf (x gets it). The same seed then gave a
// different magnet direction, hand drift and hard-iron offset on ARM, and
// every simulated figure after the first such draw differed from x86-64's
// (found by the arm64 run of HandheldCalibrationTest and compass-bench's
// paper table under QEMU, .ci/cross-test). Statements are sequenced, so the
// draws here are one statement each.
//
// The order is z, y, x, the one x86-64 builds always used: the seeds'
// streams, and every figure documented from them, stay what they were.
// A braced initializer (`Eigen::Vector3d{a(), b(), c()}`) would be sequenced
// too, but left to right, i.e. the ARM order, and it looks too much like the
// unsequenced form to be a safe rule.
//
// `draw` is any callable returning double (SimRandom::Normal wrapped in a
// lambda, or a std:: distribution bound to its engine). No allocation.
#ifndef COMPASSD_SIM_SEQUENCED_DRAWS_H_
#define COMPASSD_SIM_SEQUENCED_DRAWS_H_

#include <Eigen/Core>

namespace compassd {

template <typename Draw>
Eigen::Vector3d DrawVector3(Draw&& draw) {
  const double z = draw();
  const double y = draw();
  const double x = draw();
  return Eigen::Vector3d(x, y, z);
}

}  // namespace compassd

#endif  // COMPASSD_SIM_SEQUENCED_DRAWS_H_
