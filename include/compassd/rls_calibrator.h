// compassd — sequential hard-iron calibration by recursive least squares.
//
// THE METHOD (the paper)
// ----------------------
// A magnetometer fixed in a device measures m = B + c + n: the ambient
// (Earth's) field B rotated into the device frame, a hard-iron offset c from
// magnetised parts of the device, and noise n. While the device turns, B
// stays on a sphere of radius R = |B|, so the raw samples lie on a sphere of
// radius R centred on c. Expanding |m − c|² = R² gives a model that is LINEAR
// in a transformed state:
//
//     |m|² = 2 m·c + (R² − |c|²) = zᵀθ,   z = (2m, 1),  θ = (c, R² − |c|²).
//
// The paper estimates θ sample by sample with recursive least squares
// (eqs. 7–9), error e_n = |m_n − c|² − R² = |m_n|² − z_nᵀθ, forgetting
// factor ρ, P0 = α·I:
//
//     η   = P z e / (ρ + zᵀ P z)                     (7, the gain times e)
//     P_n = (P − P z zᵀ P / (ρ + zᵀ P z)) / ρ        (8)
//     x_n = x_{n−1} + η                              (9)
//
// There is no buffer: one 4×4 update per sample, O(1) time and memory.
//
// NUMERICS: CENTRING AND SCALING
// ------------------------------
// In the raw form the scales are badly mixed: with offsets up to 300 µT,
// |m|² reaches 10⁵ µT², the last state component R² − |c|² is of the order
// of −10⁵ µT² while c is of the order of 10² µT, and the columns of z differ
// by a factor of 600. The normal matrix is then ill conditioned, the
// covariance update loses digits every sample, and "α·I" means a prior of
// σ = √α on c but an absurdly tight one on R² − |c|². This class therefore
// runs the same least-squares problem in a centred, scaled parametrisation:
//
//     u = m − c_ref                     (c_ref: a reference point near c)
//     y = |u|² / R0,  z = (2u/R0, 1),   θ = (a, b) = (c − c_ref, (R² − |a|²)/R0)
//
// with R0 = initial_field_uT, a constant. The model is still y = zᵀθ, every
// component of z is O(1) and every component of θ is in µT; the error
// y − zᵀθ equals the paper's e divided by the constant R0 (so the
// minimiser is the same). When |a| grows beyond R0/4 the reference is moved
// onto the estimate (c_ref ← c_ref + a); this is an EXACT affine change of
// parameters, θ' = J θ + t with J = [[I, 0], [2aᵀ/R0, 1]], P' = J P Jᵀ, and
// leaves every residual — hence the least-squares cost — unchanged.
// Consequently: with ρ = 1 and every sample accepted, this calibrator
// computes exactly the batch least-squares solution
//
//     θ* = argmin Σ_k (y_k − z_kᵀθ)² + (θ − θ0)ᵀ (α·I)⁻¹ (θ − θ0)
//
// in the parametrisation centred on initial_offset_uT (θ0 = (0, R0)), up to
// rounding; test/core/rls_calibrator_test.cc checks this. α is therefore the
// prior variance, in µT², of both the offset components and of b.
//
// ROBUSTNESS EXTENSIONS (what the bare update lacks in real use)
// --------------------------------------------------------------
// 1. Still or slowly moving device (anti-windup). With ρ < 1, eq. 8 divides
//    ALL of P by ρ every sample, but a sample only brings information along
//    its own regressor z. A device at rest (one z repeated) or turning in one
//    plane (z in a 3-D subspace) lets P grow as ρ⁻ⁿ in the unexcited
//    directions (10 min at 100 Hz and ρ = 0.995: a factor 10¹³⁰), after
//    which noise drags the estimate anywhere. Two measures:
//    (a) Novelty gate: a sample closer than min_sample_spacing_uT to the
//        last accepted one carries (almost) no new information and is
//        skipped (counted in skipped_samples): a resting device updates
//        nothing at all. The distance is measured between low-passed
//        samples (first order, factor 1/4: noise σ × 0.38); on raw samples
//        the gate would let exactly the noise outliers of a resting device
//        through, and they random-walk the estimate. The estimators always
//        get the raw sample.
//    (b) Directional forgetting (Kulhavý 1987): the information matrix
//        Λ = P⁻¹ is forgotten only along the direction the new sample
//        informs, Λ ← Λ − (1−ρ)·z zᵀ/(zᵀPz) + z zᵀ. By Sherman–Morrison
//        the gain becomes P z/(ρ + zᵀPz) — exactly eq. 7, so the state
//        update (9) is the paper's — and the covariance update becomes
//            P_n = P − w P z zᵀ P / (ρ + zᵀPz),   w = 1 − (1 − ρ)/(zᵀPz),
//        instead of eq. 8. Information in directions the data do not touch
//        is kept, so P is bounded without excitation; along a direction
//        that is excited repeatedly the information settles at the same
//        level as exponential forgetting (zᵀPz → 1 − ρ, memory ≈ 1/(1−ρ)
//        samples). For ρ = 1 the two updates coincide.
//    Invariant: P stays symmetric positive definite (1 + w·zᵀPz = ρ + zᵀPz
//    > 0); the rank-one update forms element (i, j) as (pz_i·pz_j)·factor,
//    so it is exactly symmetric in floating point (test/core checks it bit
//    for bit), and P is re-symmetrised after every re-centring.
//    Memory (the default ρ = 0.999). With the novelty gate, memory is
//    counted in ACCEPTED samples, ≈ 1/(1 − ρ) = 1000 of them, each at least
//    min_sample_spacing_uT from the last: some 1500 µT of arc, five great
//    circles of a 45 µT sphere. Real devices are not spheres (soft iron:
//    0.8–1.5 µT sphere-fit residual on the BROAD recordings), and a fit to
//    the last turn only (ρ = 0.995, 200 samples) has its centre pulled
//    towards whichever part of the ellipsoid that turn covered; on BROAD the
//    longer memory cut the per-sample heading excess over the true offset
//    from +0.28/+0.15/+0.23/+0.21° to +0.21/+0.11/+0.11/−0.05° (trials 03,
//    05, 21, 29; `compass-bench --scenario broad`, and `--config` with
//    forgetting_factor = 0.995 for the old figures). Forgetting is not what
//    tracks a real change of the offset — the challenger of item 3 is — so
//    the longer memory costs no tracking: the simulated 60 µT step is
//    followed within 0.72 turns with either ρ.
// 2. Disturbances. Once the estimate is locked (it has reached the
//    calibrated state), a sample whose residual r = |m − c| − R exceeds the
//    gate disturbance_gate_uT is inconsistent with the sphere: a magnet
//    passing, a motor starting, a steel cabinet, a field-cancelling coil
//    (|m − c| ≈ 0). It does not touch the estimate; the
//    verdict says disturbed and the state is kDisturbed until
//    disturbed_hold_s after the last such sample. Inside the gate, samples
//    are Huber-weighted (weight min(1, (gate/2)/|r|)), so the tails of a
//    disturbance move the estimate only a little. The gate is fixed on
//    purpose: a gate that widens with the observed residual RMS lets a
//    persistent change inflate the RMS and swallow itself (seen on BROAD
//    trial 34). Set it to 3–4× the device's sphere-fit residual RMS (soft
//    iron); the default 4 µT suits the BROAD devices' 0.8–1.5 µT.
//    Edges: a disturbance rises and falls smoothly, and its first and last
//    samples lie inside the gate. A locked estimate therefore uses a sample
//    only quarantine_s after it arrived (a fixed ring of 64 samples; when
//    full, the oldest is used early): when the gate trips, the quarantined
//    samples — the rising edge — are dropped. After the last gated sample,
//    samples are not used for disturbed_hold_s (the falling edge). The
//    verdict's `accepted` means "passed the gates"; the estimate changes
//    quarantine_s later, unless a disturbance follows. Before the lock
//    (converging) samples are used at once.
//    Before the lock there is no sphere to judge a sample against, and a
//    magnet passing a resting device sweeps out an arc that looks like
//    motion. The daemon's pipeline therefore puts the accelerometer-based
//    VerticalFieldMonitor (compassd/vertical_field_monitor.h) in front of
//    this calibrator: it keeps a field that changes while the tilt holds out
//    of the fit, locked or not. This class itself sees the magnetometer only.
// 3. Real changes (re-learning). A real change of the offset (a part got
//    magnetised) looks exactly like a disturbance that does not end. On the
//    first gated sample a CHALLENGER estimator is started from the current
//    estimate with P = α·I; while it lives it is fed every sample that passes
//    its own novelty gate (gated or not — near the intersection of the old and
//    the new sphere samples fit both). It replaces the established estimate
//    only when all of these hold:
//      * the misfit has lasted relearn_after_s and the established estimate
//        rejected at least half of the recent samples;
//      * the challenger has relearn_min_samples accepted samples and its
//        offset σ (from its P and residuals) is below calibrated_sigma_uT —
//        this is the rotation-coverage condition: a turn in one plane leaves
//        the normal direction unresolved and the challenger is not adopted;
//      * it explains its samples: residual RMS below disturbance_gate_uT / 2;
//      * its field magnitude is plausible (item 5) and within
//        relearn_field_tolerance_uT of the established one — the Earth's
//        field did not change, so a "sphere" fitted to a moving magnet's
//        field, with some other radius, is not taken for a new offset —
//        unless the established estimate is LOST: over the challenger's
//        life of at least 5·relearn_after_s it explained fewer than 10 % of
//        the samples. Then its own field is the suspect (it locked on while
//        magnets passed during the first turns, and without this rule it
//        stayed "calibrated" on the wrong sphere for good; see the test
//        LostEstimateWithAWrongFieldIsReplaced) — or OUTFITTED: over the
//        challenger's own samples (those past its novelty gate, with the
//        same EWMA and cap as the challenger's residual statistics) the
//        established estimate's residual RMS is above half the gate and
//        three times the challenger's, after the same 5·relearn_after_s.
//        A wrong sphere need not be lost: it meets the true one on a circle,
//        and a device that keeps coming to rest there has most of its
//        samples explained (on the simulator at 2 magnets a minute, seed 29
//        stayed "calibrated" 10–20 µT off for minutes; see
//        WrongSphereThatMeetsTheTrueOneAtTheRestsIsReplaced). An outfitted
//        estimate also waives the rejected-half condition above.
//    A challenger that fails the residual test after relearn_min_samples
//    holds a disturbance in its memory (it is fed every sample): it starts
//    afresh from its own estimate, so a magnet passing while it learns does
//    not block the re-learning. The challenger is dropped when the
//    established estimate has explained every sample for 2·relearn_after_s,
//    unless it fits its own samples far better than the established
//    estimate (the OUTFITTED comparison, without the age): a rest where the
//    two spheres agree must not throw the better sphere away.
//    A passing magnet therefore leaves the estimate alone, while a step of
//    the offset is tracked after about one turn of ordinary handling. Still
//    open: magnets passing every few seconds during the very first turns,
//    before the lock, can put the first lock on a wrong sphere that the
//    challenger then needs a clean stretch of handling to replace (30 seeds
//    of the simulator at 2 magnets a minute, 5 minutes each: 28 s reported
//    "calibrated" while more than 5 µT off in all, 247 s before the
//    outfitted rule; test/sim/handheld_calibration_test.cc). A magnet that
//    passes during a fast turn can also give a challenger with the right
//    field and a wrong centre, adopted after relearn_after_s; the outfitted
//    rule then replaces it in turn (seed 20 of those: 27 s later).
// 4. State and confidence (CalibrationEstimate). kUncalibrated until a
//    plausible estimate from at least kMinSamplesToAdopt samples exists;
//    kConverging while the offset σ is above calibrated_sigma_uT; kCalibrated
//    when below (it falls back to kConverging above 2·calibrated_sigma_uT);
//    kDisturbed as described in 2. Offset σ_i = √P_ii · σ_y, where
//    σ_y = 2·R·residual_rms/R0 is the standard deviation of the scaled error
//    (residual_rms: exponentially weighted RMS of the a-priori residuals of
//    accepted samples, floored at 0.1 µT). confidence =
//    1/(1 + (σ_max/calibrated_sigma)²) · 1/(1 + (residual_rms/gate)²) ·
//    (1 − recent fraction of disturbed samples); 0 while uncalibrated.
// 5. Plausibility. An estimate whose R lies outside [field_min_uT,
//    field_max_uT] (default 22–67 µT, the Earth's field everywhere) or with
//    R² ≤ 0 is never published or adopted; the published estimate then stays
//    at the last plausible one (or the initial values).
//
// NOISE BIAS (errors in variables)
// ---------------------------------
// The algebraic fit has noise in its regressor z = (2u/R0, 1) as well as in
// y, and the two are correlated: for white noise n of σ per axis,
// E[z·(y − zᵀθ_true)] = (4σ²/R0²)·(m − c, 0), i.e. proportional to the
// field vector in the device frame. Over a full sphere it averages out; a
// device that turns only flat on a table keeps B_z constant and the bias
// pushes c along the direction the flat data cannot see — with ρ = 1 the
// offset drifts without bound (0.5 µT in 7 min at σ = 0.4 µT in the
// simulator). With noise_bias_compensation the estimating equation of
// every sample becomes z·e − k·(m − c, 0), k = 4σ̂²/R0², which is the
// bias-compensated least squares (BCLS) solution; σ̂ is estimated online
// from second differences of the raw samples (E|Δ²m|² = 18σ², clipped at
// σ = 2 µT, ~1000 samples of memory). The batch equivalence above holds
// with the compensation off (it is the plain LS problem). The correction is
// applied only once the estimate is locked: before that m − c is not the
// field vector, and with the large early P the term would destabilise the
// convergence; the challenger runs without it (it lives for seconds).
//
// REALTIME CONTRACT
// -----------------
// AddSample() is noexcept, allocates nothing (fixed-size Eigen only), does
// no I/O and runs in constant time (two 4×4 updates at most). Non-finite
// samples and samples above kMaxPlausibleMagnitudeUt are rejected and never
// reach the state. Time may be any monotonic base in seconds; a clock going
// backwards is treated as no time elapsing.
#ifndef COMPASSD_RLS_CALIBRATOR_H_
#define COMPASSD_RLS_CALIBRATOR_H_

