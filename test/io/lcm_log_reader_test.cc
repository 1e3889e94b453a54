#include "io/lcm_log_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"
#include "lcm_log_test_util.h"

namespace compassd {
namespace {

using testing::Encoded;
using testing::LogEvent;
using testing::ReadBytes;
using testing::WriteBytes;
using testing::WriteLog;

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/lcmlog_" + std::to_string(::getpid()) + "_" + name;
}

raw_t Raw(int64_t utime, int64_t sequence) {
  raw_t m{};
  m.utime = utime;
  m.sequence = sequence;
  m.mag_device_uT[0] = 10.0 + 1e-3 * static_cast<double>(sequence);
  m.mag_device_uT[1] = -20.5;
  m.mag_device_uT[2] = 30.25;
  m.accel_device_mps2[0] = 0.125;
  m.accel_device_mps2[1] = -0.5;
  m.accel_device_mps2[2] = 9.81;
  return m;
}

// A log as the daemon + lcm-logger make it: raw, heading, other channels.
std::vector<LogEvent> DaemonLikeEvents(int samples) {
  std::vector<LogEvent> events;
  for (int i = 0; i < samples; ++i) {
    const int64_t utime = 1'000'000 + 10'000 * i;
    events.push_back(Encoded("COMPASS_RAW", Raw(utime, i), utime));
    heading_t h{};
    h.utime = utime;
    events.push_back(Encoded("COMPASS_HEADING", h, utime));
  }
  return events;
}

// The string fields declared in src/lcm/types/<type>.lcm, in order: the
// identifier after each `string` token, comments skipped. (A hand scan:
// GCC 12 reports a false -Wmaybe-uninitialized inside std::regex under
// -fsanitize=address.)
std::vector<std::string> DeclaredStringFields(const std::string& type) {
  const std::string path = std::string(COMPASSD_SOURCE_DIR) + "/src/lcm/types/" + type + ".lcm";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::stringstream text;
  text << in.rdbuf();
  const std::string source = text.str();
  auto is_word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  std::vector<std::string> tokens;
  for (size_t i = 0; i < source.size();) {
    if (source.compare(i, 2, "//") == 0) {
      i = source.find('\n', i);
      if (i == std::string::npos) break;
    } else if (source.compare(i, 2, "/*") == 0) {
      i = source.find("*/", i + 2);
      if (i == std::string::npos) break;
      i += 2;
    } else if (is_word(source[i])) {
      size_t end = i;
      while (end < source.size() && is_word(source[end])) ++end;
      tokens.push_back(source.substr(i, end - i));
      i = end;
    } else {
      ++i;
    }
  }
  std::vector<std::string> names;
  for (size_t k = 0; k + 1 < tokens.size(); ++k) {
    if (tokens[k] == "string") names.push_back(tokens[k + 1]);
  }
  return names;
}

// The reader checks every string length field of the types a log is
// decoded into (compass-report, compass-replay) before LCM's decoder sees
// it: a string added to one of them must be added to the reader's list
// (lcm_log_reader.cc), or a corrupt length of it would reach the decoder.
TEST(LcmLogReader, CheckedStringsAreEveryStringOfTheLoggedTypes) {
  EXPECT_EQ(LcmCheckedStatusStrings(), DeclaredStringFields("status_t"));
  EXPECT_FALSE(LcmCheckedStatusStrings().empty());
  // The parser finds strings where they are (command_t is not logged).
  EXPECT_EQ(DeclaredStringFields("command_t"), (std::vector<std::string>{"command", "argument"}));
  for (const char* type : {"raw_t", "heading_t", "calibration_t"}) {
    EXPECT_EQ(DeclaredStringFields(type), std::vector<std::string>{})
        << type << " declares a string: teach LcmStringLengthsValid to check it";
  }
}

TEST(LcmLogReader, RoundTripThroughLcmsWriter) {
  const std::string path = TempPath("roundtrip.lcmlog");
  ASSERT_TRUE(WriteLog(path, DaemonLikeEvents(50)));
  EXPECT_TRUE(IsLcmLogFile(path));
  ReplayRecording recording;
  LcmLogRawStatistics stats;
  std::string error;
  ASSERT_TRUE(ReadLcmLogRecording(path, "COMPASS_RAW", &recording, &stats, &error)) << error;
  ASSERT_EQ(recording.rows.size(), 50u);
  EXPECT_EQ(stats.events, 100);
  EXPECT_EQ(stats.raw_messages, 50);
  EXPECT_EQ(stats.lost_samples, 0);
  EXPECT_EQ(stats.restarts, 0);
  EXPECT_EQ(stats.channels.at("COMPASS_HEADING"), 50);
  for (int i = 0; i < 50; ++i) {
    const ReplayRow& row = recording.rows[static_cast<size_t>(i)];
    EXPECT_EQ(row.sample.utime, 1'000'000 + 10'000 * i);
    EXPECT_DOUBLE_EQ(row.time_s, 1.0 + 0.01 * i);
    EXPECT_EQ(row.line_number, 2 * i);  // the event's index
    EXPECT_DOUBLE_EQ(row.sample.mag_device_uT.x(), 10.0 + 1e-3 * i);
    EXPECT_DOUBLE_EQ(row.sample.accel_device_mps2.z(), 9.81);
    EXPECT_EQ(recording.extra_values[static_cast<size_t>(i)][0], i);  // sequence
  }
  ::unlink(path.c_str());
}

TEST(LcmLogReader, SequenceGapsAreLostSamplesAndAFallIsARestart) {
  const std::string path = TempPath("gaps.lcmlog");
  std::vector<LogEvent> events;
  const int64_t sequences[] = {0, 1, 2, 5, 6, 0, 1};  // 2 lost, then a restart
  for (int i = 0; i < 7; ++i) {
    events.push_back(Encoded("COMPASS_RAW", Raw(1000 + 10 * i, sequences[i])));
  }
  ASSERT_TRUE(WriteLog(path, events));
  ReplayRecording recording;
  LcmLogRawStatistics stats;
  std::string error;
  ASSERT_TRUE(ReadLcmLogRecording(path, "COMPASS_RAW", &recording, &stats, &error)) << error;
  EXPECT_EQ(stats.lost_samples, 2);
  EXPECT_EQ(stats.restarts, 1);
  ::unlink(path.c_str());
}

// Regression (libFuzzer's lcm_log_fuzzer: signed overflow in the sum of the
// gaps): a corrupt log whose sequence jumps by ~2^63 twice (with a restart
// between) saturates lost_samples at INT64_MAX.
TEST(LcmLogReader, HugeSequenceGapsSaturateTheLostCount) {
  const std::string path = TempPath("huge_gaps.lcmlog");
  std::vector<LogEvent> events;
  const int64_t sequences[] = {0, INT64_MAX - 1, 1, INT64_MAX};
  for (int i = 0; i < 4; ++i) {
    events.push_back(Encoded("COMPASS_RAW", Raw(1000 + 10 * i, sequences[i])));
  }
  ASSERT_TRUE(WriteLog(path, events));
  ReplayRecording recording;
  LcmLogRawStatistics stats;
  std::string error;
  ASSERT_TRUE(ReadLcmLogRecording(path, "COMPASS_RAW", &recording, &stats, &error)) << error;
  EXPECT_EQ(stats.lost_samples, INT64_MAX);
  EXPECT_EQ(stats.restarts, 1);
  ::unlink(path.c_str());
}

std::string ErrorOf(const std::string& path, const std::string& channel = "COMPASS_RAW") {
  ReplayRecording recording;
  std::string error;
  EXPECT_FALSE(ReadLcmLogRecording(path, channel, &recording, nullptr, &error));
  return error;
}

TEST(LcmLogReader, TruncatedLastEventNamesTheFileAndTheEvent) {
  const std::string path = TempPath("whole.lcmlog");
  ASSERT_TRUE(WriteLog(path, DaemonLikeEvents(3)));  // 6 events
  const std::string bytes = ReadBytes(path);
  const std::string cut = TempPath("cut.lcmlog");
  // Every cut inside the last event (header or body) is reported as event 5.
  const size_t last_event_bytes = 28 + std::string("COMPASS_HEADING").size() +
                                  static_cast<size_t>(heading_t().getEncodedSize());
  for (size_t drop = 1; drop < last_event_bytes; drop += 7) {
    WriteBytes(cut, bytes.substr(0, bytes.size() - drop));
    const std::string error = ErrorOf(cut);
    EXPECT_NE(error.find(cut + ": event 5: truncated"), std::string::npos)
        << "drop " << drop << ": " << error;
  }
  ::unlink(path.c_str());
  ::unlink(cut.c_str());
}

TEST(LcmLogReader, WrongFingerprintNamesTheEventChannelAndBothFingerprints) {
  const std::string path = TempPath("fingerprint.lcmlog");
  heading_t h{};
  ASSERT_TRUE(WriteLog(path, {Encoded("COMPASS_RAW", Raw(1, 0)), Encoded("COMPASS_RAW", h)}));
  const std::string error = ErrorOf(path);
  EXPECT_NE(error.find(path + ": event 1 (channel COMPASS_RAW): type fingerprint " +
                       FingerprintText(heading_t::getHash()) + " is not compassd.raw_t's " +
                       FingerprintText(raw_t::getHash())),
            std::string::npos)
      << error;
  ::unlink(path.c_str());
}

TEST(LcmLogReader, MissingChannelListsTheChannelsTheLogHolds) {
  const std::string path = TempPath("channel.lcmlog");
  heading_t h{};
  ASSERT_TRUE(WriteLog(path, {Encoded("COMPASS_HEADING", h), Encoded("COMPASS_HEADING", h),
                              Encoded("OTHER", h)}));
  const std::string error = ErrorOf(path);
  EXPECT_NE(error.find(path + ": no event on channel COMPASS_RAW among its 3 events (channels: "
                              "COMPASS_HEADING (2), OTHER (1))"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("raw_enabled = true"), std::string::npos) << error;
  ::unlink(path.c_str());
}

TEST(LcmLogReader, CorruptBytesBetweenEventsAreAnErrorNotASilentSkip) {
  const std::string path = TempPath("corrupt.lcmlog");
  ASSERT_TRUE(WriteLog(path, DaemonLikeEvents(2)));
  std::string bytes = ReadBytes(path);
  const size_t first_event = 28 + std::string("COMPASS_RAW").size() +
                             static_cast<size_t>(raw_t().getEncodedSize());
  bytes.insert(first_event, "garbage");
  WriteBytes(path, bytes);
  const std::string error = ErrorOf(path);
  EXPECT_NE(error.find(path + ": event 1: no event starts at byte " +
                       std::to_string(first_event)),
            std::string::npos)
      << error;
  ::unlink(path.c_str());
}

TEST(LcmLogReader, MessageOfTheWrongLengthIsRejected) {
  const std::string path = TempPath("length.lcmlog");
  LogEvent event = Encoded("COMPASS_RAW", Raw(1, 0));
  event.data.push_back(0);
  LogEvent short_event = Encoded("COMPASS_RAW", Raw(2, 1));
  short_event.data.resize(20);
  ASSERT_TRUE(WriteLog(path, {event}));
  EXPECT_NE(ErrorOf(path).find("event 0 (channel COMPASS_RAW): message of "), std::string::npos);
  EXPECT_NE(ErrorOf(path).find("bytes left over"), std::string::npos) << ErrorOf(path);
  ASSERT_TRUE(WriteLog(path, {short_event}));
  EXPECT_NE(ErrorOf(path).find("truncated or corrupt"), std::string::npos) << ErrorOf(path);
  ::unlink(path.c_str());
}

TEST(LcmLogReader, TimeGoingBackIsRejected) {
  const std::string path = TempPath("time.lcmlog");
  ASSERT_TRUE(WriteLog(path, {Encoded("COMPASS_RAW", Raw(100, 0)),
                              Encoded("COMPASS_RAW", Raw(100, 1))}));
  EXPECT_NE(ErrorOf(path).find("event 1 (channel COMPASS_RAW): raw_t.utime 100 is not later"),
            std::string::npos)
      << ErrorOf(path);
  ::unlink(path.c_str());
}

TEST(LcmLogReader, NotALogAndMissingFile) {
  const std::string path = TempPath("text.csv");
  WriteBytes(path, "time_s,mag_x_uT\n");
  EXPECT_FALSE(IsLcmLogFile(path));
  EXPECT_NE(ErrorOf(path).find(path + ": not an LCM log"), std::string::npos) << ErrorOf(path);
  WriteBytes(path, "");
  EXPECT_NE(ErrorOf(path).find("not an LCM log"), std::string::npos);
  ::unlink(path.c_str());
  EXPECT_NE(ErrorOf(path).find(path + ": cannot open: No such file"), std::string::npos)
      << ErrorOf(path);
}

TEST(LcmLogReader, OtherChannelName) {
  const std::string path = TempPath("renamed.lcmlog");
  ASSERT_TRUE(WriteLog(path, {Encoded("ROBOT_RAW", Raw(5, 0))}));
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadLcmLogRecording(path, "ROBOT_RAW", &recording, nullptr, &error)) << error;
  EXPECT_EQ(recording.rows.size(), 1u);
  ::unlink(path.c_str());
}

// Regressions of the string field of status_t (the one compassd type with
// a string, decoded by compass-report). Found by libFuzzer's lcm_log_fuzzer
// (test/fuzz): a version string holding a NUL decoded "successfully" to a
// message that does not re-encode to the log's bytes (so does one whose
// terminating NUL is another byte). Seen in lcm-gen's decoder while writing
// that test: a length field of 0 or below threw std::length_error out of
// DecodeLcmLogEvent (compass-report would have terminated), INT32_MIN made
// it read 2 GiB past the message. All are rejected, naming event and channel.
class LcmLogStringFields : public ::testing::Test {
 protected:
  // A status_t event with version "ABCDE" and the offset of its string's
  // length field.
  void SetUp() override {
    status_t s{};
    s.version = "ABCDE";
    event_ = Encoded("COMPASS_STATUS", s);
    const std::string marker("ABCDE\0", 6);
    const auto at = std::search(event_.data.begin(), event_.data.end(), marker.begin(),
                                marker.end());
    ASSERT_NE(at, event_.data.end());
    text_ = static_cast<size_t>(at - event_.data.begin());
    ASSERT_GE(text_, 4u);
  }
  std::string DecodeError(const std::vector<uint8_t>& data) {
    LcmLogEvent event;
    event.index = 7;
    event.channel = "COMPASS_STATUS";
    event.data = data;
    status_t decoded;
    std::string error;
    EXPECT_FALSE(DecodeLcmLogEvent("f.lcmlog", event, "compassd.status_t", &decoded, &error));
    EXPECT_EQ(error.rfind("f.lcmlog: event 7 (channel COMPASS_STATUS): ", 0), 0u) << error;
    return error;
  }
  std::vector<uint8_t> WithLength(int32_t length) const {
    std::vector<uint8_t> data = event_.data;
    for (int i = 0; i < 4; ++i) {
      data[text_ - 4 + static_cast<size_t>(i)] =
          static_cast<uint8_t>(static_cast<uint32_t>(length) >> (24 - 8 * i));
    }
    return data;
  }
  LogEvent event_;
  size_t text_ = 0;  // offset of "ABCDE"
};

TEST_F(LcmLogStringFields, TheEncoderOutputDecodes) {
  LcmLogEvent event;
  event.channel = "COMPASS_STATUS";
  event.data = event_.data;
  status_t decoded;
  std::string error;
  ASSERT_TRUE(DecodeLcmLogEvent("f.lcmlog", event, "compassd.status_t", &decoded, &error)) << error;
  EXPECT_EQ(decoded.version, "ABCDE");
}

TEST_F(LcmLogStringFields, LengthOutOfRangeIsRejectedNotThrownOrOverread) {
  const int32_t left = static_cast<int32_t>(event_.data.size() - text_);
  for (const int32_t length : {0, -1, -5, INT32_MIN, left + 1, INT32_MAX}) {
    EXPECT_NE(DecodeError(WithLength(length)).find("the length of string version is " +
                                                   std::to_string(length) + ", not within [1, " +
                                                   std::to_string(left) + "]"),
              std::string::npos)
        << length;
  }
}

TEST_F(LcmLogStringFields, TheSecondStringsLengthIsCheckedBehindTheFirst) {
  // last_command_rejection comes after version ("ABCDE", 5 bytes longer
  // than empty): its length field moves with version's length.
  status_t s{};
  s.version = "ABCDE";
  s.last_command_rejection = "QRS";
  LogEvent event = Encoded("COMPASS_STATUS", s);
  const std::string marker("QRS\0", 4);
  const auto at =
      std::search(event.data.begin(), event.data.end(), marker.begin(), marker.end());
  ASSERT_NE(at, event.data.end());
  const size_t text = static_cast<size_t>(at - event.data.begin());
  for (const int32_t length : {0, INT32_MIN, 100}) {
    std::vector<uint8_t> data = event.data;
    for (int i = 0; i < 4; ++i) {
      data[text - 4 + static_cast<size_t>(i)] =
          static_cast<uint8_t>(static_cast<uint32_t>(length) >> (24 - 8 * i));
    }
    EXPECT_NE(DecodeError(data).find("the length of string last_command_rejection is " +
                                     std::to_string(length)),
              std::string::npos)
        << length;
  }
}

TEST_F(LcmLogStringFields, MissingTerminatorOrNulInsideIsRejected) {
  std::vector<uint8_t> no_terminator = event_.data;
  no_terminator[text_ + 5] = 'X';
  EXPECT_NE(DecodeError(no_terminator).find("not a compassd.status_t as LCM encodes it"),
            std::string::npos);
  std::vector<uint8_t> nul_inside = event_.data;
  nul_inside[text_ + 2] = 0;
  EXPECT_NE(DecodeError(nul_inside).find("without its terminating NUL or with a NUL inside"),
            std::string::npos);
}

}  // namespace
}  // namespace compassd
