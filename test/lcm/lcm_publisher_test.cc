// LcmPublisher through LCM's real file:// provider (an lcm-logger format
// log): channels, rate limiting, encoding, statistics, latency accounting.
#include "lcm/lcm_publisher.h"

#include <lcm/eventlog.h>
#include <unistd.h>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "compassd/calibration_t.hpp"
#include "compassd/command_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"

namespace compassd {
namespace {

struct Event {
  std::string channel;
  std::vector<uint8_t> data;
};

std::vector<Event> ReadLog(const std::string& path) {
  std::vector<Event> events;
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "r");
  if (log == nullptr) return events;
  while (lcm_eventlog_event_t* e = lcm_eventlog_read_next_event(log)) {
    const auto* bytes = static_cast<const uint8_t*>(e->data);
    events.push_back({std::string(e->channel, static_cast<size_t>(e->channellen)),
                      std::vector<uint8_t>(bytes, bytes + e->datalen)});
    lcm_eventlog_free_event(e);
  }
  lcm_eventlog_destroy(log);
  return events;
}

template <typename Message>
Message DecodeOrFail(const Event& e) {
  Message m{};
  EXPECT_EQ(m.decode(e.data.data(), 0, static_cast<int>(e.data.size())),
            static_cast<int>(e.data.size()))
      << e.channel;
  return m;
}

class LcmPublisherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "compassd_publisher_" + std::to_string(getpid()) + ".lcmlog";
    config_.url = "file://" + path_ + "?mode=w";
  }
  void TearDown() override { std::remove(path_.c_str()); }

  std::string path_;
  LcmConfig config_;
};

HeadingRecord Heading(int64_t utime) {
  HeadingRecord r;
  r.utime = utime;
  r.heading.quality = HeadingQuality::kGood;
  r.heading.magnetic_heading_deg = static_cast<double>(utime % 360000) / 1000.0;
  r.mag_cal_device_uT = {20.0, 0.0, -40.0};
  r.read_monotonic_us = LcmPublisher::MonotonicNowUs();
  return r;
}

TEST_F(LcmPublisherTest, PublishesOnTheConfiguredChannelsAtTheConfiguredRates) {
  config_.heading_channel = "H";
  config_.calibration_channel = "C";
  config_.status_channel = "S";
  config_.raw_channel = "R";
  config_.raw_enabled = true;
  config_.heading_rate_hz = 10.0;
  config_.calibration_rate_hz = 1.0;
  config_.status_rate_hz = 1.0;
  {
    LcmPublisher publisher(config_, "9.9.9");
    int heading_published = 0;
    for (int i = 0; i < 300; ++i) {  // 3 s at 100 Hz
      const int64_t t = 1000000 + i * 10000;
      heading_published += publisher.Publish(Heading(t)) ? 1 : 0;
      ImuSample s;
      s.utime = t;
      s.mag_device_uT = {1, 2, 3};
      EXPECT_TRUE(publisher.PublishRaw(s));
      CalibrationRecord c;
      c.utime = t;
      c.estimate.offset_uT = {152, -87, 231};
      publisher.Publish(c);
      StatusRecord st;
      st.utime = t;
      st.samples = static_cast<uint64_t>(i);
      publisher.Publish(st);
    }
    // 3 s of input: 30 periods at 10 Hz, 3 at 1 Hz; the phase may add one.
    EXPECT_NEAR(heading_published, 30, 1);
    EXPECT_EQ(publisher.publish_errors(), 0u);
    EXPECT_EQ(publisher.publish_latency().total(), static_cast<uint64_t>(heading_published));
  }
  std::map<std::string, int> per_channel;
  const auto events = ReadLog(path_);
  for (const Event& e : events) ++per_channel[e.channel];
  EXPECT_NEAR(per_channel["H"], 30, 1);
  EXPECT_EQ(per_channel["R"], 300);
  EXPECT_NEAR(per_channel["C"], 3, 1);
  EXPECT_NEAR(per_channel["S"], 3, 1);
  EXPECT_EQ(events.size(), static_cast<size_t>(per_channel["H"] + per_channel["R"] +
                                               per_channel["C"] + per_channel["S"]));
  int64_t next_raw_sequence = 0;
  for (const Event& e : events) {
    if (e.channel == "R") {
      EXPECT_EQ(DecodeOrFail<raw_t>(e).sequence, next_raw_sequence++);  // 0, 1, 2, ... no gap
    }
    if (e.channel == "H") {
      const auto m = DecodeOrFail<heading_t>(e);
      EXPECT_EQ(m.quality, +heading_t::QUALITY_GOOD);
      EXPECT_DOUBLE_EQ(m.field_magnitude_uT, std::sqrt(2000.0));
    } else if (e.channel == "C") {
      EXPECT_DOUBLE_EQ(DecodeOrFail<calibration_t>(e).offset_uT[2], 231.0);
    } else if (e.channel == "S") {
      const auto m = DecodeOrFail<status_t>(e);
      EXPECT_EQ(m.version, "9.9.9");
      EXPECT_GT(m.publish_latency_max_us, 0.0);
      EXPECT_GE(m.publish_latency_max_us, m.publish_latency_p99_us);
    } else if (e.channel == "R") {
      EXPECT_DOUBLE_EQ(DecodeOrFail<raw_t>(e).mag_device_uT[1], 2.0);
    }
  }
}

