#include "daemon/persistence.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "compassd/calibrator_options.h"
#include "compassd/soft_iron_estimator.h"
#include "compassd/soft_iron_status.h"
#include "daemon/crc32.h"
#include "sim/handheld_simulator.h"

namespace compassd {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}
bool Exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}
// Replaces the checksum line so that an edited body is "valid" as far as the
// checksum goes (to reach the checks behind it).
std::string Rechecksum(const std::string& text) {
  const auto pos = text.rfind("crc32 = ");
  const std::string body = text.substr(0, pos);
  char line[32];
  std::snprintf(line, sizeof line, "crc32 = %08" PRIx32 "\n", Crc32(body));
  return body + line;
}
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

SensorIdentity SimIdentity() {
  return SensorIdentity{"sim", "sim", "sim", "sim", "sim"};
}

// A real calibration: the RLS calibrator run over the simulated phone.
CalibrationSnapshot CalibratedSnapshot() {
  CalibratorOptions options;
  auto calibrator = MakeCalibrator(options);
  SimDeviceOptions device;
  HandheldOptions handheld;
  handheld.magnets_per_minute = 0;
  HandheldSimulator sim(device, handheld);
  for (int i = 0; i < 6000; ++i) {
    SimSample s;
    sim.Next(&s);
    calibrator->AddSample(s.time_s, s.imu.mag_device_uT);
  }
  return calibrator->Snapshot();
}

class PersistenceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/compassd-persistence-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
    path_ = dir_ + "/" + kStateFileName;
    snapshot_ = CalibratedSnapshot();
  }
  void TearDown() override {
    std::string command = "rm -rf '" + dir_ + "'";
    ASSERT_EQ(std::system(command.c_str()), 0);
  }
  std::string GoodFile() {
    PersistedCalibration state;
    state.sensor = SimIdentity();
    state.snapshot = snapshot_;
    state.saved_unix_s = 1797000000.5;
    return FormatStateFile(state);
  }
  // Loads the file into a fresh calibrator and expects a quarantine.
  void ExpectQuarantined(const std::string& contents, StateFileProblem problem,
                         const std::string& why_substring) {
    WriteFile(path_, contents);
    auto calibrator = MakeCalibrator(CalibratorOptions{});
    const CalibrationEstimate fresh = calibrator->estimate();
    const LoadResult result = LoadCalibrationState(path_, SimIdentity(), calibrator.get());
    EXPECT_EQ(result.outcome, LoadOutcome::kQuarantined);
    EXPECT_EQ(result.problem, problem) << result.message;
    EXPECT_NE(result.message.find(path_), std::string::npos) << "names the file: " << result.message;
    EXPECT_NE(result.message.find(why_substring), std::string::npos)
        << "says why (" << why_substring << "): " << result.message;
    EXPECT_EQ(result.quarantined_path, path_ + ".bad");
    EXPECT_FALSE(Exists(path_)) << "the bad file must be moved aside";
    EXPECT_EQ(ReadFile(path_ + ".bad"), contents) << "and kept intact for inspection";
    EXPECT_EQ(calibrator->estimate().offset_uT, fresh.offset_uT) << "never silently applied";
    EXPECT_EQ(calibrator->estimate().state, fresh.state);
    ::unlink((path_ + ".bad").c_str());
  }

  std::string dir_;
  std::string path_;
  CalibrationSnapshot snapshot_;
};

TEST(Crc32Test, MatchesZlib) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(Crc32(""), 0u);
}

