// libFuzzer harness: the calibration state file parser
// (daemon/persistence.h: ParseStateFile) on arbitrary bytes. Invariants: no
// crash, no UB; a rejection is kCorrupt or kFutureVersion with a message;
// an accepted file formats (FormatStateFile) to a file that parses back to
// the same snapshot text.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "daemon/persistence.h"
#include "fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  compassd::PersistedCalibration state;
  compassd::StateFileProblem problem = compassd::StateFileProblem::kNone;
  std::string error;
  if (!compassd::ParseStateFile(text, &state, &problem, &error)) {
    FUZZ_CHECK(problem == compassd::StateFileProblem::kCorrupt ||
                   problem == compassd::StateFileProblem::kFutureVersion,
               "rejections are corrupt or future-version");
    FUZZ_CHECK(!error.empty(), "a rejection explains itself");
    return 0;
  }
  const std::string formatted = compassd::FormatStateFile(state);
  compassd::PersistedCalibration again;
  FUZZ_CHECK(compassd::ParseStateFile(formatted, &again, &problem, &error), error.c_str());
  FUZZ_CHECK(compassd::FormatStateFile(again) == formatted, "FormatStateFile round trip");
  return 0;
}
