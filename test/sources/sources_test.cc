#include <gtest/gtest.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "sources/replay_source.h"
#include "sources/sensor_factory.h"
#include "sources/sim_source.h"
#ifdef COMPASSD_SOURCES_TEST_LCMLOG
#include <vector>

#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "lcm_log_test_util.h"
#endif

namespace compassd {
namespace {

int64_t NowUs() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<int64_t>(t.tv_sec) * 1'000'000 + t.tv_nsec / 1000;
}

class SourcesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/compassd-sources-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::string command = "rm -rf '" + dir_ + "'";
    ASSERT_EQ(std::system(command.c_str()), 0);
  }
  std::string WriteCsv(const std::string& name, int rows, double dt_s) {
    const std::string path = dir_ + "/" + name;
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fprintf(f, "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n");
    for (int i = 0; i < rows; ++i) {
      std::fprintf(f, "%.4f,%d,2,3,0,0,9.81\n", 5.0 + i * dt_s, i);
    }
    std::fclose(f);
    return path;
  }
  std::string dir_;
};

TEST_F(SourcesTest, ReplayFastHandsOutEveryRowThenEnds) {
  ReplaySensorConfig config;
  config.file = WriteCsv("a.csv", 5, 0.01);
  config.pace = ReplayPace::kFast;
  ReplaySource source(config);
  EXPECT_TRUE(source.free_running());
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  EXPECT_EQ(source.identity().source, "replay");
  EXPECT_EQ(source.identity().mag_device, config.file);
  EXPECT_NEAR(source.nominal_rate_hz(), 100.0, 1e-6);
  for (int i = 0; i < 5; ++i) {
    ImuSample s;
    ASSERT_EQ(source.Read(&s).status, ReadStatus::kOk);
    EXPECT_EQ(s.mag_device_uT.x(), i);
    EXPECT_EQ(s.utime, 5'000'000 + i * 10'000) << "the recording's time base";
  }
  ImuSample s;
  EXPECT_EQ(source.Read(&s).status, ReadStatus::kEndOfStream);
}

TEST_F(SourcesTest, ReplayLoopRestartsWithIncreasingTime) {
  ReplaySensorConfig config;
  config.file = WriteCsv("a.csv", 3, 0.01);
  config.pace = ReplayPace::kFast;
  config.loop = true;
  ReplaySource source(config);
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  int64_t previous = -1;
  for (int i = 0; i < 10; ++i) {
    ImuSample s;
    ASSERT_EQ(source.Read(&s).status, ReadStatus::kOk);
    EXPECT_EQ(s.mag_device_uT.x(), i % 3);
    EXPECT_GT(s.utime, previous);
    if (previous >= 0) {
      EXPECT_EQ(s.utime - previous, 10000);
    }
    previous = s.utime;
  }
}

TEST_F(SourcesTest, ReplayRecordedPaceWaitsForTheTimeStamps) {
  ReplaySensorConfig config;
  config.file = WriteCsv("a.csv", 3, 0.2);  // 200 ms apart
  config.pace = ReplayPace::kRecorded;
  ReplaySource source(config);
  EXPECT_FALSE(source.free_running());
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  ImuSample s;
  const int64_t start = NowUs();
  ASSERT_EQ(source.Read(&s).status, ReadStatus::kOk) << "the first row is due at once";
  const ReadResult early = source.Read(&s);
  if (NowUs() - start < 150'000) {
    EXPECT_EQ(early.status, ReadStatus::kNotReady) << "the second row is due after 200 ms";
  }
  int ok = 1;
  while (ok < 3 && NowUs() - start < 2'000'000) {
    if (source.Read(&s).status == ReadStatus::kOk) ++ok;
    usleep(1000);
  }
  EXPECT_EQ(ok, 3);
  EXPECT_GE(NowUs() - start, 400'000) << "not faster than recorded";
}

#ifdef COMPASSD_SOURCES_TEST_LCMLOG
// An LCM log (lcm-logger's format) of raw_t is replayed like a CSV file: the
// samples in order with the recording's times, at either pace; a bad log is
// an error naming the file and the event.
TEST_F(SourcesTest, ReplayReadsAnLcmLog) {
  std::vector<testing::LogEvent> events;
  for (int i = 0; i < 4; ++i) {
    raw_t r{};
    r.utime = 7'000'000 + i * 10'000;
    r.sequence = i;
    r.mag_device_uT[0] = i;
    r.accel_device_mps2[2] = 9.81;
    events.push_back(testing::Encoded("COMPASS_RAW", r));
    heading_t h{};
    events.push_back(testing::Encoded("COMPASS_HEADING", h));
  }
  ReplaySensorConfig config;
  config.file = dir_ + "/run.lcmlog";
  ASSERT_TRUE(testing::WriteLog(config.file, events));
  for (ReplayPace pace : {ReplayPace::kFast, ReplayPace::kRecorded}) {
    config.pace = pace;
    ReplaySource source(config);
    std::string error;
    ASSERT_TRUE(source.Open(&error)) << error;
    EXPECT_EQ(source.rows(), 4u);
    EXPECT_NEAR(source.nominal_rate_hz(), 100.0, 1e-6);
    int got = 0;
    const int64_t start = NowUs();
    while (got < 4 && NowUs() - start < 2'000'000) {
      ImuSample s;
      const ReadResult result = source.Read(&s);
      if (result.status == ReadStatus::kOk) {
        EXPECT_EQ(s.utime, 7'000'000 + got * 10'000);
        EXPECT_EQ(s.mag_device_uT.x(), got);
        ++got;
      } else {
        ASSERT_EQ(result.status, ReadStatus::kNotReady);
        usleep(1000);
      }
    }
    EXPECT_EQ(got, 4);
    if (pace == ReplayPace::kRecorded) {
      EXPECT_GE(NowUs() - start, 25'000) << "recorded pace";
    }
    ImuSample s;
    EXPECT_EQ(source.Read(&s).status, ReadStatus::kEndOfStream);
  }
  config.channel = "OTHER";
  ReplaySource wrong_channel(config);
  std::string error;
  EXPECT_FALSE(wrong_channel.Open(&error));
  EXPECT_NE(error.find("replay sensor: " + config.file + ": no event on channel OTHER"),
            std::string::npos)
      << error;
  const std::string bytes = testing::ReadBytes(config.file);
  testing::WriteBytes(config.file, bytes.substr(0, bytes.size() - 3));
  config.channel = "COMPASS_RAW";
  ReplaySource truncated(config);
  EXPECT_FALSE(truncated.Open(&error));
  EXPECT_NE(error.find(config.file + ": event 7: truncated"), std::string::npos) << error;
}
#endif

TEST_F(SourcesTest, ReplayErrorsNameTheFile) {
  ReplaySensorConfig config;
  config.file = dir_ + "/missing.csv";
  ReplaySource missing(config);
  std::string error;
  EXPECT_FALSE(missing.Open(&error));
  EXPECT_NE(error.find(config.file), std::string::npos) << error;

  const std::string bad = dir_ + "/bad.csv";
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fprintf(f, "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n"
                  "0,1,2,3,0,0,9.8\n0.01,1,x,3,0,0,9.8\n");
  std::fclose(f);
  config.file = bad;
  ReplaySource broken(config);
  EXPECT_FALSE(broken.Open(&error));
  EXPECT_NE(error.find(bad + ":3:"), std::string::npos) << "file:line: " << error;

  config.file = "";
  ReplaySource unset(config);
  EXPECT_FALSE(unset.Open(&error));
  EXPECT_NE(error.find("[sensor.replay] file"), std::string::npos) << error;

  ImuSample s;
  EXPECT_EQ(unset.Read(&s).status, ReadStatus::kError) << "never opened: reads fail";
}

TEST_F(SourcesTest, ReplayStreamsFromAFifo) {
  const std::string fifo = dir_ + "/stream";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    std::FILE* f = std::fopen(fifo.c_str(), "w");
    std::fprintf(f, "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n");
    for (int i = 0; i < 4; ++i) std::fprintf(f, "%d,%d,0,0,0,0,9.8\n", i, i);
    std::fclose(f);
  });
  ReplaySensorConfig config;
  config.file = fifo;
  ReplaySource source(config);
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  EXPECT_TRUE(source.free_running()) << "a stream paces itself";
  for (int i = 0; i < 4; ++i) {
    ImuSample s;
    ASSERT_EQ(source.Read(&s).status, ReadStatus::kOk);
    EXPECT_EQ(s.mag_device_uT.x(), i);
  }
  ImuSample s;
  EXPECT_EQ(source.Read(&s).status, ReadStatus::kEndOfStream);
  writer.join();
}

TEST_F(SourcesTest, SimProducesAnEndlessStampedStream) {
  SimSensorConfig config;
  SimSource source(config);
  std::string error;
  ASSERT_TRUE(source.Open(&error)) << error;
  EXPECT_EQ(source.identity().source, "sim");
  EXPECT_EQ(source.nominal_rate_hz(), config.device.rate_hz);
  int64_t previous = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3000; ++i) {
    ImuSample s;
    ASSERT_EQ(source.Read(&s).status, ReadStatus::kOk);
    ASSERT_TRUE(s.mag_device_uT.allFinite());
    ASSERT_GE(s.utime, previous) << "CLOCK_MONOTONIC stamps";
    previous = s.utime;
    sum += s.mag_device_uT;
    EXPECT_NEAR(s.accel_device_mps2.norm(), 9.81, 5.0);
  }
  // The stream carries the configured hard-iron offset (mean of a sphere
  // sampled around its centre, roughly).
  EXPECT_LT((sum / 3000 - config.device.hard_iron_offset_uT).norm(), 60.0);
  source.Close();
  ASSERT_TRUE(source.Open(&error));
  ImuSample s;
  EXPECT_EQ(source.Read(&s).status, ReadStatus::kOk);
}

TEST_F(SourcesTest, SimRejectsInvalidSettingsAtOpen) {
  SimSensorConfig config;
  config.device.rate_hz = -5.0;
  SimSource source(config);
  std::string error;
  EXPECT_FALSE(source.Open(&error));
  EXPECT_NE(error.find("[sensor.sim]"), std::string::npos) << error;
}

TEST_F(SourcesTest, FactoryBuildsTheConfiguredSource) {
  SensorConfig config;
  std::string error;
  auto sim = MakeSensorSource(config, &error);
  ASSERT_NE(sim, nullptr) << error;
  EXPECT_EQ(sim->identity().source, "sim");
  config.source = SensorSourceKind::kReplay;
  config.replay.file = WriteCsv("a.csv", 2, 0.01);
  auto replay = MakeSensorSource(config, &error);
  ASSERT_NE(replay, nullptr) << error;
  EXPECT_EQ(replay->identity().source, "replay");
}

}  // namespace
}  // namespace compassd