TEST_F(PersistenceTest, FormatIsVersionedReadableAndRoundTripsExactly) {
  ASSERT_EQ(snapshot_.state, CalibrationState::kCalibrated) << "precondition: a real calibration";
  const std::string text = GoodFile();
  EXPECT_EQ(text.rfind("# compassd calibration state", 0), 0u);
  EXPECT_NE(text.find("\nformat_version = 3\n"), std::string::npos);
  EXPECT_NE(text.find("\nsoft_iron_coverage = "), std::string::npos);
  EXPECT_NE(text.find("\nuse_kernel_mount_matrix = true\nmag_mount_matrix = 1 0 0 0 1 0 0 0 1\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\nmode = rls\n"), std::string::npos);
  EXPECT_NE(text.find("\nstate = calibrated\n"), std::string::npos);
  EXPECT_NE(text.find("\nsaved_utc = 2026-12-11T14:40:00Z"), std::string::npos) << text;

  PersistedCalibration parsed;
  StateFileProblem problem;
  std::string error;
  ASSERT_TRUE(ParseStateFile(text, &parsed, &problem, &error)) << error;
  EXPECT_EQ(parsed.sensor, SimIdentity());
  EXPECT_EQ(parsed.saved_unix_s, 1797000000.5);
  const CalibrationSnapshot& s = parsed.snapshot;
  EXPECT_EQ(s.mode, snapshot_.mode);
  EXPECT_EQ(s.offset_uT, snapshot_.offset_uT) << "bit-exact doubles";
  EXPECT_EQ(s.field_uT, snapshot_.field_uT);
  EXPECT_EQ(s.soft_iron_correction, snapshot_.soft_iron_correction);
  EXPECT_EQ(s.covariance, snapshot_.covariance);
  EXPECT_EQ(s.residual_rms_uT, snapshot_.residual_rms_uT);
  EXPECT_EQ(s.confidence, snapshot_.confidence);
  EXPECT_EQ(s.state, snapshot_.state);
  EXPECT_EQ(s.accepted_samples, snapshot_.accepted_samples);
  EXPECT_EQ(s.rejected_samples, snapshot_.rejected_samples);
  EXPECT_EQ(FormatStateFile(parsed), text);
}

TEST_F(PersistenceTest, SaveThenLoadRestoresTheCalibrator) {
  std::string error;
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), snapshot_, &error)) << error;
  EXPECT_FALSE(Exists(path_ + ".tmp")) << "no temp file left behind";
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  const LoadResult result = LoadCalibrationState(path_, SimIdentity(), calibrator.get());
  ASSERT_EQ(result.outcome, LoadOutcome::kRestored) << result.message;
  EXPECT_TRUE(calibrator->estimate().offset_uT.isApprox(snapshot_.offset_uT, 1e-12));
  EXPECT_EQ(calibrator->estimate().state, snapshot_.state);
  EXPECT_TRUE(Exists(path_)) << "a good file stays in place";
}

TEST_F(PersistenceTest, MissingFileIsAFreshStartNotAWarning) {
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  const LoadResult result = LoadCalibrationState(path_, SimIdentity(), calibrator.get());
  EXPECT_EQ(result.outcome, LoadOutcome::kNoFile);
  EXPECT_FALSE(Exists(path_ + ".bad"));
}

TEST_F(PersistenceTest, SaveReplacesTheOldFileAtomically) {
  std::string error;
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), snapshot_, &error)) << error;
  CalibrationSnapshot moved = snapshot_;
  moved.offset_uT.x() += 3.0;
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), moved, &error)) << error;
  PersistedCalibration parsed;
  StateFileProblem problem;
  ASSERT_TRUE(ParseStateFile(ReadFile(path_), &parsed, &problem, &error)) << error;
  EXPECT_EQ(parsed.snapshot.offset_uT, moved.offset_uT);
}

TEST_F(PersistenceTest, SaveIntoMissingDirectoryFailsWithClearError) {
  std::string error;
  EXPECT_FALSE(SaveCalibrationState(dir_ + "/nope/x.state", SimIdentity(), snapshot_, &error));
  EXPECT_NE(error.find(dir_ + "/nope/x.state.tmp"), std::string::npos) << error;
  EXPECT_NE(error.find("No such file"), std::string::npos) << error;
}

TEST_F(PersistenceTest, EveryTornLengthIsDetected) {
  const std::string text = GoodFile();
  for (std::size_t length = 0; length < text.size(); ++length) {
    PersistedCalibration parsed;
    StateFileProblem problem;
    std::string error;
    EXPECT_FALSE(ParseStateFile(text.substr(0, length), &parsed, &problem, &error))
        << "a file torn at byte " << length << " was accepted";
    EXPECT_EQ(problem, StateFileProblem::kCorrupt) << length;
  }
}

