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
#include <exception>
#include <map>
#include <string>
#include <vector>

#include "io/replay_format.h"

struct _lcm_eventlog_t;  // lcm/eventlog.h

namespace compassd {
class status_t;  // compassd/status_t.hpp (lcm-gen)
}  // namespace compassd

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
// event N (channel C): ..." when the fingerprint is not T's, the message
// is shorter or longer than T's encoding, or it is not what LCM's encoder
// writes for the values it decodes to (a corrupt string field).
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

// The string fields' length fields of an encoded T are within [1, bytes
// left]: false with *why otherwise. Types without strings: always true;
// status_t (the one logged compassd type with strings): each checked at
// the place its own encoder puts it.
template <typename T>
bool LcmStringLengthsValid(const T*, const std::vector<uint8_t>&, std::string*) {
  return true;
}
bool LcmStringLengthsValid(const status_t*, const std::vector<uint8_t>& data, std::string* why);

// The string members of status_t that LcmStringLengthsValid checks, in
// encoding order. test/io/lcm_log_reader_test.cc compares them with the
// string fields declared in src/lcm/types/*.lcm, so a string added to a
// logged type fails the build's tests until it is added here as well.
std::vector<std::string> LcmCheckedStatusStrings();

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
  int used = -1;
  // lcm-gen's C++ decoder (LCM 1.3.1) reads a string's length field L and
  // calls std::string::assign(p, L - 1) without checking L >= 1: L <= 0
  // throws std::length_error, and L = INT32_MIN wraps L - 1 to INT32_MAX
  // and reads 2 GiB past the buffer (seen reading the generated decoder
  // after lcm_log_fuzzer's finding below; compass-report decodes status_t,
  // which has a string, and would have terminated or crashed).
  // The string length fields are checked first (LcmStringLengthsValid), the
  // exception is caught for any type not covered there.
  std::string why;
  if (!LcmStringLengthsValid(static_cast<const T*>(nullptr), event.data, &why)) {
    *error = LcmLogEventPrefix(path, event) + "message of " + std::to_string(size) +
             " bytes does not decode as " + type_name + " (" + why + ": corrupt)";
    return false;
  }
  try {
    used = message->decode(event.data.data(), 0, size);
  } catch (const std::exception&) {
    *error = LcmLogEventPrefix(path, event) + "message of " + std::to_string(size) +
             " bytes does not decode as " + type_name +
             " (a string length field below 1: corrupt)";
    return false;
  }
  if (used != size) {
    *error = LcmLogEventPrefix(path, event) + "message of " + std::to_string(size) +
             " bytes does not decode as " + type_name +
             (used < 0 ? " (too short: truncated or corrupt)" : " (bytes left over)");
    return false;
  }
  // The decoder accepts a string whose last byte is not the terminating NUL
  // (it drops it unread) or that holds a NUL inside (kept, but cut there on
  // every re-encoding): the bytes are then not what any LCM encoder writes.
  // A message is taken only when it re-encodes to exactly its bytes (found
  // by libFuzzer's lcm_log_fuzzer with its re-encoding invariant: a
  // status_t whose version string held a NUL).
  std::vector<uint8_t> again(static_cast<size_t>(message->getEncodedSize()));
  if (again.size() != event.data.size() ||
      message->encode(again.data(), 0, static_cast<int>(again.size())) != size ||
      again != event.data) {
    *error = LcmLogEventPrefix(path, event) + "message of " + std::to_string(size) +
             " bytes is not a " + type_name +
             " as LCM encodes it (a string without its terminating NUL or with a NUL inside: "
             "corrupt)";
    return false;
  }
  return true;
}

}  // namespace compassd

#endif  // COMPASSD_IO_LCM_LOG_READER_H_
