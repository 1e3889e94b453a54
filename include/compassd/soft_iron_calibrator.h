// compassd — the soft-iron stage: a full (ellipsoid) calibration around any
// hard-iron calibrator, adopted only when the motion supports it.
//
// STRUCTURE: THE SPHERE CALIBRATOR RUNS IN THE CORRECTED SPACE
// ------------------------------------------------------------
// With a soft-iron correction W (symmetric positive definite, det W = 1; see
// compassd/soft_iron_estimator.h for the model and the scale convention) the
// calibrated field is mag_cal = W (m − c). Since
//
//     |W (m − c)| = R   ⇔   |W m − W c| = R,
//
// the WHITENED samples v = W m lie on a sphere of radius R centred on
// c' = W c. This class therefore feeds the inner sphere calibrator (the RLS
// of compassd/rls_calibrator.h, or the buffered one) with v, and publishes
// c = W⁻¹ c', soft_iron_correction = W and the inner R. Everything the inner
// calibrator does — its novelty gate, disturbance gate, Huber weights,
// challenger (re-learning), noise-bias compensation, confidence — judges
// residuals |v − c'| − R = |W (m − c)| − R, i.e. in the corrected space,
// without a line of it changing; with W = I the stage is exactly the inner
// calibrator. (The vertical field check in front of the calibrator compares
// raw fields while the tilt holds; a fixed W does not change what it sees.)
//
// LEARNING W
// ----------
// Samples enter the SoftIronEstimator's direction bins once the inner
// estimate exists (not uncalibrated) and the sample is not disturbed:
// after adoption by the inner calibrator's own verdict (in the corrected
// space); before it by a gate relative to the field, | |v − c'| − R | ≤
// kPreAdoptionGate·R (0.2 R, 9.6 µT at 48 µT: an a = 0.15 ellipsoid departs
// from the sphere by ±0.15 R, and the sphere's gate would reject its own
// device). Each candidate waits kQuarantineS (0.5 s) in a ring: a
// disturbance's rising edge lies inside the gate and is dropped with the
// ring when the gate trips later. Every sample counts (no spacing rule: the
// bins' caps balance the directions). A re-learnt offset (relearn_count())
// clears the bins once W is adopted (samples of the old offset are not on
// the new ellipsoid); BEFORE adoption it does not: the sphere's challenger
// is then fooled by the ellipsoid itself (a = 0.15, compass-bench seeds 4
// and 16 lost their bins to it), and the moments do not depend on the
// offset. A fit that fails the residual test (a disturbance in the bins)
// clears them.
// Samples are binned by the direction of the corrected field W (m − c).
//
// Tried and not kept (compass-bench --scenario broad-softiron, and
// --scenario broad with the stage on): widening the inner sphere's 4 µT
// gate to this stage's pre-adoption gate (0.2 R) until the first shape
// verdict. On BROAD with an injected soft iron it cut the disturbed share
// from 0.28 / 3.33 / 0.24 / 0.26 / 1.03 / 4.29 % to 0.00 / 3.02 / 0.24 /
// 0.00 / 0.27 / 3.38 %, but it let BROAD 29's standing magnet into the
// inner estimate before the verdict (max error after 15 s 1.39 → 4.15 µT,
// per-sample heading 3.38° → 3.57°). Disarming the gate altogether until
// the verdict also removed the early lock on an arc of the ellipsoid (03
// at condition 1.30: 7.8 s into the motion on a 34 µT sphere 17 µT off),
// but a magnet before any verdict then pulled the inner estimate 30 µT off
// for good (test/sim/soft_iron_sim_test.cc, handheld seed 11).
//
// Every refit_interval_samples binned samples the ellipsoid is fitted to the
// bins, INLINE, on the sample that completes the interval: fixed-size 9×9
// and 10×10 algebra over the 96 bins' sums, allocation-free and noexcept
// (about 25 µs; soft_iron_fit_cpu_ns() totals it, calibrator_benchmark's
// BM_SoftIronAddSample reports it). Running it inline at fixed sample
// counts makes every result independent of thread timing: the daemon,
// compass-replay, compass-bench and the tests compute the same numbers run
// after run.
//
// ADOPTION, KEEPING, REFITTING, FALLING BACK
// ------------------------------------------
//   * A fit that passes every adoption test (coverage, conditioning,
//     significance, shape, residual; soft_iron_estimator.h) is adopted if W
//     is still the identity, or if it differs from the current W by more
//     than kSwapSigmas (3) times its own 1-σ (shape_sigma, per entry of W):
//     refits that agree within their noise do not disturb the inner
//     calibrator.
//   * Adopting W₁ re-expresses the inner estimate in the new space: its
//     offset becomes W₁ c (c, R from the fit, which is the better estimate
//     of both over the bins) and its covariance and state are kept
//     (Restore of a modified snapshot).
//   * A fit that fails coverage or conditioning changes nothing: a device
//     that rests or turns flat keeps its W (the bins keep the directions it
//     visited earlier).
//   * A fit with enough coverage and conditioning that the sphere explains
//     as well (the significance test fails) falls back to W = I: the soft
//     iron went away, or was never there.
//   * A re-learnt offset (after adoption) clears the bins; W is kept until
//     the refit over the new samples decides (adopt, or fall back).
//   * Reset() (compassctl reset) forgets a learnt W.
//   * A known W (use_known_correction) is used as given and never learnt.
//   * Snapshot() carries W; Restore() of a snapshot with W = I (every state
//     file written before the stage existed) restores the hard iron only.
//     A saved W restores as W with the stage on; with it off (the bare RLS
//     or buffered calibrator, or a W beyond max_condition) the offset is
//     restored and W dropped, and the daemon warns (persistence.cc).
//     A saved W belongs to the sensor and its mount matrix like the offset:
//     the daemon stores both in the same file for the same sensor identity.
//
// REALTIME CONTRACT
// -----------------
// AddSample() is noexcept and allocation-free; its cost is the inner
// calibrator's plus a 3×3 product and an O(1) bin insertion, and one fit per
// refit interval.
#ifndef COMPASSD_SOFT_IRON_CALIBRATOR_H_
#define COMPASSD_SOFT_IRON_CALIBRATOR_H_

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "compassd/soft_iron_estimator.h"

