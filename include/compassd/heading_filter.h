// compassd — smoothing of the per-sample heading: a two-state Kalman
// tracker (heading, heading rate) with a physics-derived measurement noise
// and a manoeuvre gate.
//
// Why a filter at all. SolveHeading() (compassd/heading_solver.h) gives one
// heading per sample, and that heading is as noisy as the sensors. With a
// magnetometer noise of σ_m per axis, the component of the noise that lies
// in the horizontal plane and perpendicular to the horizontal field h turns
// the levelled field vector by n⊥/|h|, so
//
//   σ_ψ,mag  = σ_m / |h|                                       [rad]
//
// (σ_m = 0.4 µT on the 20 µT horizontal field of a 48 µT / 65° dip field:
// 1.1° per sample). The accelerometer noise σ_a tilts the estimated "up"
// vector by σ_a/|a| (rad, about each horizontal axis). A tilt δ about the
// magnetic-north axis rotates the vertical field component V = |h|·tan I
// (I = inclination) into the east direction, so the heading moves by
// tan I · δ:
//
//   σ_ψ,tilt = tan I · σ_a / |a|                               [rad]
//
// The two are independent; the measurement variance of sample n is
//
//   r_n = (180/π)² · ( (σ_m / |h_n|)² + (tan I_n · σ_a / |a_n|)² )  [deg²]
//
// evaluated with the sample's own |h_n| = |m_cal|·cos I_n, I_n and |a_n|, so
// a weak horizontal field (high latitude, steep tilt) is automatically
// trusted less. No per-sample heading can be better than √r_n; every
// commercial eCompass therefore smooths. The smoothing must not lag a hand
// that turns the device, must survive 359° → 0°, gaps in the data and
// invalid samples.
//
// Model. State x = (ψ, ω): heading [deg] and heading rate [deg/s]. Between
// samples the rate performs a random walk (the continuous white-noise
// angular-acceleration model, Bar-Shalom "CWNA"): over dt
//
//   x⁻ = F x,  F = | 1  dt |     P⁻ = F P Fᵀ + q · | dt³/3  dt²/2 |
//                  | 0   1 |                       | dt²/2  dt    |
//
// where the angular acceleration is white noise of spectral density
// q = σ_α² · (1 s): σ_α = angular_accel_dps2 is the RMS of the angular
// acceleration averaged over one second, i.e. the heading rate changes by
// about σ_α °/s RMS within one second; larger = less lag, more noise. A
// constant-rate turn is the model's own noise-free trajectory, so the
// tracker has no steady-state lag on it (a type-2 loop); only angular
// acceleration α lags, by roughly α / ω_n² with ω_n = (q / (r·dt))^¼ the
// tracking bandwidth (≈ 20 rad/s at the defaults, 100 Hz, r = (1.15°)²:
// 540 °/s² lags by ≈ 1.4°).
//
// Measurement z_n = heading of SolveHeading, H = (1, 0). The innovation is
// taken on the circle, ν = wrap₁₈₀(z_n − ψ⁻) ∈ [−180, 180), and ψ is wrapped
// back into [0, 360) after the update; adding 360° to ψ changes nothing
// else, so this is the filter on the unwrapped heading without its
// unbounded growth. S = P⁻₀₀ + r_n, K = P⁻Hᵀ/S, x = x⁻ + K ν,
// P = (I − K H) P⁻, symmetrised after every update (P stays positive
// definite because r_n > 0).
//
// Manoeuvre gate. A flick of the hand (thousands of °/s², far outside the
// random-walk model) shows up as innovations far beyond √S. When
// ν² > gate_sigma² · S on kManoeuvreSamples = 2 consecutive samples, the
// filter re-initialises from the measurement: ψ = z_n, ω keeps its estimate,
// P = diag(r_n, σ_ω0²) with σ_ω0 = kInitialRateSigmaDps. For a few samples it
// then follows the raw heading almost one to one while the rate is
// re-learnt, so a fast turn is not lagged by more than the two samples of
// the gate. A single outlier (probability ≈ 6·10⁻⁵ per sample at 4σ for
// Gaussian noise) is filtered normally.
//
// Resets (the output is then the raw heading, and tracking starts again):
//   * an invalid HeadingSolution: the output is invalid and the state is
//     dropped (a heading across a free fall or a vertical pose is not
//     continuous);
//   * non-finite time, time going backwards or not advancing, or a gap
//     dt > max_gap_s since the previous valid sample;
//   * the first sample after construction or Reset().
//
// Measured (compass-bench --scenario extra, simulated σ_m 0.4 µT, 10 seeds,
// defaults): slow tilted 360° turn after one figure eight, heading RMS
// 0.81° max (raw per-sample 1.31°; the true offset through the same filter
// 0.53°); flat turns at 90 °/s mean (135 °/s peak) 0.55° RMS while turning
// (raw 1.15°), at 180 °/s (270 °/s peak, 540 °/s²) 1.0° RMS, 2.9° max,
// mean lag 0.03°. The unit tests add a 180° flick in 0.3 s (900 °/s peak):
// 5.4° max error with the gate, 14° without.
//
// The tracker smooths only the heading. Pitch, roll and the inclination are
// copied from the raw solution; the declination is re-applied to the
// filtered magnetic heading (true = magnetic + (raw.true − raw.magnetic)).
//
// Cost: a handful of multiplications per sample, fixed-size state, no heap,
// Update() is noexcept. `options` are assumed valid (Validate() at the API
// edge that reads them, e.g. the config loader). With enabled = false,
// Update() passes the raw heading through unchanged.
#ifndef COMPASSD_HEADING_FILTER_H_
#define COMPASSD_HEADING_FILTER_H_

