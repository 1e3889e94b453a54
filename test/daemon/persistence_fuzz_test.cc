// Bounded, seeded mutation fuzzing of the calibration state file loader
// (daemon/persistence.h), starting from files written by the real writer
// (FormatStateFile of a real RLS calibration and of a fresh one). Seed,
// iteration count and overrides: see test/fuzz_mutator.h.
//
// What persistence.h promises, and is checked here:
//   * ParseStateFile: every strict prefix of a file (a torn write) is
//     rejected as kCorrupt with a message; a file whose body differs from
//     what the writer wrote is rejected unless its crc32 line was rewritten
//     to match (CRC-32 detects every change of up to 32 bits; the fixed seeds
//     make a 2^-32 collision a deterministic non-event);
//   * with the checksum recomputed (to reach the parser proper behind it):
//     accepted ⇒ problem kNone and every number finite, the counts written
//     as plain digits, no NUL byte in a value (the file "parses
//     completely"); rejected ⇒ kCorrupt or kFutureVersion (exactly when
//     the version line names a version above 1) with a message;
//   * LoadCalibrationState: kRestored only for a file that parsed, for the
//     running sensor and mode, and whose snapshot a fresh calibrator also
//     Restore()s; otherwise kQuarantined with a message naming the file, the
//     file moved to "<file>.bad" byte for byte, nothing left at the path, and
//     the calibrator exactly as before (it was primed with another valid
//     calibration, so a partial Restore would show).
//   * never a crash or UB (the sanitizer build runs this too).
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
#include "fuzz_mutator.h"
#include "sim/handheld_simulator.h"

