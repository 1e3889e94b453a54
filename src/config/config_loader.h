// compassd — reading and validating the TOML config file.
//
// The loader is table driven: one schema entry per key (src/config/
// config_schema.cc) names the key, the struct member it fills, its type and
// its allowed range. From that one table come parsing, validation, the
// "unknown key — did you mean ...?" suggestions, the effective-config dump
// and the list of changed keys on reload. Adding a key is one line there
// plus the member in config.h (and its line in config/compassd.toml, which a
// test enforces).
//
// Error contract: a config that is not accepted in full is rejected in full.
// On failure the output DaemonConfig is left untouched (a SIGHUP reload keeps
// the running config) and *error holds one line per problem found, each
//   FILE:LINE: key: what is wrong, what is allowed
// e.g.
//   /etc/compassd/compassd.toml:12: calibration.rls.forgetting_factor: must be in (0, 1], got 1.5
// A TOML syntax error names the column too ("FILE:LINE:COL: syntax error:
// ..."); an error about a key that is absent from the file (a cross-key rule
// broken by defaults) carries no line. Keys absent from the file take the
// defaults of the default-constructed structs (config/config.h).
//
// Not for the realtime loop: allocates and may throw internally (caught).
#ifndef COMPASSD_CONFIG_CONFIG_LOADER_H_
#define COMPASSD_CONFIG_CONFIG_LOADER_H_

#include <string>
#include <string_view>
#include <vector>

#include "config/config.h"

namespace compassd {

// Reads and validates the file at `path`. A missing or unreadable file is an
// error naming the path and the reason. An empty file yields all defaults.
bool LoadConfigFile(const std::string& path, DaemonConfig* config, std::string* error);

// Same, from text; `source_name` is the FILE part of error messages.
bool ParseConfigString(std::string_view text, std::string_view source_name,
                       DaemonConfig* config, std::string* error);

// The configuration as TOML, every key of the schema with its value (e.g.
// for `compassd --check-config` to print the effective configuration).
// Parsing the result gives back `config` exactly.
std::string FormatConfig(const DaemonConfig& config);

// Every key of the schema, dotted ("calibration.rls.forgetting_factor"), in
// schema order.
std::vector<std::string> ConfigKeys();

// Keys whose values differ between a and b, each as
// "key: old -> new" (TOML notation), in schema order. Empty when equal. For
// logging what a reload changed and deciding what to restart.
std::vector<std::string> ChangedKeys(const DaemonConfig& a, const DaemonConfig& b);

}  // namespace compassd

#endif  // COMPASSD_CONFIG_CONFIG_LOADER_H_
