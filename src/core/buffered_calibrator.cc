// compassd — conventional buffered hard-iron calibration.
// See include/compassd/buffered_calibrator.h.
#include "compassd/buffered_calibrator.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "core/calibration_checks.h"
#include "core/thread_cpu_clock.h"

namespace compassd {
namespace {

using internal::Fail;
using internal::Num;

using internal::ThreadCpuNs;

constexpr double kMaxMagnitudeUt = 5000.0;

}  // namespace

bool BufferedCalibratorOptions::Validate(std::string* error) const {
  const std::string p = "calibration.buffered.";
  if (buffer_size < 10 || buffer_size > 100000)
    return Fail(error, p + "buffer_size must be in [10, 100000], got " +
                           std::to_string(buffer_size));
  if (!(min_sample_spacing_uT >= 0.0 && std::isfinite(min_sample_spacing_uT)))
    return Fail(error, p + "min_sample_spacing_uT must be a finite number >= 0, got " +
                           Num(min_sample_spacing_uT));
  if (!(min_fill_fraction > 0.0 && min_fill_fraction <= 1.0))
    return Fail(error, p + "min_fill_fraction must be in (0, 1], got " + Num(min_fill_fraction));
  if (min_fill_fraction * buffer_size < 4.0)
    return Fail(error, p + "min_fill_fraction * buffer_size must be >= 4 (a sphere has 4 "
                           "parameters), got " + Num(min_fill_fraction * buffer_size));
  if (!(field_min_uT > 0.0 && std::isfinite(field_min_uT)))
    return Fail(error, p + "field_min_uT must be a finite number > 0, got " + Num(field_min_uT));
  if (!(field_max_uT > field_min_uT && std::isfinite(field_max_uT)))
    return Fail(error, p + "field_max_uT must be finite and greater than field_min_uT (" +
                           Num(field_min_uT) + "), got " + Num(field_max_uT));
  if (!(disturbance_gate_uT > 0.0 && std::isfinite(disturbance_gate_uT)))
    return Fail(error, p + "disturbance_gate_uT must be a finite number > 0, got " +
                           Num(disturbance_gate_uT));
  if (!(disturbed_hold_s >= 0.0 && std::isfinite(disturbed_hold_s)))
    return Fail(error, p + "disturbed_hold_s must be a finite number >= 0, got " +
                           Num(disturbed_hold_s));
  if (!(initial_field_uT >= field_min_uT && initial_field_uT <= field_max_uT))
    return Fail(error, p + "initial_field_uT must be in [field_min_uT, field_max_uT], got " +
                           Num(initial_field_uT));
  return true;
}

BufferedCalibrator::BufferedCalibrator(const BufferedCalibratorOptions& options)
    : options_(options) {
  std::string error;
  if (!options_.Validate(&error)) throw std::invalid_argument(error);
  buffer_.assign(static_cast<size_t>(options_.buffer_size), Eigen::Vector3d::Zero());
  Reset();
}

void BufferedCalibrator::Reset() noexcept {
  count_ = 0;
  next_ = 0;
  have_fit_ = false;
  covariance_.setIdentity();
  have_time_ = false;
  now_s_ = 0.0;
  ever_disturbed_ = false;
  cost_ = CalibratorCost{};
  estimate_ = CalibrationEstimate{};
  estimate_.field_uT = options_.initial_field_uT;
}

bool BufferedCalibrator::Fit() noexcept {
  const double start_ns = ThreadCpuNs();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < count_; ++i) mean += buffer_[static_cast<size_t>(i)];
  mean /= count_;
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  for (int i = 0; i < count_; ++i) {
    const Eigen::Vector3d u = buffer_[static_cast<size_t>(i)] - mean;
    Eigen::Vector4d z;
    z << 2.0 * u, 1.0;
    normal.selfadjointView<Eigen::Lower>().rankUpdate(z);
    rhs += z * u.squaredNorm();
  }
  normal = normal.selfadjointView<Eigen::Lower>();
  Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
  bool adopted = false;
  if (ldlt.info() == Eigen::Success && ldlt.isPositive() &&
      ldlt.vectorD().minCoeff() > 1e-9 * ldlt.vectorD().maxCoeff()) {
    const Eigen::Vector4d theta = ldlt.solve(rhs);
    const double field_squared = theta(3) + theta.head<3>().squaredNorm();
    if (theta.allFinite() && field_squared >= options_.field_min_uT * options_.field_min_uT &&
        field_squared <= options_.field_max_uT * options_.field_max_uT) {
      const Eigen::Vector3d offset = mean + theta.head<3>();
      const double field = std::sqrt(field_squared);
      double sum_r2 = 0.0;
      for (int i = 0; i < count_; ++i) {
        const double r = (buffer_[static_cast<size_t>(i)] - offset).norm() - field;
        sum_r2 += r * r;
      }
      const double rms = std::sqrt(sum_r2 / count_);
      // Parameter covariance σ_y² (ZᵀZ)⁻¹, σ_y = 2·R·rms (error of |u|²).
      const double sigma_y = 2.0 * field * std::max(rms, 0.1);
      covariance_ = ldlt.solve(Eigen::Matrix4d::Identity()) * sigma_y * sigma_y;
      covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
      estimate_.offset_uT = offset;
      estimate_.field_uT = field;
      estimate_.residual_rms_uT = rms;
      estimate_.offset_sigma_uT = covariance_.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt();
      have_fit_ = true;
      adopted = true;
    }
  }
  const double elapsed_ns = ThreadCpuNs() - start_ns;
  ++cost_.fits;
  cost_.last_fit_cpu_ns = elapsed_ns;
  cost_.total_fit_cpu_ns += elapsed_ns;
  return adopted;
}