TEST_F(PersistenceTest, EveryFlippedByteIsDetected) {
  const std::string text = GoodFile();
  for (std::size_t i = 0; i < text.size(); ++i) {
    std::string bad = text;
    bad[i] = static_cast<char>(bad[i] ^ 0x04);
    PersistedCalibration parsed;
    StateFileProblem problem;
    std::string error;
    EXPECT_FALSE(ParseStateFile(bad, &parsed, &problem, &error)) << "flip at " << i;
  }
}

TEST_F(PersistenceTest, TornFileIsQuarantined) {
  const std::string text = GoodFile();
  ExpectQuarantined(text.substr(0, text.size() / 2), StateFileProblem::kCorrupt, "truncated");
}

TEST_F(PersistenceTest, EmptyFileIsQuarantined) {
  ExpectQuarantined("", StateFileProblem::kCorrupt, "empty");
}

TEST_F(PersistenceTest, GarbageIsQuarantined) {
  ExpectQuarantined("\x7f" "ELF\x02\x01\x01 binary junk\n", StateFileProblem::kCorrupt,
                    "format_version");
}

TEST_F(PersistenceTest, EditedValueFailsTheChecksum) {
  std::string text = GoodFile();
  text = Replace(text, "accepted_samples = ", "accepted_samples = 9");
  ExpectQuarantined(text, StateFileProblem::kCorrupt, "checksum mismatch");
}

TEST_F(PersistenceTest, MissingChecksumLineIsQuarantined) {
  std::string text = GoodFile();
  text = text.substr(0, text.rfind("crc32 = "));
  ExpectQuarantined(text, StateFileProblem::kCorrupt, "crc32 line is missing");
}

TEST_F(PersistenceTest, NonFiniteValueIsQuarantinedEvenWithAGoodChecksum) {
  const std::string text = GoodFile();
  const auto begin = text.find("field_uT = ");
  const auto end = text.find('\n', begin);
  std::string bad = text.substr(0, begin) + "field_uT = nan" + text.substr(end);
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kCorrupt, "field_uT");
}

TEST_F(PersistenceTest, UnknownKeyIsQuarantined) {
  std::string bad = Replace(GoodFile(), "mode = rls\n", "mode = rls\ncolour = blue\n");
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kCorrupt, "unknown key \"colour\"");
}

TEST_F(PersistenceTest, MissingKeyIsQuarantined) {
  std::string bad = Replace(GoodFile(), "mode = rls\n", "");
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kCorrupt, "missing key \"mode\"");
}

TEST_F(PersistenceTest, DuplicateKeyIsQuarantined) {
  std::string bad = Replace(GoodFile(), "mode = rls\n", "mode = rls\nmode = rls\n");
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kCorrupt, "duplicate key");
}

TEST_F(PersistenceTest, FutureVersionIsQuarantined) {
  // A newer format may change anything, even the checksum: the version
  // decides first.
  std::string bad = Replace(GoodFile(), "format_version = 3\n", "format_version = 4\n");
  ExpectQuarantined(bad, StateFileProblem::kFutureVersion, "newer than this compassd");
}

// save_sequence (format version 2): written, parsed, carried by the save.
TEST_F(PersistenceTest, SaveSequenceRoundTrips) {
  std::string error;
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), snapshot_, &error, 41)) << error;
  const std::string text = ReadFile(path_);
  EXPECT_NE(text.find("\nsave_sequence = 41\n"), std::string::npos) << text;
  PersistedCalibration parsed;
  StateFileProblem problem;
  ASSERT_TRUE(ParseStateFile(text, &parsed, &problem, &error)) << error;
  EXPECT_EQ(parsed.format_version, kStateFormatVersion);
  EXPECT_EQ(parsed.save_sequence, 41u);
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  const LoadResult result = LoadCalibrationState(path_, SimIdentity(), calibrator.get());
  ASSERT_EQ(result.outcome, LoadOutcome::kRestored) << result.message;
  EXPECT_EQ(result.state.save_sequence, 41u);
}

