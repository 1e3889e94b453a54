// compassd — the inclination check (see compassd/inclination_monitor.h).
#include "compassd/inclination_monitor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/calibration_checks.h"

namespace compassd {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
// The longest step a sample may add to the mean's time (a gap is not data).
constexpr double kMaxStepS = 1.0;

}  // namespace

std::string_view ToString(InclinationCheckState state) {
  switch (state) {
    case InclinationCheckState::kOff: return "off";
    case InclinationCheckState::kPending: return "pending";
    case InclinationCheckState::kAgrees: return "agrees";
    case InclinationCheckState::kContradicts: return "contradicts";
  }
  return "unknown";
}

bool InclinationMonitorOptions::Validate(std::string* error) const {
  if (!enabled) return true;
  return internal::CheckRange("heading", "model_inclination_deg", model_inclination_deg, -90.0,
                              90.0, false, error) &&
         internal::CheckRange("heading", "inclination_tolerance_deg", tolerance_deg, 0.0, 90.0,
                              true, error) &&
         internal::CheckRange("heading", "inclination_averaging_s", averaging_s, 0.0, 3600.0,
                              true, error);
}

InclinationMonitor::InclinationMonitor(const InclinationMonitorOptions& options)
    : options_(options) {
  std::string error;
  if (!options_.Validate(&error)) throw std::invalid_argument(error);
  Reset();
}

void InclinationMonitor::Reset() noexcept {
  state_ = options_.enabled ? InclinationCheckState::kPending : InclinationCheckState::kOff;
  have_mean_ = false;
  mean_error_deg_ = 0.0;
  judged_time_s_ = 0.0;
  allowed_deg_ = 0.0;
  judged_samples_ = 0;
}

double InclinationMonitor::mean_inclination_deg() const noexcept {
  if (!have_mean_) return std::numeric_limits<double>::quiet_NaN();
  return options_.model_inclination_deg + mean_error_deg_;
}

bool InclinationMonitor::Update(double time_s, const HeadingSolution& solution,
                                const CalibrationEstimate& estimate, bool disturbed) noexcept {
  if (!options_.enabled) return false;
  if (solution.quality != HeadingQuality::kGood || estimate.state != CalibrationState::kCalibrated ||
      disturbed || !std::isfinite(solution.inclination_deg) || !std::isfinite(time_s) ||
      !(estimate.field_uT > 0.0) || !estimate.offset_sigma_uT.allFinite()) {
    return false;
  }
  const double error_deg = solution.inclination_deg - options_.model_inclination_deg;
  if (!have_mean_) {
    have_mean_ = true;
    mean_error_deg_ = error_deg;
  } else {
    const double step_s = std::clamp(time_s - last_time_s_, 0.0, kMaxStepS);
    // The plain mean of the samples so far until it has averaged_s of them
    // (alpha = 1/n), the exponential one after: no weight left on the first
    // sample when the verdict starts.
    const double alpha = std::max(1.0 - std::exp(-step_s / options_.averaging_s),
                                  1.0 / static_cast<double>(judged_samples_ + 1));
    mean_error_deg_ += alpha * (error_deg - mean_error_deg_);
    judged_time_s_ += step_s;
  }
  last_time_s_ = time_s;
  ++judged_samples_;
  const double direction_sigma =
      std::min(1.0, 3.0 * estimate.offset_sigma_uT.norm() / estimate.field_uT);
  allowed_deg_ = options_.tolerance_deg + std::asin(direction_sigma) * kRadToDeg;
  if (judged_time_s_ < options_.averaging_s) return false;
  const double magnitude = std::abs(mean_error_deg_);
  InclinationCheckState next = state_;
  if (state_ == InclinationCheckState::kContradicts) {
    if (magnitude < 0.75 * allowed_deg_) next = InclinationCheckState::kAgrees;
  } else {
    next = magnitude > allowed_deg_ ? InclinationCheckState::kContradicts
                                    : InclinationCheckState::kAgrees;
  }
  const bool changed = next != state_;
  state_ = next;
  return changed;
}

}  // namespace compassd
