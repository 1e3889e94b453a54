// compassd — soft-iron estimation (see compassd/soft_iron_estimator.h).
#include "compassd/soft_iron_estimator.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/calibration_checks.h"

namespace compassd {
namespace {

constexpr const char* kDisturbedBins =
    "the residuals are too large for an undisturbed ellipsoid (a disturbance in the bins)";
using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector10d = SoftIronEstimator::Vector10d;
using Matrix10d = SoftIronEstimator::Matrix10d;
using MonomialVector = SoftIronEstimator::MonomialVector;

// ζ = (x², y², z², xy, xz, yz, x, y, z, 1): the monomials of degree ≤ 2.
// The bins accumulate Σ w ζζᵀ; every entry is a sum of one monomial of
// degree ≤ 4, which is what the noise correction below needs.
Vector10d Monomials(const Eigen::Vector3d& u) noexcept {
  const double x = u.x(), y = u.y(), z = u.z();
  Vector10d zeta;
  zeta << x * x, y * y, z * z, x * y, x * z, y * z, x, y, z, 1.0;
  return zeta;
}
constexpr int kExp[10][3] = {{2, 0, 0}, {0, 2, 0}, {0, 0, 2}, {1, 1, 0}, {1, 0, 1},
                             {0, 1, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}};

// The kMonomials monomials xᵃyᵇzᶜ (a + b + c ≤ 4) the bins sum, by degree;
// each of degree ≥ 1 is an earlier one (its parent) times x, y or z.
constexpr int kMonomials = SoftIronEstimator::kMonomials;
struct MonomialTable {
  int exponent[kMonomials][3] = {};  // (a, b, c)
  int index[5][5][5] = {};           // of xᵃyᵇzᶜ
};
constexpr MonomialTable MakeMonomialTable() {
  MonomialTable t;
  int k = 0;
  for (int d = 0; d <= 4; ++d)
    for (int a = d; a >= 0; --a)
      for (int b = d - a; b >= 0; --b) {
        const int c = d - a - b;
        t.index[a][b][c] = k;
        t.exponent[k][0] = a, t.exponent[k][1] = b, t.exponent[k][2] = c;
        ++k;
      }
  return t;
}
constexpr MonomialTable kMonomialTable = MakeMonomialTable();
static_assert(kMonomialTable.index[0][0][4] == kMonomials - 1);

// p[k] = the k-th monomial of u in kMonomialTable's order (p[0] = 1): each
// degree's block is x times the whole block before it, then y times its
// entries without x, then z times its pure power of z (34 products, the
// x-runs contiguous so they vectorise). Checked against the table at
// compile time below.
template <typename Vector>
constexpr void MonomialPowers(double x, double y, double z, Vector& p) noexcept {
  p[0] = 1.0, p[1] = x, p[2] = y, p[3] = z;
  for (int k = 0; k < 3; ++k) p[4 + k] = x * p[1 + k];     // x², xy, xz
  p[7] = y * y, p[8] = y * z, p[9] = z * z;
  for (int k = 0; k < 6; ++k) p[10 + k] = x * p[4 + k];    // x³ … xz²
  p[16] = y * p[7], p[17] = y * p[8], p[18] = y * p[9], p[19] = z * p[9];
  for (int k = 0; k < 10; ++k) p[20 + k] = x * p[10 + k];  // x⁴ … xz³
  p[30] = y * p[16], p[31] = y * p[17], p[32] = y * p[18], p[33] = y * p[19];
  p[34] = z * p[19];
  p[35] = 0.0;  // the padding slot
}
constexpr bool MonomialPowersMatchTable() {
  double p[SoftIronEstimator::kMonomialSlots] = {};
  MonomialPowers(2.0, 3.0, 5.0, p);
  for (int k = 0; k < kMonomials; ++k) {
    double expected = 1.0;
    for (int i = 0; i < kMonomialTable.exponent[k][0]; ++i) expected *= 2.0;
    for (int i = 0; i < kMonomialTable.exponent[k][1]; ++i) expected *= 3.0;
    for (int i = 0; i < kMonomialTable.exponent[k][2]; ++i) expected *= 5.0;
    if (p[k] != expected) return false;
  }
  return true;
}
static_assert(MonomialPowersMatchTable());

// ψ = T ζ = (x² − z², y² − z², 2xy, 2xz, 2yz, x, y, z, 1, −|u|²).
Matrix10d RegressorMap() noexcept {
  Matrix10d t = Matrix10d::Zero();
  t(0, 0) = 1, t(0, 2) = -1, t(1, 1) = 1, t(1, 2) = -1, t(2, 3) = 2, t(3, 4) = 2, t(4, 5) = 2;
  t(5, 6) = 1, t(6, 7) = 1, t(7, 8) = 1, t(8, 9) = 1, t(9, 0) = -1, t(9, 1) = -1, t(9, 2) = -1;
  return t;
}

// The monomial sums S[a][b][c] = Σ w xᵃ yᵇ zᶜ (a + b + c ≤ 4) read off the
// moment matrix, and their noise-corrected versions: with isotropic
// Gaussian noise of variance v per axis, E[h_k(x + n)] = x^k for the
// Hermite-like h0 = 1, h1 = x, h2 = x² − v, h3 = x³ − 3vx,
// h4 = x⁴ − 6vx² + 3v², and independent axes multiply, so
// Σ w h_a(x) h_b(y) h_c(z) estimates the noise-free sum without bias.
struct MonomialSums {
  double s[5][5][5] = {};
  explicit MonomialSums(const Matrix10d& m_lower) noexcept {
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j <= i; ++j)
        s[kExp[i][0] + kExp[j][0]][kExp[i][1] + kExp[j][1]][kExp[i][2] + kExp[j][2]] =
            m_lower(i, j);
  }
  // Corrected moment matrix Σ w ζζᵀ of the noise-free samples.
  Matrix10d Corrected(double v) const noexcept {
    // h_k(x) = Σ_j coef[k][j] x^j.
    const double coef[5][5] = {{1, 0, 0, 0, 0},
                               {0, 1, 0, 0, 0},
                               {-v, 0, 1, 0, 0},
                               {0, -3 * v, 0, 1, 0},
                               {3 * v * v, 0, -6 * v, 0, 1}};
    Matrix10d out;
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j <= i; ++j) {
        const int a = kExp[i][0] + kExp[j][0], b = kExp[i][1] + kExp[j][1],
                  c = kExp[i][2] + kExp[j][2];
        double sum = 0.0;
        for (int p = a; p >= 0; p -= 2)
          for (int q = b; q >= 0; q -= 2)
            for (int r = c; r >= 0; r -= 2) sum += coef[a][p] * coef[b][q] * coef[c][r] * s[p][q][r];
        out(i, j) = out(j, i) = sum;
      }
    return out;
  }
};

