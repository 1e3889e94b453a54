// compassd — replay of a recorded CSV file or LCM log ([sensor] source =
// "replay").
//
// The file — compassd_io's CSV replay format, or an LCM log as lcm-logger
// writes it (io/lcm_log_reader.h: its raw_t messages on [sensor.replay]
// channel, told apart by the log's sync word) — is read completely at Open(), so
// Read() only copies a row from memory (no I/O, no allocation in the loop).
// Pace:
//   * "recorded": a row is handed out once the time since the first Read()
//     reaches its time stamp relative to the first row (kNotReady before);
//     when the loop is slower than the recording, rows queue up, none is
//     skipped.
//   * "fast": every Read() returns the next row (free_running(): the loop
//     runs back to back and waits for the publisher instead of dropping).
// At the end: kEndOfStream (the daemon saves and exits 0), or with
// loop = true the recording restarts with time stamps continuing.
//
// A FIFO (named pipe) is streamed instead: rows are decoded as they arrive,
// Read() blocks until the writer sends the next line (like a sensor bus
// that hangs — the integration tests use it to freeze the loop and see the
// watchdog stop). Streaming decodes a line with io's ReplayReader, whose
// line buffer may grow on a longer line: FIFOs are for tests and tools.
// Sample times are the recording's (imu_sample.h).
#ifndef COMPASSD_SOURCES_REPLAY_SOURCE_H_
#define COMPASSD_SOURCES_REPLAY_SOURCE_H_

#include <cstdio>
#include <memory>
#include <string>

#include "config/config.h"
#include "io/replay_format.h"
#include "io/replay_reader.h"
#include "sources/sensor_source.h"

namespace compassd {

class ReplaySource final : public SensorSource {
 public:
  explicit ReplaySource(const ReplaySensorConfig& config);
  ~ReplaySource() override;

  bool Open(std::string* error) override;
  void Close() noexcept override;
  ReadResult Read(ImuSample* sample) noexcept override;
  bool free_running() const noexcept override {
    return streaming_ || config_.pace == ReplayPace::kFast;
  }
  double nominal_rate_hz() const noexcept override { return rate_hz_; }
  const SensorIdentity& identity() const noexcept override { return identity_; }

  std::size_t rows() const { return recording_.rows.size(); }
  // Samples missing from an LCM log (raw_t.sequence gaps); 0 for CSV.
  int64_t log_lost_samples() const { return log_lost_samples_; }

 private:
  ReadResult ReadStreaming(ImuSample* sample) noexcept;

  ReplaySensorConfig config_;
  SensorIdentity identity_;
  ReplayRecording recording_;
  bool opened_ = false;
  std::size_t next_row_ = 0;
  int64_t time_shift_us_ = 0;   // added to every row (loop = true)
  int64_t start_mono_us_ = -1;  // CLOCK_MONOTONIC at the first Read()
  double rate_hz_ = 0.0;
  int64_t log_lost_samples_ = 0;
  // Streaming (FIFO) mode.
  bool streaming_ = false;
  std::FILE* stream_ = nullptr;
  std::unique_ptr<ReplayReader> reader_;
  std::string stream_error_;
  ReplayRow stream_row_;
};

}  // namespace compassd

#endif  // COMPASSD_SOURCES_REPLAY_SOURCE_H_