// A file written by a version-1 compassd (no save_sequence line) still
// restores, as sequence 0; the same layout claiming version 2 does not.
TEST_F(PersistenceTest, VersionOneFileStillRestores) {
  PersistedCalibration old;
  old.format_version = 1;
  old.sensor = SimIdentity();
  old.snapshot = snapshot_;
  old.saved_unix_s = 1797000000.5;
  old.save_sequence = 7;  // not written in version 1
  const std::string v1 = FormatStateFile(old);
  ASSERT_EQ(v1.find("save_sequence"), std::string::npos) << v1;
  ASSERT_NE(v1.find("\nformat_version = 1\n"), std::string::npos);
  WriteFile(path_, v1);
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  const LoadResult result = LoadCalibrationState(path_, SimIdentity(), calibrator.get());
  ASSERT_EQ(result.outcome, LoadOutcome::kRestored) << result.message;
  EXPECT_EQ(result.state.format_version, 1);
  EXPECT_EQ(result.state.save_sequence, 0u);
  EXPECT_TRUE(calibrator->estimate().offset_uT.isApprox(snapshot_.offset_uT, 1e-12));

  const std::string mislabelled =
      Rechecksum(Replace(v1, "format_version = 1\n", "format_version = 2\n"));
  ExpectQuarantined(mislabelled, StateFileProblem::kCorrupt, "missing key");
  const std::string mislabelled3 =
      Rechecksum(Replace(v1, "format_version = 1\n", "format_version = 3\n"));
  ExpectQuarantined(mislabelled3, StateFileProblem::kCorrupt, "missing key");
  const std::string v1_with_sequence = Rechecksum(
      Replace(v1, "mode = rls\n", "save_sequence = 3\nmode = rls\n"));
  ExpectQuarantined(v1_with_sequence, StateFileProblem::kCorrupt, "save_sequence");
}

// A file written before the soft-iron stage (version 1: no
// soft_iron_coverage, W = I) restores, as hard iron only, into a calibrator
// with the stage on; a version-2 file with a learnt W round-trips it.
TEST_F(PersistenceTest, VersionOneFileRestoresAsHardIronOnly) {
  PersistedCalibration old;
  old.format_version = 1;
  old.sensor = SimIdentity();
  old.snapshot = snapshot_;
  old.saved_unix_s = 1797000000.5;
  const std::string text = FormatStateFile(old);
  ASSERT_EQ(text.find("soft_iron_coverage"), std::string::npos);
  PersistedCalibration parsed;
  StateFileProblem problem;
  std::string error;
  ASSERT_TRUE(ParseStateFile(text, &parsed, &problem, &error)) << error;
  EXPECT_EQ(parsed.format_version, 1);
  CalibratorOptions options;
  options.soft_iron.enabled = true;
  auto calibrator = MakeCalibrator(options);
  ASSERT_TRUE(calibrator->Restore(parsed.snapshot, &error)) << error;
  EXPECT_TRUE(calibrator->estimate().soft_iron_correction.isIdentity(0.0));
  EXPECT_FALSE(calibrator->estimate().soft_iron_adopted);
  EXPECT_LT((calibrator->estimate().offset_uT - snapshot_.offset_uT).norm(), 1e-9);
  // A version-2 key in a version-1 file is corrupt, not silently accepted.
  std::string bad = Replace(text, "rejected_samples = ", "soft_iron_coverage = 0.5\nrejected_samples = ");
  EXPECT_FALSE(ParseStateFile(bad, &parsed, &problem, &error));
}

TEST_F(PersistenceTest, LearntSoftIronRoundTrips) {
  CalibratorOptions options;
  options.soft_iron.enabled = true;
  auto calibrator = MakeCalibrator(options);
  CalibrationSnapshot with_w = snapshot_;
  Eigen::Matrix3d w;
  w << 1.04, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.0;
  with_w.soft_iron_correction = w / std::cbrt(w.determinant());
  with_w.soft_iron_coverage = 0.4375;
  std::string error;
  ASSERT_TRUE(calibrator->Restore(with_w, &error)) << error;
  PersistedCalibration state;
  state.sensor = SimIdentity();
  state.snapshot = calibrator->Snapshot();
  const std::string text = FormatStateFile(state);
  PersistedCalibration parsed;
  StateFileProblem problem;
  ASSERT_TRUE(ParseStateFile(text, &parsed, &problem, &error)) << error;
  EXPECT_EQ(parsed.snapshot.soft_iron_correction, state.snapshot.soft_iron_correction);
  auto again = MakeCalibrator(options);
  ASSERT_TRUE(again->Restore(parsed.snapshot, &error)) << error;
  EXPECT_LT((again->estimate().soft_iron_correction - with_w.soft_iron_correction).norm(), 1e-12);
  EXPECT_LT((again->estimate().offset_uT - snapshot_.offset_uT).norm(), 1e-9);
  EXPECT_TRUE(again->estimate().soft_iron_adopted);
  // Not SPD / det != 1: refused with a message.
  CalibrationSnapshot bad = with_w;
  bad.soft_iron_correction = 2.0 * with_w.soft_iron_correction;
  EXPECT_FALSE(again->Restore(bad, &error));
  EXPECT_NE(error.find("determinant 1"), std::string::npos) << error;
}

