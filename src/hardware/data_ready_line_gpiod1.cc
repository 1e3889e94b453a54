// compassd — DataReadyLine over libgpiod 1.6 (Debian 12's default).
#include <fcntl.h>
#include <gpiod.h>

#include <array>
#include <cerrno>

#include "hardware/data_ready_errors.h"
#include "hardware/data_ready_line.h"

namespace compassd {
namespace {

class GpiodV1DataReadyLine final : public DataReadyLine {
 public:
  GpiodV1DataReadyLine(gpiod_chip* chip, gpiod_line* line, int fd)
      : chip_(chip), line_(line), fd_(fd) {}
  ~GpiodV1DataReadyLine() override {
    gpiod_line_release(line_);
    gpiod_chip_close(chip_);
  }
  GpiodV1DataReadyLine(const GpiodV1DataReadyLine&) = delete;
  GpiodV1DataReadyLine& operator=(const GpiodV1DataReadyLine&) = delete;

  int fd() const noexcept override { return fd_; }

  int AcknowledgeEdges() noexcept override {
    int total = 0;
    for (;;) {
      // The fd is non-blocking: read() returns EAGAIN once the queue is empty.
      const int n = gpiod_line_event_read_fd_multiple(fd_, events_.data(),
                                                      static_cast<unsigned>(events_.size()));
      if (n < 0) return (errno == EAGAIN || errno == EWOULDBLOCK) ? total : -errno;
      if (n == 0) return total;
      const timespec& ts = events_[static_cast<std::size_t>(n - 1)].ts;
      last_edge_ns_ = static_cast<uint64_t>(ts.tv_sec) * 1000000000ULL +
                      static_cast<uint64_t>(ts.tv_nsec);
      edge_count_ += static_cast<uint64_t>(n);
      total += n;
      if (static_cast<std::size_t>(n) < events_.size()) return total;
    }
  }

  uint64_t last_edge_ns() const noexcept override { return last_edge_ns_; }
  uint64_t edge_count() const noexcept override { return edge_count_; }

 private:
  gpiod_chip* chip_;
  gpiod_line* line_;
  int fd_;
  std::array<gpiod_line_event, 16> events_{};  // preallocated: no allocation when draining
  uint64_t last_edge_ns_ = 0;
  uint64_t edge_count_ = 0;
};

}  // namespace

std::string_view DataReadyLine::LibraryVersion() {
  static const std::string version = std::string("libgpiod ") + gpiod_version_string();
  return version;
}

std::unique_ptr<DataReadyLine> DataReadyLine::Open(const DataReadyOptions& options,
                                                   std::string* error) {
  if (!options.Validate(error)) return nullptr;
  if (!options.enabled()) {
    *error = "data-ready GPIO: no gpio_chip configured";
    return nullptr;
  }
  // open_lookup accepts a name, a path, a label or a number; a name is
  // tried as /dev/<name> first, which is what v2 supports as well.
  errno = 0;
  gpiod_chip* chip = gpiod_chip_open_lookup(options.gpio_chip.c_str());
  if (chip == nullptr) {
    *error = GpioChipOpenError(options, errno != 0 ? errno : ENOENT);
    return nullptr;
  }
  const unsigned num_lines = gpiod_chip_num_lines(chip);
  if (static_cast<unsigned>(options.line) >= num_lines) {
    *error = GpioLineRangeError(options, num_lines);
    gpiod_chip_close(chip);
    return nullptr;
  }
  gpiod_line* line = gpiod_chip_get_line(chip, static_cast<unsigned>(options.line));
  if (line == nullptr) {
    *error = GpioLineRangeError(options, num_lines);
    gpiod_chip_close(chip);
    return nullptr;
  }
  const int flags = options.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  int rc = -1;
  switch (options.edge) {
    case DataReadyEdge::kRising:
      rc = gpiod_line_request_rising_edge_events_flags(line, options.consumer.c_str(), flags);
      break;
    case DataReadyEdge::kFalling:
      rc = gpiod_line_request_falling_edge_events_flags(line, options.consumer.c_str(), flags);
      break;
    case DataReadyEdge::kBoth:
      rc = gpiod_line_request_both_edges_events_flags(line, options.consumer.c_str(), flags);
      break;
  }
  if (rc < 0) {
    const int e = errno;
    std::string consumer;
    if (gpiod_line_update(line) == 0 && gpiod_line_consumer(line) != nullptr) {
      consumer = gpiod_line_consumer(line);
    }
    *error = GpioLineRequestError(options, e, consumer);
    gpiod_chip_close(chip);
    return nullptr;
  }
  const int fd = gpiod_line_event_get_fd(line);
  const int fl = fd >= 0 ? fcntl(fd, F_GETFL) : -1;
  if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) {
    *error = GpioLineRequestError(options, errno != 0 ? errno : EBADF, "");
    gpiod_line_release(line);
    gpiod_chip_close(chip);
    return nullptr;
  }
  return std::make_unique<GpiodV1DataReadyLine>(chip, line, fd);
}

}  // namespace compassd