namespace compassd {

class SoftIronCalibrator final : public Calibrator {
 public:
  static constexpr double kQuarantineS = 0.5;
  static constexpr double kSwapSigmas = 3.0;
  static constexpr double kPreAdoptionGate = 0.2;

  // Takes ownership of `inner` (a sphere calibrator). field_min/max_uT: the
  // plausible field range (the inner calibrator's). Throws
  // std::invalid_argument with Validate()'s message if the options are
  // invalid (never called from the realtime loop).
  SoftIronCalibrator(std::unique_ptr<Calibrator> inner, const SoftIronOptions& options,
                     double field_min_uT, double field_max_uT);

  CalibratorMode mode() const noexcept override { return inner_->mode(); }
  SampleVerdict AddSample(double time_s, const Eigen::Vector3d& mag_device_uT) noexcept override;
  const CalibrationEstimate& estimate() const noexcept override { return estimate_; }
  void Reset() noexcept override;
  // The inner snapshot with offset c = W⁻¹ c' and W; its covariance is the
  // inner calibrator's, of the whitened problem.
  CalibrationSnapshot Snapshot() const noexcept override;
  bool Restore(const CalibrationSnapshot& snapshot, std::string* error) override;
  CalibratorCost cost() const noexcept override { return inner_->cost(); }
  uint64_t relearn_count() const noexcept override { return inner_->relearn_count(); }

  // Introspection (tests, bench, telemetry).
  const Calibrator& inner() const noexcept { return *inner_; }
  const SoftIronEstimator& estimator() const noexcept { return estimator_; }
  const SoftIronOptions& options() const noexcept { return options_; }
  const Eigen::Matrix3d& correction() const noexcept { return correction_; }
  const EllipsoidFitResult& last_fit() const noexcept { return last_fit_; }
  uint64_t soft_iron_fits() const noexcept { return fits_; }
  uint64_t soft_iron_adoptions() const noexcept { return adoptions_; }
  uint64_t soft_iron_fallbacks() const noexcept { return fallbacks_; }
  double soft_iron_fit_cpu_ns() const noexcept { return fit_cpu_ns_; }  // total
  // Time (the samples' clock) of the first adoption, NaN before.
  double first_adoption_s() const noexcept { return first_adoption_s_; }

 private:
  void SetCorrection(const Eigen::Matrix3d& w) noexcept;
  void Publish() noexcept;
  void RunFit(double time_s) noexcept;
  bool Adopt(const EllipsoidFitResult& fit) noexcept;
  bool learning() const noexcept { return options_.enabled && !options_.use_known_correction; }
  Eigen::Matrix3d InitialCorrection() const noexcept;

  std::unique_ptr<Calibrator> inner_;
  SoftIronOptions options_;
  double field_min_uT_;
  double field_max_uT_;
  Eigen::Matrix3d correction_ = Eigen::Matrix3d::Identity();          // W
  Eigen::Matrix3d correction_inverse_ = Eigen::Matrix3d::Identity();  // W⁻¹
  bool adopted_ = false;  // W is a learnt or known one
  SoftIronEstimator estimator_;
  EllipsoidFitResult last_fit_;
  uint64_t seen_relearns_ = 0;
  int binned_since_fit_ = 0;
  uint64_t fits_ = 0;
  uint64_t adoptions_ = 0;
  uint64_t fallbacks_ = 0;
  double fit_cpu_ns_ = 0.0;
  double first_adoption_s_ = 0.0;
  // Quarantine ring of candidate samples (raw m, corrected direction, time).
  static constexpr int kPendingCapacity = 128;
  Eigen::Vector3d pending_mag_uT_[kPendingCapacity];
  Eigen::Vector3d pending_direction_[kPendingCapacity];
  double pending_time_s_[kPendingCapacity] = {};
  int pending_head_ = 0;
  int pending_count_ = 0;
  CalibrationEstimate estimate_;
};

}  // namespace compassd

#endif  // COMPASSD_SOFT_IRON_CALIBRATOR_H_
