// compassd — soft-iron estimation (see compassd/soft_iron_estimator.h).
#include "compassd/soft_iron_estimator.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/calibration_checks.h"

namespace compassd {
namespace {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// Normal equations of the 9-parameter trace-normalised quadric fit.
struct Accumulator {
  Matrix9d H = Matrix9d::Zero();
  Vector9d g = Vector9d::Zero();
  double tt = 0.0;  // Σ t², t = −|u|²
  int n = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double inv_scale = 1.0;

  void Add(const Eigen::Vector3d& m) noexcept {
    const Eigen::Vector3d u = (m - centre) * inv_scale;
    const double x = u.x(), y = u.y(), z = u.z();
    Vector9d phi;
    phi << x * x - z * z, y * y - z * z, 2 * x * y, 2 * x * z, 2 * y * z, x, y, z, 1.0;
    const double t = -u.squaredNorm();
    H.selfadjointView<Eigen::Lower>().rankUpdate(phi);
    g += phi * t;
    tt += t * t;
    ++n;
  }
};

// Gauss–Newton refinement of the geometric residuals (see the header) in
// the centred, scaled coordinates u: the ellipsoid |M (u − u_c)| = 1 (M
// symmetric, 6 parameters, and u_c) and the sphere |u − u_c| = ρ.
constexpr int kGaussNewtonIterations = 5;

// Symmetric-matrix parameter k ↔ entry (i, j): diagonal first.
constexpr int kRow[6] = {0, 1, 2, 0, 0, 1};
constexpr int kCol[6] = {0, 1, 2, 1, 2, 2};

struct GeometricFit {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centre_u = Eigen::Vector3d::Zero();
  double rss = 0.0;
  Matrix9d normal = Matrix9d::Identity();  // JᵀJ at the solution
  bool ok = false;
};

// J, JᵀJ, Jᵀr and the RSS of the ellipsoid model at (M, u_c).
double EvaluateEllipsoid(const Eigen::Vector3d* u, int n, const Eigen::Matrix3d& M,
                         const Eigen::Vector3d& centre_u, Matrix9d* jtj, Vector9d* jtr) noexcept {
  jtj->setZero();
  jtr->setZero();
  double rss = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d v = u[i] - centre_u;
    const Eigen::Vector3d y = M * v;
    const double rho = y.norm();
    if (!(rho > 0.0)) continue;
    const Eigen::Vector3d nrm = y / rho;
    const double r = rho - 1.0;
    Vector9d j;
    for (int k = 0; k < 6; ++k)
      j(k) = kRow[k] == kCol[k] ? nrm(kRow[k]) * v(kRow[k])
                                : nrm(kRow[k]) * v(kCol[k]) + nrm(kCol[k]) * v(kRow[k]);
    j.tail<3>() = -(M * nrm);
    jtj->selfadjointView<Eigen::Lower>().rankUpdate(j);
    *jtr += j * r;
    rss += r * r;
  }
  *jtj = jtj->selfadjointView<Eigen::Lower>();
  return rss;
}

// Levenberg–Marquardt: a step is taken only if it lowers the RSS.
GeometricFit RefineEllipsoid(const Eigen::Vector3d* u, int n, const Eigen::Matrix3d& m0,
                             const Eigen::Vector3d& c0) noexcept {
  GeometricFit f;
  f.M = m0;
  f.centre_u = c0;
  Vector9d jtr;
  f.rss = EvaluateEllipsoid(u, n, f.M, f.centre_u, &f.normal, &jtr);
  double lambda = 1e-3;
  for (int iteration = 0; iteration < 4 * kGaussNewtonIterations; ++iteration) {
    Matrix9d damped = f.normal;
    damped.diagonal() *= 1.0 + lambda;
    const Eigen::LDLT<Matrix9d> ldlt(damped);
    if (ldlt.info() != Eigen::Success) break;
    const Vector9d step = ldlt.solve(-jtr);
    if (!step.allFinite()) break;
    Eigen::Matrix3d m = f.M;
    for (int k = 0; k < 6; ++k) {
      m(kRow[k], kCol[k]) += step(k);
      if (kRow[k] != kCol[k]) m(kCol[k], kRow[k]) += step(k);
    }
    const Eigen::Vector3d c = f.centre_u + step.tail<3>();
    Matrix9d jtj_new;
    Vector9d jtr_new;
    const double rss = EvaluateEllipsoid(u, n, m, c, &jtj_new, &jtr_new);
    if (rss < f.rss) {
      const bool converged = f.rss - rss < 1e-12 * f.rss;
      f.M = m, f.centre_u = c, f.rss = rss, f.normal = jtj_new, jtr = jtr_new;
      lambda = std::max(lambda * 0.1, 1e-9);
      if (converged) break;
    } else {
      lambda *= 10.0;
      if (lambda > 1e6) break;
    }
  }
  f.ok = f.M.allFinite() && f.centre_u.allFinite();
  return f;
}

double RefineSphereRss(const Eigen::Vector3d* u, int n, Eigen::Vector3d centre_u,
                       double radius) noexcept {
  double rss = 0.0;
  for (int iteration = 0; iteration <= kGaussNewtonIterations; ++iteration) {
    Eigen::Matrix4d jtj = Eigen::Matrix4d::Zero();
    Eigen::Vector4d jtr = Eigen::Vector4d::Zero();
    rss = 0.0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d v = u[i] - centre_u;
      const double rho = v.norm();
      if (!(rho > 0.0)) continue;
      const double r = rho - radius;
      Eigen::Vector4d j;
      j.head<3>() = -v / rho;
      j(3) = -1.0;
      jtj += j * j.transpose();
      jtr += j * r;
      rss += r * r;
    }
    if (iteration == kGaussNewtonIterations) break;
    const Eigen::Vector4d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite() || step.norm() > 0.5) break;  // a sphere near the start: small steps
    centre_u += step.head<3>();
    radius += step(3);
  }
  return rss;
}

