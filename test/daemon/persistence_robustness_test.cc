// The calibration state file loader (daemon/persistence.h) against hostile
// files, starting from files written by the real writer (FormatStateFile of
// a real RLS calibration and of a fresh one): every truncation, appended
// garbage, other versions, values with hidden or negated parts, huge
// numbers — the regression cases the bounded mutation test found before
// libFuzzer's state_file_fuzzer (test/fuzz) replaced it. What is checked:
//   * ParseStateFile: every strict prefix of a file (a torn write) is
//     rejected as kCorrupt with a message; an edited file with its checksum
//     recomputed is rejected as kCorrupt, or kFutureVersion exactly when the
//     version line names a version above the current one;
//   * LoadCalibrationState: kRestored only for a file that parsed, for the
//     running sensor and mode, and whose snapshot a fresh calibrator also
//     Restore()s; otherwise kQuarantined with a message naming the file, the
//     file moved to "<file>.bad" byte for byte, nothing left at the path, and
//     the calibrator exactly as before (it was primed with another valid
//     calibration, so a partial Restore would show).
#include <sys/stat.h>
#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "compassd/calibrator_options.h"
#include "daemon/crc32.h"
#include "daemon/persistence.h"
#include "sim/handheld_simulator.h"

namespace compassd {
namespace {

SensorIdentity Identity() { return SensorIdentity{"sim", "sim", "sim", "sim", "sim"}; }

CalibrationSnapshot RunCalibrator(int samples, double offset_shift_uT) {
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  SimDeviceOptions device;
  device.hard_iron_offset_uT += Eigen::Vector3d::Constant(offset_shift_uT);
  HandheldOptions handheld;
  handheld.magnets_per_minute = 0;
  HandheldSimulator sim(device, handheld);
  for (int i = 0; i < samples; ++i) {
    SimSample s;
    sim.Next(&s);
    calibrator->AddSample(s.time_s, s.imu.mag_device_uT);
  }
  return calibrator->Snapshot();
}

std::string Format(const CalibrationSnapshot& snapshot) {
  PersistedCalibration state;
  state.sensor = Identity();
  state.snapshot = snapshot;
  state.saved_unix_s = 1797000000.5;
  return FormatStateFile(state);
}

// Body = everything before the crc32 line.
std::string Body(const std::string& text) {
  const size_t at = text.rfind("crc32 = ");
  return at == std::string::npos ? text : text.substr(0, at);
}
std::string Rechecksum(const std::string& text) {
  const std::string body = Body(text);
  char line[32];
  std::snprintf(line, sizeof line, "crc32 = %08" PRIx32 "\n", Crc32(body));
  return body + line;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}
bool Exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

bool SnapshotFinite(const CalibrationSnapshot& s) {
  return s.offset_uT.allFinite() && std::isfinite(s.field_uT) &&
         s.soft_iron_correction.allFinite() && s.covariance.allFinite() &&
         std::isfinite(s.residual_rms_uT) && std::isfinite(s.confidence);
}

class PersistenceRobustness : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/compassd-persistence-robustness-XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
    path_ = dir_ + "/" + kStateFileName;
    calibrated_ = RunCalibrator(6000, 0.0);
    ASSERT_EQ(calibrated_.state, CalibrationState::kCalibrated);
    primer_ = RunCalibrator(6000, 25.0);  // another valid calibration
    fresh_ = MakeCalibrator(CalibratorOptions{})->Snapshot();
    originals_ = {Format(calibrated_), Format(fresh_)};
  }
  void TearDown() override {
    ::unlink(path_.c_str());
    ::unlink((path_ + ".bad").c_str());
    ::rmdir(dir_.c_str());
  }

  // Loads `contents` through the file system into a primed calibrator and
  // checks the outcome contract. `parsed_ok`: what ParseStateFile said.
  void CheckLoad(const std::string& contents, bool parsed_ok) {
    {
      std::ofstream out(path_, std::ios::binary | std::ios::trunc);
      out << contents;
    }
    auto calibrator = MakeCalibrator(CalibratorOptions{});
    std::string error;
    ASSERT_TRUE(calibrator->Restore(primer_, &error)) << error;
    const std::string before = Format(calibrator->Snapshot());
    const LoadResult result = LoadCalibrationState(path_, Identity(), calibrator.get());
    EXPECT_FALSE(result.message.empty());
    EXPECT_NE(result.message.find(path_), std::string::npos) << result.message;
    if (result.outcome == LoadOutcome::kRestored) {
      EXPECT_TRUE(parsed_ok) << "restored a file ParseStateFile rejects";
      EXPECT_EQ(result.problem, StateFileProblem::kNone);
      EXPECT_EQ(result.state.sensor, Identity());
      EXPECT_TRUE(SnapshotFinite(result.state.snapshot));
      auto again = MakeCalibrator(CalibratorOptions{});
      EXPECT_TRUE(again->Restore(result.state.snapshot, &error)) << error;
      EXPECT_TRUE(SnapshotFinite(calibrator->Snapshot()));
      EXPECT_TRUE(Exists(path_)) << "a restored file stays in place";
      EXPECT_FALSE(Exists(path_ + ".bad"));
      ::unlink(path_.c_str());
      return;
    }
    ASSERT_EQ(result.outcome, LoadOutcome::kQuarantined) << result.message;
    EXPECT_NE(result.problem, StateFileProblem::kNone);
    EXPECT_NE(result.problem, StateFileProblem::kUnreadable) << result.message;
    if (!parsed_ok) {
      EXPECT_TRUE(result.problem == StateFileProblem::kCorrupt ||
                  result.problem == StateFileProblem::kFutureVersion)
          << result.message;
    }
    EXPECT_EQ(result.quarantined_path, path_ + ".bad");
    EXPECT_NE(result.message.find(path_ + ".bad"), std::string::npos) << result.message;
    EXPECT_FALSE(Exists(path_)) << "the bad file must be moved aside";
    EXPECT_EQ(ReadFile(path_ + ".bad"), contents) << "and kept intact";
    EXPECT_EQ(Format(calibrator->Snapshot()), before) << "a rejected file changed the calibrator";
    ::unlink((path_ + ".bad").c_str());
  }