#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "compassd/heading_solver.h"

namespace compassd {

// The [heading.filter] table of the config file.
struct HeadingFilterOptions {
  bool enabled = true;               // false = the raw per-sample heading is published
  double angular_accel_dps2 = 45.0;  // σ_α: RMS angular acceleration over 1 s, (0, 100000]
  double mag_noise_uT = 0.4;         // σ_m of the magnetometer per axis (datasheet), (0, 100]
  double accel_noise_mps2 = 0.02;    // σ_a of the accelerometer per axis, [0, 20]
  double gate_sigma = 4.0;           // manoeuvre gate on |ν|/√S, [2, 100]
  double max_gap_s = 0.5;            // dt above this re-initialises the filter, (0, 3600]

  // Returns false and explains in *error ("heading.filter.<key>: must be in
  // ..., got ...") if a value is out of range or non-finite.
  bool Validate(std::string* error) const;
};

// What the last Update() did.
enum class HeadingFilterEvent : uint8_t {
  kDisabled = 0,     // options.enabled == false: raw heading passed through
  kInvalid = 1,      // the raw solution was invalid: output invalid, state dropped
  kInitialised = 2,  // first valid sample (after construction, Reset() or an invalid one)
  kGapReset = 3,     // time gap, time going backwards or non-finite time: re-initialised
  kManoeuvre = 4,    // manoeuvre gate opened: re-initialised from the measurement
  kTracking = 5,     // normal Kalman update
};

std::string_view ToString(HeadingFilterEvent event);

struct FilteredHeading {
  bool valid = false;                 // false iff the raw solution was invalid
  HeadingFilterEvent event = HeadingFilterEvent::kInvalid;
  double magnetic_heading_deg = 0.0;  // filtered, [0, 360); 0 when invalid (never NaN)
  double true_heading_deg = 0.0;      // filtered + declination, [0, 360); 0 when invalid
  double heading_rate_dps = 0.0;      // estimated dψ/dt, + = clockwise seen from above
  double heading_sigma_deg = 0.0;     // √P₀₀ after the update (raw √r when disabled/reset)
  double measurement_sigma_deg = 0.0; // √r_n of this sample (the per-sample heading's σ)
};

class HeadingFilter {
 public:
  HeadingFilter() = default;
  explicit HeadingFilter(const HeadingFilterOptions& options) noexcept : options_(options) {}

  // One sample: `raw` is SolveHeading(mag_cal_device_uT, accel_device_mps2, …)
  // of the same two vectors, `time_s` the sample time in seconds (any
  // monotonic time base; the daemon passes 1e-6 · utime).
  FilteredHeading Update(double time_s, const HeadingSolution& raw,
                         const Eigen::Vector3d& mag_cal_device_uT,
                         const Eigen::Vector3d& accel_device_mps2) noexcept;

  // Forgets the state; the next valid sample initialises it.
  void Reset() noexcept { initialised_ = false; manoeuvre_count_ = 0; }

  const HeadingFilterOptions& options() const noexcept { return options_; }

  // Per-sample heading variance r_n of the header comment, deg². Public for
  // tests and tools.
  static double MeasurementVarianceDeg2(const HeadingSolution& raw,
                                        const Eigen::Vector3d& mag_cal_device_uT,
                                        const Eigen::Vector3d& accel_device_mps2,
                                        const HeadingFilterOptions& options) noexcept;

  static constexpr int kManoeuvreSamples = 2;
  static constexpr double kInitialRateSigmaDps = 200.0;

 private:
  FilteredHeading Initialise(double time_s, const HeadingSolution& raw, double r_deg2,
                             HeadingFilterEvent event) noexcept;
  FilteredHeading Output(const HeadingSolution& raw, double r_deg2,
                         HeadingFilterEvent event) const noexcept;

  HeadingFilterOptions options_;
  bool initialised_ = false;
  int manoeuvre_count_ = 0;
  double last_time_s_ = 0.0;
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();  // (ψ [deg] in [0, 360), ω [deg/s])
  Eigen::Matrix2d P_ = Eigen::Matrix2d::Identity();
};

// `raw` with its magnetic and true heading replaced by the filtered ones
// (quality, pitch, roll, inclination kept). An invalid `filtered` returns
// `raw` unchanged (it is then invalid as well).
HeadingSolution WithFilteredHeading(const HeadingSolution& raw,
                                    const FilteredHeading& filtered) noexcept;

}  // namespace compassd

#endif  // COMPASSD_HEADING_FILTER_H_