#include <cmath>
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"

namespace compassd {

// Tuning of the RLS calibrator. Field names are the config file's keys in
// the [calibration.rls] table (see config/compassd.toml).
struct RlsCalibratorOptions {
  double forgetting_factor = 0.999;       // ρ in (0, 1]: memory ≈ 1/(1 − ρ) accepted samples
  double initial_covariance = 1.0e6;      // α: P0 = α·I, µT² (centred, scaled form): σ 1000 µT
  Eigen::Vector3d initial_offset_uT = Eigen::Vector3d::Zero();
  double initial_field_uT = 45.0;         // initial R, also the scale R0; in [field_min, field_max]
  double field_min_uT = 22.0;             // plausible range of R (Earth's field)
  double field_max_uT = 67.0;
  double min_sample_spacing_uT = 1.5;     // anti-windup: novelty needed to update (≥ 0)
  double disturbance_gate_uT = 4.0;       // |residual| above this rejects a sample (> 0)
  double relearn_after_s = 1.0;           // persistent misfit before re-learning (≥ 0)
  double calibrated_sigma_uT = 1.0;       // offset σ below which state = calibrated (> 0)
  // Added by calib (not in the lead's placeholder):
  double disturbed_hold_s = 0.5;          // state stays kDisturbed this long after a gated sample (≥ 0)
  double relearn_field_tolerance_uT = 5.0;  // challenger R must be this close to the established R (> 0)
  int relearn_min_samples = 60;           // challenger samples needed before adoption (≥ 4)
  bool noise_bias_compensation = true;    // remove the errors-in-variables bias (see header)
  double quarantine_s = 0.25;             // delay before a locked estimate uses a sample, [0, 10]

