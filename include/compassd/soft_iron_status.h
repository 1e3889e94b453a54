// compassd — what a subscriber needs to know about the soft-iron correction
// in use: where W comes from, how much of the sphere of directions the
// stage has seen, how far W is from the identity, and its fit counters.
//
// The daemon publishes this in calibration_t (soft_iron_* fields), prints it
// in `compassd --watch` and `compassctl status`, and compass-replay writes it
// per row. It is read from whichever calibrator runs, through
// SoftIronStatusOf(): the soft-iron stage (compassd/soft_iron_calibrator.h)
// and the buffered ellipsoid calibrator (compassd/buffered_ellipsoid_calibrator.h)
// report theirs; any other calibrator (a sphere) reports kOff.
//
// Sources (values are stable: calibration_t.SOFT_IRON_*):
//   kOff       no stage: W = I, nothing learnt.
//   kIdentity  the stage learns, but no W is adopted (not yet, or it fell
//              back to the sphere): W = I.
//   kLearnt    W was learnt from the motion (or restored from the state
//              file, where a learnt W is saved with the offset).
//   kKnown     W was configured ([calibration.soft_iron] correction with
//              use_known_correction) and is used as given.
//
// deviation = ‖W/∛det W − I‖_F (SoftIronDeviation): 0 for the identity, and
// about the relative size of the axis scalings and couplings otherwise
// (0.01 ≈ 1 %).
#ifndef COMPASSD_SOFT_IRON_STATUS_H_
#define COMPASSD_SOFT_IRON_STATUS_H_

#include <cstdint>
#include <string_view>

#include <Eigen/Core>

#include "compassd/calibrator.h"

namespace compassd {

enum class SoftIronSource : uint8_t {
  kOff = 0,
  kIdentity = 1,
  kLearnt = 2,
  kKnown = 3,
};

// "off", "identity", "learnt", "known".
std::string_view ToString(SoftIronSource source);

struct SoftIronStatus {
  SoftIronSource source = SoftIronSource::kOff;
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();  // W, det 1
  double coverage = 0.0;      // fraction of direction bins holding samples, [0, 1]
  double deviation = 0.0;     // ‖W/∛det W − I‖_F, unitless
  uint64_t fits = 0;          // ellipsoid fits run since start/reset
  uint64_t adoptions = 0;     // fits adopted as W
  uint64_t fallbacks = 0;     // learnt W dropped for the identity
  double fit_cpu_ns = 0.0;    // CPU time of all ellipsoid fits, ns
  // Fits applied later than their fixed sample count (the daemon's fit
  // thread was late; SoftIronCalibrator::soft_iron_late_fits()); 0 inline.
  uint64_t late_fits = 0;
};

// The soft-iron status of whatever calibrator runs (kOff for a sphere
// calibrator). noexcept, no allocation: called by the realtime loop at the
// calibration publish rate.
SoftIronStatus SoftIronStatusOf(const Calibrator& calibrator) noexcept;

}  // namespace compassd

#endif  // COMPASSD_SOFT_IRON_STATUS_H_
