// compassd — DataReadyLine: a chip's data-ready interrupt pin, read through
// the GPIO character device with libgpiod.
//
// The line is requested as an input with edge detection; its request file
// descriptor becomes readable (POLLIN) when an edge is queued. The daemon's
// loop poll()s fd() with a timeout of timeout_ms: an edge → AcknowledgeEdges()
// then SensorSource::Read(); a timeout → Read() anyway (polling fallback,
// which the loop logs: a missed edge, a pin that latches until the data is
// read, a miswired line). Read() still checks the chip's status register, so
// a spurious edge costs one kNotReady and nothing else.
//
// Build-time choice of libgpiod (CMake reads pkg-config's libgpiod version):
//   data_ready_line_gpiod2.cc  libgpiod 2.x (Debian 13, bookworm-backports 2.1.3)
//   data_ready_line_gpiod1.cc  libgpiod 1.6 (Debian 12's default)
//   data_ready_line_none.cc    no libgpiod: Open() fails with a clear message
// All three implement this header; only the C API is used (no exceptions
// from the library, and the v1 / v2 C++ bindings differ completely).
//
// Realtime: AcknowledgeEdges() reads the queued edge events into a buffer
// allocated at Open() (v2: gpiod_edge_event_buffer; v1: a fixed array of
// struct gpiod_line_event), never blocks (it only reads what is queued) and
// never allocates.
#ifndef COMPASSD_HARDWARE_DATA_READY_LINE_H_
#define COMPASSD_HARDWARE_DATA_READY_LINE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace compassd {

enum class DataReadyEdge : uint8_t { kRising = 0, kFalling = 1, kBoth = 2 };

struct DataReadyOptions {
  // "gpiochip0", "/dev/gpiochip0" (v1 also accepts a chip label or number).
  // "" = no data-ready line (the source stays timer-driven).
  std::string gpio_chip;
  int line = 0;                            // line offset on the chip, [0, 65535]
  DataReadyEdge edge = DataReadyEdge::kRising;
  bool active_low = false;                 // edges are of the logical (inverted) level
  int timeout_ms = 100;                    // the loop's polling fallback, [1, 60000]
  std::string consumer = "compassd";       // shown by gpioinfo

  bool enabled() const { return !gpio_chip.empty(); }
  // false and *error naming the [sensor.data_ready] key and its range.
  bool Validate(std::string* error) const;
};

class DataReadyLine {
 public:
  // Requests the line. nullptr and *error naming the chip, the line and the
  // fix (nonexistent chip → `gpiodetect`; line beyond the chip → `gpioinfo`;
  // busy → who holds it).
  static std::unique_ptr<DataReadyLine> Open(const DataReadyOptions& options, std::string* error);
  virtual ~DataReadyLine() = default;

  // The pollable request descriptor (POLLIN when edges are queued).
  virtual int fd() const noexcept = 0;
  // Drains every queued edge event without blocking or allocating. Returns
  // the number of events read (0 = none queued: a spurious wake-up), or
  // −errno on a read failure.
  virtual int AcknowledgeEdges() noexcept = 0;
  // Kernel timestamp of the newest edge read, ns (CLOCK_MONOTONIC unless the
  // line was configured otherwise), 0 before the first.
  virtual uint64_t last_edge_ns() const noexcept = 0;
  // Edges read since Open().
  virtual uint64_t edge_count() const noexcept = 0;

  // "libgpiod 1.6.3" — the library the wrapper was built against.
  static std::string_view LibraryVersion();
};

std::string_view ToString(DataReadyEdge edge);  // "rising", "falling", "both"

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_DATA_READY_LINE_H_
