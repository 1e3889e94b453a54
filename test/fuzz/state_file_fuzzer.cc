// libFuzzer harness: the calibration state file parser
// (daemon/persistence.h: ParseStateFile). The first input byte picks how
// the rest is used:
//   even: the bytes as a state file (mostly stopped by the crc32 line);
//   odd:  the bytes as the file's body, followed by its correct "crc32 = "
//         line (a body of a corrupt file keeps its own line in front), so
//         the fuzzer explores the parser behind the checksum.
// Invariants (those of the retired mutation test persistence_fuzz_test;
// the file-system contract of LoadCalibrationState — quarantine as
// <file>.bad, the calibrator untouched — stays in its deterministic tests,
// test/daemon/persistence_robustness_test.cc):
//   * no crash, no UB;
//   * rejected ⇒ a message, and kFutureVersion only when the (first)
//     format_version line names, in plain digits, a version above
//     kStateFormatVersion (a future file is not read further), otherwise
//     kCorrupt;
//   * accepted ⇒ problem kNone, every number of the snapshot and the save
//     time finite, 1 <= format_version <= kStateFormatVersion, the file
//     "parses completely" (no value holds a NUL byte, the counts are plain
//     digits), a calibrator either Restore()s the snapshot and then reports
//     a finite one, or refuses it with a message; FormatStateFile round trip.
#include <cinttypes>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "compassd/calibrator_options.h"
#include "daemon/crc32.h"
#include "daemon/persistence.h"
#include "fuzz_check.h"

namespace {

// The values of the `key = value` lines of text.
std::vector<std::string_view> ValuesOf(std::string_view text, std::string_view key) {
  std::vector<std::string_view> values;
  const std::string prefix = std::string(key) + " = ";
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(begin, end - begin);
    if (line.substr(0, prefix.size()) == prefix) values.push_back(line.substr(prefix.size()));
    begin = end + 1;
  }
  return values;
}

bool Digits(std::string_view value) {
  return !value.empty() && value.find_first_not_of("0123456789") == std::string_view::npos;
}

bool SnapshotFinite(const compassd::CalibrationSnapshot& s) {
  return s.offset_uT.allFinite() && std::isfinite(s.field_uT) &&
         s.soft_iron_correction.allFinite() && s.covariance.allFinite() &&
         std::isfinite(s.residual_rms_uT) && std::isfinite(s.confidence);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if ((data[0] & 1) != 0) {
    char line[32];
    std::snprintf(line, sizeof line, "crc32 = %08" PRIx32 "\n", compassd::Crc32(text));
    text += line;
  }
  compassd::PersistedCalibration state;
  compassd::StateFileProblem problem = compassd::StateFileProblem::kNone;
  std::string error;
  if (!compassd::ParseStateFile(text, &state, &problem, &error)) {
    FUZZ_CHECK(!error.empty(), "a rejection explains itself");
    const std::vector<std::string_view> versions = ValuesOf(text, "format_version");
    // (Leading zeros allowed: "00000000015" is version 15.)
    std::string_view version = versions.empty() ? std::string_view() : versions[0];
    const bool digits = Digits(version);
    while (version.size() > 1 && version[0] == '0') version.remove_prefix(1);
    const bool future = digits && version.size() < 8 &&
                        std::atoi(std::string(version).c_str()) > compassd::kStateFormatVersion;
    if (problem == compassd::StateFileProblem::kFutureVersion) {
      FUZZ_CHECK(future, "kFutureVersion only for a version above the current one");
    } else {
      FUZZ_CHECK(problem == compassd::StateFileProblem::kCorrupt, "other rejections are kCorrupt");
    }
    return 0;
  }
  FUZZ_CHECK(problem == compassd::StateFileProblem::kNone, "accepted: no problem");
  FUZZ_CHECK(SnapshotFinite(state.snapshot) && std::isfinite(state.saved_unix_s),
             "accepted: finite numbers");
  FUZZ_CHECK(state.format_version >= 1 && state.format_version <= compassd::kStateFormatVersion,
             "accepted: a known version");
  for (const char* key : {"offset_uT", "field_uT", "soft_iron_correction", "covariance",
                          "residual_rms_uT", "confidence", "saved_unix_s", "accepted_samples",
                          "rejected_samples", "format_version"}) {
    for (const std::string_view value : ValuesOf(text, key)) {
      FUZZ_CHECK(value.find('\0') == std::string_view::npos, "no value holds a NUL byte");
    }
  }
  for (const char* key : {"accepted_samples", "rejected_samples", "format_version"}) {
    for (const std::string_view value : ValuesOf(text, key)) {
      FUZZ_CHECK(Digits(value), "counts are plain digits");
    }
  }
  auto calibrator = compassd::MakeCalibrator(compassd::CalibratorOptions{});
  std::string restore_error;
  if (calibrator->Restore(state.snapshot, &restore_error)) {
    FUZZ_CHECK(SnapshotFinite(calibrator->Snapshot()), "a restored calibrator stays finite");
  } else {
    FUZZ_CHECK(!restore_error.empty(), "a refused snapshot explains itself");
  }
  const std::string formatted = compassd::FormatStateFile(state);
  compassd::PersistedCalibration again;
  FUZZ_CHECK(compassd::ParseStateFile(formatted, &again, &problem, &error), error.c_str());
  FUZZ_CHECK(compassd::FormatStateFile(again) == formatted, "FormatStateFile round trip");
  return 0;
}
