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
// WHEN THE FIT RUNS, AND WHERE
// ----------------------------
// A fit falls DUE on the sample that completes refit_interval_samples
// binned samples while no fit is in flight: the stage puts what the fit
// reads — the log of the samples binned since the last fit, with their
// frame and the bins' weight and coverage (SoftIronEstimator::TakeLog, a
// few words: the fit folds the log into the bins' 35 monomial sums and
// sums the 96 bins itself), the options and field range — into a
// SoftIronFitJob and hands it to the fit executor
// (compassd/soft_iron_fit_executor.h). The result is
// APPLIED (adopted, ignored, fallen back from, or the bins cleared: below)
// just before the first sample at least kFitDelayS later by the samples'
// timestamps (or the kFitMaxDelaySamples-th sample after the due one, if
// the timestamps stall or step back) is whitened, judged against the state
// then. Both are properties of the sample stream, so a replay applies every
// fit at the same sample, run after run. Without an executor (compass-replay, compass-bench, the
// tests) the fit — fixed-size 9×9 and 10×10 algebra, allocation-free and
// noexcept, about 30 µs with the fold of its log — is computed inline at
// once and held until that sample; the daemon gives its stage a thread
// (src/daemon/soft_iron_fit_thread.h), so the realtime loop pays only the
// handoff and two copies. The same result is applied at the same sample
// either way: the daemon, compass-replay, compass-bench and the tests
// compute the same numbers run after run.
//
// kFitDelayS = 50 ms: over 1500 times the fit's 30 µs, and twice the 24 ms
// scheduling period within which the kernel's default scheduler (CFS)
// aims to run every runnable normal-priority thread on a machine of 8 or
// more CPUs (6 ms × (1 + log2 8); less on fewer CPUs). At the default
// 100 Hz it is 5 samples, at the largest [realtime] rate_hz (1000 Hz) 50;
// adoption comes that much later than an immediate fit would (compass-bench
// --scenario softiron: the first adoption's median stays 2.8 s at
// a = 0.05 and moves from 2.8 to 2.9 s at a = 0.15). The cap, 1000 samples (1 s at 1000 Hz), only matters for a
// stream whose timestamps stop advancing. A result that is
// nevertheless not ready is applied at the first sample after it is and
// counted (soft_iron_late_fits(), SoftIronStatus::late_fits; the daemon
// logs it): only such a run depends on thread timing. While a fit is in
// flight no other falls due (the binned count keeps growing, and the next
// is due on the sample after the apply). Reset(), Restore() and a re-learnt
// offset drop the fit in flight (its samples are gone); it occupies the
// executor until its apply sample all the same. soft_iron_fits() counts the
// fits applied, soft_iron_fit_cpu_ns() their CPU time on whichever thread
// computed them (calibrator_benchmark's BM_SoftIronLoopCostRatio reports
// the loop's cost without them, and theirs per call and per sample).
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
// On the unmodified BROAD trials these rules end where the data do
// (compass-bench --scenario broad-softiron, "why:" lines; the test
// soft_iron_broad_test holds it): the final (c, W) lies 0.04 / 0.05 /
// 0.11 µT and ‖ΔW‖_F 0.001 / 0.010 / 0.004 from an ellipsoid fitted over
// all of the trial's moving rows (03 / 05 / 21), and on 29 W is that of
// the recording's own ellipsoid with the magnet's rows trimmed (0.031
// against 0.029 from a sphere), not the magnet's. What the per-sample
// heading rows there differ by is not these rules: on 03, 21, 29 and 34
// the scored rows are one rest, so the figure is the noise at that pose
// through W (its gain |Wᵀe⊥|/|b_h|, printed). Measured with variants
// patched in, none kept: adopting once and never swapping (03 / 05 / 21
// 2.583 / 3.102 / 2.722° against 2.534 / 2.824 / 2.680°), kSwapSigmas 10
// or 30 (05 3.015 / 3.056°), keeping the inner offset on a swap instead
// of the fit's (05 2.994°), and a novelty spacing of 1.5 µT before the
// bins (the RLS's own, to keep rests out; 05 2.806° but injected 03 at
// condition 1.15 +0.166° above the floor against +0.107°; for full bins
// only +0.163°).
//
// REALTIME CONTRACT
// -----------------
// AddSample() is noexcept and allocation-free; its cost is the inner
// calibrator's plus a 3×3 product, the gates and the quarantine ring, per
// binned sample its bin, weight and a 32-byte log entry (the monomial sums
// are the fit's: soft_iron_estimator.h), publishing (W⁻¹ c′ and its σ),
// and a handoff per refit interval (the fit itself, with the fold of the
// log, too when it runs inline, without an executor). calibrator_benchmark's
// BM_SoftIronLoopCostRatio (test/bench/README.md): 114–117 ns per sample
// against the bare RLS's 64 ns in the same run, 1.77–1.86× over six runs
// (fits on an executor); 263 ns, 4.1×, with the fits inline. set_fit_executor() is
// called outside the loop.
#ifndef COMPASSD_SOFT_IRON_CALIBRATOR_H_
#define COMPASSD_SOFT_IRON_CALIBRATOR_H_

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "compassd/soft_iron_estimator.h"
#include "compassd/soft_iron_fit_executor.h"

