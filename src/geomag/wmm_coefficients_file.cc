#include "geomag/wmm_coefficients_file.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#ifndef COMPASSD_WMM_FILE
#define COMPASSD_WMM_FILE "/usr/share/compassd/WMM2025.COF"
#endif

namespace compassd {
namespace {

constexpr size_t kMaxFileBytes = 1 << 20;

std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > begin) fields.push_back(line.substr(begin, i - begin));
  }
  return fields;
}

bool ParseDouble(std::string_view text, double* value) {
  if (text.empty()) return false;
  const char* begin = text.data();
  if (*begin == '+') ++begin;  // from_chars takes no '+'
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(begin, end, *value);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
}

bool ParseInt(std::string_view text, int* value) {
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return !text.empty() && result.ec == std::errc() && result.ptr == end;
}

bool IsEndMarker(std::string_view line) {
  const auto fields = Fields(line);
  if (fields.size() != 1 || fields[0].size() < 6) return false;
  for (const char ch : fields[0]) {
    if (ch != '9') return false;
  }
  return true;
}

void CopyName(std::string_view text, char* out, size_t size) {
  const size_t n = std::min(text.size(), size - 1);
  std::memcpy(out, text.data(), n);
  out[n] = '\0';
}

}  // namespace

bool ParseWmmCoefficients(std::string_view text, std::string_view source_name,
                          WmmCoefficients* model, std::string* error) {
  WmmCoefficients parsed;
  bool seen[kWmmDegree + 1][kWmmDegree + 1] = {};
  int pairs = 0;
  int line_number = 0;
  bool have_header = false;
  bool ended = false;
  const std::string where(source_name);
  auto fail = [&](const std::string& message) {
    *error = where + ":" + std::to_string(line_number) + ": " + message;
    return false;
  };
  size_t position = 0;
  while (position < text.size()) {
    size_t newline = text.find('\n', position);
    if (newline == std::string_view::npos) newline = text.size();
    std::string_view line = text.substr(position, newline - position);
    position = newline + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto fields = Fields(line);
    if (ended) {
      if (!fields.empty() && !IsEndMarker(line)) return fail("text after the end marker (the line of 9s)");
      continue;
    }
    if (fields.empty()) {
      if (!have_header) return fail("expected the header \"EPOCH NAME DATE\", got an empty line");
      continue;
    }
    if (!have_header) {
      if (fields.size() != 3 || !ParseDouble(fields[0], &parsed.epoch_year) ||
          parsed.epoch_year < 1900.0 || parsed.epoch_year > 2200.0) {
        return fail("expected the header \"EPOCH NAME DATE\" (e.g. \"2025.0 WMM-2025 11/13/2024\")");
      }
      if (fields[1].size() >= parsed.name.size() || fields[2].size() >= parsed.release_date.size()) {
        return fail("model name or release date too long");
      }
      CopyName(fields[1], parsed.name.data(), parsed.name.size());
      CopyName(fields[2], parsed.release_date.data(), parsed.release_date.size());
      have_header = true;
      continue;
    }
    if (IsEndMarker(line)) {
      ended = true;
      continue;
    }
    int n = 0;
    int m = 0;
    double values[4];
    if (fields.size() != 6 || !ParseInt(fields[0], &n) || !ParseInt(fields[1], &m)) {
      return fail("expected \"n m g h g_dot h_dot\" (6 numbers), got \"" +
                  std::string(line.substr(0, 80)) + "\"");
    }
    if (n < 1 || n > kWmmDegree || m < 0 || m > n) {
      return fail("degree/order (" + std::to_string(n) + ", " + std::to_string(m) +
                  ") outside 1 <= n <= 12, 0 <= m <= n");
    }
    for (int i = 0; i < 4; ++i) {
      if (!ParseDouble(fields[2 + i], &values[i]) || std::fabs(values[i]) > 1e6) {
        return fail("coefficient \"" + std::string(fields[2 + i].substr(0, 40)) +
                    "\" is not a finite number of nT (|x| <= 1e6)");
      }
    }
    if (seen[n][m]) {
      return fail("(n, m) = (" + std::to_string(n) + ", " + std::to_string(m) + ") given twice");
    }
    seen[n][m] = true;
    ++pairs;
    parsed.g[n][m] = values[0];
    parsed.h[n][m] = values[1];
    parsed.g_dot[n][m] = values[2];
    parsed.h_dot[n][m] = values[3];
  }
  constexpr int kPairs = (kWmmDegree + 1) * (kWmmDegree + 2) / 2 - 1;  // 90
  if (!have_header) return fail("empty file: expected the header \"EPOCH NAME DATE\"");
  if (pairs != kPairs) {
    for (int n = 1; n <= kWmmDegree; ++n) {
      for (int m = 0; m <= n; ++m) {
        if (!seen[n][m]) {
          return fail("(n, m) = (" + std::to_string(n) + ", " + std::to_string(m) +
                      ") missing: a degree-12 model has " + std::to_string(kPairs) +
                      " coefficient lines, got " + std::to_string(pairs) +
                      " (truncated file?)");
        }
      }
    }
  }
  if (!ended) return fail("no end marker (a line of 9s): truncated file?");
  *model = parsed;
  return true;
}

bool LoadWmmCoefficientsFile(const std::string& path, WmmCoefficients* model, std::string* error) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    *error = path + ": cannot open the WMM coefficient file: " + std::strerror(errno) +
             " (heading.wmm_file; \"\" = the installed " + std::string(DefaultWmmCoefficientsPath()) +
             ")";
    return false;
  }
  std::string text(kMaxFileBytes + 1, '\0');
  file.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (file.bad()) {
    *error = path + ": read failed: " + std::strerror(errno);
    return false;
  }
  text.resize(static_cast<size_t>(file.gcount()));
  if (text.size() > kMaxFileBytes) {
    *error = path + ": larger than 1 MiB: not a WMM coefficient file";
    return false;
  }
  return ParseWmmCoefficients(text, path, model, error);
}

std::string_view DefaultWmmCoefficientsPath() {
#ifdef COMPASSD_WMM_SOURCE_FILE
  // Run from the build tree before `cmake --install`: the source tree's copy.
  static const bool installed = std::ifstream(COMPASSD_WMM_FILE).good();
  if (!installed) return COMPASSD_WMM_SOURCE_FILE;
#endif
  return COMPASSD_WMM_FILE;
}

}  // namespace compassd
