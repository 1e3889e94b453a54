// compassd — soft-iron (ellipsoid) estimation over a bounded, coverage-binned
// sample set.
//
// THE MODEL
// ---------
// Besides the hard-iron offset c, the soft-magnetic parts of a device (nickel
// plating, steel screws, battery cans, ferrite) bend and scale the field the
// sensor sees: m = S·B + c + n with S close to the identity. While the device
// turns, B stays on a sphere of radius |B|, so the raw samples lie on an
// ELLIPSOID centred on c. The correction is a symmetric matrix W with
//
//     mag_cal = W (m − c),   |mag_cal| = R   on the data.
//
// W is fixed only up to a rotation and a scale by the data. The rotation is
// removed by requiring W symmetric positive definite (the polar factor of
// S⁻¹: a rotation of the device frame cannot be seen by a magnetometer
// alone, and the symmetric choice changes the field's direction least).
// SCALE CONVENTION: det W = 1, and R absorbs the scale. Only the direction of
// W (m − c) matters to a heading; with det W = 1 the corrected field keeps
// the geometric-mean radius of the ellipsoid, so R stays the ambient field
// magnitude's estimate within the soft iron's own scaling (a few percent).
//
// THE FIT (FitEllipsoid, SoftIronEstimator::Fit): ADJUSTED LEAST SQUARES
// ---------------------------------------------------------------------
// In a frame u = (m − c0)/s (c0, s: the sphere estimate when the bins
// started; every quantity is O(1)) the ellipsoid is a quadric
// uᵀAu + bᵀu + d = 0 with A positive definite. Its scale is fixed by
// trace A = 3 (A = I + D, D symmetric and traceless: p1…p5), a LINEAR
// normalisation no near-sphere violates, so the fit is least squares in
// nine parameters θ = (p1…p5, b, d):
//
//     t = −|u|² = p1(x²−z²) + p2(y²−z²) + 2p3·xy + 2p4·xz + 2p5·yz + bᵀu + d
//       = φ(u)ᵀθ.
//
// The fit depends on the samples only through the moment matrix
// Σ ζζᵀ of the ten monomials ζ = (x², y², z², xy, xz, yz, x, y, z, 1)
// (ψ = (φ, t) is a fixed linear map of ζ), and the trace-normalised
// quadric is closed under translation, so the result does not depend on the
// frame (only its rounding does). The bins below therefore keep moment
// sums, not samples.
// Plain least squares is biased by the noise in the regressors (errors in
// variables), and the bias is amplified by the poorly conditioned directions
// of partial coverage: on 3 figures of eight of a SPHERE device it invented
// ‖W − I‖ ≈ 0.16 with the offset 12 µT off (compass-bench --scenario
// softiron, seeds 0/14/15 of a = 0). The fit is therefore ADJUSTED (Kukush,
// Markovsky, Van Huffel's consistent estimator for implicit quadratic
// models): with isotropic Gaussian noise of variance v per axis,
// E[h_k(x + n)] = x^k for h0 = 1, h1 = x, h2 = x² − v, h3 = x³ − 3vx,
// h4 = x⁴ − 6vx² + 3v², independent axes multiply, so replacing every
// monomial sum Σ xᵃyᵇzᶜ (a + b + c ≤ 4, all read off the moment matrix) by
// Σ h_a h_b h_c gives the moments of the noise-FREE samples without bias.
// v is unknown: it is the value at which the corrected residual minimum
// f(v) = min_θ Σ_corrected (t − φᵀθ)² vanishes (noise-free samples lie on the
// ellipsoid exactly); f decreases in v, and a safeguarded regula falsi
// finds the root to 1e-4 of v in a few steps. noise_uT = √v·s is reported.
// Then, from the corrected θ,
//
//     u_c = −A⁻¹b/2,  k = u_cᵀ A u_c − d (> 0),  M = (A/k)^½,
//     c = c0 + s·u_c,  W = M/∛det M,  R = s/∛det M
//
// (A^½ from the symmetric eigen-decomposition, SPD by construction once
// every eigenvalue of A is positive, which is checked). On noiseless samples
// v = 0 and the fit recovers (c, W, R) exactly (test/core checks it).
// The SPHERE is the sub-model D = 0 (b, d alone), adjusted the same way.
// Both are scored by their residual sums on the MEASURED moments,
// RSS = [−θ; 1]ᵀ Q [−θ; 1], nested (RSS_sphere ≥ RSS_ellipsoid), which the
// significance test needs. rms_*_uT = (s²/2R)·√(RSS/N): the algebraic
// residual is ≈ 2ρ0·δ with ρ0 = R/s the fitted radius in the frame and δ
// the radial distance in frame units (δ·s µT). (Until this was corrected it
// read (R/2)·√(RSS/N), right only for s = R: the frame is set from the
// inner estimate when the bins start, and on BROAD 03 with an injected
// soft iron that was a 22.4 µT sphere against R = 44 µT, which reported
// 2.6 µT for a 0.67 µT residual and brought the residual test 5 within
// reach of undisturbed data.)
//
// ADOPTION TESTS (all must hold; why_not names the first that fails)
// -----------------------------------------------------------------
// 1. Samples: a bin weight of at least kMinFitSamples (50), so the
//    9-parameter fit has ≥ 40 degrees of freedom for its noise estimate.
// 2. Coverage of directions: the fraction of the kBinCount direction bins
//    (below) holding a sample is at least min_coverage (default 0.14, i.e.
//    14 of the 96 bins: 3 figures of eight fill 0.11–0.39 of them on the
//    simulator). An ellipsoid is observable only from rotations in all
//    directions: one plane of turns (flat on a table) or a few poses leave
//    components of D unresolved. The floor is set by the flat turn it must
//    refuse: a flat turn with ±10° of wobble at 65° of dip fills 12 bins
//    (0.125; test/core), and the floor asks for two more. Test 3 alone
//    would refuse that ring too, but with a thin margin (shape_sigma 0.036
//    at σ = 0.4 µT per axis, and it shrinks with the sensor's noise), so
//    the floor stays above the ring's share. It was 0.15 (15 bins), which
//    also refused 14-bin fits that test 3 accepts: on compass-bench
//    --scenario softiron the a = 0.15 seed 0 fills 14 bins in its 3
//    figures of eight, and its fit there would give the scored turn
//    1.31–1.45° if held (COMPASS_BENCH_SOFT_IRON_DEBUG=1, "fit if held");
//    refused until 16.8 s into the motion it scored 3.56°, adopted at
//    4.8 s 1.53°. Seed 15 (11–12 bins in the figures, 14 late in the
//    turn) is adopted 18.8 s in: 2.90° → 1.38°. Nothing else moves: floors from
//    0.10 to 0.14 give the same softiron and broad-softiron tables. The
//    a = 0.05 seeds 0 and 14 fill 13 bins in the figures (fits 1.19–1.63°
//    if held) and stay refused, later by test 6.
// 3. Conditioning, as a statistical statement: cov θ = σ² H⁻¹ with
//    σ² = RSS_ellipsoid/(N − 9). (It understates the adjusted estimate's
//    spread where partial coverage leaves the noise-corrected H_c nearly
//    singular: a fit at 21 % coverage of BROAD 05 with an injected
//    condition-1.15 soft iron passed with shape_sigma 0.029 and was 0.47
//    off, condition 1.86. The sandwich σ² H_c⁻¹ H H_c⁻¹ refuses it, but on
//    compass-bench --scenario softiron it moved the a = 0.05 median from
//    1.212° to 1.223° and on broad-softiron it traded 05's +0.051° above
//    the floor for +0.100°: not adopted.) D's six entries are linear in p1…p5
//    (D22 = −p1 − p2) and W ≈ I + D/2, so shape_sigma = ½·max σ(D_ij) is the
//    largest 1-σ of an entry of W. It must be at most max_shape_sigma
//    (default 0.03, ≈ 1.7° in the worst direction: 3 figures of eight give
//    0.003–0.017 on the simulator; a flat turn with ±10° of wobble gives
//    0.038, test/core). Unobservable directions give a singular H: refused.
//    offset_sigma_uT, the largest 1-σ of a component of c (linearised:
//    du_c = −A⁻¹(dA u_c + db/2), same covariance), is reported (not a
//    test; compass-bench's debug lines print it).
// 4. Shape: A positive definite, k > 0, the condition number of W at most
//    max_condition (default 2: real devices measured at ≤ 1.35), R within
//    the field range.
// 5. Residual: rms_ellipsoid_uT ≤ kMaxResidualFraction·R (0.08 R, 3.8 µT at
//    48 µT). An ellipsoid of undisturbed samples leaves the sensor noise
//    (0.4 µT on the simulator, 0.5–0.7 µT on BROAD); a magnet standing by
//    inside the pre-adoption gate left 20 µT (BROAD trial 29, which
//    otherwise threw the offset 35 µT off). disturbed_bins() says so, and
//    the calibrator clears the bins.
// 6. Significance: F = ((RSS_sphere − RSS_ellipsoid)/5)/σ² (≈ F(5, N − 9)
//    for a sphere device) must exceed min_f_ratio (default 25: far beyond
//    chance for N − 9 ≥ 40; a = 0.05 gives F in the hundreds). When only
//    this test fails the data say "sphere" (sphere_suffices): the caller
//    falls back to W = I.
//
// THE SAMPLE SET (SoftIronEstimator): PER-BIN MOMENT SUMS
// -------------------------------------------------------
// Samples are binned by the DIRECTION of the corrected field (the caller's
// current W (m − c)): a cube map, kFaces = 6 faces of kGrid × kGrid cells
// (96 bins). Each bin keeps the moment sum Σ ζζᵀ of its samples and their
// weight, capped at kPerBin = 64: beyond it the bin's sum is scaled by
// (kPerBin − 1)/weight before the new sample is added, so a bin remembers
// about its last 64 samples and every direction weighs at most 64 — a
// device that rests for an hour counts as one direction, not as the fit.
// 3 figures of eight (600 samples at 100 Hz) fit inside the caps whole (the
// old 8 raw samples per bin kept 200 of them). A device that rests or turns
// flat only refreshes the bins it visits and keeps the rest (the fit keeps
// its coverage). The 100 entries of Σ ζζᵀ are sums of only kMonomials = 35
// distinct monomials xᵃyᵇzᶜ (a + b + c ≤ 4), so a bin stores those 35 sums:
// a sample's 35 monomials (34 products) are added to them (when the log
// below is folded), where the whole 10×10 outer product was 100
// multiply-adds over 13 cache lines, and the 96 bins take 96 × 304 B ≈ 29 KiB (a first-level data
// cache holds them; the 10×10 sums took 76 KiB). A full bin fades lazily,
// through a scale factor of its own, so it costs no more than a filling
// one: O(1), no allocation, no division. TakeMoments() sums the 96 bins
// and spreads the 35 sums over the 10×10 matrix; the fit solves 9×9
// systems (about 25 µs, 30 µs with the fold of the log below;
// calibrator_benchmark reports it), allocation-free.
// There is no trimmed refit: the gates in front of the bins (the calibrator
// header), the residual test 5 and the per-bin fading take its place.
//
// WHERE THE SUMS ARE ADDED: THE LOG. Insert() does only what the caller
// reads on every sample at once — the bin (BinOf), the bin's weight, the
// filled bins and the total weight — and appends the sample (m and its
// bin, 32 B) to a log; the monomials and the sums, the fading included,
// are added when the log is FOLDED (FoldLog()), in the order the samples
// were inserted, with the same arithmetic, so the sums are the same to
// the bit as if each sample had been added at once. The soft-iron stage
// hands the log to its fit (TakeLog(): a batch of the samples since the
// last one, the frame they were inserted in, and the weight and coverage
// at that sample), and the fit folds it before it reads the moments, on
// whichever thread computes it; the realtime loop pays neither the
// monomials nor TakeMoments(). Two logs of kLogCapacity samples alternate:
// the loop appends to one while a fit folds the other. A log that fills
// up is folded at once, in the caller, if no batch is out (a refit
// interval beyond kLogCapacity binned samples); while one is out (a fit
// on a thread whose result has not been taken back, LogReturned()), a
// sample that finds its log full is not binned at all and counted
// (log_overflows()): kLogCapacity = 2048 holds the stage's default 200
// samples between fits, the 128 of its quarantine ring and the
// kFitMaxDelaySamples (1000) a fit may stay in flight, so only a fit
// thread far behind its apply sample (a late fit, which the stage counts
// too) loses samples. Clear() empties the current log and clears the sums
// at the next fold. 2 × 64 KiB, allocation-free.
//
// What goes into the bins (undisturbed, quarantined samples of a locked
// estimate), when the fit runs and how its result is swapped in: see
// compassd/soft_iron_calibrator.h.
#ifndef COMPASSD_SOFT_IRON_ESTIMATOR_H_
#define COMPASSD_SOFT_IRON_ESTIMATOR_H_