SampleVerdict BufferedCalibrator::AddSample(double time_s,
                                            const Eigen::Vector3d& mag_device_uT) noexcept {
  SampleVerdict verdict;
  if (!mag_device_uT.allFinite() || !std::isfinite(time_s) ||
      mag_device_uT.squaredNorm() > kMaxMagnitudeUt * kMaxMagnitudeUt) {
    ++estimate_.rejected_samples;
    return verdict;
  }
  if (!have_time_ || time_s > now_s_) now_s_ = time_s;
  have_time_ = true;

  if (have_fit_) {
    verdict.residual_uT = (mag_device_uT - estimate_.offset_uT).norm() - estimate_.field_uT;
    if (std::abs(verdict.residual_uT) > options_.disturbance_gate_uT) {
      verdict.disturbed = true;
      last_disturbed_s_ = now_s_;
      ever_disturbed_ = true;
    }
  }

  const double spacing2 = options_.min_sample_spacing_uT * options_.min_sample_spacing_uT;
  bool novel = true;
  for (int i = 0; i < count_ && novel; ++i) {
    novel = (buffer_[static_cast<size_t>(i)] - mag_device_uT).squaredNorm() >= spacing2;
  }
  if (!novel) {
    ++estimate_.skipped_samples;
  } else {
    buffer_[static_cast<size_t>(next_)] = mag_device_uT;
    next_ = (next_ + 1) % options_.buffer_size;
    count_ = std::min(count_ + 1, options_.buffer_size);
    ++estimate_.accepted_samples;
    verdict.accepted = true;
    if (count_ >= options_.min_fill_fraction * options_.buffer_size) Fit();
  }

  if (!have_fit_) {
    estimate_.state = CalibrationState::kUncalibrated;
    estimate_.confidence = 0.0;
  } else {
    const double fill = static_cast<double>(count_) / options_.buffer_size;
    estimate_.state =
        fill >= 1.0 ? CalibrationState::kCalibrated : CalibrationState::kConverging;
    if (ever_disturbed_ && now_s_ - last_disturbed_s_ < options_.disturbed_hold_s)
      estimate_.state = CalibrationState::kDisturbed;
    const double q = estimate_.residual_rms_uT / options_.disturbance_gate_uT;
    estimate_.confidence = std::clamp(
        fill / (1.0 + q * q) *
            (estimate_.state == CalibrationState::kDisturbed ? 0.25 : 1.0),
        0.0, 1.0);
  }
  return verdict;
}

CalibrationSnapshot BufferedCalibrator::Snapshot() const noexcept {
  CalibrationSnapshot snapshot;
  snapshot.mode = CalibratorMode::kBuffered;
  snapshot.offset_uT = estimate_.offset_uT;
  snapshot.field_uT = estimate_.field_uT;
  snapshot.covariance = covariance_;
  snapshot.residual_rms_uT = estimate_.residual_rms_uT;
  snapshot.confidence = estimate_.confidence;
  snapshot.state = have_fit_ ? estimate_.state : CalibrationState::kUncalibrated;
  if (snapshot.state == CalibrationState::kDisturbed) snapshot.state = CalibrationState::kCalibrated;
  snapshot.accepted_samples = estimate_.accepted_samples;
  snapshot.rejected_samples = estimate_.rejected_samples;
  return snapshot;
}

bool BufferedCalibrator::Restore(const CalibrationSnapshot& snapshot, std::string* error) {
  // A saved soft-iron correction restores as hard iron (W dropped).
  if (!internal::CheckSphereCalibratorSnapshot(snapshot, CalibratorMode::kBuffered, kMaxMagnitudeUt,
                                               options_.field_min_uT, options_.field_max_uT,
                                               error))
    return false;
  Reset();
  estimate_.offset_uT = snapshot.offset_uT;
  estimate_.field_uT = snapshot.field_uT;
  estimate_.residual_rms_uT = snapshot.residual_rms_uT;
  estimate_.accepted_samples = snapshot.accepted_samples;
  estimate_.rejected_samples = snapshot.rejected_samples;
  covariance_ = snapshot.covariance;
  estimate_.offset_sigma_uT = covariance_.diagonal().head<3>().cwiseSqrt();
  if (snapshot.state != CalibrationState::kUncalibrated) {
    have_fit_ = true;
    estimate_.state = CalibrationState::kConverging;  // the buffer must refill
    estimate_.confidence = std::min(snapshot.confidence, 0.5);
  }
  return true;
}

}  // namespace compassd
