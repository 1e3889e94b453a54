#include "daemon/wakeup.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <system_error>

namespace compassd {

Wakeup::Wakeup() : fd_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {
  if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "eventfd");
}

Wakeup::~Wakeup() { ::close(fd_); }

void Wakeup::Notify() noexcept {
  const uint64_t one = 1;
  // EAGAIN (counter at its maximum) means the waiter is already notified.
  ssize_t rc;
  do {
    rc = ::write(fd_, &one, sizeof one);
  } while (rc < 0 && errno == EINTR);
}

bool Wakeup::Consume() noexcept {
  uint64_t count = 0;
  ssize_t rc;
  do {
    rc = ::read(fd_, &count, sizeof count);
  } while (rc < 0 && errno == EINTR);
  return rc == static_cast<ssize_t>(sizeof count) && count > 0;
}

bool Wakeup::Wait(int timeout_ms) noexcept {
  pollfd pfd{fd_, POLLIN, 0};
  int rc;
  do {
    rc = ::poll(&pfd, 1, timeout_ms);
  } while (rc < 0 && errno == EINTR);
  if (rc <= 0) return false;
  return Consume();
}

}  // namespace compassd