// A learnt W saved with [calibration.soft_iron] on and loaded with it off
// (the bare RLS or buffered calibrator): restored as hard iron, the offset
// kept and W dropped with a warning; loaded with the stage on, W restored.
TEST_F(PersistenceTest, SavedSoftIronLoadedWithTheStageOffRestoresAsHardIron) {
  Eigen::Matrix3d w;
  w << 1.04, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.0;
  for (CalibratorMode mode : {CalibratorMode::kRls, CalibratorMode::kBuffered}) {
    CalibratorOptions on;
    on.mode = mode;
    on.soft_iron.enabled = true;
    CalibrationSnapshot with_w = snapshot_;
    with_w.mode = mode;
    with_w.soft_iron_correction = w / std::cbrt(w.determinant());
    auto learnt = MakeCalibrator(on);
    std::string error;
    ASSERT_TRUE(learnt->Restore(with_w, &error)) << error;
    PersistedCalibration state;
    state.sensor = SimIdentity();
    state.snapshot = learnt->Snapshot();
    ASSERT_FALSE(state.snapshot.soft_iron_correction.isIdentity(1e-12));
    WriteFile(path_, FormatStateFile(state));

    CalibratorOptions off = on;
    off.soft_iron.enabled = false;
    auto sphere = MakeCalibrator(off);
    const LoadResult result = LoadCalibrationState(path_, SimIdentity(), sphere.get());
    ASSERT_EQ(result.outcome, LoadOutcome::kRestored) << result.message;
    EXPECT_TRUE(Exists(path_)) << "not quarantined";
    EXPECT_NE(result.warning.find("soft-iron correction"), std::string::npos) << result.warning;
    EXPECT_NE(result.warning.find(path_), std::string::npos) << result.warning;
    EXPECT_LT((sphere->estimate().offset_uT - state.snapshot.offset_uT).norm(), 1e-9)
        << "the offset is kept";
    EXPECT_TRUE(sphere->estimate().soft_iron_correction.isIdentity(0.0));

    auto stage = MakeCalibrator(on);
    const LoadResult again = LoadCalibrationState(path_, SimIdentity(), stage.get());
    ASSERT_EQ(again.outcome, LoadOutcome::kRestored) << again.message;
    EXPECT_TRUE(again.warning.empty()) << again.warning;
    EXPECT_LT((stage->estimate().soft_iron_correction - state.snapshot.soft_iron_correction).norm(),
              1e-12);
    EXPECT_LT((stage->estimate().offset_uT - state.snapshot.offset_uT).norm(), 1e-9);
    EXPECT_TRUE(stage->estimate().soft_iron_adopted);
  }
  // A saved W that is not a valid correction is still refused (quarantined).
  CalibrationSnapshot bad = snapshot_;
  bad.soft_iron_correction = 2.0 * Eigen::Matrix3d::Identity();
  std::string error;
  EXPECT_FALSE(MakeCalibrator(CalibratorOptions{})->Restore(bad, &error));
  EXPECT_NE(error.find("determinant 1"), std::string::npos) << error;
}

TEST_F(PersistenceTest, ForeignSensorIsQuarantined) {
  std::string bad = Replace(GoodFile(), "mag_chip = sim\n", "mag_chip = hmc5883l\n");
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kForeignSensor, "different sensor");
}

TEST_F(PersistenceTest, OtherModeIsQuarantined) {
  std::string bad = Replace(GoodFile(), "mode = rls\n", "mode = buffered\n");
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kRejected, "buffered calibrator");
}