namespace compassd {

class SoftIronCalibrator final : public Calibrator {
 public:
  static constexpr double kQuarantineS = 0.5;
  static constexpr double kSwapSigmas = 3.0;
  static constexpr double kPreAdoptionGate = 0.2;
  // A fit's result is applied on the first sample at least kFitDelayS (by
  // the samples' own clock) after the sample it fell due on, or on the
  // kFitMaxDelaySamples-th after it if the clock stalls, whichever executor
  // computes it (see the header).
  static constexpr double kFitDelayS = 0.05;
  static constexpr int kFitMaxDelaySamples = 1000;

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

  // Computes the fits on `executor` (the daemon: a thread) instead of
  // inline; the results are applied at the same sample counts. Call while
  // no sample is being added (not from the realtime loop: it frees the old
  // executor); a fit in flight on the old one is dropped.
  void set_fit_executor(std::unique_ptr<SoftIronFitExecutor> executor) noexcept;
  bool fit_in_flight() const noexcept { return fit_in_flight_; }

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
  // Fits whose result was not ready on its apply sample (an executor thread
  // that did not get the CPU in time): applied at the first sample after it
  // was, so that run's numbers depend on thread timing. Always 0 inline.
  uint64_t soft_iron_late_fits() const noexcept { return late_fits_; }
  // Time (the samples' clock) of the first adoption, NaN before.
  double first_adoption_s() const noexcept { return first_adoption_s_; }

 private:
  void SetCorrection(const Eigen::Matrix3d& w) noexcept;
  void Publish() noexcept;
  void StartFit(double time_s) noexcept;
  void PollFit(double time_s) noexcept;
  void ApplyFit(double time_s) noexcept;
  void DropFitInFlight() noexcept;
  bool Adopt(const EllipsoidFitResult& fit) noexcept;
  bool learning() const noexcept { return options_.enabled && !options_.use_known_correction; }
  Eigen::Matrix3d InitialCorrection() const noexcept;

  std::unique_ptr<Calibrator> inner_;
  SoftIronOptions options_;
  double field_min_uT_;
  double field_max_uT_;
  Eigen::Matrix3d correction_ = Eigen::Matrix3d::Identity();          // W
  Eigen::Matrix3d correction_inverse_ = Eigen::Matrix3d::Identity();  // W⁻¹
  Eigen::Matrix3d correction_inverse_squared_ = Eigen::Matrix3d::Identity();  // (W⁻¹)ᵢⱼ²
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
  // The fit in flight: due on one sample, applied (or dropped) on the first
  // sample kFitDelayS later (or at fit_apply_at_), or, from an executor, on
  // the first sample after that on which its result is ready.
  uint64_t samples_ = 0;  // AddSample calls since construction
  bool fit_in_flight_ = false;
  bool fit_on_executor_ = false;  // else its result is in fit_result_ already
  bool fit_dropped_ = false;      // Reset, Restore or a re-learnt offset since it was due
  bool fit_late_ = false;
  uint64_t fit_apply_at_ = 0;  // the cap: due + kFitMaxDelaySamples
  double fit_due_s_ = 0.0;
  double fit_result_cpu_ns_ = 0.0;
  EllipsoidFitResult fit_result_;
  SoftIronFitJob fit_job_;  // scratch: the snapshot handed to the fit
  uint64_t late_fits_ = 0;
  // Quarantine ring of candidate samples (raw m, corrected direction, time).
  static constexpr int kPendingCapacity = 128;
  static constexpr int kPendingMask = kPendingCapacity - 1;  // a power of two
  static_assert((kPendingCapacity & kPendingMask) == 0);
  Eigen::Vector3d pending_mag_uT_[kPendingCapacity];
  Eigen::Vector3d pending_direction_[kPendingCapacity];
  double pending_time_s_[kPendingCapacity] = {};
  int pending_head_ = 0;
  int pending_count_ = 0;
  CalibrationEstimate estimate_;
  std::unique_ptr<SoftIronFitExecutor> executor_;  // null: inline (destroyed first)
};

}  // namespace compassd

#endif  // COMPASSD_SOFT_IRON_CALIBRATOR_H_