// Q = T M Tᵀ: the moments of ψ = (φ, t) from those of ζ.
Matrix10d RegressorMoments(const Matrix10d& m) noexcept {
  static const Matrix10d t = RegressorMap();
  return t * m * t.transpose();
}

// min over θ of Σ (t − φᵀθ)² for the moment matrix q: the Schur complement
// tt − gᵀH⁻¹g; NaN if H is not positive definite.
double MinimumRss(const Matrix10d& q, Vector9d* theta) noexcept {
  const Matrix9d H = q.topLeftCorner<9, 9>();
  const Eigen::LDLT<Matrix9d> ldlt(H);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return NAN;
  *theta = ldlt.solve(q.col(9).head<9>());
  return q(9, 9) - theta->dot(q.col(9).head<9>());
}

// The fit and its adoption tests from the moment matrix Q = Σ w ψψᵀ
// (lower triangle), total weight n, in the frame (centre_uT, scale_uT).
EllipsoidFitResult SolveMoments(const Matrix10d& m_lower, double n, const Eigen::Vector3d& centre_uT,
                                double scale_uT, double coverage, const SoftIronOptions& options,
                                double field_min_uT, double field_max_uT) noexcept {
  EllipsoidFitResult r;
  r.samples = static_cast<int>(std::lround(n));
  r.coverage = coverage;
  if (!(n >= SoftIronEstimator::kMinFitSamples)) {
    r.why_not = "too few samples";
    return r;
  }
  const MonomialSums sums(m_lower);
  const Matrix10d q = RegressorMoments(sums.Corrected(0.0));
  const Matrix9d H = q.topLeftCorner<9, 9>();
  const Vector9d g = q.col(9).head<9>();
  const double tt = q(9, 9);
  const Eigen::LDLT<Matrix9d> ldlt(H);
  const Eigen::Matrix4d Hs = H.bottomRightCorner<4, 4>();
  const Eigen::LDLT<Eigen::Matrix4d> ldlt_sphere(Hs);
  if (ldlt.info() != Eigen::Success || ldlt_sphere.info() != Eigen::Success ||
      !(ldlt.vectorD().minCoeff() > 1e-12 * H.diagonal().maxCoeff()) ||
      !(ldlt_sphere.vectorD().minCoeff() > 0.0)) {
    r.why_not = "the samples do not determine an ellipsoid (singular normal matrix)";
    return r;
  }
  // Adjusted least squares: the noise variance v (frame units) at which
  // the noise-corrected residual minimum vanishes (see the header); found
  // by a safeguarded secant on f(v) = min_θ RSS_v(θ), decreasing in v.
  Vector9d theta = ldlt.solve(g);
  const double rss0 = tt - theta.dot(g);
  double v = 0.0;
  if (rss0 > 0.0) {
    double lo = 0.0, f_lo = rss0, hi = rss0 / n, f_hi = NAN;
    Vector9d th;
    for (int k = 0; k < 8 && !(f_hi < 0.0); ++k, hi *= 2.0) {
      f_hi = MinimumRss(RegressorMoments(sums.Corrected(hi)), &th);
      if (std::isnan(f_hi)) f_hi = -1.0;  // over-corrected: H indefinite
      if (f_hi < 0.0) break;
      lo = hi, f_lo = f_hi;
    }
    if (f_hi < 0.0) {
      // f is nearly linear in v (its v² terms are O(v²) against O(v)):
      // regula falsi reaches 1e-4 of v in a few steps; a step that stalls
      // (the same end moved twice) bisects.
      int same_side = 0;
      for (int k = 0; k < 30; ++k) {
        double mid = lo - f_lo * (hi - lo) / (f_hi - f_lo);
        if (!(mid > lo && mid < hi) || same_side >= 2) mid = 0.5 * (lo + hi), same_side = 0;
        double f = MinimumRss(RegressorMoments(sums.Corrected(mid)), &th);
        if (std::isnan(f)) f = -1.0;
        if (f >= 0.0) {
          same_side = f_lo >= 0.0 && lo > 0.0 ? same_side + 1 : 0;
          lo = mid, f_lo = f;
        } else {
          hi = mid, f_hi = f;
          same_side = 0;
        }
        if (hi - lo <= 1e-4 * hi || std::abs(f) <= 1e-9 * rss0) break;
      }
      v = lo;
    }
  }
  const Matrix10d q_c = RegressorMoments(sums.Corrected(v));
  const double f_c = MinimumRss(q_c, &theta);
  if (std::isnan(f_c) || !theta.allFinite()) {
    r.why_not = "the samples do not determine an ellipsoid (singular normal matrix)";
    return r;
  }
  const Eigen::LDLT<Eigen::Matrix4d> ldlt_sphere_c(q_c.block<4, 4>(5, 5));
  if (ldlt_sphere_c.info() != Eigen::Success || !(ldlt_sphere_c.vectorD().minCoeff() > 0.0)) {
    r.why_not = "the samples do not determine an ellipsoid (singular normal matrix)";
    return r;
  }
  const Eigen::Vector4d theta_sphere = ldlt_sphere_c.solve(q_c.col(9).segment<4>(5));
  // Residual sums of the corrected estimates on the measured samples.
  Eigen::Matrix<double, 10, 1> ext;
  ext.head<9>() = -theta;
  ext(9) = 1.0;
  const double rss = std::max(ext.dot(q * ext), 0.0);
  Eigen::Matrix<double, 10, 1> ext_s = Eigen::Matrix<double, 10, 1>::Zero();
  ext_s.segment<4>(5) = -theta_sphere;
  ext_s(9) = 1.0;
  const double rss_sphere = std::max(ext_s.dot(q * ext_s), rss);
  r.noise_uT = std::sqrt(v) * scale_uT;
  Eigen::Matrix3d A;
  A << 1 + theta(0), theta(2), theta(3),
       theta(2), 1 + theta(1), theta(4),
       theta(3), theta(4), 1 - theta(0) - theta(1);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> shape(A);
  const Eigen::Vector3d lambda = shape.eigenvalues();
  if (shape.info() != Eigen::Success || !(lambda.minCoeff() > 0.0)) {
    r.why_not = "the fitted quadric is not an ellipsoid";
    return r;
  }
  const Eigen::Matrix3d& V = shape.eigenvectors();
  const Eigen::Vector3d centre_u =
      -0.5 * V * (V.transpose() * theta.segment<3>(5)).cwiseQuotient(lambda);
  const double k = centre_u.dot(A * centre_u) - theta(8);
  if (!(k > 0.0)) {
    r.why_not = "the fitted quadric is not an ellipsoid";
    return r;
  }
  // |M (u − u_c)| = 1 with M = (A/k)^½; W = M/∛det M, R = s/∛det M.
  const Eigen::Vector3d m_eig = (lambda / k).cwiseSqrt();
  const double cbrt_det = std::cbrt(m_eig.prod());
  r.correction = V * (m_eig / cbrt_det).asDiagonal() * V.transpose();
  r.correction = (0.5 * (r.correction + r.correction.transpose())).eval();
  r.offset_uT = centre_uT + scale_uT * centre_u;
  r.field_uT = scale_uT / cbrt_det;
  r.condition = m_eig.maxCoeff() / m_eig.minCoeff();
  // Algebraic residual e = t − φᵀθ = −k (ρ'² − 1) ≈ −2ρ0·δ in frame units,
  // with ρ0 = R/s the fitted radius in the frame (k ≈ ρ0²) and δ the radial
  // distance in the frame: δ·s = e·s²/(2R) µT.
  const double to_uT = 0.5 * scale_uT * scale_uT / r.field_uT;
  r.rms_ellipsoid_uT = to_uT * std::sqrt(rss / n);
  r.rms_sphere_uT = to_uT * std::sqrt(rss_sphere / n);
  const double dof = n - 9.0;
  const double sigma2 = rss / dof;
  r.f_ratio = rss > 0.0 ? ((rss_sphere - rss) / 5.0) / sigma2
                        : (rss_sphere > 0.0 ? INFINITY : 0.0);
  // Covariance of p1…p5: σ² (H⁻¹) top-left; D's six entries are linear in
  // them (D22 = −p1 − p2) and W ≈ I + D/2 to first order.
  Eigen::Matrix<double, 9, 5> unit = Eigen::Matrix<double, 9, 5>::Zero();
  unit.topRows<5>().setIdentity();
  const Eigen::Matrix<double, 9, 5> h_inv_cols = ldlt.solve(unit);
  const Eigen::Matrix<double, 5, 5> cov_p = sigma2 * h_inv_cols.topRows<5>();
  Eigen::Matrix<double, 6, 5> l = Eigen::Matrix<double, 6, 5>::Zero();
  l(0, 0) = 1, l(1, 1) = 1, l(2, 0) = -1, l(2, 1) = -1, l(3, 2) = 1, l(4, 3) = 1, l(5, 4) = 1;
  const Eigen::Matrix<double, 6, 1> var_d = (l * cov_p * l.transpose()).diagonal();
  r.shape_sigma = 0.5 * std::sqrt(std::max(var_d.maxCoeff(), 0.0));
  if (!std::isfinite(r.shape_sigma)) r.shape_sigma = INFINITY;
  // Covariance of the centre u_c (A u_c = −b/2): du_c = −A⁻¹ (dA u_c + db/2),
  // dA/dp1 = diag(1, 0, −1), dA/dp2 = diag(0, 1, −1), dA/dp3..5 the
  // symmetric unit pairs (xy, xz, yz); d does not move the centre.
  const Eigen::Matrix3d a_inv = V * lambda.cwiseInverse().asDiagonal() * V.transpose();
  Eigen::Matrix<double, 3, 9> jac = Eigen::Matrix<double, 3, 9>::Zero();
  jac.col(0) = -a_inv * Eigen::Vector3d(centre_u.x(), 0.0, -centre_u.z());
  jac.col(1) = -a_inv * Eigen::Vector3d(0.0, centre_u.y(), -centre_u.z());
  jac.col(2) = -a_inv * Eigen::Vector3d(centre_u.y(), centre_u.x(), 0.0);
  jac.col(3) = -a_inv * Eigen::Vector3d(centre_u.z(), 0.0, centre_u.x());
  jac.col(4) = -a_inv * Eigen::Vector3d(0.0, centre_u.z(), centre_u.y());
  jac.block<3, 3>(0, 5) = -0.5 * a_inv;
  const Eigen::Matrix<double, 9, 3> h_inv_jt = ldlt.solve(jac.transpose());
  const Eigen::Vector3d var_c = sigma2 * (jac * h_inv_jt).diagonal();
  r.offset_sigma_uT = scale_uT * std::sqrt(std::max(var_c.maxCoeff(), 0.0));
  if (!std::isfinite(r.offset_sigma_uT)) r.offset_sigma_uT = INFINITY;

  if (coverage < options.min_coverage) {
    r.why_not = "too little coverage of directions";
    return r;
  }
  if (!(r.shape_sigma <= options.max_shape_sigma)) {
    r.why_not = "the shape is too uncertain (poor conditioning)";
    return r;
  }
  if (!(r.condition <= options.max_condition)) {
    r.why_not = "the ellipsoid is implausibly elongated";
    return r;
  }
  if (!(r.field_uT >= field_min_uT && r.field_uT <= field_max_uT) || !r.offset_uT.allFinite()) {
    r.why_not = "implausible field magnitude";
    return r;
  }
  if (!(r.rms_ellipsoid_uT <= SoftIronEstimator::kMaxResidualFraction * r.field_uT)) {
    r.why_not = kDisturbedBins;
    return r;
  }
  if (!(r.f_ratio >= options.min_f_ratio)) {
    r.why_not = "the sphere explains the samples as well";
    r.sphere_suffices = true;
    return r;
  }
  r.adoptable = true;
  return r;
}

}  // namespace