namespace compassd {
namespace {

constexpr uint64_t kSeed = 0x57A7E;
constexpr int kIterations = 3000;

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

// The value of `key = value` lines of text ("" if absent); several if repeated.
std::vector<std::string> ValuesOf(std::string_view text, std::string_view key) {
  std::vector<std::string> values;
  const std::string prefix = std::string(key) + " = ";
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(begin, end - begin);
    if (line.starts_with(prefix)) values.emplace_back(line.substr(prefix.size()));
    begin = end + 1;
  }
  return values;
}

CalibrationSnapshot ParseOrDie(const std::string& text) {
  PersistedCalibration state;
  StateFileProblem problem = StateFileProblem::kNone;
  std::string error;
  EXPECT_TRUE(ParseStateFile(text, &state, &problem, &error)) << error;
  return state.snapshot;
}

bool SnapshotFinite(const CalibrationSnapshot& s) {
  return s.offset_uT.allFinite() && std::isfinite(s.field_uT) &&
         s.soft_iron_correction.allFinite() && s.covariance.allFinite() &&
         std::isfinite(s.residual_rms_uT) && std::isfinite(s.confidence);
}

class PersistenceFuzz : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/compassd-persistence-fuzz-XXXXXX";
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

const std::vector<std::string>& Tokens() {
  static const std::vector<std::string> tokens = {
      " = ", "=", " ", "\n", "#", "-", "+", ".", "e", "e-400", "0x", "nan", "inf", "\t",
      std::string(1, '\0'), "\r", "format_version = 3\n", "format_version = 0\n",
      "mode = buffered\n", "state = disturbed\n", "offset_uT = 1 2 3\n", "crc32 = 00000000\n",
      "accepted_samples = 5\n", "rejected_samples = 18446744073709551615\n", "source = iio\n"};
  return tokens;
}

TEST_F(PersistenceFuzz, TheWriterOutputIsAccepted) {
  for (const std::string& text : originals_) {
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kCorrupt;
    std::string error;
    EXPECT_TRUE(ParseStateFile(text, &state, &problem, &error)) << error;
    CheckLoad(text, true);
  }
}

TEST_F(PersistenceFuzz, EveryTruncationIsRejected) {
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

TEST_F(PersistenceFuzz, AppendedGarbageAndOtherVersionsAreRejected) {
  const std::string& text = originals_[0];
  fuzz::Mutator mutator(fuzz::Seed(kSeed + 2), Tokens());
  for (int i = 0; i < 50; ++i) {
    const std::string garbage = i == 0 ? "\n" : i == 1 ? "x\n" : mutator.RandomBytes(1 + mutator.Below(40));
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kNone;
    std::string error;
    EXPECT_FALSE(ParseStateFile(text + garbage, &state, &problem, &error)) << fuzz::Escape(garbage);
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

// Regression for two holes found while writing the "parses completely"
// invariant of RechecksummedMutationsAreRejectedOrValid (strtod/strtoull
// stop at a NUL and skip blanks): a value with bytes behind a NUL byte was
// accepted, and a count spelled " -1" was accepted as 18446744073709551615.
// Every numeric value with such an edit, checksum recomputed, is rejected.
TEST_F(PersistenceFuzz, ValuesWithHiddenOrNegatedPartsAreRejected) {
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
      SCOPED_TRACE(std::string(key) + " = \"" + fuzz::Escape(edit) + "\"");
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

// Regression (found by RechecksummedMutationsAreRejectedOrValid with
// COMPASSD_FUZZ_SEED=7 COMPASSD_FUZZ_ITERATIONS=9467): a covariance entry
// of 1.7976931348623157e308 passed the snapshot checks (its norm overflows
// to inf, which made the symmetry test vacuous), and the restored
// calibrator's own snapshot then held inf/NaN. Huge entries are rejected.
// Likewise residual_rms_uT = 1.7976931348623157e308 (seed 9 iteration
// 1424): Restore() squares it, and the calibrator then reported inf.
TEST_F(PersistenceFuzz, HugeResidualIsRejected) {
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

TEST_F(PersistenceFuzz, HugeCovarianceIsRejected) {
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

// Raw mutations, checksum left as written: only an unchanged body passes.
TEST_F(PersistenceFuzz, MutatedFilesFailTheChecksumOrAreUnchanged) {
  const uint64_t seed = fuzz::Seed(kSeed);
  const int iterations = fuzz::Iterations(3 * kIterations);  // parse only, mostly: cheap
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator mutator(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), Tokens());
    const std::string& original = originals_[mutator.Below(originals_.size())];
    const std::string text = mutator.Mutate(original, 4);
    SCOPED_TRACE(fuzz::Trace(seed, i, text));
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kNone;
    std::string error;
    const bool ok = ParseStateFile(text, &state, &problem, &error);
    if (ok) {
      EXPECT_EQ(problem, StateFileProblem::kNone);
      EXPECT_EQ(Body(text), Body(original)) << "an edited body passed the checksum";
      EXPECT_EQ(Format(state.snapshot), Format(ParseOrDie(original)));
    } else {
      EXPECT_FALSE(error.empty());
      EXPECT_TRUE(problem == StateFileProblem::kCorrupt ||
                  problem == StateFileProblem::kFutureVersion);
    }
    if (i % 10 == 0) CheckLoad(text, ok);
    if (HasFailure()) break;
  }
}

// Mutations with the checksum recomputed: the parser behind the checksum.
TEST_F(PersistenceFuzz, RechecksummedMutationsAreRejectedOrValid) {
  const uint64_t seed = fuzz::Seed(kSeed + 1);
  const int iterations = fuzz::Iterations(kIterations);
  int accepted = 0;
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator mutator(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), Tokens());
    const std::string& original = originals_[mutator.Below(originals_.size())];
    const std::string text = Rechecksum(mutator.Mutate(Body(original), 3));
    SCOPED_TRACE(fuzz::Trace(seed, i, text));
    PersistedCalibration state;
    StateFileProblem problem = StateFileProblem::kNone;
    std::string error;
    const bool ok = ParseStateFile(text, &state, &problem, &error);
    if (ok) {
      ++accepted;
      EXPECT_EQ(problem, StateFileProblem::kNone);
      EXPECT_TRUE(SnapshotFinite(state.snapshot));
      EXPECT_TRUE(std::isfinite(state.saved_unix_s));
      EXPECT_GE(state.format_version, 1);
      EXPECT_LE(state.format_version, kStateFormatVersion);
      // "Parses completely": no value carries bytes the parser skipped.
      for (const char* key : {"offset_uT", "field_uT", "soft_iron_correction", "covariance",
                              "residual_rms_uT", "confidence", "saved_unix_s",
                              "accepted_samples", "rejected_samples", "format_version"}) {
        const std::vector<std::string> values = ValuesOf(text, key);
        ASSERT_EQ(values.size(), 1u) << key;
        EXPECT_EQ(values[0].find('\0'), std::string::npos)
            << key << ": a value with a NUL byte was accepted";
      }
      for (const char* key : {"accepted_samples", "rejected_samples", "format_version"}) {
        const std::string value = ValuesOf(text, key)[0];
        EXPECT_TRUE(!value.empty() && value.find_first_not_of("0123456789") == std::string::npos)
            << key << " = \"" << fuzz::Escape(value) << "\" accepted as a count";
      }
    } else {
      EXPECT_FALSE(error.empty());
      const std::vector<std::string> versions = ValuesOf(text, "format_version");
      const bool future = !versions.empty() && versions[0].size() < 8 &&
                          versions[0].find_first_not_of("0123456789") == std::string::npos &&
                          std::atoi(versions[0].c_str()) > kStateFormatVersion;
      if (problem == StateFileProblem::kFutureVersion) {
        EXPECT_TRUE(future) << error;
      } else {
        EXPECT_EQ(problem, StateFileProblem::kCorrupt) << error;
      }
    }
    CheckLoad(text, ok);
    if (HasFailure()) break;
  }
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, iterations);
  std::printf("persistence fuzz: seed %llu, %d iterations, %d accepted\n",
              static_cast<unsigned long long>(seed), iterations, accepted);
}

}  // namespace
}  // namespace compassd