TEST_F(PersistenceTest, SnapshotTheCalibratorRefusesIsQuarantined) {
  // Parses and checks out, but the field is outside the plausible range.
  const std::string text = GoodFile();
  const auto begin = text.find("field_uT = ");
  const auto end = text.find('\n', begin);
  std::string bad = text.substr(0, begin) + "field_uT = 500" + text.substr(end);
  ExpectQuarantined(Rechecksum(bad), StateFileProblem::kRejected, "calibrator rejected it");
}

TEST_F(PersistenceTest, BadFileAfterQuarantineIsReplacedOnNextSave) {
  WriteFile(path_, "junk\n");
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  ASSERT_EQ(LoadCalibrationState(path_, SimIdentity(), calibrator.get()).outcome,
            LoadOutcome::kQuarantined);
  std::string error;
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), snapshot_, &error)) << error;
  auto again = MakeCalibrator(CalibratorOptions{});
  EXPECT_EQ(LoadCalibrationState(path_, SimIdentity(), again.get()).outcome,
            LoadOutcome::kRestored);
  EXPECT_TRUE(Exists(path_ + ".bad"));
}

// ---- format version 3: the mount (issue 10) -------------------------------

SensorMount RotatedMount() {
  SensorMount mount;
  mount.mag_mount_matrix << 0, 1, 0, -1, 0, 0, 0, 0, 1;  // 90° about z
  return mount;
}

CalibrationSnapshot WithLearntW(const CalibrationSnapshot& snapshot) {
  CalibrationSnapshot with_w = snapshot;
  Eigen::Matrix3d w;
  w << 1.04, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.0;
  with_w.soft_iron_correction = w / std::cbrt(w.determinant());
  with_w.soft_iron_coverage = 0.4375;
  return with_w;
}

CalibratorOptions StageOn() {
  CalibratorOptions options;
  options.soft_iron.enabled = true;
  return options;
}

// A file written by today's version 2 (no mount lines; a W, here a learnt
// one) still restores, W and all, under any mount; the same layout labelled
// version 3 is corrupt (missing keys), and version-3 keys in a version-2
// file too.
TEST_F(PersistenceTest, VersionTwoFileStillRestoresWithItsSoftIron) {
  auto source = MakeCalibrator(StageOn());
  std::string error;
  ASSERT_TRUE(source->Restore(WithLearntW(snapshot_), &error)) << error;
  PersistedCalibration v2;
  v2.format_version = 2;
  v2.sensor = SimIdentity();
  v2.save_sequence = 12;
  v2.snapshot = source->Snapshot();
  v2.saved_unix_s = 1797000000.5;
  const std::string text = FormatStateFile(v2);
  ASSERT_NE(text.find("\nformat_version = 2\n"), std::string::npos);
  ASSERT_EQ(text.find("mount"), std::string::npos) << text;
  WriteFile(path_, text);
  auto calibrator = MakeCalibrator(StageOn());
  const LoadResult result =
      LoadCalibrationState(path_, SimIdentity(), calibrator.get(), RotatedMount());
  ASSERT_EQ(result.outcome, LoadOutcome::kRestored) << result.message;
  EXPECT_EQ(result.state.format_version, 2);
  EXPECT_FALSE(result.state.has_mount);
  EXPECT_EQ(result.state.save_sequence, 12u);
  EXPECT_LT((calibrator->estimate().soft_iron_correction - v2.snapshot.soft_iron_correction).norm(),
            1e-12);
  EXPECT_LT((calibrator->estimate().offset_uT - snapshot_.offset_uT).norm(), 1e-9);
  EXPECT_EQ(SoftIronStatusOf(*calibrator).source, SoftIronSource::kLearnt);

  ExpectQuarantined(Rechecksum(Replace(text, "format_version = 2\n", "format_version = 3\n")),
                    StateFileProblem::kCorrupt, "missing key");
  ExpectQuarantined(Rechecksum(Replace(text, "crc32 = ", "mag_mount_matrix = 1 0 0 0 1 0 0 0 1\ncrc32 = ")),
                    StateFileProblem::kCorrupt, "unknown key \"mag_mount_matrix\"");
}

