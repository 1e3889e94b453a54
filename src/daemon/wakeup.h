// compassd — a wake-up signal between threads that a poll() can wait on.
//
// The non-realtime threads (control, maintenance) sleep until something
// happens instead of ticking: each owns a Wakeup, the threads that have news
// for it call Notify(), and it waits in poll() on fd() (together with its
// other descriptors, e.g. the signalfd) with a timeout taken from its next
// deadline. An idle daemon therefore wakes only for its own deadlines; at
// 100 Hz a 20 ms tick in two threads used to cost about a quarter of the
// daemon's CPU (see README, "Measured").
//
// It is an eventfd(2) counter, non-blocking on both ends:
//   * Notify() adds 1. It never blocks (the counter cannot overflow in
//     practice: 2^64 - 2 notifications between two waits), never allocates
//     and is async-signal-safe, so the realtime loop may call it for its rare
//     events (first sample, end of a replay, a failed read);
//   * Wait(timeout_ms) returns true when notified (consuming every pending
//     notification: several Notify() calls before a wait wake it once),
//     false on timeout. timeout_ms < 0 waits without a timeout.
// A notification is never lost: one sent before Wait() makes it return at
// once. Notifications carry no data; the waiter re-checks its flags and
// queues after every wake-up.
//
// Construction throws std::system_error (from errno) if the kernel refuses
// an eventfd (EMFILE, ENFILE, ENOMEM), like libgpiod's C++ bindings.
//
// Header-only, so compassd_lcm's CommandListener (which may not link the
// daemon library) uses it too for its stop signal.
#ifndef COMPASSD_DAEMON_WAKEUP_H_
#define COMPASSD_DAEMON_WAKEUP_H_

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <system_error>

namespace compassd {

class Wakeup {
 public:
  Wakeup() : fd_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {
    if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "eventfd");
  }
  ~Wakeup() { ::close(fd_); }
  Wakeup(const Wakeup&) = delete;
  Wakeup& operator=(const Wakeup&) = delete;

  void Notify() noexcept {
    const uint64_t one = 1;
    // EAGAIN (counter at its maximum) means the waiter is already notified.
    ssize_t rc;
    do {
      rc = ::write(fd_, &one, sizeof one);
    } while (rc < 0 && errno == EINTR);
  }

  bool Wait(int timeout_ms) noexcept {
    pollfd pfd{fd_, POLLIN, 0};
    int rc;
    do {
      rc = ::poll(&pfd, 1, timeout_ms);
    } while (rc < 0 && errno == EINTR);
    return rc > 0 && Consume();
  }

  // Consumes pending notifications without waiting; true if there were any.
  bool Consume() noexcept {
    uint64_t count = 0;
    ssize_t rc;
    do {
      rc = ::read(fd_, &count, sizeof count);
    } while (rc < 0 && errno == EINTR);
    return rc == static_cast<ssize_t>(sizeof count) && count > 0;
  }

  // For a poll() over several descriptors: readable while notified; call
  // Consume() after it polled readable.
  int fd() const noexcept { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_WAKEUP_H_