  std::string dir_;
  std::string path_;
  CalibrationSnapshot calibrated_;
  CalibrationSnapshot primer_;
  CalibrationSnapshot fresh_;
  std::vector<std::string> originals_;
};

TEST_F(PersistenceRobustness, TheWriterOutputIsAccepted) {
  for (const std::string& text : originals_) {
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kCorrupt;
    std::string error;
    EXPECT_TRUE(ParseStateFile(text, &state, &problem, &error)) << error;
    CheckLoad(text, true);
  }
}

TEST_F(PersistenceRobustness, EveryTruncationIsRejected) {
  for (const std::string& text : originals_) {
    for (size_t length = 0; length < text.size(); ++length) {
      const std::string cut = text.substr(0, length);
      SCOPED_TRACE("truncated to " + std::to_string(length) + " of " +
                   std::to_string(text.size()) + " bytes");
      PersistedCalibration state;
      StateFileProblem problem = StateFileProblem::kNone;
      std::string error;
      EXPECT_FALSE(ParseStateFile(cut, &state, &problem, &error));
      EXPECT_EQ(problem, StateFileProblem::kCorrupt) << error;
      EXPECT_FALSE(error.empty());
      if (length % 9 == 0) CheckLoad(cut, false);
      if (HasFailure()) return;
    }
  }
}

TEST_F(PersistenceRobustness, AppendedGarbageAndOtherVersionsAreRejected) {
  const std::string& text = originals_[0];
  const std::string nul(1, '\0');
  for (const std::string& garbage :
       {std::string("\n"), std::string("x\n"), std::string("crc32 = 00000000\n"), nul,
        nul + "\n", std::string("\xff\xfe"), std::string(" = \n"), std::string("#\n"),
        std::string("offset_uT = 1 2 3\n"), std::string(40, 'a')}) {
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kNone;
    std::string error;
    EXPECT_FALSE(ParseStateFile(text + garbage, &state, &problem, &error)) << garbage;
    EXPECT_FALSE(error.empty());
  }
  for (const char* version : {"0", "1", "2", "4", "1000000", "1000001", "-1", "+1", "1.0", "", "x",
                              "99999999999999999999", "18446744073709551617"}) {
    std::string edited = text;
    // ("1", "2": a version-1/2 file has no mount lines, so this one is corrupt.)
    edited.replace(edited.find("format_version = 3"), 18, std::string("format_version = ") + version);
    edited = Rechecksum(edited);
    SCOPED_TRACE(std::string("format_version = ") + version);
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kNone;
    std::string error;
    EXPECT_FALSE(ParseStateFile(edited, &state, &problem, &error));
    const std::string_view v(version);
    const bool future = v == "4" || v == "1000000";
    EXPECT_EQ(problem, future ? StateFileProblem::kFutureVersion : StateFileProblem::kCorrupt)
        << error;
    EXPECT_FALSE(error.empty());
    CheckLoad(edited, false);
  }
}

// Regression (found by libFuzzer's state_file_fuzzer through its
// recomputed-checksum mode): saved_unix_s = 1797574055.9e77 was accepted,
// and FormatStateFile's time_t conversion of it overflowed. A save time is a
// CLOCK_REALTIME reading: [0, 9999-12-31T23:59:59Z].
TEST_F(PersistenceRobustness, SaveTimeOutsideTheCalendarIsRejected) {
  const std::string& text = originals_[0];
  const std::string prefix = "\nsaved_unix_s = ";
  const size_t begin = text.find(prefix) + prefix.size();
  const size_t end = text.find('\n', begin);
  for (const char* value : {"1797574055.9e77", "-1", "253402300800", "1e300"}) {
    const std::string edited = Rechecksum(text.substr(0, begin) + value + text.substr(end));
    SCOPED_TRACE(value);
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kNone;
    std::string error;
    EXPECT_FALSE(ParseStateFile(edited, &state, &problem, &error));
    EXPECT_EQ(problem, StateFileProblem::kCorrupt) << error;
    CheckLoad(edited, false);
  }
  const std::string last = Rechecksum(text.substr(0, begin) + "253402300799" + text.substr(end));
  PersistedCalibration state;
  StateFileProblem problem = StateFileProblem::kNone;
  std::string error;
  ASSERT_TRUE(ParseStateFile(last, &state, &problem, &error)) << error;
  EXPECT_NE(FormatStateFile(state).find("saved_utc = 9999-12-31T23:59:59Z"), std::string::npos);
}