#include <cstdint>
#include <string>

#include <Eigen/Core>

namespace compassd {

// Tuning of the soft-iron stage: the [calibration.soft_iron] table.
struct SoftIronOptions {
  // Learn W while the device is used. Off by default: with it on, the BROAD
  // tables move by more than their noise (test/bench/README.md).
  bool enabled = false;
  // A known W (e.g. from a bench calibration): used as given, never learnt.
  // Must be symmetric positive definite; it is scaled to det W = 1.
  bool use_known_correction = false;
  Eigen::Matrix3d known_correction = Eigen::Matrix3d::Identity();
  double min_coverage = 0.14;          // fraction of direction bins filled, (0, 1]
  double max_shape_sigma = 0.03;       // 1-σ bound of the shape parameters, (0, 1]
  double min_f_ratio = 25.0;           // significance of ellipsoid vs sphere, [1, 1e6]
  double max_condition = 2.0;          // condition number of W, [1, 10]
  int refit_interval_samples = 200;    // binned samples between fits, [10, 100000]

  // Returns false and explains in *error (naming the key) if out of range.
  bool Validate(std::string* error) const;
};

// Result of one ellipsoid fit and its adoption tests.
struct EllipsoidFitResult {
  bool adoptable = false;       // every adoption test passed
  bool sphere_suffices = false; // tests 1–3 passed, the significance test did not
  const char* why_not = "";     // the first failed test (static string)
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();        // c
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();   // W, SPD, det 1
  double field_uT = 0.0;        // R
  int samples = 0;
  double coverage = 0.0;        // filled bins / kBinCount
  double f_ratio = 0.0;
  double shape_sigma = 0.0;     // largest 1-σ of an entry of W
  double offset_sigma_uT = 0.0; // largest 1-σ of a component of c, µT
  double condition = 0.0;       // of W
  double rms_sphere_uT = 0.0;   // algebraic residual RMS, converted to µT (× s²/2R)
  double rms_ellipsoid_uT = 0.0;
  double noise_uT = 0.0;        // σ per axis of the noise the adjusted fit removed
  // The fit failed the residual test (kMaxResidualFraction): the bins hold
  // samples of a disturbance.
  bool disturbed_bins() const noexcept;
  int trimmed = 0;              // always 0 (no trimmed refit any more; kept for compatibility)
};

// What the fit needs of the bins (SoftIronEstimator::TakeMoments): their
// summed moment matrix Σ w ζζᵀ in the frame u = (m − frame_centre)/frame_scale,
// the total weight and the coverage. A plain value (about 900 B, no heap):
// the soft-iron stage hands it to a fit executor (inline, or a thread in the
// daemon; compassd/soft_iron_fit_executor.h) and FitMoments() turns it into
// a fit wherever it runs.
struct SoftIronMoments {
  Eigen::Matrix<double, 10, 10> moments = Eigen::Matrix<double, 10, 10>::Zero();
  double weight = 0.0;
  Eigen::Vector3d frame_centre_uT = Eigen::Vector3d::Zero();
  double frame_scale_uT = 1.0;
  double coverage = 0.0;
};

// A binned sample whose monomials are not yet in its bin's sums
// (SoftIronEstimator's log).
struct SoftIronLoggedSample {
  Eigen::Vector3d mag_device_uT;  // raw m
  int bin;                        // SoftIronEstimator::BinOf of its direction
};

// The samples of one log, handed to a fit by SoftIronEstimator::TakeLog()
// and folded into the bins' sums by SoftIronEstimator::FoldLog(). Plain
// values and a pointer into the estimator's log (no heap).
struct SoftIronLogBatch {
  const SoftIronLoggedSample* samples = nullptr;
  int count = 0;
  bool clear_first = false;  // Clear() was called before these samples
  // The frame the samples were inserted in, and the bins' total weight and
  // coverage after the last of them (what TakeMoments() reports).
  Eigen::Vector3d frame_centre_uT = Eigen::Vector3d::Zero();
  double frame_scale_uT = 1.0;
  double frame_inverse_scale = 1.0;
  double weight = 0.0;
  double coverage = 0.0;
};

class SoftIronEstimator {
 public:
  using Vector10d = Eigen::Matrix<double, 10, 1>;
  using Matrix10d = Eigen::Matrix<double, 10, 10>;
  static constexpr int kFaces = 6;
  static constexpr int kGrid = 4;
  static constexpr int kBinCount = kFaces * kGrid * kGrid;
  // Weight cap of one bin (samples): beyond it the bin's moments fade by
  // (kPerBin − 1)/weight per new sample, so every direction weighs at most
  // kPerBin and a bin remembers about its last kPerBin samples.
  static constexpr int kPerBin = 64;
  static constexpr int kCapacity = kBinCount * kPerBin;  // largest total weight
  static constexpr int kMinFitSamples = 50;
  // Monomials xᵃyᵇzᶜ with a + b + c ≤ 4 (the distinct entries of Σ ζζᵀ),
  // stored in kMonomialSlots (one slot of padding, always 0: an even count
  // is whole SIMD packets, which the compiler vectorises at -O2).
  static constexpr int kMonomials = 35;
  static constexpr int kMonomialSlots = 36;
  using MonomialVector = Eigen::Matrix<double, kMonomialSlots, 1>;
  // Largest RMS residual of an adoptable fit, as a fraction of R: 0.08 R
  // (3.8 µT at 48 µT). Fits of undisturbed data leave sensor noise: 0.4 µT
  // on the simulator, 0.5–0.7 µT on BROAD; a magnet in the bins leaves
  // 20 µT (BROAD trial 29). Above it the bins are cleared.
  static constexpr double kMaxResidualFraction = 0.08;
  // A bin's lazy fading scale is folded into its sums above this (far from
  // overflow: the sums grow with it).
  static constexpr double kRenormaliseScale = 1e100;
  // Samples one log holds (see the header): ≥ 200 + 128 + 1000.
  static constexpr int kLogCapacity = 2048;