bool SoftIronOptions::Validate(std::string* error) const {
  using internal::CheckRange;
  constexpr std::string_view t = "calibration.soft_iron";
  if (!CheckRange(t, "min_coverage", min_coverage, 0.0, 1.0, true, error) ||
      !CheckRange(t, "max_shape_sigma", max_shape_sigma, 0.0, 1.0, true, error) ||
      !CheckRange(t, "min_f_ratio", min_f_ratio, 1.0, 1e6, false, error) ||
      !CheckRange(t, "max_condition", max_condition, 1.0, 10.0, false, error) ||
      !CheckRange(t, "refit_interval_samples", refit_interval_samples, 10, 100000, false, error))
    return false;
  if (use_known_correction) {
    const Eigen::Matrix3d& w = known_correction;
    if (!w.allFinite() || (w - w.transpose()).norm() > 1e-9 * std::max(1.0, w.norm()))
      return internal::Fail(error, "calibration.soft_iron.correction: must be a finite symmetric "
                                   "3x3 matrix (the correction W in mag_cal = W (m - c))");
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(w);
    const Eigen::Vector3d l = eig.eigenvalues();
    if (!(l.minCoeff() > 0.0) || l.maxCoeff() / l.minCoeff() > 10.0)
      return internal::Fail(error, "calibration.soft_iron.correction: must be positive definite "
                                   "with a condition number <= 10, got eigenvalues " +
                                       internal::Num(l(0)) + ", " + internal::Num(l(1)) + ", " +
                                       internal::Num(l(2)));
  }
  return true;
}

