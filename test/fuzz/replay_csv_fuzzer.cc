// libFuzzer harness: the replay CSV reader (io/replay_reader.h), streaming
// and whole-file. Invariants (those of the retired mutation test
// test/io/replay_reader_fuzz_test.cc):
//   * no crash, no UB, no exception;
//   * Open() fails only with "t.csv:1:COL: text" (COL a column of line 1);
//   * after a successful Open(), Next() never returns kError on an in-memory
//     stream, the line number grows with every call, and it ends (kEnd)
//     after at most one call per line;
//   * kBadRow: the error is "t.csv:LINE:COL: text" with LINE the reader's
//     line_number() and COL a column of that line of the input;
//   * kRow: row.line_number = line_number(), every required cell a plain
//     decimal number (one optional sign: "+-5" is not -5), every required
//     value finite, every truth value NaN (empty) or finite, time_s strictly
//     after the previous accepted row's, utime = llround(time_s · 1e6);
//   * ReadReplayStream on the same bytes succeeds exactly when streaming saw
//     no bad row, with the same rows (line numbers and times), and otherwise
//     returns the first error.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.h"
#include "io/replay_reader.h"

namespace {

bool FiniteOrNan(double value) { return std::isnan(value) || std::isfinite(value); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using compassd::fuzz::CheckLocation;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::vector<std::string_view> lines = compassd::fuzz::Lines(text);
  std::istringstream in(text);
  compassd::ReplayReader reader(in, "t.csv");
  std::string error;
  std::string first_error;
  std::vector<compassd::ReplayRow> rows;
  if (!reader.Open(&error)) {
    FUZZ_CHECK(CheckLocation(error, "t.csv", 1, lines).empty(), "Open errors are at line 1:COL");
    first_error = error;
  } else {
    FUZZ_CHECK(reader.line_number() == 1, "the header is line 1");
    int64_t previous_line = reader.line_number();
    double last_time_s = -INFINITY;
    for (size_t calls = 0;; ++calls) {
      FUZZ_CHECK(calls <= lines.size() + 1, "Next() ends");
      compassd::ReplayRow row;
      error.clear();
      const auto status = reader.Next(&row, &error);
      if (status == compassd::ReplayReader::Status::kEnd) break;
      FUZZ_CHECK(status != compassd::ReplayReader::Status::kError, "no kError in memory");
      FUZZ_CHECK(reader.line_number() > previous_line, "the line number grows");
      previous_line = reader.line_number();
      if (status == compassd::ReplayReader::Status::kBadRow) {
        FUZZ_CHECK(CheckLocation(error, "t.csv", reader.line_number(), lines).empty(),
                   "bad rows are named at their line and column");
        if (first_error.empty()) first_error = error;
        continue;
      }
      FUZZ_CHECK(row.line_number == reader.line_number(), "row.line_number");
      for (const char* column : {"time_s", "mag_x_uT", "mag_y_uT", "mag_z_uT", "accel_x_mps2",
                                 "accel_y_mps2", "accel_z_mps2"}) {
        FUZZ_CHECK(compassd::fuzz::IsPlainDecimal(reader.Field(reader.ColumnIndex(column)), false),
                   "a required cell accepted as a number is a plain decimal number");
      }
      FUZZ_CHECK(std::isfinite(row.time_s) && row.time_s > last_time_s, "time strictly increases");
      last_time_s = row.time_s;
      FUZZ_CHECK(row.sample.mag_device_uT.allFinite() && row.sample.accel_device_mps2.allFinite(),
                 "finite samples");
      FUZZ_CHECK(FiniteOrNan(row.truth.heading_deg) && FiniteOrNan(row.truth.y_up) &&
                     FiniteOrNan(row.truth.still) && FiniteOrNan(row.truth.disturbed) &&
                     FiniteOrNan(row.truth.offset_uT.x()) && FiniteOrNan(row.truth.offset_uT.y()) &&
                     FiniteOrNan(row.truth.offset_uT.z()),
                 "truth values are NaN (empty) or finite");
      FUZZ_CHECK(row.sample.utime == std::llround(row.time_s * 1e6), "utime = llround(time_s 1e6)");
      rows.push_back(row);
    }
  }
  std::istringstream again(text);
  compassd::ReplayRecording recording;
  std::string whole_error;
  const bool whole_ok = compassd::ReadReplayStream(again, "t.csv", &recording, &whole_error);
  FUZZ_CHECK(whole_ok == first_error.empty(), "whole-file read agrees with streaming");
  if (whole_ok) {
    FUZZ_CHECK(recording.rows.size() == rows.size(), "same rows");
    FUZZ_CHECK(recording.extra_values.size() == rows.size(), "one extra-values row per row");
    for (size_t i = 0; i < rows.size(); ++i) {
      FUZZ_CHECK(recording.rows[i].line_number == rows[i].line_number &&
                     recording.rows[i].time_s == rows[i].time_s,
                 "the same rows");
    }
  } else {
    FUZZ_CHECK(whole_error == first_error, "the whole-file read returns the first error");
  }
  return 0;
}