  // Direction bin of a (non-zero) vector: cube-map face and cell.
  static int BinOf(const Eigen::Vector3d& direction) noexcept;

  // The frame u = (m − centre)/scale the moments are accumulated in; takes
  // effect only while the estimator is empty (after Clear()). Without it the
  // first Insert() centres the frame on its own sample. The fit does not
  // depend on the frame (translation invariance), only its rounding does.
  void SetFrame(const Eigen::Vector3d& centre_uT, double scale_uT) noexcept;

  // Adds raw sample m (device frame, µT) to the bin of `direction` (the
  // corrected field W (m − c)): its weight at once, its moments through
  // the log (see the header). O(1), noexcept, no allocation (a full log is
  // folded here, O(kLogCapacity), unless a batch is out).
  void Insert(const Eigen::Vector3d& mag_device_uT, const Eigen::Vector3d& direction) noexcept;
  void Clear() noexcept;

  // Hands out the current log (the samples inserted since the last batch)
  // and starts the other one. Call only while no batch is out: the batch
  // stays valid, and is out, until LogReturned().
  SoftIronLogBatch TakeLog() noexcept;
  // Adds a batch's samples to the bins' sums, in order (and clears them
  // first if the batch says so), then, if `out` is given, writes the
  // moments TakeMoments() would have written when the batch was taken.
  // Touches only the sums, never what Insert() and TakeLog() write, so a
  // fit thread may run it while the loop inserts. Each batch exactly once.
  void FoldLog(const SoftIronLogBatch& batch, SoftIronMoments* out) noexcept;
  // The batch handed out has been folded (its fit's result was taken).
  void LogReturned() noexcept { log_out_ = false; }
  // Samples not binned because their log was full while a batch was out.
  uint64_t log_overflows() const noexcept { return log_overflows_; }

