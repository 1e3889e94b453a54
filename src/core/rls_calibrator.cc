// compassd — sequential hard-iron calibration by recursive least squares.
// See include/compassd/rls_calibrator.h for the math and the design.
#include "compassd/rls_calibrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/calibration_checks.h"

namespace compassd {
namespace {

// EWMA factor of the residual statistics: ~32 accepted samples of memory.
constexpr double kResidualLambda = 1.0 / 32.0;
// EWMA factor of the disturbed indicator and of the primary's rejection rate.
constexpr double kDisturbedLambda = 1.0 / 32.0;
// A challenger may differ in field magnitude from an established estimate
// that explained fewer than this fraction of the samples over this many
// re-learning periods of the challenger's life (header, item 3).
constexpr double kLostAfterRelearnPeriods = 5.0;
constexpr double kLostExplainedFraction = 0.1;
// ... or that misfits the challenger's own samples this many times worse
// than the challenger does, over as many re-learning periods (OUTFITTED).
constexpr double kOutfitRatio = 3.0;
// Low-pass factor of the novelty gate's sample: noise σ × 0.38, lag 3 samples.
constexpr double kNoveltyLowpass = 0.25;
// EWMA factor of the noise estimate (~1000 samples) and the cap of one
// squared second difference (σ up to 2 µT; spikes and edges are clipped).
constexpr double kNoiseLambda = 1.0 / 1024.0;
constexpr double kNoiseD2CapUt2 = 18.0 * 2.0 * 2.0;
// Floor of the residual RMS used for σ (no sensor is noise-free).
constexpr double kResidualFloorUt = 0.1;

using internal::Fail;
using internal::Num;

}  // namespace

bool RlsCalibratorOptions::Validate(std::string* error) const {
  const std::string p = "calibration.rls.";
  if (!(forgetting_factor > 0.0 && forgetting_factor <= 1.0))
    return Fail(error, p + "forgetting_factor must be in (0, 1], got " + Num(forgetting_factor));
  if (!(initial_covariance > 0.0 && std::isfinite(initial_covariance)))
    return Fail(error, p + "initial_covariance must be a finite number > 0, got " +
                           Num(initial_covariance));
  if (!initial_offset_uT.allFinite() ||
      initial_offset_uT.norm() > RlsCalibrator::kMaxPlausibleMagnitudeUt)
    return Fail(error, p + "initial_offset_uT must be finite with a norm below " +
                           Num(RlsCalibrator::kMaxPlausibleMagnitudeUt) + " uT");
  if (!(field_min_uT > 0.0 && std::isfinite(field_min_uT)))
    return Fail(error, p + "field_min_uT must be a finite number > 0, got " + Num(field_min_uT));
  if (!(field_max_uT > field_min_uT && std::isfinite(field_max_uT)))
    return Fail(error, p + "field_max_uT must be finite and greater than field_min_uT (" +
                           Num(field_min_uT) + "), got " + Num(field_max_uT));
  if (!(initial_field_uT >= field_min_uT && initial_field_uT <= field_max_uT))
    return Fail(error, p + "initial_field_uT must be in [field_min_uT, field_max_uT] = [" +
                           Num(field_min_uT) + ", " + Num(field_max_uT) + "], got " +
                           Num(initial_field_uT));
  if (!(min_sample_spacing_uT >= 0.0 && min_sample_spacing_uT < field_min_uT))
    return Fail(error, p + "min_sample_spacing_uT must be in [0, field_min_uT), got " +
                           Num(min_sample_spacing_uT));
  if (!(disturbance_gate_uT > 0.0 && std::isfinite(disturbance_gate_uT)))
    return Fail(error, p + "disturbance_gate_uT must be a finite number > 0, got " +
                           Num(disturbance_gate_uT));
  if (!(relearn_after_s >= 0.0 && std::isfinite(relearn_after_s)))
    return Fail(error, p + "relearn_after_s must be a finite number >= 0, got " +
                           Num(relearn_after_s));
  if (!(calibrated_sigma_uT > 0.0 && std::isfinite(calibrated_sigma_uT)))
    return Fail(error, p + "calibrated_sigma_uT must be a finite number > 0, got " +
                           Num(calibrated_sigma_uT));
  if (!(disturbed_hold_s >= 0.0 && std::isfinite(disturbed_hold_s)))
    return Fail(error, p + "disturbed_hold_s must be a finite number >= 0, got " +
                           Num(disturbed_hold_s));
  if (!(relearn_field_tolerance_uT > 0.0 && std::isfinite(relearn_field_tolerance_uT)))
    return Fail(error, p + "relearn_field_tolerance_uT must be a finite number > 0, got " +
                           Num(relearn_field_tolerance_uT));
  if (!(quarantine_s >= 0.0 && quarantine_s <= 10.0))
    return Fail(error, p + "quarantine_s must be in [0, 10], got " + Num(quarantine_s));
  if (relearn_min_samples < 4)
    return Fail(error, p + "relearn_min_samples must be >= 4 (a sphere has 4 parameters), got " +
                           std::to_string(relearn_min_samples));
  return true;
}

RlsCalibrator::RlsCalibrator(const RlsCalibratorOptions& options)
    : options_(options), r0_uT_(options.initial_field_uT) {
  std::string error;
  if (!options_.Validate(&error)) throw std::invalid_argument(error);
  inv_r0_ = 1.0 / r0_uT_;
  two_over_r0_ = 2.0 / r0_uT_;
  four_over_r0_squared_ = 4.0 / (r0_uT_ * r0_uT_);
  recentre_threshold_uT2_ = 0.0625 * r0_uT_ * r0_uT_;
  one_minus_rho_ = 1.0 - options_.forgetting_factor;
  inv_calibrated_sigma_ = 1.0 / options_.calibrated_sigma_uT;
  inv_disturbance_gate_ = 1.0 / options_.disturbance_gate_uT;
  Reset();
}

void RlsCalibrator::InitFilter(Filter* filter, const Eigen::Vector3d& offset_uT,
                               double field_uT) const noexcept {
  filter->reference_uT = offset_uT;
  filter->theta << 0.0, 0.0, 0.0, field_uT * field_uT / r0_uT_;
  filter->P = Eigen::Matrix4d::Identity() * options_.initial_covariance;
  filter->last_accepted_uT.setZero();
  filter->has_last_accepted = false;
  filter->accepted = 0;
  filter->residuals = {};
  filter->RefreshField(r0_uT_);
}

void RlsCalibrator::Reset() noexcept {
  InitFilter(&primary_, options_.initial_offset_uT, options_.initial_field_uT);
  challenger_active_ = false;
  challenger_start_s_ = 0.0;
  primary_rejected_fraction_ = 0.0;
  challenger_life_samples_ = 0;
  challenger_life_explained_ = 0;
  challenger_primary_residuals_ = {};
  locked_ = false;
  calibrated_ = false;
  published_ = false;
  have_time_ = false;
  now_s_ = 0.0;
  last_disturbed_s_ = -std::numeric_limits<double>::infinity();
  disturbed_level_ = 0.0;
  base_confidence_ = 0.0;
  relearn_count_ = 0;
  history_ = 0;
  pending_head_ = 0;
  pending_count_ = 0;
  noise_ms_uT2_ = 0.0;
  noise_weight_ = 0.0;
  estimate_ = CalibrationEstimate{};
  estimate_.offset_uT = options_.initial_offset_uT;
  estimate_.field_uT = options_.initial_field_uT;
  estimate_.offset_sigma_uT.setConstant(std::sqrt(options_.initial_covariance));
}

void RlsCalibrator::Recentre(Filter* filter) const noexcept {
  // Exact change of parameters c_ref ← c_ref + δ with δ = a (see header):
  // a' = a − δ = 0, b' = b + (2δ·a − |δ|²)/R0, P' = J P Jᵀ.
  const Eigen::Vector3d delta = filter->theta.head<3>();
  Eigen::Matrix4d jacobian = Eigen::Matrix4d::Identity();
  jacobian.block<1, 3>(3, 0) = 2.0 * delta.transpose() / r0_uT_;
  filter->reference_uT += delta;
  filter->theta(3) += delta.squaredNorm() / r0_uT_;
  filter->theta.head<3>().setZero();
  const Eigen::Matrix4d p = jacobian * filter->P * jacobian.transpose();
  filter->P = 0.5 * (p + p.transpose());
  filter->RefreshField(r0_uT_);
}

bool RlsCalibrator::Update(Filter* filter, const Eigen::Vector3d& m, double weight,
                           bool compensate) const noexcept {
  // Per sample this is one division (and the noise-bias term's one): the
  // constants 1/R0, 2/R0, 4/R0² are precomputed, and the three quotients of
  // the textbook form share one reciprocal (below).
  const Eigen::Vector3d u = m - filter->reference_uT;
  // (Built from scalars: a comma initialiser goes through dynamic-size blocks
  // and a non-inlined copy loop.)
  const Eigen::Vector4d z(u(0) * two_over_r0_, u(1) * two_over_r0_, u(2) * two_over_r0_, 1.0);
  const double y = u.squaredNorm() * inv_r0_;
  const double e = y - z.dot(filter->theta);
  const Eigen::Vector4d pz = filter->P * z;
  const double r = z.dot(pz);
  if (!(r > 0.0) || !std::isfinite(r) || !std::isfinite(e)) return false;
  // Directional forgetting: info += w·z zᵀ, w = q·(1 − (1−ρ)/r). With
  // wr = w·r = q·(r − (1−ρ)) and d = 1 + wr (= ρ + r for q = 1; > 0 since
  // wr > −(1−ρ) ≥ −1) the two factors of the update are
  //   q·e/d = q·e·r/(r·d)   and   w/d = wr/(r·d),
  // so one reciprocal 1/(r·d) serves both.
  const double wr = weight * (r - one_minus_rho_);
  const double denominator = 1.0 + wr;
  const double inverse = 1.0 / (r * denominator);
  // Errors-in-variables correction (header, "noise bias"): the estimating
  // equation gains −k·(m − c, 0), k = 4σ²/R0², with m − c taken before the
  // update.
  const bool compensate_bias =
      compensate && options_.noise_bias_compensation && noise_weight_ > 0.0;
  const Eigen::Vector3d field_vector_uT = u - filter->theta.head<3>();
  filter->theta += (weight * e * r * inverse) * pz;
  // P −= (w/d)·pz pzᵀ, element (i, j) formed as (pz_i·pz_j)·(w/d): products
  // commute exactly, so the update keeps P exactly symmetric (Eigen's own
  // outer-product kernel would fold the factor into one side and lose that).
  const double p_factor = wr * inverse;
  filter->P.col(0) -= (pz * pz(0)) * p_factor;
  filter->P.col(1) -= (pz * pz(1)) * p_factor;
  filter->P.col(2) -= (pz * pz(2)) * p_factor;
  filter->P.col(3) -= (pz * pz(3)) * p_factor;
  if (compensate_bias) {
    const double k = four_over_r0_squared_ * (noise_ms_uT2_ / noise_weight_);
    filter->theta.noalias() -= (weight * k) * (filter->P.leftCols<3>() * field_vector_uT);
  }
  ++filter->accepted;
  if (filter->theta.head<3>().squaredNorm() > recentre_threshold_uT2_) {
    Recentre(filter);  // refreshes the field cache
  } else {
    filter->RefreshField(r0_uT_);
  }
  return true;
}

inline double RlsCalibrator::Residual(const Filter& filter,
                                      const Eigen::Vector3d& m) const noexcept {
  return (m - filter.Offset()).norm() - filter.field_uT;
}

double RlsCalibrator::noise_sigma_uT() const noexcept {
  return noise_weight_ > 0.0 ? std::sqrt(noise_ms_uT2_ / noise_weight_) : 0.0;
}

inline Eigen::Vector3d RlsCalibrator::OffsetSigma(const Filter& filter,
                                                  double residual_rms) const noexcept {
  const double rms = std::max(residual_rms, kResidualFloorUt);
  const double field = FieldOrR0(filter);
  const double sigma_y = field * rms * two_over_r0_;
  return filter.P.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt() * sigma_y;
}

inline bool RlsCalibrator::Plausible(double field_squared) const noexcept {
  return field_squared >= options_.field_min_uT * options_.field_min_uT &&
         field_squared <= options_.field_max_uT * options_.field_max_uT;
}

void RlsCalibrator::ResidualStatistics::Add(double residual_uT, double cap_uT) noexcept {
  const double r = std::min(std::abs(residual_uT), cap_uT);
  ms_uT2 = (1.0 - kResidualLambda) * ms_uT2 + kResidualLambda * r * r;
  weight = (1.0 - kResidualLambda) * weight + kResidualLambda;
}

bool RlsCalibrator::ChallengerFitsFarBetter(double challenger_rms) const noexcept {
  const double primary_rms = challenger_primary_residuals_.Rms();
  return primary_rms > 0.5 * options_.disturbance_gate_uT &&
         primary_rms > kOutfitRatio * std::max(challenger_rms, kResidualFloorUt);
}

void RlsCalibrator::FeedChallenger(double time_s, const Eigen::Vector3d& m,
                                   double primary_residual_uT) noexcept {
  Filter& ch = challenger_;
  if (ch.has_last_accepted &&
      (lowpass_uT_ - ch.last_accepted_uT).squaredNorm() <
          options_.min_sample_spacing_uT * options_.min_sample_spacing_uT) {
    return;
  }
  const double cap_uT = 2.0 * options_.disturbance_gate_uT;
  ch.residuals.Add(Residual(ch, m), cap_uT);
  // The established estimate's misfit of the same samples, for OUTFITTED.
  challenger_primary_residuals_.Add(primary_residual_uT, cap_uT);
  if (Update(&ch, m, 1.0, /*compensate=*/false)) {
    ch.last_accepted_uT = lowpass_uT_;
    ch.has_last_accepted = true;
  }

  // Adoption test (header, item 3).
  const double age_s = time_s - challenger_start_s_;
  if (age_s < options_.relearn_after_s) return;
  if (ch.accepted < static_cast<uint64_t>(options_.relearn_min_samples)) return;
  if (!Plausible(ch.field_squared_uT2)) return;
  const double rms = ch.residuals.Rms();
  // The established estimate is outfitted when, for kLostAfterRelearnPeriods
  // re-learning periods, it has misfitted the challenger's own samples
  // kOutfitRatio times worse than the challenger (and by more than the
  // challenger's own limit, half the gate) — even if it still explains many
  // samples: a wrong sphere that was locked on during the first turns
  // agrees with the true one where the device dwells.
  const bool old_enough = age_s >= kLostAfterRelearnPeriods * options_.relearn_after_s;
  const bool outfitted = old_enough && ChallengerFitsFarBetter(rms);
  if (!outfitted && primary_rejected_fraction_ < 0.5) return;
  // The field magnitude must match the established one — unless the
  // established estimate is outfitted, or lost: it has explained almost
  // none of the samples for kLostAfterRelearnPeriods re-learning periods.
  // Then its own R is the suspect (e.g. a sphere locked on while a magnet
  // passed during the first turn), or the field really changed.
  const bool primary_lost =
      old_enough && static_cast<double>(challenger_life_explained_) <
          kLostExplainedFraction * static_cast<double>(challenger_life_samples_);
  if (!primary_lost && !outfitted &&
      std::abs(ch.field_uT - primary_.field_uT) > options_.relearn_field_tolerance_uT)
    return;
  if (rms > 0.5 * options_.disturbance_gate_uT) {
    // It does not explain its own samples: a disturbance (a passing magnet)
    // is in its memory. Start it afresh from where it got to, so that it
    // can still find the new sphere once the disturbance is over.
    InitFilter(&ch, ch.Offset(), FieldOrR0(ch));
    challenger_primary_residuals_ = {};
    return;
  }
  if (OffsetSigma(ch, rms).maxCoeff() > options_.calibrated_sigma_uT) return;

  const uint64_t accepted_total = primary_.accepted;
  pending_count_ = 0;  // consistent with the old estimate, not the new one
  primary_ = ch;
  primary_.accepted = accepted_total + ch.accepted;
  challenger_active_ = false;
  ++relearn_count_;
  last_disturbed_s_ = -std::numeric_limits<double>::infinity();
  disturbed_level_ = 0.0;
}

void RlsCalibrator::UpdateState(double time_s) noexcept {
  if (!published_) return;
  estimate_.confidence = base_confidence_ * (1.0 - disturbed_level_);
  if (estimate_.state == CalibrationState::kDisturbed &&
      time_s - last_disturbed_s_ >= options_.disturbed_hold_s) {
    estimate_.state = calibrated_ ? CalibrationState::kCalibrated : CalibrationState::kConverging;
  } else if (locked_ && time_s - last_disturbed_s_ < options_.disturbed_hold_s) {
    estimate_.state = CalibrationState::kDisturbed;
  }
}

void RlsCalibrator::Publish(double time_s) noexcept {
  const bool plausible =
      Plausible(primary_.field_squared_uT2) && primary_.accepted >= kMinSamplesToAdopt;
  CalibrationState base = CalibrationState::kUncalibrated;
  if (plausible) {
    const double rms = primary_.residuals.Rms();
    const Eigen::Vector3d sigma = OffsetSigma(primary_, rms);
    const double sigma_max = sigma.maxCoeff();
    estimate_.offset_uT = primary_.Offset();
    estimate_.field_uT = primary_.field_uT;  // R² is plausible, so > 0
    estimate_.offset_sigma_uT = sigma;
    estimate_.residual_rms_uT = rms;
    published_ = true;
    if (sigma_max <= options_.calibrated_sigma_uT ||
        (calibrated_ && sigma_max <= 2.0 * options_.calibrated_sigma_uT)) {
      base = CalibrationState::kCalibrated;
      calibrated_ = true;
      locked_ = true;
    } else {
      base = CalibrationState::kConverging;
      calibrated_ = false;
    }
    const double s = sigma_max * inv_calibrated_sigma_;
    const double q = rms * inv_disturbance_gate_;
    base_confidence_ = std::clamp(1.0 / ((1.0 + s * s) * (1.0 + q * q)), 0.0, 1.0);
    estimate_.confidence = base_confidence_ * (1.0 - disturbed_level_);
  } else if (published_) {
    base = CalibrationState::kConverging;
    calibrated_ = false;
    base_confidence_ = std::min(base_confidence_, 0.25);
    estimate_.confidence = base_confidence_ * (1.0 - disturbed_level_);
  } else {
    base_confidence_ = 0.0;
    estimate_.confidence = 0.0;
  }
  if (locked_ && published_ && time_s - last_disturbed_s_ < options_.disturbed_hold_s) {
    base = CalibrationState::kDisturbed;
  }
  estimate_.state = base;
}

SampleVerdict RlsCalibrator::AddSample(double time_s,
                                       const Eigen::Vector3d& mag_device_uT) noexcept {
  SampleVerdict verdict;
  // One comparison rejects NaN, ±inf (|m|² is then NaN or inf) and absurd
  // magnitudes alike.
  if (!(mag_device_uT.squaredNorm() <= kMaxPlausibleMagnitudeUt * kMaxPlausibleMagnitudeUt) ||
      !std::isfinite(time_s)) {
    ++estimate_.rejected_samples;
    return verdict;
  }
  if (!have_time_ || time_s > now_s_) now_s_ = time_s;
  const double now = now_s_;
  // Low-passed sample for the novelty gate only (the estimators get the raw
  // sample): noise excursions of a resting device must not look like motion.
  if (!have_time_) lowpass_uT_ = mag_device_uT;
  lowpass_uT_ += kNoveltyLowpass * (mag_device_uT - lowpass_uT_);
  have_time_ = true;
  // Sensor noise from second differences: E|m_k − 2m_{k−1} + m_{k−2}|² = 18σ²
  // (motion adds only |acceleration|·dt², negligible at sensor rates).
  if (history_ >= 2) {
    const double d2 = std::min(
        (mag_device_uT - 2.0 * previous_uT_[0] + previous_uT_[1]).squaredNorm(), kNoiseD2CapUt2);
    noise_ms_uT2_ = (1.0 - kNoiseLambda) * noise_ms_uT2_ + (kNoiseLambda / 18.0) * d2;
    noise_weight_ = (1.0 - kNoiseLambda) * noise_weight_ + kNoiseLambda;
  }
  previous_uT_[1] = previous_uT_[0];
  previous_uT_[0] = mag_device_uT;
  history_ = std::min(history_ + 1, 2);

  const double residual = Residual(primary_, mag_device_uT);
  verdict.residual_uT = residual;
  const double gate = options_.disturbance_gate_uT;
  const bool disturbed = locked_ && std::abs(residual) > gate;
  disturbed_level_ = (1.0 - kDisturbedLambda) * disturbed_level_ +
                     (disturbed ? kDisturbedLambda : 0.0);

  if (disturbed) {
    verdict.disturbed = true;
    last_disturbed_s_ = now;
    ++estimate_.rejected_samples;
    if (!challenger_active_) {
      InitFilter(&challenger_, primary_.Offset(), FieldOrR0(primary_));
      challenger_active_ = true;
      challenger_start_s_ = now;
      primary_rejected_fraction_ = 1.0;
      challenger_life_samples_ = 0;
      challenger_life_explained_ = 0;
      challenger_primary_residuals_ = {};
    }
  }
  if (challenger_active_) {
    primary_rejected_fraction_ = (1.0 - kDisturbedLambda) * primary_rejected_fraction_ +
                                 (disturbed ? kDisturbedLambda : 0.0);
    ++challenger_life_samples_;
    challenger_life_explained_ += disturbed ? 0 : 1;
    const uint64_t before = relearn_count_;
    FeedChallenger(now, mag_device_uT, residual);
    if (relearn_count_ != before) {
      verdict.accepted = true;
      verdict.disturbed = false;
      Publish(now);
      return verdict;
    }
    // Drop the challenger once the established estimate has explained every
    // sample for a while — but not one that fits its own samples far better
    // than the established estimate does (a rest where the two spheres
    // agree would otherwise throw away the better one, again and again).
    if (challenger_active_ && now - last_disturbed_s_ > 2.0 * options_.relearn_after_s &&
        !ChallengerFitsFarBetter(challenger_.residuals.Rms())) {
      challenger_active_ = false;
    }
  }

  if (disturbed) {
    // The quarantined samples just before the gate tripped are the rising
    // edge of the disturbance: drop them.
    estimate_.rejected_samples += static_cast<uint64_t>(pending_count_);
    pending_count_ = 0;
  } else if (locked_ && now - last_disturbed_s_ < options_.disturbed_hold_s) {
    ++estimate_.rejected_samples;  // the falling edge: inside the gate, not yet trusted
  } else {
    const double spacing = options_.min_sample_spacing_uT;
    if (primary_.has_last_accepted &&
        (lowpass_uT_ - primary_.last_accepted_uT).squaredNorm() < spacing * spacing) {
      ++estimate_.skipped_samples;
    } else {
      verdict.accepted = true;
      primary_.last_accepted_uT = lowpass_uT_;
      primary_.has_last_accepted = true;
      if (!locked_ || !(options_.quarantine_s > 0.0)) {
        ApplyToPrimary(mag_device_uT);
        Publish(now);
        return verdict;
      }
      if (pending_count_ == kQuarantineCapacity) {
        ApplyToPrimary(pending_uT_[static_cast<size_t>(pending_head_)]);
        pending_head_ = (pending_head_ + 1) & kQuarantineMask;
        --pending_count_;
      }
      const int tail = (pending_head_ + pending_count_) & kQuarantineMask;
      pending_uT_[static_cast<size_t>(tail)] = mag_device_uT;
      pending_time_s_[static_cast<size_t>(tail)] = now;
      ++pending_count_;
    }
  }
  bool applied = false;
  while (pending_count_ > 0 &&
         now - pending_time_s_[static_cast<size_t>(pending_head_)] >= options_.quarantine_s) {
    ApplyToPrimary(pending_uT_[static_cast<size_t>(pending_head_)]);
    pending_head_ = (pending_head_ + 1) & kQuarantineMask;
    --pending_count_;
    applied = true;
  }
  if (applied) {
    Publish(now);
  } else {
    UpdateState(now);
  }
  return verdict;
}

void RlsCalibrator::ApplyToPrimary(const Eigen::Vector3d& m) noexcept {
  const double gate = options_.disturbance_gate_uT;
  const double residual = Residual(primary_, m);
  double weight = 1.0;
  if (locked_ && std::abs(residual) > 0.5 * gate) weight = 0.5 * gate / std::abs(residual);
  primary_.residuals.Add(residual, 2.0 * gate);
  // (The primary's novelty reference was set when the sample was queued.)
  Update(&primary_, m, weight, /*compensate=*/locked_);
  ++estimate_.accepted_samples;
}

CalibrationSnapshot RlsCalibrator::Snapshot() const noexcept {
  CalibrationSnapshot snapshot;
  snapshot.mode = CalibratorMode::kRls;
  snapshot.accepted_samples = estimate_.accepted_samples;
  snapshot.rejected_samples = estimate_.rejected_samples;
  snapshot.residual_rms_uT = estimate_.residual_rms_uT;
  snapshot.confidence = estimate_.confidence;
  snapshot.state = estimate_.state;
  if (published_ && Plausible(primary_.field_squared_uT2)) {
    Filter centred = primary_;
    Recentre(&centred);
    snapshot.offset_uT = centred.reference_uT;
    snapshot.field_uT = std::sqrt(centred.FieldSquared(r0_uT_));
    snapshot.covariance = centred.P;
  } else {
    snapshot.offset_uT = estimate_.offset_uT;
    snapshot.field_uT = estimate_.field_uT;
    snapshot.covariance = Eigen::Matrix4d::Identity() * options_.initial_covariance;
    snapshot.state = CalibrationState::kUncalibrated;
    snapshot.confidence = 0.0;
  }
  return snapshot;
}

bool RlsCalibrator::Restore(const CalibrationSnapshot& snapshot, std::string* error) {
  // A saved soft-iron correction restores as hard iron (W dropped).
  if (!internal::CheckSphereCalibratorSnapshot(snapshot, CalibratorMode::kRls, kMaxPlausibleMagnitudeUt,
                                               options_.field_min_uT, options_.field_max_uT,
                                               error))
    return false;

  Reset();
  InitFilter(&primary_, snapshot.offset_uT, snapshot.field_uT);
  primary_.P = snapshot.covariance;
  primary_.accepted = std::max<uint64_t>(snapshot.accepted_samples, kMinSamplesToAdopt);
  primary_.residuals = {snapshot.residual_rms_uT * snapshot.residual_rms_uT, 1.0};
  estimate_.accepted_samples = snapshot.accepted_samples;
  estimate_.rejected_samples = snapshot.rejected_samples;
  calibrated_ = snapshot.state == CalibrationState::kCalibrated ||
                snapshot.state == CalibrationState::kDisturbed;  // hysteresis starts there
  Publish(0.0);
  // Only a state that was calibrated and still is by its σ re-arms the gate.
  locked_ = estimate_.state == CalibrationState::kCalibrated &&
            (snapshot.state == CalibrationState::kCalibrated ||
             snapshot.state == CalibrationState::kDisturbed);
  if (!locked_ && estimate_.state == CalibrationState::kCalibrated) {
    estimate_.state = CalibrationState::kConverging;
    calibrated_ = false;
  }
  return true;
}

}  // namespace compassd
