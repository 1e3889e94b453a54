// compassd — the config schema as data (internal to compassd_config).
//
// One KeySpec per key of the file. Each knows how to read its TOML node into
// the DaemonConfig member of the same dotted name, with the type and range
// check, and how to print the member back as TOML. Rules that involve more
// than one key (min < max, a key required by another's value, distinct
// channels) are CrossChecks, run after every key has been read.
#ifndef COMPASSD_CONFIG_CONFIG_SCHEMA_H_
#define COMPASSD_CONFIG_CONFIG_SCHEMA_H_

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "config/config.h"

namespace compassd::config_internal {

struct KeySpec {
  std::string key;  // dotted: "calibration.rls.forgetting_factor"
  // Reads `node` into the member. Returns "" on success, else what is wrong
  // and what is allowed ("must be in (0, 1], got 1.5"); the member is then
  // unchanged.
  std::function<std::string(const toml::node& node, DaemonConfig& config)> parse;
  // The member's value in TOML notation ("0.995", "\"rls\"", "[0.0, 1.0, 2.0]").
  std::function<std::string(const DaemonConfig& config)> format;
};

struct CrossCheck {
  // Keys involved; the error is reported as about the first of them that is
  // present in the file (at its line), else about the first one.
  std::vector<std::string> keys;
  // "" when the rule holds, else what is wrong with `key` (one of `keys`,
  // the one the message will be about) and what is allowed.
  std::function<std::string(const DaemonConfig& config, std::string_view key)> check;
};

const std::vector<KeySpec>& Schema();
const std::vector<CrossCheck>& CrossChecks();

// Shortest text that reads back as the same double, always with a '.' or
// exponent so TOML sees a float ("100.0", "0.995", "1e-06").
std::string FormatDouble(double value);
// A TOML basic string with escapes.
std::string QuoteString(std::string_view text);
// Lower-case ASCII copy.
std::string ToLower(std::string_view text);
// Optimal string alignment distance (Levenshtein plus adjacent
// transpositions), case-insensitive: for "did you mean" suggestions.
size_t EditDistance(std::string_view a, std::string_view b);
// "string \"abc\"", "float 1.5", "integer 3", "boolean true", "array of 2 elements", "table".
std::string DescribeNode(const toml::node& node);

}  // namespace compassd::config_internal

#endif  // COMPASSD_CONFIG_CONFIG_SCHEMA_H_