EllipsoidFitResult Solve(Accumulator* acc, const Eigen::Vector3d* u, double scale_uT,
                         double coverage, const SoftIronOptions& options, double field_min_uT,
                         double field_max_uT) noexcept {
  EllipsoidFitResult r;
  r.samples = acc->n;
  r.coverage = coverage;
  if (acc->n < SoftIronEstimator::kMinFitSamples) {
    r.why_not = "too few samples";
    return r;
  }
  // 1. The algebraic fit: the starting point.
  const Matrix9d H = acc->H.selfadjointView<Eigen::Lower>();
  const Eigen::LDLT<Matrix9d> ldlt(H);
  const Eigen::Matrix4d Hs = H.bottomRightCorner<4, 4>();
  const Eigen::LDLT<Eigen::Matrix4d> ldlt_sphere(Hs);
  if (ldlt.info() != Eigen::Success || ldlt_sphere.info() != Eigen::Success ||
      !(ldlt.vectorD().minCoeff() > 1e-12 * H.diagonal().maxCoeff()) ||
      !(ldlt_sphere.vectorD().minCoeff() > 0.0)) {
    r.why_not = "the samples do not determine an ellipsoid (singular normal matrix)";
    return r;
  }
  const Vector9d theta = ldlt.solve(acc->g);
  const Eigen::Vector4d theta_sphere = ldlt_sphere.solve(acc->g.tail<4>());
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
  const Eigen::Vector3d centre_alg = -0.5 * shape.eigenvectors() *
                                     (shape.eigenvectors().transpose() * theta.segment<3>(5))
                                         .cwiseQuotient(lambda);
  const double k = centre_alg.dot(A * centre_alg) - theta(8);
  if (!(k > 0.0)) {
    r.why_not = "the fitted quadric is not an ellipsoid";
    return r;
  }
  const Eigen::Matrix3d m0 = shape.eigenvectors() * (lambda / k).cwiseSqrt().asDiagonal() *
                             shape.eigenvectors().transpose();
  // 2. Geometric refinement of both models.
  const GeometricFit geo = RefineEllipsoid(u, acc->n, m0, centre_alg);
  const Eigen::Vector3d sphere_centre = -0.5 * theta_sphere.head<3>();
  const double sphere_r2 = sphere_centre.squaredNorm() - theta_sphere(3);
  const double rss_sphere_geo =
      RefineSphereRss(u, acc->n, sphere_centre, sphere_r2 > 0.0 ? std::sqrt(sphere_r2) : 1.0);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> m_shape(geo.M);
  if (!geo.ok || m_shape.info() != Eigen::Success || !(m_shape.eigenvalues().minCoeff() > 0.0)) {
    r.why_not = "the fitted quadric is not an ellipsoid";
    return r;
  }
  const double det_m = m_shape.eigenvalues().prod();
  const double cbrt_det = std::cbrt(det_m);
  r.correction = geo.M / cbrt_det;
  r.correction = (0.5 * (r.correction + r.correction.transpose())).eval();
  r.offset_uT = acc->centre + scale_uT * geo.centre_u;
  r.field_uT = scale_uT / cbrt_det;
  r.condition = m_shape.eigenvalues().maxCoeff() / m_shape.eigenvalues().minCoeff();
  const double dof = static_cast<double>(acc->n - 9);
  // The residuals are relative (|M v| − 1 ≈ (|W (m − c)| − R)/R): × R is µT.
  const double rss = geo.rss;
  const double rss_sphere = std::max(rss_sphere_geo, rss);
  r.rms_ellipsoid_uT = r.field_uT * std::sqrt(rss / acc->n);
  r.rms_sphere_uT = r.field_uT * std::sqrt(rss_sphere / acc->n);
  const double sigma2 = rss / dof;
  r.f_ratio = rss > 0.0 ? ((rss_sphere - rss) / 5.0) / sigma2
                        : (rss_sphere > 0.0 ? INFINITY : 0.0);
  // σ of the entries of M (≈ of W): σ_r · √diag((JᵀJ)⁻¹).
  const Eigen::LDLT<Matrix9d> normal(geo.normal);
  double max_var = INFINITY;
  if (normal.info() == Eigen::Success && normal.vectorD().minCoeff() > 0.0) {
    max_var = 0.0;
    for (int i = 0; i < 6; ++i) {
      Vector9d e = Vector9d::Zero();
      e(i) = 1.0;
      max_var = std::max(max_var, normal.solve(e)(i));
    }
  }
  r.shape_sigma = std::sqrt(std::max(sigma2, 0.0) * max_var) / cbrt_det;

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
  if (!(r.f_ratio >= options.min_f_ratio)) {
    r.why_not = "the sphere explains the samples as well";
    r.sphere_suffices = true;
    return r;
  }
  r.adoptable = true;
  return r;
}

