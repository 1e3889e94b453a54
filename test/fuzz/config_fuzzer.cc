// libFuzzer harness: the TOML config loader (config/config_loader.h) on
// arbitrary text, with the invariants of test/config/config_invariants.h
// (those of the retired mutation test config_loader_fuzz_test): no crash,
// no UB, no exception escapes; a rejection is one "t.toml:LINE[:COL]: text"
// per error line, within the document, and leaves the passed-in config
// untouched; an accepted document's options pass their Validate(), hold no
// NaN or infinity, and the effective config (FormatConfig) parses back to
// the same configuration.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "../config/config_invariants.h"
#include "fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  compassd::DaemonConfig config;
  bool ok = false;
  const std::string broken = compassd::config_invariants::CheckParsedDocument(text, &ok, &config);
  FUZZ_CHECK(broken.empty(), broken.c_str());
  if (ok) {
    compassd::DaemonConfig again;
    std::string error;
    FUZZ_CHECK(compassd::ParseConfigString(compassd::FormatConfig(config), "e.toml", &again, &error),
               error.c_str());
    FUZZ_CHECK(compassd::ChangedKeys(config, again).empty(), "FormatConfig round trip");
  }
  return 0;
}
