// Bounded, seeded mutation fuzzing of the LCM log reader (test/fuzz_mutator.h):
// logs written by LCM's own writer, mutated (bit flips, cuts, inserted sync
// words and lengths, ...), read back. Every input is either accepted with
// finite samples in strictly increasing time, or rejected with a message
// that names the file and says what is wrong; never a crash (the suite also
// runs under ASan+UBSan) and never a huge allocation from a corrupt length.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "fuzz_mutator.h"
#include "io/lcm_log_reader.h"
#include "lcm_log_test_util.h"

namespace compassd {
namespace {

constexpr uint64_t kSeed = 20261;
constexpr int kIterations = 1000;

std::string ValidLog(fuzz::Mutator* mutator, const std::string& path) {
  std::vector<testing::LogEvent> events;
  const int samples = 1 + static_cast<int>(mutator->Below(6));
  for (int i = 0; i < samples; ++i) {
    raw_t r{};
    r.utime = 1000 + 10 * i;
    r.sequence = i;
    r.mag_device_uT[0] = 12.5;
    r.accel_device_mps2[2] = 9.81;
    events.push_back(testing::Encoded("COMPASS_RAW", r));
    if (mutator->OneIn(2)) {
      heading_t h{};
      events.push_back(testing::Encoded("COMPASS_HEADING", h));
    }
  }
  EXPECT_TRUE(testing::WriteLog(path, events));
  return testing::ReadBytes(path);
}

void CheckLog(const std::string& path, const std::string& trace) {
  ReplayRecording recording;
  std::string error;
  if (ReadLcmLogRecording(path, "COMPASS_RAW", &recording, nullptr, &error)) {
    ASSERT_FALSE(recording.rows.empty()) << trace;
    for (size_t i = 0; i < recording.rows.size(); ++i) {
      const ReplayRow& row = recording.rows[i];
      ASSERT_TRUE(row.sample.mag_device_uT.allFinite() && row.sample.accel_device_mps2.allFinite())
          << trace;
      if (i > 0) {
        ASSERT_GT(row.sample.utime, recording.rows[i - 1].sample.utime) << trace;
      }
    }
    return;
  }
  ASSERT_EQ(error.rfind(path + ": ", 0), 0u) << "message must start with the file: " << error
                                             << "\n" << trace;
  const bool explained = error.find(": event ") != std::string::npos ||
                         error.find("not an LCM log") != std::string::npos ||
                         error.find("no event on channel") != std::string::npos;
  ASSERT_TRUE(explained) << error << "\n" << trace;
}

TEST(LcmLogReaderFuzz, MutatedLogsAreReadOrRejectedWithTheFileAndEvent) {
  const uint64_t seed = fuzz::Seed(kSeed);
  const int iterations = fuzz::Iterations(kIterations);
  const std::string path =
      ::testing::TempDir() + "/lcmlog_fuzz_" + std::to_string(::getpid()) + ".lcmlog";
  const std::vector<std::string> tokens = {
      std::string("\xED\xA1\xDA\x01", 4),       // the sync word
      std::string("\x7F\xFF\xFF\xFF", 4),       // huge lengths
      std::string("\xFF\xFF\xFF\xFF", 4),       // -1
      std::string("\x00\x00\x00\x00", 4),       // 0
      std::string("\x00\x00\x03\xE8", 4),       // 1000
      "COMPASS_RAW", "COMPASS_HEADING", std::string(8, '\xFF')};
  int done = 0;
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator mutator(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), tokens);
    const std::string bytes = mutator.Mutate(ValidLog(&mutator, path), 4);
    testing::WriteBytes(path, bytes);
    CheckLog(path, fuzz::Trace(seed, i, bytes));
    if (::testing::Test::HasFailure()) break;
    ++done;
  }
  ::unlink(path.c_str());
  std::printf("lcm log fuzz: seed %llu, %d iterations\n", static_cast<unsigned long long>(seed),
              done);
}

}  // namespace
}  // namespace compassd
