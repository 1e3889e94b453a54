// compassd — the conventional buffered calibration with an ellipsoid fit
// (the buffered mode's comparison when [calibration.soft_iron] is enabled).
//
// WHAT THE CONVENTIONAL ELLIPSOID CALIBRATION DOES
// ------------------------------------------------
// The conventional compass calibrations that fit soft iron (NXP's
// 10-element fit in MotionCal, ArduPilot's and PX4's calibrators) keep a
// buffer of raw samples and fit an ELLIPSOID to the whole buffer in one
// batch: a centre c, a symmetric matrix W and a radius R with
//
//     |W (m − c)| = R   on the buffer,   mag_cal = W (m − c).
//
// This class is that method with the buffer policy of compassd's
// conventional sphere calibrator (compassd/buffered_calibrator.h), so that
// the paper's comparison (Fig. 8: CPU per sample against the buffer size)
// carries over to soft iron unchanged:
//
//   * The buffer, its spacing rule, the fit schedule and the sphere fit are
//     an inner BufferedCalibrator's, fed the raw samples: a sample at least
//     min_sample_spacing_uT from every buffered one is kept, and whenever a
//     sample was kept and the buffer is min_fill_fraction full the sphere is
//     refitted (the inner's cost() counts it).
//   * The ellipsoid is fitted over the same buffer (FitEllipsoid of
//     compassd/soft_iron_estimator.h: algebraic fit with the trace
//     normalisation, trimmed refit, Levenberg–Marquardt on the geometric
//     residuals; W symmetric positive definite, det W = 1, the scale in R),
//     centred on and scaled by the current estimate, at the first sphere
//     refit and then every [calibration.soft_iron] refit_interval_samples
//     sphere refits (kept samples; default 200, one buffer's worth at the
//     default buffer_size). Not at every refit as the sphere: one ellipsoid
//     fit over 100–1000 samples costs 0.3–1.1 ms of CPU on the development
//     machine (x86-64), against 3–23 µs for the sphere fit; at every kept
//     sample that is about 0.26–0.35 ms per sample, 3 % of a core at 100 Hz
//     there and several times that on a small ARM board, while with the
//     default interval it adds 1.1–2.1 µs per sample to the sphere's 4–11 µs
//     (calibrator_benchmark BM_BufferedEllipsoidAddSample/N/200 and /N/10
//     against BM_BufferedAddSample/N). Its CPU time is measured with the
//     thread CPU clock. At most
//     kMaxFitPoints (1024) samples enter a fit; a larger buffer is
//     subsampled with a fixed stride (every ⌈N/1024⌉-th slot), which keeps
//     the directions balanced.
//
// ADOPTION (the same tests as the soft-iron stage's, no extra rules)
// -----------------------------------------------------------------
// The coverage figure of test 2 is the share of SoftIronEstimator's 96
// direction bins (cube map) holding at least one buffered sample, binned by
// the direction of the currently corrected field W (m − c). Then, with
// FitEllipsoid's verdict:
//   * adoptable (samples, coverage, conditioning, significance against the
//     sphere, shape): the fit's (c, W, R) replaces the estimate — the
//     conventional method always takes its latest good fit;
//   * sphere_suffices (tests 1–3 pass, the ellipsoid is not significantly
//     better than the sphere): W falls back to the identity and the inner
//     sphere fit is the estimate again;
//   * any other failure (coverage, conditioning): the last estimate stays.
// With W = I the published estimate IS the inner sphere calibrator's.
//
// DISTURBANCES AND STATE
// ----------------------
// As in the sphere calibrator, the conventional method does not gate its
// input (disturbed samples still enter the buffer: the weakness the paper
// points out); the disturbed flag is for the client. Once W is adopted the
// residual is the ellipsoid's, |W (m − c)| − R, judged against
// disturbance_gate_uT with disturbed_hold_s of hold — the sphere's own
// residual would flag an ellipsoid device constantly (a = 0.15 departs from
// the sphere by about ±7 µT, more than the 4 µT gate). State and confidence
// follow the sphere calibrator's rules with that residual.
//
// PERSISTENCE
// -----------
// Snapshot() carries c, R and W (mode "buffered"); Restore() accepts a
// snapshot with W = I (every file of the sphere calibrator) or a W that is
// symmetric positive definite, det W = 1, with a condition number at most
// max_condition, and refills the buffer from there.
//
// REALTIME CONTRACT
// -----------------
// AddSample() is noexcept and allocation-free (the fit's arrays live on the
// stack or in this object, allocated once); its cost is the inner's plus one
// ellipsoid fit per refit_interval_samples kept samples.
#ifndef COMPASSD_BUFFERED_ELLIPSOID_CALIBRATOR_H_
#define COMPASSD_BUFFERED_ELLIPSOID_CALIBRATOR_H_

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "compassd/buffered_calibrator.h"
#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "compassd/soft_iron_estimator.h"

