// Writes the seed corpus of lcm_log_fuzzer (test/fuzz/README.md) into the
// directory given as the only argument: LCM logs written with LCM's own
// writer (lcm_eventlog_write_event, the code lcm-logger uses) shaped like a
// recorded daemon run — raw, heading, calibration and status on their
// default channels — plus one file per kind of bad log of
// test/io/lcm_log_reader_test.cc (truncated event, bytes between events,
// wrong fingerprint, wrong length, time going back, missing raw channel,
// sequence gaps and a restart). Binary files generated in the build
// instead of committed: they follow the message types (a field added to a
// .lcm file changes its fingerprint and size).
#include <cstdio>
#include <string>
#include <vector>

#include "compassd/calibration_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"
#include "io/lcm_log_test_util.h"

namespace {

using compassd::testing::Encoded;
using compassd::testing::LogEvent;

compassd::raw_t Raw(int64_t utime, int64_t sequence) {
  compassd::raw_t m{};
  m.utime = utime;
  m.sequence = sequence;
  m.mag_device_uT[0] = 21.5 + 0.25 * static_cast<double>(sequence);
  m.mag_device_uT[1] = -3.75;
  m.mag_device_uT[2] = -42.0;
  m.accel_device_mps2[0] = 0.125;
  m.accel_device_mps2[1] = -0.25;
  m.accel_device_mps2[2] = 9.80665;
  return m;
}

// A short daemon run: `samples` raw + heading events, a calibration and a
// status message every few samples.
std::vector<LogEvent> DaemonRun(int samples, int64_t first_sequence = 0) {
  std::vector<LogEvent> events;
  for (int i = 0; i < samples; ++i) {
    const int64_t utime = 1'000'000 + 20'000 * i;
    events.push_back(Encoded("COMPASS_RAW", Raw(utime, first_sequence + i), utime));
    compassd::heading_t h{};
    h.utime = utime;
    h.magnetic_heading_deg = 10.0 * i;
    h.true_heading_deg = 10.0 * i + 3.5;
    h.field_magnitude_uT = 48.5;
    h.quality = compassd::heading_t::QUALITY_GOOD;
    h.declination_deg = 3.5;
    h.declination_source = compassd::heading_t::DECLINATION_WMM;
    events.push_back(Encoded("COMPASS_HEADING", h, utime));
    if (i % 3 == 0) {
      compassd::calibration_t c{};
      c.utime = utime;
      c.soft_iron_correction[0][0] = c.soft_iron_correction[1][1] = c.soft_iron_correction[2][2] = 1.0;
      events.push_back(Encoded("COMPASS_CALIBRATION", c, utime));
      compassd::status_t s{};
      s.utime = utime;
      s.version = "0.1.0";
      s.loop_rate_hz = 50.0;
      events.push_back(Encoded("COMPASS_STATUS", s, utime));
    }
  }
  return events;
}

bool Write(const std::string& directory, const std::string& name, const std::vector<LogEvent>& events) {
  if (compassd::testing::WriteLog(directory + "/" + name, events)) return true;
  std::fprintf(stderr, "lcm_log_seeds: cannot write %s/%s\n", directory.c_str(), name.c_str());
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: lcm_log_seeds DIRECTORY\n");
    return 2;
  }
  const std::string dir = argv[1];
  using compassd::testing::ReadBytes;
  using compassd::testing::WriteBytes;
  bool ok = Write(dir, "daemon_run.lcmlog", DaemonRun(6));
  ok = ok && Write(dir, "one_raw.lcmlog", {Encoded("COMPASS_RAW", Raw(5, 0))});
  // Sequence gaps (2 lost) and a restart.
  {
    std::vector<LogEvent> events;
    const int64_t sequences[] = {0, 1, 2, 5, 6, 0, 1};
    for (int i = 0; i < 7; ++i) events.push_back(Encoded("COMPASS_RAW", Raw(1000 + 10 * i, sequences[i])));
    ok = ok && Write(dir, "gaps_restart.lcmlog", events);
  }
  // No raw channel.
  ok = ok && Write(dir, "no_raw.lcmlog", {Encoded("COMPASS_HEADING", compassd::heading_t{}),
                                          Encoded("OTHER", compassd::heading_t{})});
  // Wrong fingerprint on the raw channel, wrong lengths, time going back.
  ok = ok && Write(dir, "fingerprint.lcmlog", {Encoded("COMPASS_RAW", Raw(1, 0)),
                                               Encoded("COMPASS_RAW", compassd::heading_t{})});
  {
    LogEvent long_event = Encoded("COMPASS_RAW", Raw(1, 0));
    long_event.data.push_back(0);
    ok = ok && Write(dir, "long_message.lcmlog", {long_event});
    LogEvent short_event = Encoded("COMPASS_RAW", Raw(2, 1));
    short_event.data.resize(20);
    ok = ok && Write(dir, "short_message.lcmlog", {short_event});
  }
  ok = ok && Write(dir, "time_back.lcmlog", {Encoded("COMPASS_RAW", Raw(100, 0)),
                                             Encoded("COMPASS_RAW", Raw(100, 1))});
  if (!ok) return 1;
  // Truncated last event, bytes between events.
  const std::string whole = ReadBytes(dir + "/daemon_run.lcmlog");
  WriteBytes(dir + "/truncated.lcmlog", whole.substr(0, whole.size() - 17));
  std::string corrupt = whole;
  corrupt.insert(28 + 11 + static_cast<size_t>(compassd::raw_t().getEncodedSize()), "garbage");
  WriteBytes(dir + "/corrupt.lcmlog", corrupt);
  return 0;
}
