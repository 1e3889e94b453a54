// compassd — checking the calibrated field's dip against the World Magnetic
// Model: the inclination half of "the model replaces the generic plausibility
// range" (the field-magnitude half is geomag/true_north.h's ModelFieldRange).
//
// The physics. Let û be the unit "up" vector in the device frame from the
// accelerometer and b the calibrated field (estimate().Correct(m)). The
// angle between b and the horizontal plane is the inclination (dip)
//
//   I_measured = asin(−b·û / |b|)          (HeadingSolution::inclination_deg)
//
// and the model gives I_model at the configured place and date. A correct
// calibration on a correctly mounted sensor at that place measures I_model;
// a magnetised enclosure or nearby steel that bends the field, a wrong mount
// matrix (magnetometer and accelerometer axes disagree), a residual offset,
// or a wrong [heading] latitude/longitude measure something else — none of
// which the field magnitude alone reveals (a wrong mount matrix leaves |b|
// exactly right).
//
// Which samples are judged: only those whose heading quality is kGood (|a|
// within accel_tolerance_mps2 of g), whose calibration state is kCalibrated
// (before that b is not the Earth's field yet) and that the calibrator did
// not mark disturbed (they are flagged already). Even then û is tilted by
// the device's linear acceleration: a 1 m/s² horizontal push tilts it by
// atan(1/9.81) = 5.8° while |a| changes by only 0.05 m/s², so single
// samples of a hand-held device are off by degrees. The check therefore
// judges the mean of I_measured − I_model over time (an exponential mean
// with time constant averaging_s, default 10 s): the mean acceleration over
// T seconds is Δv/T, which for a hand-held device (|Δv| below ~1 m/s) is
// below 0.1 m/s² after 10 s, i.e. below 0.6° of tilt. A verdict needs
// averaging_s of judged samples.
//
// The tolerance. The mean error is judged against
//
//   allowed = tolerance_deg + asin(min(1, 3·|σ_c| / F))
//
// where σ_c is the estimate's offset σ (per axis, µT; |σ_c| its norm) and F
// the estimate's field magnitude: an offset error of 3σ can turn b by up to
// that angle, so a calibration that is still uncertain is allowed its own
// uncertainty (at the calibrated_sigma_uT = 1 µT threshold, |σ_c| ≤ 1.7 µT:
// 6° at F = 50 µT; a converged estimate has |σ_c| of a few 0.1 µT: ~1°).
// tolerance_deg (default 3°) covers what is left: the averaged tilt of the
// motion (< 0.6°, above), the accelerometer's bias (0.1 m/s², a consumer
// part's typical zero-g offset: 0.6°), the mounting misalignment of the
// two sensors (~1°), and the model's own error: the WMM is the core field
// only, and the crustal field bends the local inclination by a fraction of
// a degree almost everywhere (NOAA's error model; more over strong
// anomalies: raise the tolerance there). A real enclosure or mount error is
// typically tens of degrees.
//
// What it does: nothing to the calibration, ever (it only observes): the
// state says kContradicts while the mean is outside `allowed`, and goes back
// to kAgrees when it is back inside 0.75·allowed (hysteresis: one log line
// per episode, not one per sample). The daemon logs each change and
// publishes the state, the measured mean and the model's value in status_t.
// Realtime: noexcept, no allocation.
#ifndef COMPASSD_INCLINATION_MONITOR_H_
#define COMPASSD_INCLINATION_MONITOR_H_

#include <cstdint>
#include <string>

#include "compassd/calibration.h"
#include "compassd/heading_solver.h"

namespace compassd {

// [heading] inclination_tolerance_deg and the model's inclination
// (geomag/true_north.h), resolved by the daemon.
struct InclinationMonitorOptions {
  bool enabled = false;              // true when the model and the place are known
  double model_inclination_deg = 0.0;  // the model's I here, degrees, positive down, [-90, 90]
  double tolerance_deg = 3.0;        // allowed mean |I − I_model| beyond the calibration's σ, (0, 90]
  double averaging_s = 10.0;         // time constant of the mean, s, (0, 3600]

  // Returns false and explains in *error if a value is out of range or
  // non-finite (only checked when enabled).
  bool Validate(std::string* error) const;
};

enum class InclinationCheckState : uint8_t {
  kOff = 0,          // no model (declination_source = "fixed") or tolerance 0
  kPending = 1,      // not yet averaging_s of judged samples
  kAgrees = 2,       // the mean is within the allowed error
  kContradicts = 3,  // the mean is outside it: enclosure, mount matrix, location
};
std::string_view ToString(InclinationCheckState state);

class InclinationMonitor {
 public:
  // Throws std::invalid_argument when enabled options do not validate.
  explicit InclinationMonitor(const InclinationMonitorOptions& options = {});

  // One sample: its solution (from the calibrated field), the estimate it
  // was corrected with and whether the calibrator marked it disturbed.
  // Returns true when the state changed (the caller logs it).
  bool Update(double time_s, const HeadingSolution& solution, const CalibrationEstimate& estimate,
              bool disturbed) noexcept;

  // Starts the mean afresh (after a calibrator reset or a sensor gap).
  void Reset() noexcept;

  InclinationCheckState state() const noexcept { return state_; }
  const InclinationMonitorOptions& options() const noexcept { return options_; }
  // Mean of the judged samples' measured inclination, degrees (NaN until
  // the first judged sample).
  double mean_inclination_deg() const noexcept;
  // The allowed mean error at the last judged sample, degrees.
  double allowed_deg() const noexcept { return allowed_deg_; }
  // Judged samples since construction or Reset().
  long judged_samples() const noexcept { return judged_samples_; }

 private:
  InclinationMonitorOptions options_;
  InclinationCheckState state_ = InclinationCheckState::kOff;
  bool have_mean_ = false;
  double mean_error_deg_ = 0.0;  // exponential mean of I_measured − I_model
  double judged_time_s_ = 0.0;   // time covered by judged samples since Reset()
  double last_time_s_ = 0.0;
  double allowed_deg_ = 0.0;
  long judged_samples_ = 0;
};

}  // namespace compassd

#endif  // COMPASSD_INCLINATION_MONITOR_H_
