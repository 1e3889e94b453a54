// compassd — writes LCM logs for the tests with LCM's own writer
// (lcm_eventlog_t in "w" mode, the code lcm-logger uses).
#ifndef COMPASSD_TEST_IO_LCM_LOG_TEST_UTIL_H_
#define COMPASSD_TEST_IO_LCM_LOG_TEST_UTIL_H_

#include <lcm/eventlog.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace compassd::testing {

struct LogEvent {
  std::string channel;
  std::vector<uint8_t> data;
  int64_t timestamp_us = 0;
};

template <typename T>
LogEvent Encoded(const std::string& channel, const T& message, int64_t timestamp_us = 0) {
  LogEvent event{channel, std::vector<uint8_t>(static_cast<size_t>(message.getEncodedSize())),
                 timestamp_us};
  message.encode(event.data.data(), 0, static_cast<int>(event.data.size()));
  return event;
}

// Writes the events with lcm_eventlog_write_event. False if it cannot.
inline bool WriteLog(const std::string& path, const std::vector<LogEvent>& events) {
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "w");
  if (log == nullptr) return false;
  bool ok = true;
  for (const LogEvent& e : events) {
    lcm_eventlog_event_t le{};
    le.timestamp = e.timestamp_us;
    le.channellen = static_cast<int32_t>(e.channel.size());
    le.datalen = static_cast<int32_t>(e.data.size());
    le.channel = const_cast<char*>(e.channel.c_str());
    le.data = const_cast<uint8_t*>(e.data.data());
    ok = ok && lcm_eventlog_write_event(log, &le) == 0;
  }
  lcm_eventlog_destroy(log);
  return ok;
}

inline std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

}  // namespace compassd::testing

#endif  // COMPASSD_TEST_IO_LCM_LOG_TEST_UTIL_H_