  // Returns false and explains in *error if a value is out of range.
  bool Validate(std::string* error) const;
};

class RlsCalibrator final : public Calibrator {
 public:
  // Samples larger than this are sensor garbage (no hard iron is that big).
  static constexpr double kMaxPlausibleMagnitudeUt = 5000.0;
  // Accepted samples needed before an estimate can be published.
  static constexpr uint64_t kMinSamplesToAdopt = 20;

  // Throws std::invalid_argument with Validate()'s message if the options
  // are invalid (never called from the realtime loop).
  explicit RlsCalibrator(const RlsCalibratorOptions& options);

  CalibratorMode mode() const noexcept override { return CalibratorMode::kRls; }
  SampleVerdict AddSample(double time_s, const Eigen::Vector3d& mag_device_uT) noexcept override;
  const CalibrationEstimate& estimate() const noexcept override { return estimate_; }
  void Reset() noexcept override;
  // covariance = P of (a, b) centred on snapshot.offset_uT (a = 0), scaled
  // by R0 = initial_field_uT as described above.
  CalibrationSnapshot Snapshot() const noexcept override;
  bool Restore(const CalibrationSnapshot& snapshot, std::string* error) override;

  const RlsCalibratorOptions& options() const noexcept { return options_; }
  // Introspection (tests, bench, telemetry).
  // P of the established estimator, centred on its current reference.
  const Eigen::Matrix4d& covariance() const noexcept { return primary_.P; }
  // Estimated magnetometer noise σ per axis, µT (0 before 3 samples).
  double noise_sigma_uT() const noexcept;
  bool relearning() const noexcept { return challenger_active_; }
  uint64_t relearn_count() const noexcept override { return relearn_count_; }

