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
// THE FIT (FitEllipsoid)
// ----------------------
// In coordinates centred on and scaled by the current sphere estimate,
// u = (m − c0)/s (s = the sphere's R: every quantity below is O(1)), the
// ellipsoid is a quadric uᵀAu + bᵀu + d = 0 with A positive definite. Its
// scale is fixed by trace A = 3 (A = I + D, D symmetric and traceless: five
// parameters p1…p5), which is a LINEAR normalisation that no near-sphere
// violates, so the fit is ordinary least squares in nine parameters:
//
//     −|u|² = p1(x²−z²) + p2(y²−z²) + 2p3·xy + 2p4·xz + 2p5·yz + bᵀu + d
//           = φ(u)ᵀθ,     θ = (p1…p5, b, d),
//     H θ = g,  H = Σ φφᵀ (9×9),  g = Σ φ·(−|u|²), solved by LDLT.
//
// On noiseless ellipsoid samples the residuals vanish and the fit recovers
// (c, W, R) exactly, whatever the normalisation (test/core checks it). Then
// u_c = −A⁻¹b/2, k = u_cᵀ A u_c − d (> 0 for an ellipsoid), and back in µT
//
//     c = c0 + s·u_c,   W = A^½ / det(A)^{1/6},   R = s·√k / det(A)^{1/6}
//
// (A^½ from the symmetric eigen-decomposition; W is SPD by construction once
// every eigenvalue of A is positive, which is checked).
// That algebraic solution is only the STARTING POINT: with partial coverage
// its errors-in-variables bias is amplified by the poorly conditioned
// directions of H (on 3 figures of eight of a SPHERE device it was 0.15 off
// the identity). Both models are therefore refined on the geometric
// residuals, r = |M (u − u_c)| − 1 for the ellipsoid (M symmetric, 9
// parameters with u_c) and r = |u − u_c| − ρ for the sphere (4), by
// Levenberg–Marquardt (a step is taken only if it lowers Σr²), and the
// tests below use the refined fits; then W = M/∛det M, c = c0 + s·u_c,
// R = s/∛det M.
// The algebraic SPHERE is the sub-model D = 0 (the four parameters b, d alone) of the
// same least-squares problem: its solution comes from the 4×4 lower-right
// block of H. The two residual sums RSS_sphere ≥ RSS_ellipsoid are exact
// quadratic forms (RSS = Σt² − θᵀg at the optimum) and nested, which is
// what the significance test below needs.
//
// ADOPTION TESTS (all must hold; why_not names the first that fails)
// -----------------------------------------------------------------
// 1. Samples: at least kMinFitSamples (50), so the 9-parameter fit has
//    ≥ 40 degrees of freedom for its noise estimate.
// 2. Coverage of directions: the fraction of the kBinCount direction bins
//    (below) holding a sample is at least min_coverage (default 0.15: 3
//    figures of eight fill 0.18–0.36 of them on the simulator). An ellipsoid is
//    observable only from rotations in all directions: one plane of turns
//    (flat on a table) or a few poses leave components of D unresolved.
// 3. Conditioning, as a statistical statement: the covariance of the
//    refined parameters is σ_r² (JᵀJ)⁻¹ with σ_r² = RSS_ellipsoid/(N − 9);
//    the largest 1-σ of the six entries of M (scaled like W) must be at most
//    max_shape_sigma. A W that is wrong by δ turns the corrected field by up
//    to δ rad. The default 0.04 is loose (up to ~2° in the worst direction):
//    with the stricter 0.004 that the heading targets would need, 3 figures
//    of eight never adopt (their σ is 0.01–0.03, compass-bench --scenario
//    softiron), and with 0.04 the adopted W is not accurate enough — which
//    is why the stage ships off (test/bench/README.md). Unobservable
//    directions (planar motion) give a singular or near-singular JᵀJ and an
//    unbounded σ: refused. This test also covers the noise.
// 4. Significance: the ellipsoid explains the samples significantly better
//    than the sphere. With the nested models above,
//        F = ((RSS_sphere − RSS_ellipsoid)/5) / (RSS_ellipsoid/(N − 9))
//    follows an F(5, N − 9) distribution if the device is a sphere; it must
//    exceed min_f_ratio (default 25: for N − 9 ≥ 40 the chance of reaching it
//    from noise alone is below 10⁻¹⁰, so a sphere device never adopts a
//    soft iron by chance, while the smallest soft iron the issue measures,
//    a = 0.05, gives F in the thousands). When the fit passes 1–3 but not
//    this test, the data say "sphere": the caller falls back to W = I.
// 5. Shape: A positive definite, k > 0, the condition number of W at most
//    max_condition (default 2: the simulator accepts up to 10, real devices
//    measured at ≤ 1.35) and R plausible.
//
// THE SAMPLE SET (SoftIronEstimator)
// ----------------------------------
// A fit over the whole history would need unbounded memory and be dominated
// by wherever the device happened to rest or turn most. Samples are instead
// binned by the DIRECTION of the corrected field (the caller's current
// W (m − c)): a cube map, kFaces = 6 faces of kGrid × kGrid cells (96 bins),
// each bin a ring of kPerBin = 8 raw samples, the newest replacing the
// oldest. Every direction the device visited therefore counts about equally
// (the fit is balanced by construction), a device that rests or turns flat
// only refreshes the bins it visits and keeps the rest (the fit keeps its
// coverage), and memory is fixed: 768 samples, 18 KiB. Insert() is O(1), no
// allocation; Fit() is O(kCapacity) per Levenberg–Marquardt step with
// fixed-size 9×9 algebra (about 340 µs in all: calibrator_allocation_test
// prints it), allocation-free too.
//
// ROBUSTNESS: A TRIMMED REFIT
// ---------------------------
// Before W is known the sphere calibrator cannot tell soft iron from a
// disturbance (an a = 0.15 ellipsoid departs from the sphere by ±7 µT, more
// than its gate), so the bins cannot rely on its disturbance verdicts alone.
// Fit() therefore fits twice: over every stored sample, then over those
// whose residual |W (m − c)| − R against the first fit is within kTrimSigmas
// (3.5) robust standard deviations (1.4826 × the median |residual|, the
// Gaussian-consistent scale) or kTrimFloorUt (0.5 µT, a little above the
// sensor noise σ of the simulator and BROAD), whichever is larger. The few
// bins a passing magnet reached are outliers of the first fit and do not
// enter the second; the adoption tests run on the second.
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
  // Learn W while the device is used. Off by default: the learnt W does not
  // meet the heading targets yet (test/bench/README.md).
  bool enabled = false;
  // A known W (e.g. from a bench calibration): used as given, never learnt.
  // Must be symmetric positive definite; it is scaled to det W = 1.
  bool use_known_correction = false;
  Eigen::Matrix3d known_correction = Eigen::Matrix3d::Identity();
  double min_coverage = 0.15;          // fraction of direction bins filled, (0, 1]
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
  double shape_sigma = 0.0;     // largest 1-σ of p1…p5
  double condition = 0.0;       // of W
  double rms_sphere_uT = 0.0;   // algebraic residual RMS, converted to µT (× s/2)
  double rms_ellipsoid_uT = 0.0;
  double noise_uT = 0.0;        // σ per axis of the noise the adjusted fit removed
  // The fit failed the residual test (kMaxResidualFraction): the bins hold
  // samples of a disturbance.
  bool disturbed_bins() const noexcept;
  int trimmed = 0;              // always 0 (no trimmed refit any more; kept for compatibility)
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
  // Largest RMS residual of an adoptable fit, as a fraction of R: 0.04 R
  // (1.9 µT at 48 µT). Fits of undisturbed data leave sensor noise: 0.4 µT
  // on the simulator, 0.5–0.7 µT on BROAD; a magnet in the bins leaves
  // 20 µT (BROAD trial 29). Above it the bins are cleared.
  static constexpr double kMaxResidualFraction = 0.08;

  // Direction bin of a (non-zero) vector: cube-map face and cell.
  static int BinOf(const Eigen::Vector3d& direction) noexcept;

  // The frame u = (m − centre)/scale the moments are accumulated in; takes
  // effect only while the estimator is empty (after Clear()). Without it the
  // first Insert() centres the frame on its own sample. The fit does not
  // depend on the frame (translation invariance), only its rounding does.
  void SetFrame(const Eigen::Vector3d& centre_uT, double scale_uT) noexcept;

  // Adds raw sample m (device frame, µT) to the bin of `direction` (the
  // corrected field W (m − c)). O(1), noexcept, no allocation.
  void Insert(const Eigen::Vector3d& mag_device_uT, const Eigen::Vector3d& direction) noexcept;
  void Clear() noexcept;

  // Total weight of the bins (≈ the samples they remember), rounded.
  int samples() const noexcept { return static_cast<int>(total_weight_ + 0.5); }
  int filled_bins() const noexcept { return filled_bins_; }
  double coverage() const noexcept {
    return static_cast<double>(filled_bins_) / static_cast<double>(kBinCount);
  }

  // Fits the ellipsoid to the bins' moments and runs the adoption tests.
  // centre_uT/scale_uT are accepted for source compatibility and unused (the
  // moments carry their own frame). noexcept, no allocation, O(kBinCount).
  EllipsoidFitResult Fit(const Eigen::Vector3d& centre_uT, double scale_uT,
                         const SoftIronOptions& options, double field_min_uT,
                         double field_max_uT) const noexcept;

 private:
  struct Bin {
    Matrix10d moments = Matrix10d::Zero();  // Σ w ψψᵀ, lower triangle
    double weight = 0.0;
  };
  Bin bins_[kBinCount];
  double total_weight_ = 0.0;
  int filled_bins_ = 0;
  Eigen::Vector3d frame_centre_uT_ = Eigen::Vector3d::Zero();
  double frame_scale_uT_ = 1.0;
  bool frame_set_ = false;
};

// The ellipsoid fit of FitEllipsoid above over n raw samples (the
// estimator's core, exposed for tests and compass-bench). coverage is the
// caller's figure for test 2. noexcept, no allocation.
EllipsoidFitResult FitEllipsoid(const Eigen::Vector3d* mag_uT, int n,
                                const Eigen::Vector3d& centre_uT, double scale_uT,
                                double coverage, const SoftIronOptions& options,
                                double field_min_uT, double field_max_uT) noexcept;

// ‖W/∛det W − I‖_F: how far a correction is from "no soft iron".
double SoftIronDeviation(const Eigen::Matrix3d& correction) noexcept;

}  // namespace compassd

#endif  // COMPASSD_SOFT_IRON_ESTIMATOR_H_
