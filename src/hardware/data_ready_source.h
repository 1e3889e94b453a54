// compassd — DataReadySource: makes any SensorSource event driven by a
// data-ready GPIO line.
//
// A decorator: it forwards Open/Close/Read/identity/nominal_rate_hz to the
// wrapped source and adds the line:
//   * Open() opens the wrapped source first (which configures the chip and
//     so enables its data-ready pin), then requests the line; either failing
//     fails Open() with the other released.
//   * event_fd() is the line request's descriptor, event_mask() POLLIN.
//   * AcknowledgeEvent() drains the queued edge events (no allocation, no
//     blocking); the count and the newest kernel timestamp are kept.
//   * timeout_ms() is how long the daemon's loop should wait on event_fd()
//     before it reads anyway (polling fallback) and logs it; the wrapped
//     source's Read() tells a real sample from no new data (kNotReady).
// It works over the raw I²C source and equally over IIO polled mode (a chip
// whose kernel driver does not claim its interrupt pin).
//
//   auto source = MakeI2cSource(i2c_options, &error);
//   if (data_ready_options.enabled())
//     source = std::make_unique<DataReadySource>(std::move(source), data_ready_options);
#ifndef COMPASSD_HARDWARE_DATA_READY_SOURCE_H_
#define COMPASSD_HARDWARE_DATA_READY_SOURCE_H_

#include <cstdint>
#include <memory>
#include <string>

#include "hardware/data_ready_line.h"
#include "sources/sensor_source.h"

namespace compassd {

class DataReadySource final : public SensorSource {
 public:
  // inner must not be null. options are checked by Open().
  DataReadySource(std::unique_ptr<SensorSource> inner, DataReadyOptions options);

  bool Open(std::string* error) override;
  void Close() noexcept override;
  ReadResult Read(ImuSample* sample) noexcept override { return inner_->Read(sample); }

  int event_fd() const noexcept override { return line_ ? line_->fd() : inner_->event_fd(); }
  short event_mask() const noexcept override;
  void AcknowledgeEvent() noexcept override;

  double nominal_rate_hz() const noexcept override { return inner_->nominal_rate_hz(); }
  const SensorIdentity& identity() const noexcept override { return inner_->identity(); }

  // The loop's poll timeout before falling back to one polled Read(), ms.
  int timeout_ms() const noexcept { return options_.timeout_ms; }
  const DataReadyOptions& options() const noexcept { return options_; }
  // Edges drained since construction, wake-ups without a queued edge, and
  // the last read error (−errno, 0 = none).
  uint64_t edge_count() const noexcept { return edges_; }
  uint64_t spurious_wakeups() const noexcept { return spurious_; }
  int last_ack_error() const noexcept { return last_ack_error_; }
  // Kernel timestamp of the newest edge, ns, 0 before the first.
  uint64_t last_edge_ns() const noexcept { return line_ ? line_->last_edge_ns() : 0; }

 private:
  std::unique_ptr<SensorSource> inner_;
  DataReadyOptions options_;
  std::unique_ptr<DataReadyLine> line_;
  uint64_t edges_ = 0;
  uint64_t spurious_ = 0;
  int last_ack_error_ = 0;
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_DATA_READY_SOURCE_H_
