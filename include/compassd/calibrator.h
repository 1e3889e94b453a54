// compassd — the one interface every hard-iron calibrator implements.
//
// Contract for implementations (the realtime loop relies on it):
//   * AddSample() performs no heap allocation, throws nothing and does no I/O;
//     it is called once per sample from the realtime thread.
//   * Non-finite input is rejected (counted in rejected_samples), never
//     propagated into the estimate.
//   * An estimate whose field magnitude lies outside the configured plausible
//     range is never adopted.
#ifndef COMPASSD_CALIBRATOR_H_
#define COMPASSD_CALIBRATOR_H_

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "compassd/calibration.h"

namespace compassd {

class Calibrator {
 public:
  virtual ~Calibrator() = default;

  virtual CalibratorMode mode() const noexcept = 0;

  // Consumes one raw magnetometer sample taken at time_s (seconds, any
  // monotonic time base).
  virtual SampleVerdict AddSample(double time_s,
                                  const Eigen::Vector3d& mag_device_uT) noexcept = 0;

  virtual const CalibrationEstimate& estimate() const noexcept = 0;

  // Forgets everything and starts again from the configured initial values.
  virtual void Reset() noexcept = 0;

  virtual CalibrationSnapshot Snapshot() const noexcept = 0;

  // Resumes from a snapshot (e.g. loaded from disk). Returns false and
  // explains in *error if the snapshot is unusable (wrong mode, non-finite
  // values, field outside the plausible range, covariance not positive
  // definite); the calibrator is then unchanged.
  virtual bool Restore(const CalibrationSnapshot& snapshot, std::string* error) = 0;

  virtual CalibratorCost cost() const noexcept { return {}; }

  // How many times the estimate re-learnt the offset (a real change of the
  // hard iron replaced it). The soft-iron stage forgets its samples then.
  virtual uint64_t relearn_count() const noexcept { return 0; }
};

}  // namespace compassd

#endif  // COMPASSD_CALIBRATOR_H_