 private:
  // Exponentially weighted mean square of residuals, each clipped at a cap
  // (kResidualLambda: ~32 samples of memory), with its normaliser (the bias
  // correction while it fills).
  struct ResidualStatistics {
    double ms_uT2 = 0.0;
    double weight = 0.0;
    void Add(double residual_uT, double cap_uT) noexcept;
    double Rms() const noexcept { return weight > 0.0 ? std::sqrt(ms_uT2 / weight) : 0.0; }
  };

  // One RLS estimator in the centred, scaled parametrisation.
  struct Filter {
    Eigen::Vector3d reference_uT = Eigen::Vector3d::Zero();  // c_ref
    Eigen::Vector4d theta = Eigen::Vector4d::Zero();          // (a, b), µT
    Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
    Eigen::Vector3d last_accepted_uT = Eigen::Vector3d::Zero();
    bool has_last_accepted = false;
    uint64_t accepted = 0;
    ResidualStatistics residuals;  // of the a-priori residuals, capped at 2·gate
    // Cache of R² = b·R0 + |a|² and R = √R² (0 when R² ≤ 0), refreshed by
    // RefreshField() whenever theta changes: the gate, the Huber weight and
    // Publish() read R on every sample, theta changes at most once.
    double field_squared_uT2 = 0.0;
    double field_uT = 0.0;