int SoftIronEstimator::BinOf(const Eigen::Vector3d& d) noexcept {
  const Eigen::Vector3d a = d.cwiseAbs();
  int axis = 0;
  if (a(1) > a(axis)) axis = 1;
  if (a(2) > a(axis)) axis = 2;
  const double inverse_major = 1.0 / (a(axis) > 0.0 ? a(axis) : 1.0);
  const int face = 2 * axis + (d(axis) < 0.0 ? 1 : 0);
  static constexpr int kNext[3] = {1, 2, 0}, kAfterNext[3] = {2, 0, 1};
  const double s = d(kNext[axis]) * inverse_major,  // in [−1, 1]
      t = d(kAfterNext[axis]) * inverse_major;
  auto cell = [](double v) {
    int c = static_cast<int>((v + 1.0) * 0.5 * kGrid);
    return std::clamp(c, 0, kGrid - 1);
  };
  return (face * kGrid + cell(s)) * kGrid + cell(t);
}

void SoftIronEstimator::SetFrame(const Eigen::Vector3d& centre_uT, double scale_uT) noexcept {
  if (total_weight_ > 0.0 || !centre_uT.allFinite() || !(scale_uT > 0.0)) return;
  frame_centre_uT_ = centre_uT;
  frame_scale_uT_ = scale_uT;
  frame_inverse_scale_ = 1.0 / scale_uT;
  frame_set_ = true;
}

