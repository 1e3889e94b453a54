// compassd — the soft-iron fit thread (see daemon/soft_iron_fit_thread.h).
#include "daemon/soft_iron_fit_thread.h"

#include <pthread.h>

#include "core/thread_cpu_clock.h"

namespace compassd {

SoftIronFitThread::SoftIronFitThread() : thread_([this] { Main(); }) {}

SoftIronFitThread::~SoftIronFitThread() {
  stop_.store(true, std::memory_order_release);
  wake_.fetch_add(1, std::memory_order_release);
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

bool SoftIronFitThread::Submit(const SoftIronFitJob& job) noexcept {
  if (state_.load(std::memory_order_acquire) != kIdle) return false;
  job_ = job;
  state_.store(kSubmitted, std::memory_order_release);
  wake_.fetch_add(1, std::memory_order_release);
  wake_.notify_one();
  return true;
}

bool SoftIronFitThread::TryTake(EllipsoidFitResult* result, double* cpu_ns) noexcept {
  if (state_.load(std::memory_order_acquire) != kDone) return false;
  *result = result_;
  *cpu_ns = cpu_ns_;
  state_.store(kIdle, std::memory_order_release);
  return true;
}

void SoftIronFitThread::Main() {
  pthread_setname_np(pthread_self(), "compassd-fit");
  while (true) {
    // The counter is read before the state: a Submit() after this read
    // bumps it, so the wait below returns at once.
    const uint32_t seen = wake_.load(std::memory_order_acquire);
    if (stop_.load(std::memory_order_acquire)) return;
    if (state_.load(std::memory_order_acquire) == kSubmitted) {
      const double t0 = internal::ThreadCpuNs();
      result_ = job_.Run();
      cpu_ns_ = internal::ThreadCpuNs() - t0;
      computed_.fetch_add(1, std::memory_order_relaxed);
      state_.store(kDone, std::memory_order_release);
      continue;
    }
    wake_.wait(seen, std::memory_order_acquire);
  }
}

}  // namespace compassd
