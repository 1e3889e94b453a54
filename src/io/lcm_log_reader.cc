#include "io/lcm_log_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <iterator>

#include <lcm/eventlog.h>

#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"

namespace compassd {
namespace {

constexpr uint32_t kSyncWord = 0xEDA1DA01u;
constexpr int64_t kHeaderBytes = 4 + 8 + 8 + 4 + 4;

uint32_t BigEndian32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
uint64_t BigEndian64(const uint8_t* p) {
  return (uint64_t{BigEndian32(p)} << 32) | BigEndian32(p + 4);
}

// Reads `size` bytes at `offset` of the file without moving LCM's FILE*.
bool ReadAt(int fd, int64_t offset, uint8_t* buffer, int64_t size) {
  int64_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, buffer + done, static_cast<size_t>(size - done), offset + done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += n;
  }
  return true;
}

}  // namespace

bool IsLcmLogFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  uint8_t head[4] = {0, 0, 0, 0};
  const bool ok = std::fread(head, 1, 4, f) == 4 && BigEndian32(head) == kSyncWord;
  std::fclose(f);
  return ok;
}

std::string LcmLogEventPrefix(const std::string& path, const LcmLogEvent& event) {
  return path + ": event " + std::to_string(event.index) + " (channel " + event.channel + "): ";
}

std::string FingerprintText(int64_t fingerprint) {
  char text[24];
  std::snprintf(text, sizeof text, "0x%016" PRIx64, static_cast<uint64_t>(fingerprint));
  return text;
}

int64_t LcmLogFingerprint(const LcmLogEvent& event) {
  if (event.data.size() < 8) return 0;
  return static_cast<int64_t>(BigEndian64(event.data.data()));
}

namespace {

// status_t's string members, in the order of status_t.lcm (= encoding
// order), and their names. A string added there must be added here: the
// test LcmLogReader.CheckedStringsAreEveryStringOfTheLoggedTypes fails
// until it is.
constexpr std::string status_t::*kStatusStrings[] = {&status_t::version,
                                                     &status_t::last_command_rejection};
constexpr const char* kStatusStringNames[] = {"version", "last_command_rejection"};
constexpr size_t kStatusStringCount = sizeof kStatusStrings / sizeof kStatusStrings[0];
static_assert(sizeof kStatusStringNames / sizeof kStatusStringNames[0] == kStatusStringCount);

// Where status_t's encoder puts each string's length field when every
// string is empty (length field 1), found from the encoder itself: the
// encodings with member k = "" and = "X" first differ in the length
// field's last byte (1 vs 2). Follows fields added before, between or after.
const std::array<size_t, kStatusStringCount>& StatusStringOffsets() {
  static const std::array<size_t, kStatusStringCount> offsets = [] {
    std::array<size_t, kStatusStringCount> result{};
    const status_t empty{};
    std::vector<uint8_t> a(static_cast<size_t>(empty.getEncodedSize()));
    empty.encode(a.data(), 0, static_cast<int>(a.size()));
    for (size_t k = 0; k < kStatusStringCount; ++k) {
      status_t one{};
      // push_back, not = "X": GCC 12's -Wrestrict misjudges the inlined
      // string copy at -O3 (the packages' Release build).
      (one.*kStatusStrings[k]).push_back('X');
      std::vector<uint8_t> b(static_cast<size_t>(one.getEncodedSize()));
      one.encode(b.data(), 0, static_cast<int>(b.size()));
      size_t i = 0;
      while (i < a.size() && a[i] == b[i]) ++i;
      result[k] = i - 3;
    }
    return result;
  }();
  return offsets;
}

}  // namespace

std::vector<std::string> LcmCheckedStatusStrings() {
  return {std::begin(kStatusStringNames), std::end(kStatusStringNames)};
}

