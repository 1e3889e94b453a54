// compassd — bounded lock-free single-producer / single-consumer queue.
//
// The realtime loop (the one producer) hands plain records to the publisher
// thread (the one consumer) through this ring. Both sides are wait-free:
//
//   * TryPush() copies the item into the slot at head_ and publishes it with
//     a release store of head_ + 1; it returns false (and the caller counts a
//     drop) when the ring is full. It never blocks, never allocates.
//   * TryPop() reads head_ with acquire ordering, copies the slot at tail_ and
//     releases it with a release store of tail_ + 1.
//
// Invariants: 0 <= head_ - tail_ <= Capacity (indices are free-running
// 64-bit counters, the slot is index % Capacity, Capacity a power of two);
// only the producer writes head_, only the consumer writes tail_. Each side
// caches the other side's index to avoid touching its cache line on every
// call. T must be trivially copyable enough to be assigned without
// allocation (the telemetry records are).
#ifndef COMPASSD_DAEMON_SPSC_QUEUE_H_
#define COMPASSD_DAEMON_SPSC_QUEUE_H_

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace compassd {

template <typename T, std::size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "SpscQueue capacity must be a power of two");

 public:
  SpscQueue() = default;
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  static constexpr std::size_t capacity() { return Capacity; }

  // Producer side. Returns false when full (the item is not queued).
  bool TryPush(const T& item) noexcept {
    const uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - cached_tail_ >= Capacity) {
      cached_tail_ = tail_.load(std::memory_order_acquire);
      if (head - cached_tail_ >= Capacity) return false;
    }
    slots_[head & (Capacity - 1)] = item;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side. Returns false when empty (*item untouched).
  bool TryPop(T* item) noexcept {
    const uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == cached_head_) {
      cached_head_ = head_.load(std::memory_order_acquire);
      if (tail == cached_head_) return false;
    }
    *item = slots_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Approximate (exact when called from either side with the other idle).
  std::size_t size() const noexcept {
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) -
                                    tail_.load(std::memory_order_acquire));
  }
  bool empty() const noexcept { return size() == 0; }

 private:
  // Producer-owned line.
  alignas(64) std::atomic<uint64_t> head_{0};
  uint64_t cached_tail_ = 0;
  // Consumer-owned line.
  alignas(64) std::atomic<uint64_t> tail_{0};
  uint64_t cached_head_ = 0;
  alignas(64) std::array<T, Capacity> slots_{};
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_SPSC_QUEUE_H_
