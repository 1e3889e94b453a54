#include "sources/replay_source.h"

#ifdef COMPASSD_HAVE_LCMLOG
#include "io/lcm_log_reader.h"
#endif

#include <sys/stat.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace compassd {
namespace {

int64_t MonotonicUs() noexcept {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<int64_t>(now.tv_sec) * 1'000'000 + now.tv_nsec / 1000;
}

}  // namespace

ReplaySource::ReplaySource(const ReplaySensorConfig& config) : config_(config) {
  identity_.source = "replay";
  identity_.mag_device = config.file;
  identity_.mag_chip = "replay";
  identity_.accel_device = config.file;
  identity_.accel_chip = "replay";
}

ReplaySource::~ReplaySource() { Close(); }

bool ReplaySource::Open(std::string* error) {
  Close();
  if (config_.file.empty()) {
    *error = "replay sensor: [sensor.replay] file is not set (give the path of a CSV recording or an LCM log)";
    return false;
  }
  struct stat st {};
  if (::stat(config_.file.c_str(), &st) == 0 && S_ISFIFO(st.st_mode)) {
    streaming_ = true;
    stream_ = std::fopen(config_.file.c_str(), "r");
    if (stream_ == nullptr) {
      *error = "replay sensor: cannot open FIFO " + config_.file + ": " + std::strerror(errno);
      return false;
    }
    reader_ = std::make_unique<ReplayReader>(stream_, config_.file);
    if (!reader_->Open(error)) {
      *error = "replay sensor: " + *error;
      Close();
      return false;
    }
    opened_ = true;
    return true;
  }
  if (recording_.rows.empty()) {
    ReplayRecording recording;
#ifdef COMPASSD_HAVE_LCMLOG
    const bool is_log = IsLcmLogFile(config_.file);
#else
    const bool is_log = false;
#endif
    bool read = false;
    if (is_log) {
#ifdef COMPASSD_HAVE_LCMLOG
      LcmLogRawStatistics statistics;
      read = ReadLcmLogRecording(config_.file, config_.channel, &recording, &statistics, error);
      log_lost_samples_ = statistics.lost_samples;
#endif
    } else {
      read = ReadReplayFile(config_.file, &recording, error);
    }
    if (!read) {
      *error = "replay sensor: " + *error;
      return false;
    }
    if (recording.rows.empty()) {
      *error = "replay sensor: " + config_.file + " has a header but no samples";
      return false;
    }
    recording_ = std::move(recording);
    const auto& rows = recording_.rows;
    if (rows.size() > 1) {
      const double span_s = rows.back().time_s - rows.front().time_s;
      if (span_s > 0) rate_hz_ = static_cast<double>(rows.size() - 1) / span_s;
    }
    next_row_ = 0;
    time_shift_us_ = 0;
    start_mono_us_ = -1;
  }
  // A re-open after a fault continues where the replay was.
  opened_ = true;
  return true;
}

void ReplaySource::Close() noexcept {
  opened_ = false;
  reader_.reset();
  if (stream_ != nullptr) {
    std::fclose(stream_);
    stream_ = nullptr;
  }
}

ReadResult ReplaySource::Read(ImuSample* sample) noexcept {
  if (!opened_) return {ReadStatus::kError, EBADF, "replay source not open"};
  if (streaming_) return ReadStreaming(sample);
  if (next_row_ >= recording_.rows.size()) {
    if (!config_.loop) return {ReadStatus::kEndOfStream, 0, "end of the recording"};
    const auto& rows = recording_.rows;
    const int64_t span_us = rows.back().sample.utime - rows.front().sample.utime;
    const int64_t step_us = rows.size() > 1 ? span_us / static_cast<int64_t>(rows.size() - 1)
                                            : 10'000;
    time_shift_us_ += span_us + step_us;
    next_row_ = 0;
  }
  const ReplayRow& row = recording_.rows[next_row_];
  if (config_.pace == ReplayPace::kRecorded) {
    const int64_t now = MonotonicUs();
    if (start_mono_us_ < 0) start_mono_us_ = now;
    const int64_t due_us =
        row.sample.utime + time_shift_us_ - recording_.rows.front().sample.utime;
    if (now - start_mono_us_ < due_us) return {ReadStatus::kNotReady, 0, nullptr};
  }
  *sample = row.sample;
  sample->utime += time_shift_us_;
  ++next_row_;
  return {};
}

ReadResult ReplaySource::ReadStreaming(ImuSample* sample) noexcept {
  for (;;) {
    ReplayReader::Status status;
    try {
      status = reader_->Next(&stream_row_, &stream_error_);
    } catch (...) {
      return {ReadStatus::kError, ENOMEM, "replay stream: out of memory"};
    }
    switch (status) {
      case ReplayReader::Status::kRow:
        *sample = stream_row_.sample;
        return {};
      case ReplayReader::Status::kEnd:
        return {ReadStatus::kEndOfStream, 0, "end of the replay stream"};
      case ReplayReader::Status::kBadRow:
        return {ReadStatus::kRejected, 0, "malformed replay row"};
      case ReplayReader::Status::kError:
        return {ReadStatus::kError, EIO, "replay stream read failed"};
    }
  }
}

}  // namespace compassd
