// libFuzzer harness: the replay CSV reader (io/replay_reader.h), streaming
// and whole-file. Invariants: no crash, no UB; an in-memory stream never
// gives kError after a successful Open(); Next() ends within one call per
// line; every accepted row has finite required values and a time strictly
// after the previous row's; ReadReplayStream succeeds exactly when
// streaming saw no bad row, with as many rows.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_check.h"
#include "io/replay_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  compassd::ReplayReader reader(in, "t.csv");
  std::string error;
  if (!reader.Open(&error)) {
    FUZZ_CHECK(error.rfind("t.csv:1:", 0) == 0, "Open errors name line 1");
    return 0;
  }
  size_t lines = 1;
  for (const char ch : text) lines += ch == '\n';
  size_t rows = 0, bad = 0, calls = 0;
  double last_time_s = -INFINITY;
  for (;;) {
    compassd::ReplayRow row;
    const auto status = reader.Next(&row, &error);
    FUZZ_CHECK(++calls <= lines + 1, "Next() ends");
    if (status == compassd::ReplayReader::Status::kEnd) break;
    FUZZ_CHECK(status != compassd::ReplayReader::Status::kError, "no kError in memory");
    if (status == compassd::ReplayReader::Status::kBadRow) {
      FUZZ_CHECK(error.rfind("t.csv:", 0) == 0, "bad rows name the file");
      ++bad;
      continue;
    }
    ++rows;
    FUZZ_CHECK(std::isfinite(row.time_s) && row.time_s > last_time_s, "time strictly increases");
    last_time_s = row.time_s;
    for (int i = 0; i < 3; ++i) {
      FUZZ_CHECK(std::isfinite(row.sample.mag_device_uT[i]), "finite magnetometer");
      FUZZ_CHECK(std::isfinite(row.sample.accel_device_mps2[i]), "finite accelerometer");
    }
  }
  std::istringstream again(text);
  compassd::ReplayRecording recording;
  std::string whole_error;
  const bool whole_ok = compassd::ReadReplayStream(again, "t.csv", &recording, &whole_error);
  FUZZ_CHECK(whole_ok == (bad == 0), "whole-file read agrees with streaming");
  if (whole_ok) FUZZ_CHECK(recording.rows.size() == rows, "same rows");
  return 0;
}