TEST_F(LcmPublisherTest, RawSequenceContinuesAcrossARecreatedPublisher) {
  // A reload of [lcm] recreates the publisher with ContinueCounts(): the
  // raw_t.sequence of the new one continues, so a log shows no false gap.
  config_.raw_enabled = true;
  HeadingPublishStatistics carried;
  {
    LcmPublisher first(config_);
    for (int i = 0; i < 5; ++i) first.PublishRaw(ImuSample{});
    carried = first.publish_statistics();
  }
  EXPECT_EQ(carried.raw_sequence, 5u);
  {
    LcmPublisher second(config_);
    second.ContinueCounts(carried);
    ImuSample s;
    s.utime = 1;
    second.PublishRaw(s);
  }
  std::vector<int64_t> sequences;
  for (const Event& e : ReadLog(path_)) {
    if (e.channel == config_.raw_channel) sequences.push_back(DecodeOrFail<raw_t>(e).sequence);
  }
  ASSERT_FALSE(sequences.empty());
  EXPECT_EQ(sequences.back(), 5);
}

TEST_F(LcmPublisherTest, RawIsOffUnlessEnabled) {
  LcmPublisher publisher(config_);
  EXPECT_FALSE(publisher.PublishRaw(ImuSample{}));
  EXPECT_EQ(publisher.published_messages(), 0u);
}

TEST_F(LcmPublisherTest, HeadingRateZeroPublishesEverySample) {
  config_.heading_rate_hz = 0.0;
  LcmPublisher publisher(config_);
  for (int i = 0; i < 50; ++i) EXPECT_TRUE(publisher.Publish(Heading(i * 10000)));
}

TEST_F(LcmPublisherTest, UnmeasuredRecordsAreNotInTheLatencyHistogram) {
  LcmPublisher publisher(config_);
  HeadingRecord r = Heading(0);
  r.read_monotonic_us = 0;
  EXPECT_TRUE(publisher.Publish(r));
  EXPECT_EQ(publisher.publish_latency().total(), 0u);
}

TEST_F(LcmPublisherTest, StatusEchoesTheCommandListener) {
  CommandListener commands([](const std::string&) {});
  command_t cmd{};
  cmd.nonce = 4242;
  cmd.command = "save";
  std::vector<uint8_t> bytes(static_cast<size_t>(cmd.getEncodedSize()));
  cmd.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  commands.HandleMessage(bytes.data(), bytes.size());
  commands.HandleMessage(bytes.data(), 3);  // garbage
  {
    LcmPublisher publisher(config_);
    publisher.AttachCommandListener(&commands);
    EXPECT_TRUE(publisher.Publish(StatusRecord{}));
  }
  const auto events = ReadLog(path_);
  ASSERT_EQ(events.size(), 1u);
  const auto m = DecodeOrFail<status_t>(events[0]);
  EXPECT_EQ(m.commands_accepted, 1);
  EXPECT_EQ(m.commands_rejected, 1);
  EXPECT_EQ(m.last_command_nonce, 4242);
}

TEST_F(LcmPublisherTest, StatusCarriesTheLoopPublishersNumbers) {
  {
    LcmPublisher publisher(config_);
    ASSERT_TRUE(publisher.Publish(Heading(1'000'000)));  // one of its own
    StatusRecord status;
    status.headings_published_in_loop = true;
    status.heading_publish.published = 900;
    status.heading_publish.errors = 3;
    status.heading_publish.latency_p99_us = 41.0;
    status.heading_publish.latency_max_us = 77.0;
    EXPECT_TRUE(publisher.Publish(status));
  }
  const auto events = ReadLog(path_);
  ASSERT_EQ(events.size(), 2u);
  const auto m = DecodeOrFail<status_t>(events[1]);
  EXPECT_EQ(m.publish_latency_p99_us, 41.0) << "the loop's latency, not the publisher thread's";
  EXPECT_EQ(m.publish_latency_max_us, 77.0);
  EXPECT_EQ(m.published_messages, 901);
  EXPECT_EQ(m.publish_errors, 3);
}

TEST(LcmPublisherRealtime, OnlyUdpmCanPublishFromTheLoop) {
  LcmConfig config;
  config.url = "memq://";
  std::string why_not;
  EXPECT_EQ(LcmPublisher::MakeRealtime(config, &why_not), nullptr);
  EXPECT_NE(why_not.find("only udpm"), std::string::npos) << why_not;
}

TEST(LcmPublisherErrors, BadUrlNamesTheUrl) {
  LcmConfig config;
  config.url = "udpx://239.255.76.67:7667";
  try {
    LcmPublisher publisher(config);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("udpx://239.255.76.67:7667"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("unknown provider"), std::string::npos);
  }
}

TEST(LcmPublisherErrors, UdpmFailureSuggestsTheRoute) {
  const std::string text = LcmHandle::ExplainOpenFailure("udpm://239.255.76.67:7667?ttl=0");
  EXPECT_NE(text.find("ip route add 239.0.0.0/8 dev lo"), std::string::npos) << text;
}

TEST(LcmPublisherErrors, BadChannelNamesTheKey) {
  LcmConfig config;
  config.url = "memq://";
  config.status_channel = "two words";
  try {
    LcmPublisher publisher(config);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("[lcm] status_channel"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace compassd
