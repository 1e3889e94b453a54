// compassd — where the soft-iron stage's ellipsoid fit runs.
//
// The stage (compassd/soft_iron_calibrator.h) decides WHEN a fit is due and
// WHEN its result is applied, both on samples that the sample stream alone
// fixes (its counts and its timestamps); an executor only
// decides on which thread the fit is computed in between. Without one the
// stage computes the fit inline, at once, and holds the result until the
// apply sample (compass-replay, compass-bench, the tests); the daemon gives
// its stage a thread (src/daemon/soft_iron_fit_thread.h), so the realtime
// loop only copies the moment snapshot in and the result out. Either way
// the numbers are the same, unless a thread's result is not ready at the
// apply sample (then the stage applies it at the first sample after it is,
// and counts it: SoftIronCalibrator::soft_iron_late_fits()).
//
// CONTRACT (the stage relies on it): one fit in flight at a time, and each
// submitted job Run() exactly once before TryTake() hands out its result
// (the job folds the stage's log of binned samples into the bins' sums
// first: compassd/soft_iron_estimator.h). Submit() and TryTake() are called
// from the realtime loop's thread only: noexcept, no allocation, no
// blocking (a lock-free handoff).
#ifndef COMPASSD_SOFT_IRON_FIT_EXECUTOR_H_
#define COMPASSD_SOFT_IRON_FIT_EXECUTOR_H_

#include "compassd/soft_iron_estimator.h"

namespace compassd {

// One fit: the bins' moments and what the adoption tests read. Plain values
// and, from the stage, a pointer to its estimator with the batch of logged
// samples to fold into it first (copied without allocation).
struct SoftIronFitJob {
  SoftIronMoments moments;  // fitted as given when `bins` is null
  SoftIronOptions options;
  double field_min_uT = 0.0;
  double field_max_uT = 0.0;
  SoftIronEstimator* bins = nullptr;  // else: fold `log` into it, fit its moments
  SoftIronLogBatch log;

  // Once per job (it folds the log).
  EllipsoidFitResult Run() const noexcept {
    if (bins == nullptr) return FitMoments(moments, options, field_min_uT, field_max_uT);
    SoftIronMoments folded;
    bins->FoldLog(log, &folded);
    return FitMoments(folded, options, field_min_uT, field_max_uT);
  }
};

class SoftIronFitExecutor {
 public:
  virtual ~SoftIronFitExecutor() = default;
  // Starts computing `job` (copied). Returns false if a fit is still in
  // flight (the stage never asks then).
  virtual bool Submit(const SoftIronFitJob& job) noexcept = 0;
  // The submitted fit's result once it is ready, with the CPU time it took
  // (the computing thread's clock, ns); frees the slot. False while it is
  // still being computed (or nothing was submitted).
  virtual bool TryTake(EllipsoidFitResult* result, double* cpu_ns) noexcept = 0;
};

}  // namespace compassd

#endif  // COMPASSD_SOFT_IRON_FIT_EXECUTOR_H_
