// compassd — the calling thread's CPU time, for the calibrators' cost
// figures (CalibratorCost, the soft-iron fit's CPU): CLOCK_THREAD_CPUTIME_ID,
// a vDSO read on Linux, noexcept and allocation-free, so the realtime loop
// may call it. 0 if the clock cannot be read.
#ifndef COMPASSD_CORE_THREAD_CPU_CLOCK_H_
#define COMPASSD_CORE_THREAD_CPU_CLOCK_H_

#include <ctime>

namespace compassd::internal {

inline double ThreadCpuNs() noexcept {
  timespec ts{};
  if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return 0.0;
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

}  // namespace compassd::internal

#endif  // COMPASSD_CORE_THREAD_CPU_CLOCK_H_
