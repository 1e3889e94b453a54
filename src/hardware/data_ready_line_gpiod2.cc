// compassd — DataReadyLine over libgpiod 2.x.
#include <gpiod.h>

#include <cerrno>
#include <memory>

#include "hardware/data_ready_errors.h"
#include "hardware/data_ready_line.h"

namespace compassd {
namespace {

constexpr std::size_t kEventBufferCapacity = 16;

// RAII owners of the v2 objects used while requesting the line.
struct ChipCloser { void operator()(gpiod_chip* c) const { gpiod_chip_close(c); } };
struct ChipInfoFree { void operator()(gpiod_chip_info* i) const { gpiod_chip_info_free(i); } };
struct LineInfoFree { void operator()(gpiod_line_info* i) const { gpiod_line_info_free(i); } };
struct SettingsFree { void operator()(gpiod_line_settings* s) const { gpiod_line_settings_free(s); } };
struct LineConfigFree { void operator()(gpiod_line_config* c) const { gpiod_line_config_free(c); } };
struct RequestConfigFree {
  void operator()(gpiod_request_config* c) const { gpiod_request_config_free(c); }
};
struct RequestRelease {
  void operator()(gpiod_line_request* r) const { gpiod_line_request_release(r); }
};
struct BufferFree {
  void operator()(gpiod_edge_event_buffer* b) const { gpiod_edge_event_buffer_free(b); }
};

class GpiodV2DataReadyLine final : public DataReadyLine {
 public:
  GpiodV2DataReadyLine(std::unique_ptr<gpiod_line_request, RequestRelease> request,
                       std::unique_ptr<gpiod_edge_event_buffer, BufferFree> buffer)
      : request_(std::move(request)), buffer_(std::move(buffer)),
        fd_(gpiod_line_request_get_fd(request_.get())) {}

  int fd() const noexcept override { return fd_; }

  int AcknowledgeEdges() noexcept override {
    int total = 0;
    for (;;) {
      // A zero timeout: only what is queued, never block.
      const int pending = gpiod_line_request_wait_edge_events(request_.get(), 0);
      if (pending < 0) return -errno;
      if (pending == 0) return total;
      const int n = gpiod_line_request_read_edge_events(request_.get(), buffer_.get(),
                                                        kEventBufferCapacity);
      if (n < 0) return -errno;
      if (n == 0) return total;
      gpiod_edge_event* last =
          gpiod_edge_event_buffer_get_event(buffer_.get(), static_cast<unsigned long>(n - 1));
      if (last != nullptr) last_edge_ns_ = gpiod_edge_event_get_timestamp_ns(last);
      edge_count_ += static_cast<uint64_t>(n);
      total += n;
    }
  }

  uint64_t last_edge_ns() const noexcept override { return last_edge_ns_; }
  uint64_t edge_count() const noexcept override { return edge_count_; }

 private:
  std::unique_ptr<gpiod_line_request, RequestRelease> request_;
  std::unique_ptr<gpiod_edge_event_buffer, BufferFree> buffer_;  // preallocated at Open()
  int fd_;
  uint64_t last_edge_ns_ = 0;
  uint64_t edge_count_ = 0;
};

}  // namespace

std::string_view DataReadyLine::LibraryVersion() {
  static const std::string version = std::string("libgpiod ") + gpiod_api_version();
  return version;
}

std::unique_ptr<DataReadyLine> DataReadyLine::Open(const DataReadyOptions& options,
                                                   std::string* error) {
  if (!options.Validate(error)) return nullptr;
  if (!options.enabled()) {
    *error = "data-ready GPIO: no gpio_chip configured";
    return nullptr;
  }
  errno = 0;
  std::unique_ptr<gpiod_chip, ChipCloser> chip(
      gpiod_chip_open(GpioChipPath(options.gpio_chip).c_str()));
  if (!chip) {
    *error = GpioChipOpenError(options, errno != 0 ? errno : ENOENT);
    return nullptr;
  }
  std::unique_ptr<gpiod_chip_info, ChipInfoFree> info(gpiod_chip_get_info(chip.get()));
  const std::size_t num_lines = info ? gpiod_chip_info_get_num_lines(info.get()) : 0;
  const auto offset = static_cast<unsigned int>(options.line);
  if (offset >= num_lines) {
    *error = GpioLineRangeError(options, static_cast<unsigned>(num_lines));
    return nullptr;
  }
  std::unique_ptr<gpiod_line_settings, SettingsFree> settings(gpiod_line_settings_new());
  std::unique_ptr<gpiod_line_config, LineConfigFree> line_config(gpiod_line_config_new());
  std::unique_ptr<gpiod_request_config, RequestConfigFree> request_config(
      gpiod_request_config_new());
  std::unique_ptr<gpiod_edge_event_buffer, BufferFree> buffer(
      gpiod_edge_event_buffer_new(kEventBufferCapacity));
  if (!settings || !line_config || !request_config || !buffer) {
    *error = GpioLineRequestError(options, ENOMEM, "");
    return nullptr;
  }
  gpiod_line_edge edge = GPIOD_LINE_EDGE_RISING;
  if (options.edge == DataReadyEdge::kFalling) edge = GPIOD_LINE_EDGE_FALLING;
  if (options.edge == DataReadyEdge::kBoth) edge = GPIOD_LINE_EDGE_BOTH;
  if (gpiod_line_settings_set_direction(settings.get(), GPIOD_LINE_DIRECTION_INPUT) < 0 ||
      gpiod_line_settings_set_edge_detection(settings.get(), edge) < 0) {
    *error = GpioLineRequestError(options, errno != 0 ? errno : EINVAL, "");
    return nullptr;
  }
  gpiod_line_settings_set_active_low(settings.get(), options.active_low);
  if (gpiod_line_config_add_line_settings(line_config.get(), &offset, 1, settings.get()) < 0) {
    *error = GpioLineRequestError(options, errno != 0 ? errno : EINVAL, "");
    return nullptr;
  }
  gpiod_request_config_set_consumer(request_config.get(), options.consumer.c_str());
  std::unique_ptr<gpiod_line_request, RequestRelease> request(
      gpiod_chip_request_lines(chip.get(), request_config.get(), line_config.get()));
  if (!request) {
    const int e = errno != 0 ? errno : EIO;
    std::string consumer;
    std::unique_ptr<gpiod_line_info, LineInfoFree> line_info(
        gpiod_chip_get_line_info(chip.get(), offset));
    if (line_info && gpiod_line_info_is_used(line_info.get()) &&
        gpiod_line_info_get_consumer(line_info.get()) != nullptr) {
      consumer = gpiod_line_info_get_consumer(line_info.get());
    }
    *error = GpioLineRequestError(options, e, consumer);
    return nullptr;
  }
  // The request keeps its own descriptor; the chip may be closed now.
  return std::make_unique<GpiodV2DataReadyLine>(std::move(request), std::move(buffer));
}

}  // namespace compassd