void SoftIronEstimator::Insert(const Eigen::Vector3d& m, const Eigen::Vector3d& direction) noexcept {
  if (!m.allFinite() || !direction.allFinite() || direction.squaredNorm() == 0.0) return;
  if (log_count_ == kLogCapacity) {  // full
    if (log_out_) {  // the other log is still being folded: not binned
      ++log_overflows_;
      return;
    }
    FoldInto(bins_, CurrentBatch());
    log_count_ = 0;
    log_clear_first_ = false;
  }
  if (!frame_set_) {  // no frame given: centred on the first sample, scaled by |direction|
    frame_centre_uT_ = m;
    frame_scale_uT_ = direction.norm();
    frame_inverse_scale_ = 1.0 / frame_scale_uT_;
    frame_set_ = true;
  }
  // The weights as FoldInto() keeps them for the sums (see there).
  const int bin = BinOf(direction);
  double& weight = bin_weight_[bin];
  if (weight + 1.0 > kPerBin) {
    total_weight_ -= weight - (kPerBin - 1.0);
    weight = kPerBin - 1.0;
  }
  if (weight == 0.0) ++filled_bins_;
  weight += 1.0;
  total_weight_ += 1.0;
  SoftIronLoggedSample& logged = logs_[log_][log_count_++];
  logged.mag_device_uT = m;
  logged.bin = bin;
}