bool LcmStringLengthsValid(const status_t*, const std::vector<uint8_t>& data, std::string* why) {
  int64_t shift = 0;  // the strings before this one are longer than 0 bytes by this much
  for (size_t k = 0; k < kStatusStringCount; ++k) {
    const int64_t at = static_cast<int64_t>(StatusStringOffsets()[k]) + shift;
    if (static_cast<int64_t>(data.size()) < at + 4) return true;  // too short: the decoder says so
    const auto length = static_cast<int32_t>(BigEndian32(data.data() + at));
    const int64_t left = static_cast<int64_t>(data.size()) - at - 4;
    if (length < 1 || length > left) {
      *why = std::string("the length of string ") + kStatusStringNames[k] + " is " + std::to_string(length) +
             ", not within [1, " + std::to_string(left) + "]";
      return false;
    }
    shift += length - 1;
  }
  return true;
}

LcmLogReader::LcmLogReader(std::string path) : path_(std::move(path)) {}

LcmLogReader::~LcmLogReader() {
  if (log_ != nullptr) lcm_eventlog_destroy(log_);
}

bool LcmLogReader::Open(std::string* error) {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) {
    *error = path_ + ": cannot open: " + std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    *error = path_ + ": not a regular file (an LCM log is read whole)";
    return false;
  }
  file_size_ = static_cast<int64_t>(st.st_size);
  if (!IsLcmLogFile(path_)) {
    *error = path_ + ": not an LCM log (it does not start with the sync word 0xEDA1DA01; "
             "record one with lcm-logger)";
    return false;
  }
  log_ = lcm_eventlog_create(path_.c_str(), "r");
  if (log_ == nullptr) {
    *error = path_ + ": cannot open: " + std::strerror(errno);
    return false;
  }
  return true;
}

LcmLogReader::Status LcmLogReader::Next(LcmLogEvent* event, std::string* error) {
  if (failed_ || log_ == nullptr) {
    if (error->empty()) *error = path_ + ": the log is not open";
    return Status::kError;
  }
  auto fail = [&](const std::string& what) {
    *error = path_ + ": event " + std::to_string(next_index_) + ": " + what;
    failed_ = true;
    return Status::kError;
  };
  const int64_t at = end_of_last_event_;
  if (at == file_size_) return Status::kEnd;
  // Check the event's header ourselves (LCM skips to the next sync word and
  // allocates whatever length a corrupt header states).
  const int64_t left = file_size_ - at;
  const std::string where = " at byte " + std::to_string(at);
  if (left < kHeaderBytes) {
    return fail("truncated (" + std::to_string(left) + " bytes after the last complete event" +
                where + ", an event header has " + std::to_string(kHeaderBytes) + ")");
  }
  uint8_t header[kHeaderBytes];
  if (!ReadAt(fileno(log_->f), at, header, kHeaderBytes)) {
    return fail(std::string("read failed") + where + ": " + std::strerror(errno));
  }
  if (BigEndian32(header) != kSyncWord) {
    return fail("no event starts" + where + " (no sync word 0xEDA1DA01: the log is corrupt)");
  }
  const int64_t event_number = static_cast<int64_t>(BigEndian64(header + 4));
  const int32_t channel_length = static_cast<int32_t>(BigEndian32(header + 20));
  const int32_t data_length = static_cast<int32_t>(BigEndian32(header + 24));
  if (channel_length <= 0 || channel_length > 1000 || data_length < 0) {
    return fail("corrupt event header" + where + " (channel length " +
                std::to_string(channel_length) + ", data length " +
                std::to_string(data_length) + ")");
  }
  const int64_t event_bytes = kHeaderBytes + channel_length + int64_t{data_length};
  if (event_bytes > left) {
    return fail("truncated (the event" + where + " needs " + std::to_string(event_bytes) +
                " bytes, the file has " + std::to_string(left) + " left)");
  }
  // LCM's reader also refuses an event that is followed by anything but the
  // next sync word (or the end): name that place as the next event's fault.
  const int64_t next = at + event_bytes;
  if (file_size_ - next >= 4) {
    uint8_t sync[4];
    if (!ReadAt(fileno(log_->f), next, sync, 4) || BigEndian32(sync) != kSyncWord) {
      ++next_index_;
      return fail("no event starts at byte " + std::to_string(next) +
                  " (no sync word 0xEDA1DA01: the log is corrupt)");
    }
  }
  // The event is complete and well-formed: let LCM read it.
  if (std::fseek(log_->f, static_cast<long>(at), SEEK_SET) != 0) {
    return fail(std::string("seek failed: ") + std::strerror(errno));
  }
  lcm_eventlog_event_t* raw = lcm_eventlog_read_next_event(log_);
  if (raw == nullptr) return fail("LCM's log reader rejected the event" + where);
  event->index = next_index_;
  event->event_number = raw->eventnum;
  event->log_time_us = raw->timestamp;
  event->channel.assign(raw->channel, static_cast<size_t>(raw->channellen));
  const auto* bytes = static_cast<const uint8_t*>(raw->data);
  event->data.assign(bytes, bytes + raw->datalen);
  lcm_eventlog_free_event(raw);
  (void)event_number;
  end_of_last_event_ = at + event_bytes;
  ++next_index_;
  return Status::kEvent;
}