// Fits points[0..n) (raw, µT): the algebraic fit, a trimmed refit without
// the outliers of the first, each refined geometrically.
EllipsoidFitResult FitPoints(const Eigen::Vector3d* points, int n, const Eigen::Vector3d& centre_uT,
                             double scale_uT, double coverage, const SoftIronOptions& options,
                             double field_min_uT, double field_max_uT) noexcept {
  static_assert(SoftIronEstimator::kCapacity <= 1024);
  Eigen::Vector3d u[1024];
  if (n > 1024) n = 1024;
  Accumulator acc;
  acc.centre = centre_uT;
  acc.inv_scale = 1.0 / scale_uT;
  for (int i = 0; i < n; ++i) {
    acc.Add(points[i]);
    u[i] = (points[i] - centre_uT) * acc.inv_scale;
  }
  EllipsoidFitResult first =
      Solve(&acc, u, scale_uT, coverage, options, field_min_uT, field_max_uT);
  if (first.samples < SoftIronEstimator::kMinFitSamples || !(first.field_uT > 0.0)) return first;
  double residual[1024];
  double sorted[1024];
  for (int i = 0; i < n; ++i) {
    residual[i] = std::abs((first.correction * (points[i] - first.offset_uT)).norm() -
                           first.field_uT);
    sorted[i] = residual[i];
  }
  std::nth_element(sorted, sorted + n / 2, sorted + n);
  const double limit = std::max(SoftIronEstimator::kTrimSigmas * 1.4826 * sorted[n / 2],
                                SoftIronEstimator::kTrimFloorUt);
  Accumulator trimmed;
  trimmed.centre = centre_uT;
  trimmed.inv_scale = acc.inv_scale;
  int kept = 0;
  for (int i = 0; i < n; ++i)
    if (residual[i] <= limit) {
      trimmed.Add(points[i]);
      u[kept++] = (points[i] - centre_uT) * acc.inv_scale;
    }
  EllipsoidFitResult second =
      Solve(&trimmed, u, scale_uT, coverage, options, field_min_uT, field_max_uT);
  second.trimmed = n - kept;
  return second;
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
  const double major = a(axis) > 0.0 ? a(axis) : 1.0;
  const int face = 2 * axis + (d(axis) < 0.0 ? 1 : 0);
  const double s = d((axis + 1) % 3) / major, t = d((axis + 2) % 3) / major;  // in [−1, 1]
  auto cell = [](double v) {
    int c = static_cast<int>((v + 1.0) * 0.5 * kGrid);
    return std::clamp(c, 0, kGrid - 1);
  };
  return (face * kGrid + cell(s)) * kGrid + cell(t);
}

void SoftIronEstimator::Insert(const Eigen::Vector3d& m, const Eigen::Vector3d& direction) noexcept {
  if (!m.allFinite() || !direction.allFinite() || direction.squaredNorm() == 0.0) return;
  Bin& bin = bins_[BinOf(direction)];
  bin.mag_uT[bin.next] = m;
  bin.next = (bin.next + 1) % kPerBin;
  if (bin.count < kPerBin) {
    if (bin.count == 0) ++filled_bins_;
    ++bin.count;
    ++samples_;
  }
}

void SoftIronEstimator::Clear() noexcept {
  for (Bin& bin : bins_) bin.count = bin.next = 0;
  samples_ = filled_bins_ = 0;
}

EllipsoidFitResult SoftIronEstimator::Fit(const Eigen::Vector3d& centre_uT, double scale_uT,
                                          const SoftIronOptions& options, double field_min_uT,
                                          double field_max_uT) const noexcept {
  Eigen::Vector3d points[kCapacity];
  int n = 0;
  for (const Bin& bin : bins_)
    for (int i = 0; i < bin.count; ++i) points[n++] = bin.mag_uT[i];
  return FitPoints(points, n, centre_uT, scale_uT, coverage(), options, field_min_uT,
                   field_max_uT);
}

EllipsoidFitResult FitEllipsoid(const Eigen::Vector3d* mag_uT, int n,
                                const Eigen::Vector3d& centre_uT, double scale_uT,
                                double coverage, const SoftIronOptions& options,
                                double field_min_uT, double field_max_uT) noexcept {
  return FitPoints(mag_uT, n, centre_uT, scale_uT, coverage, options, field_min_uT,
                   field_max_uT);
}

double SoftIronDeviation(const Eigen::Matrix3d& w) noexcept {
  const double det = w.determinant();
  if (!(det > 0.0)) return INFINITY;
  return (w / std::cbrt(det) - Eigen::Matrix3d::Identity()).norm();
}

}  // namespace compassd
