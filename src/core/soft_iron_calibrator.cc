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
  fit_job_.options = options_;
  fit_job_.field_min_uT = field_min_uT_;
  fit_job_.field_max_uT = field_max_uT_;
  Reset();
}

Eigen::Matrix3d SoftIronCalibrator::InitialCorrection() const noexcept {
  if (options_.use_known_correction) return UnitDeterminant(options_.known_correction);
  return Eigen::Matrix3d::Identity();
}

void SoftIronCalibrator::SetCorrection(const Eigen::Matrix3d& w) noexcept {
  correction_ = w;
  correction_inverse_ = w.inverse();
  correction_inverse_squared_ = correction_inverse_.cwiseAbs2();
}

void SoftIronCalibrator::set_fit_executor(std::unique_ptr<SoftIronFitExecutor> executor) noexcept {
  // A fit in flight on the old executor is lost with it (the daemon sets
  // the executor before the first sample, when none is).
  // Whether the old one folded the fit's batch of binned samples into the
  // sums is not known: they are cleared.
  const bool dropped = fit_in_flight_ && fit_on_executor_;
  executor_ = std::move(executor);  // the old one finishes first (a thread is joined)
  if (dropped) {
    fit_in_flight_ = false;
    estimator_.LogReturned();
    estimator_.Clear();
    binned_since_fit_ = 0;
  }
}

void SoftIronCalibrator::DropFitInFlight() noexcept {
  // The executor's slot stays busy until the apply count either way, so
  // the next fit starts at the same sample count in every mode.
  if (fit_in_flight_) fit_dropped_ = true;
}

void SoftIronCalibrator::Reset() noexcept {
  inner_->Reset();
  DropFitInFlight();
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
  estimate_.offset_uT = correction_inverse_.lazyProduct(whitened_offset);
  // σ of c = W⁻¹ c' with independent components of c' (the inner σ).
  const Eigen::Vector3d var = estimate_.offset_sigma_uT.cwiseAbs2();
  estimate_.offset_sigma_uT = correction_inverse_squared_.lazyProduct(var).cwiseSqrt();
  estimate_.soft_iron_correction = correction_;
  estimate_.soft_iron_coverage = estimator_.coverage();
  estimate_.soft_iron_adopted = adopted_;
}

SampleVerdict SoftIronCalibrator::AddSample(double time_s,
                                            const Eigen::Vector3d& mag_device_uT) noexcept {
  ++samples_;
  if (fit_in_flight_) PollFit(time_s);  // a result applies before its sample is whitened
  // (lazyProduct: the 3×3 product inline, without Eigen's temporary.)
  const Eigen::Vector3d whitened = correction_.lazyProduct(mag_device_uT);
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
      DropFitInFlight();  // a fit of the old offset's samples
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
        pending_head_ = (pending_head_ + 1) & kPendingMask;
        --pending_count_;
      }
      const int slot = (pending_head_ + pending_count_) & kPendingMask;
      pending_mag_uT_[slot] = mag_device_uT;
      pending_direction_[slot] = whitened - inner.offset_uT;
      pending_time_s_[slot] = time_s;
      ++pending_count_;
    }
    while (pending_count_ > 0 && time_s - pending_time_s_[pending_head_] >= kQuarantineS) {
      estimator_.Insert(pending_mag_uT_[pending_head_], pending_direction_[pending_head_]);
      ++binned_since_fit_;
      pending_head_ = (pending_head_ + 1) & kPendingMask;
      --pending_count_;
    }
    if (!fit_in_flight_ && binned_since_fit_ >= options_.refit_interval_samples &&
        estimator_.samples() >= SoftIronEstimator::kMinFitSamples) {
      binned_since_fit_ = 0;
      StartFit(time_s);
    }
  }
  Publish();
  return verdict;
}

void SoftIronCalibrator::StartFit(double time_s) noexcept {
  // The fit folds the samples binned since the last one into the sums and
  // reads their moments, wherever it runs (soft_iron_estimator.h).
  fit_job_.bins = &estimator_;
  fit_job_.log = estimator_.TakeLog();
  fit_in_flight_ = true;
  fit_dropped_ = false;
  fit_late_ = false;
  fit_due_s_ = time_s;
  fit_apply_at_ = samples_ + kFitMaxDelaySamples;
  if (executor_ != nullptr && executor_->Submit(fit_job_)) {
    fit_on_executor_ = true;
    return;
  }
  // Inline: computed now, applied kFitDelayS later all the same.
  fit_on_executor_ = false;
  const double t0 = ThreadCpuNs();
  fit_result_ = fit_job_.Run();
  fit_result_cpu_ns_ = ThreadCpuNs() - t0;
  estimator_.LogReturned();
}

void SoftIronCalibrator::PollFit(double time_s) noexcept {
  // (A NaN time compares false: then the cap decides.)
  if (!(time_s - fit_due_s_ >= kFitDelayS) && samples_ < fit_apply_at_) return;
  if (fit_on_executor_ && !executor_->TryTake(&fit_result_, &fit_result_cpu_ns_)) {
    if (!fit_late_) {
      fit_late_ = true;
      ++late_fits_;
    }
    return;
  }
  fit_in_flight_ = false;
  if (fit_on_executor_) estimator_.LogReturned();
  if (fit_dropped_) return;
  ++fits_;
  fit_cpu_ns_ += fit_result_cpu_ns_;
  ApplyFit(time_s);
}

void SoftIronCalibrator::ApplyFit(double time_s) noexcept {
  last_fit_ = fit_result_;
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
    binned_since_fit_ = 0;
  } else if (last_fit_.sphere_suffices && adopted_) {
    const CalibrationEstimate& inner = inner_->estimate();
    EllipsoidFitResult sphere = last_fit_;
    sphere.correction.setIdentity();
    sphere.offset_uT = correction_inverse_ * inner.offset_uT;
    sphere.field_uT = inner.field_uT;
    if (Adopt(sphere)) {
      ++fallbacks_;
    }
  }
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
  DropFitInFlight();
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