bool ReadLcmLogRecording(const std::string& path, const std::string& channel,
                         ReplayRecording* recording, LcmLogRawStatistics* statistics,
                         std::string* error) {
  LcmLogRawStatistics stats;
  LcmLogReader reader(path);
  if (!reader.Open(error)) return false;
  recording->name = path;
  recording->columns.assign(kReplayRequiredColumns.begin(), kReplayRequiredColumns.end());
  recording->rows.clear();
  recording->extra_columns = {"sequence"};
  recording->extra_values.clear();
  LcmLogEvent event;
  int64_t previous_sequence = -1;
  for (;;) {
    const LcmLogReader::Status status = reader.Next(&event, error);
    if (status == LcmLogReader::Status::kError) return false;
    if (status == LcmLogReader::Status::kEnd) break;
    ++stats.events;
    ++stats.channels[event.channel];
    if (event.channel != channel) continue;
    raw_t message;
    if (!DecodeLcmLogEvent(path, event, "compassd.raw_t", &message, error)) return false;
    ReplayRow row;
    row.line_number = event.index;
    row.sample.utime = message.utime;
    row.time_s = 1e-6 * static_cast<double>(message.utime);
    for (int i = 0; i < 3; ++i) {
      row.sample.mag_device_uT[i] = message.mag_device_uT[i];
      row.sample.accel_device_mps2[i] = message.accel_device_mps2[i];
    }
    if (!row.sample.mag_device_uT.allFinite() || !row.sample.accel_device_mps2.allFinite()) {
      *error = LcmLogEventPrefix(path, event) + "raw_t holds a value that is not finite";
      return false;
    }
    if (!recording->rows.empty() && message.utime <= recording->rows.back().sample.utime) {
      *error = LcmLogEventPrefix(path, event) + "raw_t.utime " +
               std::to_string(message.utime) + " is not later than the previous sample's " +
               std::to_string(recording->rows.back().sample.utime);
      return false;
    }
    if (previous_sequence >= 0) {
      if (message.sequence > previous_sequence) {
        // Saturating: a corrupt log's sequence can jump by 2^62 twice (the
        // sum overflowed: found by libFuzzer's lcm_log_fuzzer).
        const int64_t gap = message.sequence - previous_sequence - 1;
        stats.lost_samples =
            gap > INT64_MAX - stats.lost_samples ? INT64_MAX : stats.lost_samples + gap;
      } else {
        ++stats.restarts;
      }
    }
    previous_sequence = message.sequence;
    recording->rows.push_back(row);
    recording->extra_values.push_back({static_cast<double>(message.sequence)});
    ++stats.raw_messages;
  }
  if (recording->rows.empty()) {
    std::string held;
    for (const auto& [name, count] : stats.channels) {
      held += (held.empty() ? "" : ", ") + name + " (" + std::to_string(count) + ")";
    }
    *error = path + ": no event on channel " + channel + " among its " +
             std::to_string(stats.events) + " events (" +
             (held.empty() ? std::string("the log is empty") : "channels: " + held) +
             "); the daemon publishes raw samples only with [lcm] raw_enabled = true";
    return false;
  }
  if (statistics != nullptr) *statistics = stats;
  return true;
}

}  // namespace compassd
