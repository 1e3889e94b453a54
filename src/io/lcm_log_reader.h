// compassd — reader of LCM log files (the format lcm-logger writes), with
// LCM's own log API (lcm_eventlog_t, lcm/eventlog.h).
//
// An LCM log is a sequence of events, each
//
//     sync word 0xEDA1DA01, event number (int64), receive time (int64, µs
//     since the epoch), channel length (int32), data length (int32),
//     channel name, data (an LCM message: 8-byte type fingerprint + fields)
//
// all big-endian. lcm-logger numbers its events 0, 1, 2, … in file order.
// LCM's reader silently skips bytes until the next sync word and returns
// "no event" both at the clean end and at a half-written last event, so
// this reader adds what a user needs to trust a log:
//   * a truncated last event (the bytes after the last complete event do
//     not make an event): an error "FILE: event N: truncated (K bytes after
//     the last complete event at byte B)";
//   * bytes that are not an event (no sync word where the next event must
//     start: a corrupt log): an error "FILE: event N: no event starts at
//     byte B" instead of LCM's silent skip to the next sync word;
//   * a message whose type fingerprint is not the expected type's: an error
//     naming the event, the channel, both fingerprints (DecodeLcmLogEvent);
//   * a channel the log does not hold: an error listing the channels it
//     does hold (ReadLcmLogRecording).
// Every message is "FILE: event N: what is wrong" with N the event's
// 0-based position in the file (= lcm-logger's event number). No input
// crashes the reader: event sizes are bounded by the file's size before
// LCM allocates them.
//
// Not for the realtime loop (allocates, reads files): the daemon's replay
// source reads the whole log at Open().
#ifndef COMPASSD_IO_LCM_LOG_READER_H_
#define COMPASSD_IO_LCM_LOG_READER_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "io/replay_format.h"

struct _lcm_eventlog_t;  // lcm/eventlog.h

namespace compassd {

// True if the file starts with the LCM log sync word (the replay source and
// compass-replay use it to tell a log from a CSV file).
bool IsLcmLogFile(const std::string& path);

struct LcmLogEvent {
  int64_t index = 0;           // 0-based position in the file
  int64_t event_number = 0;    // as written by the logger
  int64_t log_time_us = 0;     // receive time written by the logger
  std::string channel;
  std::vector<uint8_t> data;   // the LCM message (fingerprint first)
};

class LcmLogReader {
 public:
  enum class Status : uint8_t { kEvent = 0, kEnd = 1, kError = 2 };

  explicit LcmLogReader(std::string path);
  ~LcmLogReader();
  LcmLogReader(const LcmLogReader&) = delete;
  LcmLogReader& operator=(const LcmLogReader&) = delete;

  // Opens the file. False with "FILE: ..." in *error (missing, unreadable,
  // not an LCM log).
  bool Open(std::string* error);
  // The next event, the clean end, or an error (message in *error; further
  // calls return kError).
  Status Next(LcmLogEvent* event, std::string* error);

  const std::string& path() const { return path_; }

 private:
  std::string path_;
  ::_lcm_eventlog_t* log_ = nullptr;
  int64_t file_size_ = 0;
  int64_t next_index_ = 0;
  int64_t end_of_last_event_ = 0;  // byte offset just past the last complete event
  bool failed_ = false;
};

// Decodes event.data as LCM type T (lcm-gen C++ class). False with "FILE:
// event N (channel C): ..." when the fingerprint is not T's or the message
// is shorter or longer than T's encoding.
template <typename T>
bool DecodeLcmLogEvent(const std::string& path, const LcmLogEvent& event, const char* type_name,
                       T* message, std::string* error);

// What ReadLcmLogRecording found besides the samples.
struct LcmLogRawStatistics {
  int64_t events = 0;          // events in the file, every channel
  int64_t raw_messages = 0;    // on the raw channel
  int64_t lost_samples = 0;    // sum of raw_t.sequence gaps
  int64_t restarts = 0;        // raw_t.sequence fell (the daemon restarted)
  std::map<std::string, int64_t> channels;  // events per channel
};

// Reads every raw_t message on `channel` of the log into *recording (rows
// in file order; time_s = utime / 1e6, sample.utime = utime; line_number =
// the event's index; no truth). A row whose utime is not later than the
// previous row's is an error (as in the CSV format), so is a log without
// any event on `channel`.
bool ReadLcmLogRecording(const std::string& path, const std::string& channel,
                         ReplayRecording* recording, LcmLogRawStatistics* statistics,
                         std::string* error);

// The raw channel's default name ([lcm] raw_channel).
inline constexpr const char* kDefaultRawChannel = "COMPASS_RAW";

// ---- implementation of the template ----------------------------------------
std::string LcmLogEventPrefix(const std::string& path, const LcmLogEvent& event);
std::string FingerprintText(int64_t fingerprint);
int64_t LcmLogFingerprint(const LcmLogEvent& event);  // 0 if shorter than 8 bytes

template <typename T>
bool DecodeLcmLogEvent(const std::string& path, const LcmLogEvent& event, const char* type_name,
                       T* message, std::string* error) {
  const int64_t expected = T::getHash();
  if (event.data.size() < 8) {
    *error = LcmLogEventPrefix(path, event) + "message of " + std::to_string(event.data.size()) +
             " bytes is too short for an LCM message (8-byte fingerprint first)";
    return false;
  }
  const int64_t found = LcmLogFingerprint(event);
  if (found != expected) {
    *error = LcmLogEventPrefix(path, event) + "type fingerprint " + FingerprintText(found) +
             " is not " + type_name + "'s " + FingerprintText(expected) +
             " (another type on this channel, or a log from a compassd with a different " +
             type_name + ")";
    return false;
  }
  const int size = static_cast<int>(event.data.size());
  const int used = message->decode(event.data.data(), 0, size);
  if (used != size) {
    *error = LcmLogEventPrefix(path, event) + "message of " + std::to_string(size) +
             " bytes does not decode as " + type_name +
             (used < 0 ? " (too short: truncated or corrupt)" : " (bytes left over)");
    return false;
  }
  return true;
}

}  // namespace compassd

#endif  // COMPASSD_IO_LCM_LOG_READER_H_