// A learnt W saved by the daemon comes back bit-exact with its offset and
// mount, through the file, into a fresh stage: the published status says
// "learnt", with the saved W.
TEST_F(PersistenceTest, LearntSoftIronRoundTripsThroughTheFileWithItsMount) {
  auto source = MakeCalibrator(StageOn());
  std::string error;
  ASSERT_TRUE(source->Restore(WithLearntW(snapshot_), &error)) << error;
  const CalibrationSnapshot saved = source->Snapshot();
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), saved, &error, 5, RotatedMount()))
      << error;
  const std::string text = ReadFile(path_);
  EXPECT_NE(text.find("\nmag_mount_matrix = 0 1 0 -1 0 0 0 0 1\n"), std::string::npos) << text;
  auto calibrator = MakeCalibrator(StageOn());
  const LoadResult result =
      LoadCalibrationState(path_, SimIdentity(), calibrator.get(), RotatedMount());
  ASSERT_EQ(result.outcome, LoadOutcome::kRestored) << result.message;
  EXPECT_TRUE(result.state.has_mount);
  EXPECT_TRUE(result.state.mount.SameAs(RotatedMount()));
  EXPECT_EQ(result.state.snapshot.soft_iron_correction, saved.soft_iron_correction)
      << "bit-exact through the file";
  EXPECT_EQ(result.state.snapshot.offset_uT, saved.offset_uT);
  const SoftIronStatus status = SoftIronStatusOf(*calibrator);
  EXPECT_EQ(status.source, SoftIronSource::kLearnt);
  EXPECT_LT((status.correction - saved.soft_iron_correction).norm(), 1e-12);
  EXPECT_NEAR(status.deviation, SoftIronDeviation(saved.soft_iron_correction), 1e-12);
  EXPECT_GT(status.deviation, 0.01);
  EXPECT_LT((calibrator->Snapshot().offset_uT - saved.offset_uT).norm(), 1e-9);
}

// The offset and W are device-frame quantities: a file saved under another
// [frames] mount (matrix or use_kernel_mount_matrix) is not applied, like a
// file of another sensor: renamed aside, fresh start, the message names
// both mounts.
TEST_F(PersistenceTest, SoftIronAndOffsetBelongToTheMount) {
  std::string error;
  const CalibrationSnapshot saved = [&] {
    auto source = MakeCalibrator(StageOn());
    EXPECT_TRUE(source->Restore(WithLearntW(snapshot_), &error)) << error;
    return source->Snapshot();
  }();
  for (int variant = 0; variant < 2; ++variant) {
    SensorMount running = RotatedMount();
    if (variant == 1) running.use_kernel_mount_matrix = false;
    SensorMount saved_mount = RotatedMount();
    if (variant == 0) saved_mount.mag_mount_matrix.setIdentity();
    ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), saved, &error, 1, saved_mount))
        << error;
    const std::string contents = ReadFile(path_);
    auto calibrator = MakeCalibrator(StageOn());
    const LoadResult result = LoadCalibrationState(path_, SimIdentity(), calibrator.get(), running);
    EXPECT_EQ(result.outcome, LoadOutcome::kQuarantined) << result.message;
    EXPECT_EQ(result.problem, StateFileProblem::kForeignSensor);
    EXPECT_NE(result.message.find("another mount"), std::string::npos) << result.message;
    EXPECT_NE(result.message.find("[frames] now has"), std::string::npos) << result.message;
    EXPECT_EQ(ReadFile(path_ + ".bad"), contents);
    EXPECT_TRUE(calibrator->estimate().soft_iron_correction.isIdentity(0.0)) << "W not applied";
    EXPECT_EQ(calibrator->estimate().state, CalibrationState::kUncalibrated);
    ::unlink((path_ + ".bad").c_str());
  }
  // The same mount: restored.
  ASSERT_TRUE(SaveCalibrationState(path_, SimIdentity(), saved, &error, 1, RotatedMount()));
  auto calibrator = MakeCalibrator(StageOn());
  EXPECT_EQ(LoadCalibrationState(path_, SimIdentity(), calibrator.get(), RotatedMount()).outcome,
            LoadOutcome::kRestored);
  // And the sensor identity still counts for a file with a W.
  EXPECT_EQ(LoadCalibrationState(path_, SensorIdentity{"iio", "/sys/bus/iio/devices/iio:device0",
                                                       "hmc5883l", "sim", "sim"},
                                 MakeCalibrator(StageOn()).get(), RotatedMount())
                .problem,
            StateFileProblem::kForeignSensor);
}