void SoftIronEstimator::FoldInto(Bin* bins, const SoftIronLogBatch& batch) noexcept {
  if (batch.clear_first) ClearSums(bins);
  for (int i = 0; i < batch.count; ++i) {
    const SoftIronLoggedSample& logged = batch.samples[i];
    Bin& bin = bins[logged.bin];
    if (bin.weight + 1.0 > kPerBin) {  // capped: the bin's older samples fade
      // by keep = (kPerBin − 1)/weight, lazily: the stored sums are not
      // touched, the scale grows by 1/keep, and the weight becomes kPerBin − 1.
      bin.scale *= bin.weight * (1.0 / (kPerBin - 1.0));
      bin.weight = kPerBin - 1.0;
      if (bin.scale > kRenormaliseScale) {  // every ~15000 samples of one bin
        bin.sums *= 1.0 / bin.scale;
        bin.scale = 1.0;
      }
    }
    MonomialVector p;
    const Eigen::Vector3d u = (logged.mag_device_uT - batch.frame_centre_uT) * batch.frame_inverse_scale;
    MonomialPowers(u.x(), u.y(), u.z(), p);
    bin.sums.noalias() += bin.scale * p;
    bin.weight += 1.0;
  }
}

void SoftIronEstimator::ClearSums(Bin* bins) noexcept {
  for (int b = 0; b < kBinCount; ++b) {
    bins[b].sums.setZero();
    bins[b].weight = 0.0;
    bins[b].scale = 1.0;
  }
}

void SoftIronEstimator::Clear() noexcept {
  for (double& weight : bin_weight_) weight = 0.0;
  total_weight_ = 0.0;
  filled_bins_ = 0;
  frame_set_ = false;
  log_count_ = 0;
  log_clear_first_ = true;  // the sums, at the next fold
}

