// compassd — the daemon's soft-iron fit executor: a thread of normal
// priority that computes the stage's ellipsoid fits off the realtime loop
// (compassd/soft_iron_fit_executor.h).
//
// HANDOFF: one slot and an atomic state, idle → submitted (the loop, after
// copying the job in) → done (this thread, after writing the result) → idle
// (the loop, after copying the result out). Each side writes the slot only
// in the states it owns, and the release/acquire pair on the state orders
// the copies. The loop never waits: Submit() is a copy, a store and a futex
// wake (std::atomic::notify_one); TryTake() is a load and, once done, a
// copy. The thread sleeps on a futex counter between fits.
//
// The thread inherits the creating thread's scheduling (the control
// thread's: normal priority, not pinned), never the loop's SCHED_FIFO.
// Its fits' CPU time is read from its own thread clock.
#ifndef COMPASSD_DAEMON_SOFT_IRON_FIT_THREAD_H_
#define COMPASSD_DAEMON_SOFT_IRON_FIT_THREAD_H_

#include <atomic>
#include <cstdint>
#include <thread>

#include "compassd/soft_iron_fit_executor.h"

namespace compassd {

class SoftIronFitThread final : public SoftIronFitExecutor {
 public:
  SoftIronFitThread();  // starts the thread (allocates: not from the loop)
  ~SoftIronFitThread() override;  // stops and joins it (a fit in progress finishes)
  SoftIronFitThread(const SoftIronFitThread&) = delete;
  SoftIronFitThread& operator=(const SoftIronFitThread&) = delete;

  bool Submit(const SoftIronFitJob& job) noexcept override;
  bool TryTake(EllipsoidFitResult* result, double* cpu_ns) noexcept override;

  uint64_t fits_computed() const noexcept { return computed_.load(std::memory_order_relaxed); }

 private:
  enum : uint32_t { kIdle = 0, kSubmitted = 1, kDone = 2 };
  void Main();

  std::atomic<uint32_t> state_{kIdle};
  std::atomic<uint32_t> wake_{0};
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> computed_{0};
  SoftIronFitJob job_;         // written by the loop while idle
  EllipsoidFitResult result_;  // written by the thread while submitted
  double cpu_ns_ = 0.0;
  std::thread thread_;         // last: started after the members above exist
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_SOFT_IRON_FIT_THREAD_H_
