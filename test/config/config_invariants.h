// compassd — the invariants of the TOML config loader
// (config/config_loader.h) on any document, shared by libFuzzer's
// config_fuzzer (test/fuzz) and the loader's robustness tests
// (config_loader_robustness_test.cc). No gtest: each check returns "" or
// what is wrong.
//
//   * ParseConfigString returns true exactly when the error is empty;
//   * on failure: every line of the error is "NAME:LINE: ..." or
//     "NAME:LINE:COL: ..." with LINE a line of the document (1 ..
//     newlines + 1) and COL a column of that line (1 .. its length + 1), and
//     text after the location; the passed-in config is untouched (every key
//     of the schema, through FormatConfig);
//   * on success: the calibration, heading and heading-filter options pass
//     their own Validate(), no number is NaN or infinite, and the effective
//     config round-trips (FormatConfig → ParseConfigString gives the same
//     config, as config_loader.h promises).
#ifndef COMPASSD_TEST_CONFIG_CONFIG_INVARIANTS_H_
#define COMPASSD_TEST_CONFIG_CONFIG_INVARIANTS_H_

#include <algorithm>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>

#include "config/config_loader.h"

namespace compassd::config_invariants {

// A valid non-default config: a failed parse must leave exactly this.
inline DaemonConfig Sentinel() {
  DaemonConfig config;
  config.loop.rate_hz = 42.0;
  config.calibration.rls.forgetting_factor = 0.9;
  config.lcm.heading_channel = "SENTINEL";
  config.sensor.iio.buffer_length = 17;
  return config;
}

inline size_t LineCount(std::string_view text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
}

// Length of 1-based line `line` of text (without its '\n').
inline size_t LineLength(std::string_view text, size_t line) {
  size_t begin = 0;
  for (size_t i = 1; i < line; ++i) begin = text.find('\n', begin) + 1;
  const size_t end = text.find('\n', begin);
  return (end == std::string_view::npos ? text.size() : end) - begin;
}

// Reads digits at *pos; false if there are none.
inline bool ReadNumberAt(std::string_view text, size_t* pos, uint64_t* value) {
  const size_t start = *pos;
  *value = 0;
  while (*pos < text.size() && text[*pos] >= '0' && text[*pos] <= '9' && *pos - start < 12) {
    *value = *value * 10 + static_cast<uint64_t>(text[*pos] - '0');
    ++*pos;
  }
  return *pos > start;
}

// "" if every line of `error` has the required "NAME:LINE[:COL]: text"
// form for `document`, else what is wrong.
inline std::string CheckErrorFormat(std::string_view error, std::string_view name,
                             std::string_view document) {
  if (error.empty()) return "empty error";
  const size_t lines = LineCount(document);
  size_t begin = 0;
  while (begin <= error.size()) {
    size_t end = error.find('\n', begin);
    if (end == std::string_view::npos) end = error.size();
    const std::string_view message = error.substr(begin, end - begin);
    const std::string quoted = "error line \"" + std::string(message) + "\"";
    if (!message.starts_with(std::string(name) + ":")) return quoted + " does not start with NAME:";
    size_t pos = name.size() + 1;
    uint64_t line = 0;
    if (!ReadNumberAt(message, &pos, &line)) return quoted + " has no line number";
    if (line < 1 || line > lines) {
      return quoted + " names line " + std::to_string(line) + " of a document of " +
             std::to_string(lines) + " lines";
    }
    if (pos < message.size() && message[pos] == ':' && pos + 1 < message.size() &&
        message[pos + 1] >= '0' && message[pos + 1] <= '9') {
      ++pos;
      uint64_t column = 0;
      ReadNumberAt(message, &pos, &column);
      const size_t length = LineLength(document, static_cast<size_t>(line));
      // toml++ reports an end-of-file error one column past the final '\n'
      // of the last line (e.g. an unterminated """ string): tolerated there.
      const bool at_end_of_file = message.find("end-of-file") != std::string_view::npos &&
                                  static_cast<size_t>(line) + 1 >= lines;
      if (column < 1 || column > length + (at_end_of_file ? 2 : 1)) {
        return quoted + " names column " + std::to_string(column) + " of a line of " +
               std::to_string(length) + " characters";
      }
    }
    if (message.substr(pos, 2) != ": " || message.size() <= pos + 2) {
      return quoted + " has no \": text\" after the location";
    }
    begin = end + 1;
  }
  return "";
}

// "" if no number of the effective config is NaN or infinite.
inline std::string NonFiniteValue(const DaemonConfig& config) {
  std::istringstream lines(FormatConfig(config));
  std::string line;
  while (std::getline(lines, line)) {
    const size_t eq = line.find(" = ");
    if (eq == std::string::npos) continue;
    const std::string value = line.substr(eq + 3);
    if (value.starts_with("\"")) continue;  // a string may spell anything
    if (value.find("nan") != std::string::npos || value.find("inf") != std::string::npos) {
      return line;
    }
  }
  return "";
}

// Parses `document` as "t.toml" into a copy of Sentinel() and checks every
// invariant above; *ok says whether it parsed, *config holds the result.
inline std::string CheckParsedDocument(std::string_view document, bool* ok,
                                       DaemonConfig* config) {
  const DaemonConfig sentinel = Sentinel();
  const std::string sentinel_text = FormatConfig(sentinel);
  *config = sentinel;
  std::string error;
  *ok = ParseConfigString(document, "t.toml", config, &error);
  if (*ok != error.empty()) return "the verdict and the error disagree: " + error;
  if (!*ok) {
    std::string format = CheckErrorFormat(error, "t.toml", document);
    if (!format.empty()) return format + "; full error:\n" + error;
    if (FormatConfig(*config) != sentinel_text) return "a failed parse changed the config";
    return "";
  }
  std::string message;
  if (!config->calibration.Validate(&message)) return "accepted but invalid: " + message;
  if (!config->heading.Validate(&message)) return "accepted but invalid: " + message;
  if (!config->heading_filter.Validate(&message)) return "accepted but invalid: " + message;
  const std::string non_finite = NonFiniteValue(*config);
  if (!non_finite.empty()) return "a number is not finite: " + non_finite;
  const std::string effective = FormatConfig(*config);
  DaemonConfig again = sentinel;
  std::string again_error;
  if (!ParseConfigString(effective, "effective.toml", &again, &again_error)) {
    return "the effective config does not parse: " + again_error;
  }
  if (FormatConfig(again) != effective) return "the effective config does not round-trip";
  return "";
}

}  // namespace compassd::config_invariants

#endif  // COMPASSD_TEST_CONFIG_CONFIG_INVARIANTS_H_