  // Total weight of the bins (≈ the samples they remember), rounded.
  int samples() const noexcept { return static_cast<int>(total_weight_ + 0.5); }
  int filled_bins() const noexcept { return filled_bins_; }
  double coverage() const noexcept {
    return static_cast<double>(filled_bins_) / static_cast<double>(kBinCount);
  }

  // Fits the ellipsoid to the bins' moments and runs the adoption tests.
  // centre_uT/scale_uT are accepted for source compatibility and unused (the
  // moments carry their own frame). noexcept, no allocation, O(kBinCount).
  // Fit() is TakeMoments() followed by FitMoments().
  EllipsoidFitResult Fit(const Eigen::Vector3d& centre_uT, double scale_uT,
                         const SoftIronOptions& options, double field_min_uT,
                         double field_max_uT) const noexcept;

  // The bins' summed moments, weight, frame and coverage: everything the fit
  // reads. O(kBinCount) (96 sums of a 10×10 matrix, about 1 µs) and the
  // current log folded into a copy of the sums, noexcept, no allocation.
  // Not while a batch is out (its samples would be missing).
  void TakeMoments(SoftIronMoments* out) const noexcept;

 private:
  struct Bin {
    // The bin's monomial sums Σ w xᵃyᵇzᶜ are sums/scale: fading multiplies
    // scale by weight/(kPerBin − 1) alone, and a new sample adds its
    // monomials × scale, so a full bin costs no more than a filling one.
    MonomialVector sums = MonomialVector::Zero();
    double weight = 0.0;
    double scale = 1.0;
  };
  static void ClearSums(Bin* bins) noexcept;
  static void FoldInto(Bin* bins, const SoftIronLogBatch& batch) noexcept;
  // *out: the moments of `bins`, with the weight, frame and coverage the
  // batch carries (as of its last sample).
  static void SumMoments(const Bin* bins, const SoftIronLogBatch& batch,
                         SoftIronMoments* out) noexcept;
  SoftIronLogBatch CurrentBatch() const noexcept;