// A bad mount line is corrupt, not a silent identity.
TEST_F(PersistenceTest, BadMountLinesAreCorrupt) {
  const std::string text = GoodFile();
  ExpectQuarantined(Rechecksum(Replace(text, "mag_mount_matrix = 1 0 0 0 1 0 0 0 1",
                                       "mag_mount_matrix = 1 0 0 0 1 0 0 0 0")),
                    StateFileProblem::kCorrupt, "mag_mount_matrix");
  ExpectQuarantined(Rechecksum(Replace(text, "mag_mount_matrix = 1 0 0 0 1 0 0 0 1",
                                       "mag_mount_matrix = 1 0 0 0 1 0 0 0")),
                    StateFileProblem::kCorrupt, "mag_mount_matrix");
  ExpectQuarantined(Rechecksum(Replace(text, "use_kernel_mount_matrix = true",
                                       "use_kernel_mount_matrix = yes")),
                    StateFileProblem::kCorrupt, "use_kernel_mount_matrix");
}

// A new W is saved like a moved offset (SavePolicy::kMinSoftIronChange).
TEST(SavePolicyTest, ANewSoftIronCorrectionIsSaved) {
  SavePolicy policy(/*min_offset_change_uT=*/0.5, /*save_interval_s=*/60.0);
  CalibrationSnapshot s;
  s.accepted_samples = 100;
  s.state = CalibrationState::kCalibrated;
  policy.MarkSaved(s, 0.0);
  CalibrationSnapshot w = s;
  w.soft_iron_correction(0, 1) = w.soft_iron_correction(1, 0) = 0.01;
  EXPECT_FALSE(policy.ShouldSave(w, 30.0)) << "the interval still holds";
  EXPECT_TRUE(policy.ShouldSave(w, 61.0));
  EXPECT_TRUE(policy.Differs(w));
  CalibrationSnapshot tiny = s;
  tiny.soft_iron_correction(0, 0) += 1e-4;
  EXPECT_FALSE(policy.ShouldSave(tiny, 61.0)) << "below kMinSoftIronChange";
  EXPECT_TRUE(policy.Differs(tiny)) << "but the shutdown save writes it";
}

TEST(SavePolicyTest, MeaningfulChangeAndInterval) {
  SavePolicy policy(/*min_offset_change_uT=*/0.5, /*save_interval_s=*/60.0);
  CalibrationSnapshot s;
  EXPECT_FALSE(policy.ShouldSave(s, 0.0)) << "nothing learned yet: nothing to save";
  s.accepted_samples = 10;
  EXPECT_TRUE(policy.ShouldSave(s, 0.0));
  policy.MarkSaved(s, 0.0);
  CalibrationSnapshot moved = s;
  moved.offset_uT.x() = 0.4;
  EXPECT_FALSE(policy.ShouldSave(moved, 100.0)) << "below min_offset_change_uT";
  EXPECT_TRUE(policy.Differs(moved)) << "but saved at shutdown";
  moved.offset_uT.x() = 0.6;
  EXPECT_FALSE(policy.ShouldSave(moved, 30.0)) << "not before save_interval_s (flash wear)";
  EXPECT_TRUE(policy.ShouldSave(moved, 61.0));
  CalibrationSnapshot state_change = s;
  state_change.state = CalibrationState::kCalibrated;
  EXPECT_TRUE(policy.ShouldSave(state_change, 61.0)) << "a state change is meaningful";
  EXPECT_FALSE(policy.Differs(s));
}

TEST(StateDirectoryTest, EnvironmentThenConfigThenDefault) {
  ::unsetenv("STATE_DIRECTORY");
  EXPECT_EQ(ResolveStateDirectory(""), "/var/lib/compassd");
  EXPECT_EQ(ResolveStateDirectory("/data/compass"), "/data/compass");
  ::setenv("STATE_DIRECTORY", "/var/lib/compassd-x:/var/lib/other", 1);
  EXPECT_EQ(ResolveStateDirectory("/data/compass"), "/var/lib/compassd-x");
  ::unsetenv("STATE_DIRECTORY");
}

}  // namespace
}  // namespace compassd
