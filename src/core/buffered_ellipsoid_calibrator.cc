// compassd — the conventional buffered ellipsoid calibration.
// See include/compassd/buffered_ellipsoid_calibrator.h.
#include "compassd/buffered_ellipsoid_calibrator.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "core/calibration_checks.h"
#include "core/thread_cpu_clock.h"

namespace compassd {
namespace {

using internal::Fail;
using internal::Num;

using internal::ThreadCpuNs;

}  // namespace

BufferedEllipsoidCalibrator::BufferedEllipsoidCalibrator(const BufferedCalibratorOptions& buffered,
                                                         const SoftIronOptions& soft_iron)
    : inner_(buffered), buffered_(buffered), soft_iron_(soft_iron) {
  std::string error;
  if (!soft_iron_.Validate(&error)) throw std::invalid_argument(error);
  fit_points_ = std::make_unique<Eigen::Vector3d[]>(kMaxFitPoints);
  Reset();
}

void BufferedEllipsoidCalibrator::Reset() noexcept {
  inner_.Reset();
  correction_.setIdentity();
  offset_uT_.setZero();
  field_uT_ = 0.0;
  residual_rms_uT_ = 0.0;
  adopted_ = false;
  last_fit_ = EllipsoidFitResult{};
  coverage_ = 0.0;
  fits_ = adoptions_ = fallbacks_ = 0;
  kept_since_fit_ = 0;
  last_fit_cpu_ns_ = total_fit_cpu_ns_ = 0.0;
  now_s_ = 0.0;
  have_time_ = false;
  ever_disturbed_ = false;
  last_disturbed_s_ = 0.0;
  Publish();
}

void BufferedEllipsoidCalibrator::RunFit() noexcept {
  const double start_ns = ThreadCpuNs();
  const int count = inner_.buffered_samples();
  const Eigen::Vector3d* buffer = inner_.buffer_data();
  const CalibrationEstimate& sphere = inner_.estimate();
  const Eigen::Vector3d centre = adopted_ ? offset_uT_ : sphere.offset_uT;
  const double scale = adopted_ ? field_uT_ : sphere.field_uT;
  // Coverage: direction bins of the currently corrected field W (m − c).
  bool filled[SoftIronEstimator::kBinCount] = {};
  int filled_bins = 0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d direction = correction_ * (buffer[i] - centre);
    if (!(direction.squaredNorm() > 0.0)) continue;
    const int bin = SoftIronEstimator::BinOf(direction);
    if (bin >= 0 && bin < SoftIronEstimator::kBinCount && !filled[bin]) {
      filled[bin] = true;
      ++filled_bins;
    }
  }
  coverage_ = static_cast<double>(filled_bins) / SoftIronEstimator::kBinCount;
  const Eigen::Vector3d* points = buffer;
  int n = count;
  if (count > kMaxFitPoints) {  // fixed-stride subsample, balanced over the ring
    const int stride = (count + kMaxFitPoints - 1) / kMaxFitPoints;
    n = 0;
    for (int i = 0; i < count && n < kMaxFitPoints; i += stride) fit_points_[n++] = buffer[i];
    points = fit_points_.get();
  }
  last_fit_ = FitEllipsoid(points, n, centre, scale > 0.0 ? scale : buffered_.initial_field_uT,
                           coverage_, soft_iron_, buffered_.field_min_uT, buffered_.field_max_uT);
  ++fits_;
  if (last_fit_.adoptable) {
    correction_ = last_fit_.correction;
    offset_uT_ = last_fit_.offset_uT;
    field_uT_ = last_fit_.field_uT;
    residual_rms_uT_ = last_fit_.rms_ellipsoid_uT;
    adopted_ = true;
    ++adoptions_;
  } else if (last_fit_.sphere_suffices && adopted_) {
    correction_.setIdentity();
    adopted_ = false;
    ++fallbacks_;
  }
  last_fit_cpu_ns_ = ThreadCpuNs() - start_ns;
  total_fit_cpu_ns_ += last_fit_cpu_ns_;
}

SampleVerdict BufferedEllipsoidCalibrator::AddSample(double time_s,
                                                     const Eigen::Vector3d& mag_device_uT) noexcept {
  const bool finite = mag_device_uT.allFinite() && std::isfinite(time_s);
  // The residual against the estimate before this sample (as the sphere's).
  double residual_uT = 0.0;
  if (finite && adopted_) {
    residual_uT = (correction_ * (mag_device_uT - offset_uT_)).norm() - field_uT_;
  }
  const uint64_t sphere_fits = inner_.cost().fits;
  SampleVerdict verdict = inner_.AddSample(time_s, mag_device_uT);
  if (!finite) {
    Publish();
    return verdict;
  }
  if (!have_time_ || time_s > now_s_) now_s_ = time_s;
  have_time_ = true;
  if (adopted_) {
    verdict.residual_uT = residual_uT;
    verdict.disturbed = std::abs(residual_uT) > buffered_.disturbance_gate_uT;
    if (verdict.disturbed) {
      ever_disturbed_ = true;
      last_disturbed_s_ = now_s_;
    }
  }
  if (inner_.cost().fits != sphere_fits) {  // the buffer changed and the sphere was refitted
    ++kept_since_fit_;
    if (fits_ == 0 || kept_since_fit_ >= soft_iron_.refit_interval_samples) {
      kept_since_fit_ = 0;
      RunFit();
    }
  }
  Publish();
  return verdict;
}

