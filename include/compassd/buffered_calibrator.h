// compassd — conventional buffered hard-iron calibration (for comparison).
//
// THE METHOD THE PAPER COMPARES AGAINST
// -------------------------------------
// Conventional compass calibrations (the ones the paper measures against)
// collect raw samples m into a buffer and, once the buffer holds enough of
// them, fit a sphere |m − c|² = R² to the whole buffer by batch least
// squares. With the same linearisation as the RLS calibrator,
//
//     |u|² = 2 u·a + b,   u = m − m̄,  a = c − m̄,  b = R² − |a|²,
//
// (centred on the buffer mean m̄ for conditioning) the fit is the solution
// of the 4×4 normal equations (Σ z zᵀ) θ = Σ z |u|², z = (2u, 1), solved by
// Cholesky (LDLT). Accumulating the normal equations is O(N) per fit and
// the buffer is refitted every time it changes, so the cost per sample grows
// with the buffer size: that growth is what Fig. 8 of the paper shows and
// what cost() measures.
//
// Buffer policy: a ring of buffer_size samples, allocated once at
// construction (AddSample never allocates). A sample is kept only if it is
// at least min_sample_spacing_uT away from every sample in the buffer (an
// O(N) scan, as in the conventional systems: it keeps the buffer "well
// spaced" so a device at rest does not fill it with one point); when full
// the oldest sample is overwritten. A fit runs whenever a sample was kept
// and the buffer is at least min_fill_fraction full.
//
// Plausibility: a fit is adopted only if the normal matrix is positive
// definite and the fitted R lies in [field_min_uT, field_max_uT]; otherwise
// the previous estimate stays. State: kUncalibrated until the first adopted
// fit, then kCalibrated, or kConverging while the buffer is less than
// full; kDisturbed for disturbed_hold_s after a sample whose residual
// exceeds disturbance_gate_uT. The conventional method does not gate its
// input: disturbed samples still enter the buffer (that is the weakness the
// paper points out); the flag is for the client's benefit only.
//
// CPU accounting: every fit is timed with clock_gettime(CLOCK_THREAD_CPUTIME_ID)
// (a vDSO call, no allocation) → CalibratorCost.
#ifndef COMPASSD_BUFFERED_CALIBRATOR_H_
#define COMPASSD_BUFFERED_CALIBRATOR_H_

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"

namespace compassd {

// Tuning of the buffered calibrator: the [calibration.buffered] table.
struct BufferedCalibratorOptions {
  int buffer_size = 200;                  // samples kept (ring buffer capacity), [10, 100000]
  double min_sample_spacing_uT = 5.0;     // a sample closer than this to a kept one is skipped
  double min_fill_fraction = 0.5;         // fit once this fraction of the buffer is filled, (0, 1]
  double field_min_uT = 22.0;             // plausible range of the fitted R
  double field_max_uT = 67.0;
  // Added by calib (not in the lead's placeholder):
  double disturbance_gate_uT = 4.0;       // |residual| above this flags a sample disturbed (> 0)
  double disturbed_hold_s = 0.5;          // state stays kDisturbed this long (≥ 0)
  double initial_field_uT = 45.0;         // R reported before the first fit

  bool Validate(std::string* error) const;
};

class BufferedCalibrator final : public Calibrator {
 public:
  // Throws std::invalid_argument with Validate()'s message if invalid.
  explicit BufferedCalibrator(const BufferedCalibratorOptions& options);

  CalibratorMode mode() const noexcept override { return CalibratorMode::kBuffered; }
  SampleVerdict AddSample(double time_s, const Eigen::Vector3d& mag_device_uT) noexcept override;
  const CalibrationEstimate& estimate() const noexcept override { return estimate_; }
  void Reset() noexcept override;
  // The buffer itself is not persisted: covariance = the fit's parameter
  // covariance of (a, b) centred on the offset; a restored calibrator
  // reports the snapshot's estimate and refills its buffer.
  CalibrationSnapshot Snapshot() const noexcept override;
  bool Restore(const CalibrationSnapshot& snapshot, std::string* error) override;
  CalibratorCost cost() const noexcept override { return cost_; }

  const BufferedCalibratorOptions& options() const noexcept { return options_; }
  int buffered_samples() const noexcept { return count_; }
  // The buffered samples, buffered_samples() of them in ring order (the
  // buffered ellipsoid fit runs over them: buffered_ellipsoid_calibrator.h).
  const Eigen::Vector3d* buffer_data() const noexcept { return buffer_.data(); }

 private:
  bool Fit() noexcept;

  BufferedCalibratorOptions options_;
  std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>> buffer_;
  int count_ = 0;  // filled slots
  int next_ = 0;   // slot the next kept sample goes to
  bool have_fit_ = false;
  Eigen::Matrix4d covariance_ = Eigen::Matrix4d::Identity();
  bool have_time_ = false;
  double now_s_ = 0.0;
  double last_disturbed_s_ = 0.0;
  bool ever_disturbed_ = false;
  CalibratorCost cost_;
  CalibrationEstimate estimate_;
};

}  // namespace compassd

#endif  // COMPASSD_BUFFERED_CALIBRATOR_H_