// Regression for two holes found while writing the "parses completely"
// invariant of the mutation test (now state_file_fuzzer's; strtod/strtoull
// stop at a NUL and skip blanks): a value with bytes behind a NUL byte was
// accepted, and a count spelled " -1" was accepted as 18446744073709551615.
// Every numeric value with such an edit, checksum recomputed, is rejected.
TEST_F(PersistenceRobustness, ValuesWithHiddenOrNegatedPartsAreRejected) {
  const std::string& text = originals_[0];
  const std::string nul(1, '\0');
  for (const char* key : {"format_version", "saved_unix_s", "offset_uT", "field_uT",
                          "soft_iron_correction", "covariance", "residual_rms_uT", "confidence",
                          "accepted_samples", "rejected_samples"}) {
    const std::string prefix = "\n" + std::string(key) + " = ";
    const size_t begin = text.find(prefix) + prefix.size();
    const size_t end = text.find('\n', begin);
    ASSERT_NE(begin, std::string::npos);
    const std::string value = text.substr(begin, end - begin);
    std::vector<std::string> edits = {value + nul, value + nul + "junk", value + nul + " 1"};
    if (value.find(' ') == std::string::npos && value.find('.') == std::string::npos) {
      edits.insert(edits.end(), {" -1", "  -5", "\t-1", " +1", "-0"});  // counts
    }
    for (const std::string& edit : edits) {
      const std::string edited =
          Rechecksum(text.substr(0, begin) + edit + text.substr(end));
      SCOPED_TRACE(std::string(key) + " = (" + std::to_string(edit.size()) + " bytes) " +
                   edit.substr(0, edit.find('\0')));
      PersistedCalibration state;
      StateFileProblem problem = StateFileProblem::kNone;
      std::string error;
      EXPECT_FALSE(ParseStateFile(edited, &state, &problem, &error))
          << "accepted; accepted_samples = " << state.snapshot.accepted_samples;
      EXPECT_EQ(problem, StateFileProblem::kCorrupt) << error;
      CheckLoad(edited, false);
    }
  }
}

// Regression (found by the retired mutation test with seed 7 iteration
// 9467): a covariance entry
// of 1.7976931348623157e308 passed the snapshot checks (its norm overflows
// to inf, which made the symmetry test vacuous), and the restored
// calibrator's own snapshot then held inf/NaN. Huge entries are rejected.
// Likewise residual_rms_uT = 1.7976931348623157e308 (seed 9 iteration
// 1424): Restore() squares it, and the calibrator then reported inf.
TEST_F(PersistenceRobustness, HugeResidualIsRejected) {
  for (const char* huge : {"1.7976931348623157e308", "1e200", "1e5"}) {
    for (const std::string& original : originals_) {
      const std::string prefix = "\nresidual_rms_uT = ";
      const size_t begin = original.find(prefix) + prefix.size();
      const size_t end = original.find('\n', begin);
      const std::string edited = Rechecksum(original.substr(0, begin) + huge + original.substr(end));
      SCOPED_TRACE(std::string("residual_rms_uT = ") + huge);
      PersistedCalibration state;
      StateFileProblem problem = StateFileProblem::kNone;
      std::string error;
      ASSERT_TRUE(ParseStateFile(edited, &state, &problem, &error)) << error;
      auto calibrator = MakeCalibrator(CalibratorOptions{});
      EXPECT_FALSE(calibrator->Restore(state.snapshot, &error));
      CheckLoad(edited, true);
    }
  }
}

TEST_F(PersistenceRobustness, HugeCovarianceIsRejected) {
  for (const char* huge : {"1.7976931348623157e308", "1e300", "1e13"}) {
    for (const std::string& original : originals_) {
      const std::string prefix = "\ncovariance = ";
      const size_t begin = original.find(prefix) + prefix.size();
      const size_t end = original.find(' ', begin);
      const std::string edited =
          Rechecksum(original.substr(0, begin) + huge + original.substr(end));
      SCOPED_TRACE(std::string("covariance[0][0] = ") + huge);
      PersistedCalibration state;
      StateFileProblem problem = StateFileProblem::kNone;
      std::string error;
      ASSERT_TRUE(ParseStateFile(edited, &state, &problem, &error)) << error;
      auto calibrator = MakeCalibrator(CalibratorOptions{});
      EXPECT_FALSE(calibrator->Restore(state.snapshot, &error));
      CheckLoad(edited, true);
    }
  }
}

}  // namespace
}  // namespace compassd