void BufferedEllipsoidCalibrator::Publish() noexcept {
  estimate_ = inner_.estimate();
  estimate_.soft_iron_coverage = coverage_;
  estimate_.soft_iron_adopted = adopted_;
  if (!adopted_) return;  // W = I: the sphere calibrator's estimate as it is
  estimate_.offset_uT = offset_uT_;
  estimate_.field_uT = field_uT_;
  estimate_.soft_iron_correction = correction_;
  estimate_.residual_rms_uT = residual_rms_uT_;
  if (estimate_.state == CalibrationState::kCalibrated ||
      estimate_.state == CalibrationState::kDisturbed) {
    estimate_.state = ever_disturbed_ && now_s_ - last_disturbed_s_ < buffered_.disturbed_hold_s
                          ? CalibrationState::kDisturbed
                          : CalibrationState::kCalibrated;
  }
  // The sphere calibrator's confidence rule with the ellipsoid's residual.
  const double fill =
      static_cast<double>(inner_.buffered_samples()) / static_cast<double>(buffered_.buffer_size);
  const double q = residual_rms_uT_ / buffered_.disturbance_gate_uT;
  estimate_.confidence =
      std::clamp(std::min(fill, 1.0) / (1.0 + q * q) *
                     (estimate_.state == CalibrationState::kDisturbed ? 0.25 : 1.0),
                 0.0, 1.0);
}

CalibratorCost BufferedEllipsoidCalibrator::cost() const noexcept {
  CalibratorCost cost = inner_.cost();
  if (fits_ > 0 && kept_since_fit_ == 0) cost.last_fit_cpu_ns += last_fit_cpu_ns_;
  cost.total_fit_cpu_ns += total_fit_cpu_ns_;
  return cost;
}

CalibrationSnapshot BufferedEllipsoidCalibrator::Snapshot() const noexcept {
  CalibrationSnapshot snapshot = inner_.Snapshot();
  snapshot.soft_iron_coverage = coverage_;
  if (adopted_) {
    snapshot.offset_uT = offset_uT_;
    snapshot.field_uT = field_uT_;
    snapshot.soft_iron_correction = correction_;
    snapshot.residual_rms_uT = residual_rms_uT_;
  }
  return snapshot;
}

bool BufferedEllipsoidCalibrator::Restore(const CalibrationSnapshot& snapshot,
                                          std::string* error) {
  const Eigen::Matrix3d& w = snapshot.soft_iron_correction;
  const bool identity = w.isIdentity(1e-12);
  if (!identity) {
    if (!w.allFinite() || (w - w.transpose()).norm() > 1e-9 * std::max(1.0, w.norm()))
      return Fail(error, "calibration snapshot soft_iron_correction is not a finite symmetric "
                         "matrix");
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(w);
    const Eigen::Vector3d l = eig.eigenvalues();
    if (!(l.minCoeff() > 0.0) || l.maxCoeff() / l.minCoeff() > soft_iron_.max_condition)
      return Fail(error, "calibration snapshot soft_iron_correction is not positive definite "
                         "with a condition number <= " + Num(soft_iron_.max_condition));
    if (std::abs(w.determinant() - 1.0) > 1e-6)
      return Fail(error, "calibration snapshot soft_iron_correction must have determinant 1, "
                         "got " + Num(w.determinant()));
  }
  CalibrationSnapshot sphere = snapshot;
  sphere.soft_iron_correction.setIdentity();
  if (!inner_.Restore(sphere, error)) return false;
  // Everything of ours from scratch, then the restored W on top.
  correction_.setIdentity();
  adopted_ = false;
  last_fit_ = EllipsoidFitResult{};
  coverage_ = 0.0;
  fits_ = adoptions_ = fallbacks_ = 0;
  kept_since_fit_ = 0;
  last_fit_cpu_ns_ = total_fit_cpu_ns_ = 0.0;
  have_time_ = false;
  ever_disturbed_ = false;
  if (!identity && snapshot.state != CalibrationState::kUncalibrated) {
    correction_ = w;
    offset_uT_ = snapshot.offset_uT;
    field_uT_ = snapshot.field_uT;
    residual_rms_uT_ = snapshot.residual_rms_uT;
    adopted_ = true;
  }
  Publish();
  return true;
}

}  // namespace compassd