    Eigen::Vector3d Offset() const { return reference_uT + theta.head<3>(); }
    double FieldSquared(double r0) const { return theta(3) * r0 + theta.head<3>().squaredNorm(); }
    void RefreshField(double r0) {
      field_squared_uT2 = FieldSquared(r0);
      field_uT = field_squared_uT2 > 0.0 ? std::sqrt(field_squared_uT2) : 0.0;
    }
  };

  void InitFilter(Filter* filter, const Eigen::Vector3d& offset_uT, double field_uT) const noexcept;
  // The filter's R, or R0 while its R² is not positive.
  double FieldOrR0(const Filter& filter) const noexcept {
    return filter.field_squared_uT2 > 0.0 ? filter.field_uT : r0_uT_;
  }
  void Recentre(Filter* filter) const noexcept;
  // One RLS step with Huber weight q ∈ (0, 1]; `compensate` applies the
  // noise-bias correction (only to a locked estimate: far from the truth,
  // m − c is not the field vector and the correction would destabilise).
  // Returns false (and changes nothing) if the sample cannot be used
  // (non-positive or non-finite zᵀPz, non-finite error).
  bool Update(Filter* filter, const Eigen::Vector3d& m, double weight,
              bool compensate) const noexcept;
  // Residual |m − c| − R of a filter; NaN-free (R² ≤ 0 gives R = 0).
  double Residual(const Filter& filter, const Eigen::Vector3d& m) const noexcept;
  // σ of the offset components from P and `residual_rms` (= filter.residuals.Rms()).
  Eigen::Vector3d OffsetSigma(const Filter& filter, double residual_rms) const noexcept;
  bool Plausible(double field_squared) const noexcept;
  // `primary_residual_uT` = Residual(primary_, m), which AddSample() has
  // already computed for the gate.
  void FeedChallenger(double time_s, const Eigen::Vector3d& m,
                      double primary_residual_uT) noexcept;
  // Over the challenger's samples, the established estimate's residual RMS
  // is above half the gate and kOutfitRatio times the challenger's own,
  // `challenger_rms` (= challenger_.residuals.Rms()).
  bool ChallengerFitsFarBetter(double challenger_rms) const noexcept;
  // Huber weight, residual statistics and Update() of the primary.
  void ApplyToPrimary(const Eigen::Vector3d& m) noexcept;
  // Recomputes the published estimate from the primary (after an update).
  void Publish(double time_s) noexcept;
  // Only the kDisturbed hold timing (samples that changed nothing).
  void UpdateState(double time_s) noexcept;

