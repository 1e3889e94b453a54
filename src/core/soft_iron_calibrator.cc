// compassd — the soft-iron stage (see compassd/soft_iron_calibrator.h).
#include "compassd/soft_iron_calibrator.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "core/calibration_checks.h"
#include "core/thread_cpu_clock.h"

namespace compassd {
namespace {

using internal::ThreadCpuNs;

// W scaled to det W = 1 (W positive definite).
Eigen::Matrix3d UnitDeterminant(const Eigen::Matrix3d& w) {
  const Eigen::Matrix3d s = 0.5 * (w + w.transpose());
  return s / std::cbrt(s.determinant());
}

}  // namespace

SoftIronCalibrator::SoftIronCalibrator(std::unique_ptr<Calibrator> inner,
                                       const SoftIronOptions& options, double field_min_uT,
                                       double field_max_uT)
    : inner_(std::move(inner)),
      options_(options),
      field_min_uT_(field_min_uT),
      field_max_uT_(field_max_uT) {
  std::string error;
  if (inner_ == nullptr) throw std::invalid_argument("SoftIronCalibrator: no inner calibrator");
  if (!options_.Validate(&error)) throw std::invalid_argument(error);
  Reset();
}

Eigen::Matrix3d SoftIronCalibrator::InitialCorrection() const noexcept {
  if (options_.use_known_correction) return UnitDeterminant(options_.known_correction);
  return Eigen::Matrix3d::Identity();
}

void SoftIronCalibrator::SetCorrection(const Eigen::Matrix3d& w) noexcept {
  correction_ = w;
  correction_inverse_ = w.inverse();
}

void SoftIronCalibrator::Reset() noexcept {
  inner_->Reset();
  SetCorrection(InitialCorrection());
  adopted_ = options_.use_known_correction;
  estimator_.Clear();
  last_fit_ = EllipsoidFitResult{};
  seen_relearns_ = inner_->relearn_count();
  binned_since_fit_ = 0;
  fits_ = adoptions_ = fallbacks_ = 0;
  fit_cpu_ns_ = 0.0;
  first_adoption_s_ = std::numeric_limits<double>::quiet_NaN();
  pending_head_ = pending_count_ = 0;
  Publish();
}

void SoftIronCalibrator::Publish() noexcept {
  estimate_ = inner_->estimate();
  const Eigen::Vector3d whitened_offset = estimate_.offset_uT;
  estimate_.offset_uT.noalias() = correction_inverse_ * whitened_offset;
  // σ of c = W⁻¹ c' with independent components of c' (the inner σ).
  const Eigen::Vector3d var = estimate_.offset_sigma_uT.cwiseAbs2();
  estimate_.offset_sigma_uT = (correction_inverse_.cwiseAbs2() * var).cwiseSqrt();
  estimate_.soft_iron_correction = correction_;
  estimate_.soft_iron_coverage = estimator_.coverage();
  estimate_.soft_iron_adopted = adopted_;
}

SampleVerdict SoftIronCalibrator::AddSample(double time_s,
                                            const Eigen::Vector3d& mag_device_uT) noexcept {
  const Eigen::Vector3d whitened = correction_ * mag_device_uT;
  const SampleVerdict verdict = inner_->AddSample(time_s, whitened);
  if (learning() && mag_device_uT.allFinite()) {
    const uint64_t relearns = inner_->relearn_count();
    if (relearns != seen_relearns_ && !adopted_) {
      // Before W is adopted the sphere's challenger is fooled by the
      // ellipsoid itself (its residuals reach ±0.15 R at a = 0.15): the
      // moments, which do not depend on the offset, are kept.
      seen_relearns_ = relearns;
    } else if (relearns != seen_relearns_) {
      // A new offset: the binned samples lie on the old ellipsoid.
      seen_relearns_ = relearns;
      estimator_.Clear();
      pending_count_ = 0;
      binned_since_fit_ = 0;
    }
    const CalibrationEstimate& inner = inner_->estimate();
    // Disturbance verdicts mean something only once W is adopted (before,
    // the ellipsoid itself trips the sphere's gate): see the header.
    const bool disturbed =
        adopted_ ? verdict.disturbed
                 : std::abs(verdict.residual_uT) > kPreAdoptionGate * inner.field_uT;
    if (disturbed) {
      pending_count_ = 0;  // the rising edge of the disturbance
    } else if (inner.state != CalibrationState::kUncalibrated) {
      if (estimator_.samples() == 0 && pending_count_ == 0)
        estimator_.SetFrame(correction_inverse_ * inner.offset_uT, inner.field_uT);
      if (pending_count_ == kPendingCapacity) {  // full: the oldest goes in early
        estimator_.Insert(pending_mag_uT_[pending_head_], pending_direction_[pending_head_]);
        ++binned_since_fit_;
        pending_head_ = (pending_head_ + 1) % kPendingCapacity;
        --pending_count_;
      }
      const int slot = (pending_head_ + pending_count_) % kPendingCapacity;
      pending_mag_uT_[slot] = mag_device_uT;
      pending_direction_[slot] = whitened - inner.offset_uT;
      pending_time_s_[slot] = time_s;
      ++pending_count_;
    }
    while (pending_count_ > 0 && time_s - pending_time_s_[pending_head_] >= kQuarantineS) {
      estimator_.Insert(pending_mag_uT_[pending_head_], pending_direction_[pending_head_]);
      ++binned_since_fit_;
      pending_head_ = (pending_head_ + 1) % kPendingCapacity;
      --pending_count_;
    }
    if (binned_since_fit_ >= options_.refit_interval_samples &&
        estimator_.samples() >= SoftIronEstimator::kMinFitSamples) {
      binned_since_fit_ = 0;
      RunFit(time_s);
    }
  }
  Publish();
  return verdict;
}

void SoftIronCalibrator::RunFit(double time_s) noexcept {
  const double t0 = ThreadCpuNs();
  const CalibrationEstimate& inner = inner_->estimate();
  const Eigen::Vector3d centre = correction_inverse_ * inner.offset_uT;
  const double scale = inner.field_uT > 0.0 ? inner.field_uT : 45.0;
  last_fit_ = estimator_.Fit(centre, scale, options_, field_min_uT_, field_max_uT_);
  ++fits_;
  if (last_fit_.adoptable) {
    // shape_sigma is the 1-σ of an entry of W.
    const double change = (last_fit_.correction - correction_).norm();
    if (!adopted_ || change > kSwapSigmas * last_fit_.shape_sigma) {
      if (Adopt(last_fit_)) {
        ++adoptions_;
        if (std::isnan(first_adoption_s_)) first_adoption_s_ = time_s;
      }
    }
  } else if (last_fit_.disturbed_bins()) {
    // A disturbance reached the bins (a magnet inside the pre-adoption
    // gate): start them afresh; W, if any, is kept.
    estimator_.Clear();
    pending_count_ = 0;
  } else if (last_fit_.sphere_suffices && adopted_) {
    EllipsoidFitResult sphere = last_fit_;
    sphere.correction.setIdentity();
    sphere.offset_uT = centre;
    sphere.field_uT = inner.field_uT;
    if (Adopt(sphere)) {
      ++fallbacks_;
    }
  }
  fit_cpu_ns_ += ThreadCpuNs() - t0;
}

bool SoftIronCalibrator::Adopt(const EllipsoidFitResult& fit) noexcept {
  CalibrationSnapshot snapshot = inner_->Snapshot();
  snapshot.soft_iron_correction.setIdentity();
  snapshot.offset_uT = fit.correction * fit.offset_uT;
  snapshot.field_uT = fit.field_uT;
  // Restore() only reads the snapshot and the inner options; it allocates
  // nothing when it succeeds (no error message is built), and the values
  // passed the same plausibility tests as the fit.
  if (!inner_->Restore(snapshot, nullptr)) return false;
  SetCorrection(fit.correction);
  adopted_ = !fit.correction.isIdentity(0.0);
  seen_relearns_ = inner_->relearn_count();
  return true;
}

CalibrationSnapshot SoftIronCalibrator::Snapshot() const noexcept {
  CalibrationSnapshot snapshot = inner_->Snapshot();
  snapshot.offset_uT = correction_inverse_ * snapshot.offset_uT;
  snapshot.soft_iron_correction = correction_;
  snapshot.soft_iron_coverage = estimator_.coverage();
  return snapshot;
}

bool SoftIronCalibrator::Restore(const CalibrationSnapshot& snapshot, std::string* error) {
  const Eigen::Matrix3d& w = snapshot.soft_iron_correction;
  if (!w.isIdentity(1e-12) && !internal::CheckSoftIronCorrection(w, 10.0, error)) return false;
  // A saved W more elongated than max_condition allows restores as hard
  // iron only (as with the stage off): the offset is kept, W relearnt.
  const bool saved_usable = w.isIdentity(1e-12) ||
                            internal::CheckSoftIronCorrection(w, options_.max_condition, nullptr);
  // A configured W wins over a saved one; without learning a saved W is
  // not used either (the stage is off: hard iron only).
  const Eigen::Matrix3d use = options_.use_known_correction ? InitialCorrection()
                              : options_.enabled && saved_usable ? Eigen::Matrix3d(w)
                                                           : Eigen::Matrix3d::Identity();
  CalibrationSnapshot inner = snapshot;
  inner.soft_iron_correction.setIdentity();
  inner.offset_uT = use * snapshot.offset_uT;
  if (!inner_->Restore(inner, error)) return false;
  SetCorrection(use);
  adopted_ = !use.isIdentity(0.0);
  estimator_.Clear();
  last_fit_ = EllipsoidFitResult{};
  seen_relearns_ = inner_->relearn_count();
  binned_since_fit_ = 0;
  pending_head_ = pending_count_ = 0;
  Publish();
  return true;
}

}  // namespace compassd
