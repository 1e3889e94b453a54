// libFuzzer harness: the TOML config loader (config/config_loader.h) on
// arbitrary text. Invariants: no crash, no UB, no exception escapes; a
// rejection has a message starting "t.toml"; an accepted document formats
// (FormatConfig) to a document that parses back to the same configuration
// (no key changes).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "config/config_loader.h"
#include "fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  compassd::DaemonConfig config;
  std::string error;
  if (!compassd::ParseConfigString(text, "t.toml", &config, &error)) {
    FUZZ_CHECK(error.rfind("t.toml", 0) == 0, "an error names the file");
    return 0;
  }
  const std::string formatted = compassd::FormatConfig(config);
  compassd::DaemonConfig again;
  std::string again_error;
  FUZZ_CHECK(compassd::ParseConfigString(formatted, "effective.toml", &again, &again_error),
             again_error.c_str());
  FUZZ_CHECK(compassd::ChangedKeys(config, again).empty(), "FormatConfig round trip");
  return 0;
}