  // The sums (FoldLog's side; their own copy of the weights for fading).
  Bin bins_[kBinCount];
  // Insert's side.
  double bin_weight_[kBinCount] = {};
  double total_weight_ = 0.0;
  int filled_bins_ = 0;
  Eigen::Vector3d frame_centre_uT_ = Eigen::Vector3d::Zero();
  double frame_scale_uT_ = 1.0;
  double frame_inverse_scale_ = 1.0;  // 1/frame_scale_uT_
  bool frame_set_ = false;
  SoftIronLoggedSample logs_[2][kLogCapacity];  // not initialised: written before read
  int log_ = 0;            // the log Insert() appends to
  int log_count_ = 0;
  bool log_clear_first_ = false;
  bool log_out_ = false;   // the other log is a batch not yet returned
  uint64_t log_overflows_ = 0;
};

// The ellipsoid fit of FitEllipsoid above over n raw samples (the
// estimator's core, exposed for tests and compass-bench). coverage is the
// caller's figure for test 2. noexcept, no allocation.
EllipsoidFitResult FitEllipsoid(const Eigen::Vector3d* mag_uT, int n,
                                const Eigen::Vector3d& centre_uT, double scale_uT,
                                double coverage, const SoftIronOptions& options,
                                double field_min_uT, double field_max_uT) noexcept;

// The ellipsoid fit and its adoption tests on a moment snapshot
// (SoftIronEstimator::TakeMoments). A pure function of its arguments, so it
// gives the same result on whichever thread it runs. noexcept, no allocation.
EllipsoidFitResult FitMoments(const SoftIronMoments& moments, const SoftIronOptions& options,
                              double field_min_uT, double field_max_uT) noexcept;

// ‖W/∛det W − I‖_F: how far a correction is from "no soft iron".
double SoftIronDeviation(const Eigen::Matrix3d& correction) noexcept;

}  // namespace compassd

#endif  // COMPASSD_SOFT_IRON_ESTIMATOR_H_