namespace compassd {

class BufferedEllipsoidCalibrator final : public Calibrator {
 public:
  static constexpr int kMaxFitPoints = 1024;

  // Throws std::invalid_argument with the options' Validate() message if
  // either table is invalid (never called from the realtime loop).
  BufferedEllipsoidCalibrator(const BufferedCalibratorOptions& buffered,
                              const SoftIronOptions& soft_iron);

  CalibratorMode mode() const noexcept override { return CalibratorMode::kBuffered; }
  SampleVerdict AddSample(double time_s, const Eigen::Vector3d& mag_device_uT) noexcept override;
  const CalibrationEstimate& estimate() const noexcept override { return estimate_; }
  void Reset() noexcept override;
  CalibrationSnapshot Snapshot() const noexcept override;
  bool Restore(const CalibrationSnapshot& snapshot, std::string* error) override;
  // The sphere fits and the ellipsoid fits together: fits counts the sphere
  // refits, total_fit_cpu_ns is the CPU of both kinds, last_fit_cpu_ns the
  // last refit's (with the ellipsoid fit when one ran with it).
  CalibratorCost cost() const noexcept override;

  // Introspection (tests, bench, telemetry: compassd/soft_iron_status.h).
  const BufferedCalibrator& sphere() const noexcept { return inner_; }
  const SoftIronOptions& soft_iron_options() const noexcept { return soft_iron_; }
  const Eigen::Matrix3d& correction() const noexcept { return correction_; }
  bool adopted() const noexcept { return adopted_; }
  const EllipsoidFitResult& last_fit() const noexcept { return last_fit_; }
  double coverage() const noexcept { return coverage_; }
  uint64_t ellipsoid_fits() const noexcept { return fits_; }
  uint64_t ellipsoid_adoptions() const noexcept { return adoptions_; }
  uint64_t ellipsoid_fallbacks() const noexcept { return fallbacks_; }
  double ellipsoid_fit_cpu_ns() const noexcept { return total_fit_cpu_ns_; }  // total

 private:
  void RunFit() noexcept;
  void Publish() noexcept;

  BufferedCalibrator inner_;
  BufferedCalibratorOptions buffered_;
  SoftIronOptions soft_iron_;
  Eigen::Matrix3d correction_ = Eigen::Matrix3d::Identity();  // W (identity until adopted)
  Eigen::Vector3d offset_uT_ = Eigen::Vector3d::Zero();       // c of the adopted fit
  double field_uT_ = 0.0;                                     // R of the adopted fit
  double residual_rms_uT_ = 0.0;                              // its geometric RMS
  bool adopted_ = false;
  EllipsoidFitResult last_fit_;
  double coverage_ = 0.0;
  uint64_t fits_ = 0;
  uint64_t adoptions_ = 0;
  uint64_t fallbacks_ = 0;
  int kept_since_fit_ = 0;  // sphere refits since the last ellipsoid fit
  double last_fit_cpu_ns_ = 0.0;
  double total_fit_cpu_ns_ = 0.0;
  double now_s_ = 0.0;
  bool have_time_ = false;
  bool ever_disturbed_ = false;
  double last_disturbed_s_ = 0.0;
  // The subsampled buffer handed to FitEllipsoid when it holds more than
  // kMaxFitPoints samples (allocated with the object, never in AddSample).
  std::unique_ptr<Eigen::Vector3d[]> fit_points_;
  CalibrationEstimate estimate_;
};

}  // namespace compassd

#endif  // COMPASSD_BUFFERED_ELLIPSOID_CALIBRATOR_H_
