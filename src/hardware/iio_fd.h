// compassd — IioFd: the one owner of a file descriptor used by the IIO
// sources (sysfs attributes kept open for pread, directory fds, the
// /dev/iio:deviceN character device).
//
// Invariant: get() is either -1 or a descriptor this object closes exactly
// once (destructor, reset() or move-assignment). Move-only.
#ifndef COMPASSD_HARDWARE_IIO_FD_H_
#define COMPASSD_HARDWARE_IIO_FD_H_

#include <unistd.h>

#include <utility>

namespace compassd {

class IioFd {
 public:
  IioFd() noexcept = default;
  explicit IioFd(int fd) noexcept : fd_(fd) {}
  ~IioFd() { reset(); }

  IioFd(IioFd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  IioFd& operator=(IioFd&& other) noexcept {
    if (this != &other) reset(std::exchange(other.fd_, -1));
    return *this;
  }
  IioFd(const IioFd&) = delete;
  IioFd& operator=(const IioFd&) = delete;

  int get() const noexcept { return fd_; }
  bool valid() const noexcept { return fd_ >= 0; }
  explicit operator bool() const noexcept { return valid(); }

  // Closes the held descriptor (if any) and takes ownership of `fd`.
  void reset(int fd = -1) noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = fd;
  }
  // Gives up ownership without closing.
  int release() noexcept { return std::exchange(fd_, -1); }

 private:
  int fd_ = -1;
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_FD_H_