SoftIronLogBatch SoftIronEstimator::CurrentBatch() const noexcept {
  SoftIronLogBatch batch;
  batch.samples = logs_[log_];
  batch.count = log_count_;
  batch.clear_first = log_clear_first_;
  batch.frame_centre_uT = frame_centre_uT_;
  batch.frame_scale_uT = frame_scale_uT_;
  batch.frame_inverse_scale = frame_inverse_scale_;
  batch.weight = total_weight_;
  batch.coverage = coverage();
  return batch;
}

SoftIronLogBatch SoftIronEstimator::TakeLog() noexcept {
  const SoftIronLogBatch batch = CurrentBatch();
  log_ ^= 1;
  log_count_ = 0;
  log_clear_first_ = false;
  log_out_ = true;
  return batch;
}

void SoftIronEstimator::FoldLog(const SoftIronLogBatch& batch, SoftIronMoments* out) noexcept {
  FoldInto(bins_, batch);
  if (out != nullptr) SumMoments(bins_, batch, out);
}

void SoftIronEstimator::SumMoments(const Bin* bins, const SoftIronLogBatch& batch,
                                   SoftIronMoments* out) noexcept {
  MonomialVector sums = MonomialVector::Zero();
  for (int b = 0; b < kBinCount; ++b)
    if (bins[b].weight > 0.0) sums.noalias() += (1.0 / bins[b].scale) * bins[b].sums;
  // Σ ζ_i ζ_j is the sum of the monomial of exponent kExp[i] + kExp[j].
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      out->moments(i, j) = sums[kMonomialTable.index[kExp[i][0] + kExp[j][0]]
                                                     [kExp[i][1] + kExp[j][1]]
                                                     [kExp[i][2] + kExp[j][2]]];
  out->weight = batch.weight;
  out->frame_centre_uT = batch.frame_centre_uT;
  out->frame_scale_uT = batch.frame_scale_uT;
  out->coverage = batch.coverage;
}

void SoftIronEstimator::TakeMoments(SoftIronMoments* out) const noexcept {
  const SoftIronLogBatch batch = CurrentBatch();
  if (batch.count == 0 && !batch.clear_first) {
    SumMoments(bins_, batch, out);
  } else {  // the current log folded into a copy of the sums
    Bin folded[kBinCount];
    std::copy(bins_, bins_ + kBinCount, folded);
    FoldInto(folded, batch);
    SumMoments(folded, batch, out);
  }
}

EllipsoidFitResult SoftIronEstimator::Fit(const Eigen::Vector3d&, double,
                                          const SoftIronOptions& options, double field_min_uT,
                                          double field_max_uT) const noexcept {
  SoftIronMoments moments;
  TakeMoments(&moments);
  return FitMoments(moments, options, field_min_uT, field_max_uT);
}

EllipsoidFitResult FitMoments(const SoftIronMoments& m, const SoftIronOptions& options,
                              double field_min_uT, double field_max_uT) noexcept {
  return SolveMoments(m.moments, m.weight, m.frame_centre_uT, m.frame_scale_uT, m.coverage,
                      options, field_min_uT, field_max_uT);
}

EllipsoidFitResult FitEllipsoid(const Eigen::Vector3d* mag_uT, int n,
                                const Eigen::Vector3d& centre_uT, double scale_uT,
                                double coverage, const SoftIronOptions& options,
                                double field_min_uT, double field_max_uT) noexcept {
  Matrix10d q = Matrix10d::Zero();
  int used = 0;
  for (int i = 0; i < n; ++i) {
    if (!mag_uT[i].allFinite()) continue;
    q.selfadjointView<Eigen::Lower>().rankUpdate(Monomials((mag_uT[i] - centre_uT) / scale_uT));
    ++used;
  }
  return SolveMoments(q, used, centre_uT, scale_uT, coverage, options, field_min_uT,
                      field_max_uT);
}

bool EllipsoidFitResult::disturbed_bins() const noexcept { return why_not == kDisturbedBins; }

double SoftIronDeviation(const Eigen::Matrix3d& w) noexcept {
  const double det = w.determinant();
  if (!(det > 0.0)) return INFINITY;
  return (w / std::cbrt(det) - Eigen::Matrix3d::Identity()).norm();
}

}  // namespace compassd
