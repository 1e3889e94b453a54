// libFuzzer harness: the LCM log reader (io/lcm_log_reader.h), the parser
// of the logs compass-replay, the daemon's replay source and compass-report
// read. The input is the log file's bytes; the harness puts them in a
// memory file (memfd, no disk I/O) and reads it by its /proc/self/fd path
// like any log:
//   1. event by event with LcmLogReader, decoding every event as each of
//      compassd's published types (raw_t, heading_t, calibration_t,
//      status_t: what compass-report does by channel), so lcm-gen's decoders
//      see every message the reader lets through;
//   2. whole, with ReadLcmLogRecording on the raw channel (what
//      compass-replay and the replay source do).
// Invariants beyond "no crash, no UB, no leak, no huge allocation":
//   * events are numbered 0, 1, 2, ... in file order; each one's bytes
//     (28-byte header + channel + data) lie inside the file, and at kEnd the
//     events account for every byte of the file;
//   * an error starts with the file's path and names the event (or says
//     "not an LCM log" / "no event on channel"); after an error the reader
//     stays in error;
//   * a decoded message re-encodes to exactly the event's bytes;
//   * an accepted recording has as many rows as raw messages, finite
//     samples, strictly increasing time, and agrees with the event-by-event
//     read (same number of raw events, no reader error).
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "compassd/calibration_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"
#include "fuzz_check.h"
#include "io/lcm_log_reader.h"

namespace {

constexpr size_t kEventHeaderBytes = 28;

// The one memory file every input is written to.
const std::string& MemoryFilePath() {
  static const std::string path = [] {
    const int fd = ::memfd_create("lcm_log_fuzzer.lcmlog", 0);
    if (fd < 0) std::abort();
    return "/proc/self/fd/" + std::to_string(fd);
  }();
  return path;
}

int MemoryFile() { return std::stoi(MemoryFilePath().substr(std::string("/proc/self/fd/").size())); }

void WriteMemoryFile(const uint8_t* data, size_t size) {
  const int fd = MemoryFile();
  if (::ftruncate(fd, 0) != 0) std::abort();
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pwrite(fd, data + done, size - done, static_cast<off_t>(done));
    if (n <= 0) std::abort();
    done += static_cast<size_t>(n);
  }
}

// Decodes the event as T when its fingerprint is T's; a decoded message
// must re-encode to the same bytes.
template <typename T>
void DecodeAs(const std::string& path, const compassd::LcmLogEvent& event, const char* name) {
  T message;
  std::string error;
  if (!compassd::DecodeLcmLogEvent(path, event, name, &message, &error)) {
    FUZZ_CHECK(error.rfind(path + ": event " + std::to_string(event.index) + " (channel ", 0) == 0,
               "a decode error names the file, the event and the channel");
    return;
  }
  std::vector<uint8_t> again(static_cast<size_t>(message.getEncodedSize()));
  FUZZ_CHECK(message.encode(again.data(), 0, static_cast<int>(again.size())) ==
                 static_cast<int>(again.size()),
             "a decoded message encodes");
  if (again != event.data) std::fprintf(stderr, "%s of event %lld\n", name, static_cast<long long>(event.index));
  FUZZ_CHECK(again == event.data, "a decoded message re-encodes to the event's bytes");
}

bool Explained(const std::string& path, const std::string& error) {
  if (error.rfind(path + ": ", 0) != 0) return false;
  return error.find(": event ") != std::string::npos ||
         error.find("not an LCM log") != std::string::npos ||
         error.find("no event on channel") != std::string::npos;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = MemoryFilePath();
  WriteMemoryFile(data, size);

  // 1. Event by event.
  int64_t raw_events = 0;
  bool reader_failed = false;
  {
    compassd::LcmLogReader reader(path);
    std::string error;
    if (!reader.Open(&error)) {
      FUZZ_CHECK(error.rfind(path + ": ", 0) == 0, "Open errors name the file");
      reader_failed = true;
    } else {
      size_t bytes = 0;
      int64_t expected_index = 0;
      for (;;) {
        compassd::LcmLogEvent event;
        const auto status = reader.Next(&event, &error);
        if (status == compassd::LcmLogReader::Status::kEnd) {
          FUZZ_CHECK(bytes == size, "at the end the events account for every byte");
          break;
        }
        if (status == compassd::LcmLogReader::Status::kError) {
          FUZZ_CHECK(Explained(path, error), "a reader error names the file and the event");
          std::string again;
          compassd::LcmLogEvent ignored;
          FUZZ_CHECK(reader.Next(&ignored, &again) == compassd::LcmLogReader::Status::kError,
                     "the reader stays in error");
          reader_failed = true;
          break;
        }
        FUZZ_CHECK(event.index == expected_index++, "events are numbered in file order");
        bytes += kEventHeaderBytes + event.channel.size() + event.data.size();
        FUZZ_CHECK(bytes <= size, "an event lies inside the file");
        FUZZ_CHECK(!event.channel.empty(), "an event has a channel");
        DecodeAs<compassd::raw_t>(path, event, "compassd.raw_t");
        DecodeAs<compassd::heading_t>(path, event, "compassd.heading_t");
        DecodeAs<compassd::calibration_t>(path, event, "compassd.calibration_t");
        DecodeAs<compassd::status_t>(path, event, "compassd.status_t");
        raw_events += event.channel == compassd::kDefaultRawChannel;
      }
    }
  }

  // 2. Whole, on the raw channel.
  compassd::ReplayRecording recording;
  compassd::LcmLogRawStatistics statistics;
  std::string error;
  if (!compassd::ReadLcmLogRecording(path, compassd::kDefaultRawChannel, &recording, &statistics,
                                     &error)) {
    FUZZ_CHECK(Explained(path, error), "a rejected log is explained with the file");
    return 0;
  }
  FUZZ_CHECK(!reader_failed, "an accepted log reads event by event without error");
  FUZZ_CHECK(!recording.rows.empty(), "an accepted log has samples");
  FUZZ_CHECK(static_cast<int64_t>(recording.rows.size()) == statistics.raw_messages,
             "one row per raw message");
  FUZZ_CHECK(statistics.raw_messages == raw_events, "as many raw messages as raw events");
  FUZZ_CHECK(recording.extra_values.size() == recording.rows.size(), "one sequence per row");
  FUZZ_CHECK(statistics.lost_samples >= 0 && statistics.restarts >= 0, "non-negative counts");
  for (size_t i = 0; i < recording.rows.size(); ++i) {
    const compassd::ReplayRow& row = recording.rows[i];
    FUZZ_CHECK(row.sample.mag_device_uT.allFinite() && row.sample.accel_device_mps2.allFinite(),
               "finite samples");
    if (i > 0) FUZZ_CHECK(row.sample.utime > recording.rows[i - 1].sample.utime, "time increases");
  }
  return 0;
}