  RlsCalibratorOptions options_;
  double r0_uT_;  // scale R0 = initial_field_uT
  // Constants of the per-sample path, fixed by the options (multiplications
  // instead of divisions); set in the constructor once they are validated.
  double inv_r0_ = 0.0;                     // 1/R0
  double two_over_r0_ = 0.0;                // 2/R0
  double four_over_r0_squared_ = 0.0;       // 4/R0²
  double recentre_threshold_uT2_ = 0.0;     // (R0/4)²: re-centre when |a|² exceeds it
  double one_minus_rho_ = 0.0;              // 1 − ρ
  double inv_calibrated_sigma_ = 0.0;       // 1/calibrated_sigma_uT
  double inv_disturbance_gate_ = 0.0;       // 1/disturbance_gate_uT
  Filter primary_;
  Filter challenger_;
  bool challenger_active_ = false;
  double challenger_start_s_ = 0.0;
  double primary_rejected_fraction_ = 0.0;  // EWMA over samples while relearning
  // Over the challenger's life: samples seen, and how many of them the
  // established estimate explained (inside the gate).
  uint64_t challenger_life_samples_ = 0;
  uint64_t challenger_life_explained_ = 0;
  // The established estimate's residuals over the samples the challenger
  // learns from (the same cap as the challenger's own).
  ResidualStatistics challenger_primary_residuals_;
  bool locked_ = false;       // has reached kCalibrated: disturbance gate active
  bool calibrated_ = false;   // σ below the threshold (with hysteresis)
  bool published_ = false;    // a plausible estimate has been published
  bool have_time_ = false;
  double now_s_ = 0.0;
  Eigen::Vector3d lowpass_uT_ = Eigen::Vector3d::Zero();  // novelty gate input
  Eigen::Vector3d previous_uT_[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  int history_ = 0;             // valid entries of previous_uT_
  // Quarantine ring (see header, item 2).
  static constexpr int kQuarantineCapacity = 64;  // a power of two: index & kQuarantineMask
  static constexpr int kQuarantineMask = kQuarantineCapacity - 1;
  static_assert((kQuarantineCapacity & kQuarantineMask) == 0);
  Eigen::Vector3d pending_uT_[kQuarantineCapacity];
  double pending_time_s_[kQuarantineCapacity] = {};
  int pending_head_ = 0;
  int pending_count_ = 0;
  double noise_ms_uT2_ = 0.0;   // EWMA of σ² estimates (per axis)
  double noise_weight_ = 0.0;   // its normaliser
  double last_disturbed_s_ = -1e300;
  double disturbed_level_ = 0.0;  // EWMA of the disturbed indicator
  double base_confidence_ = 0.0;  // confidence before the disturbance factor
  uint64_t relearn_count_ = 0;
  CalibrationEstimate estimate_;
};

}  // namespace compassd

#endif  // COMPASSD_RLS_CALIBRATOR_H_
