// compassd — what the libFuzzer harnesses share: an invariant check that
// crashes (so libFuzzer records the input as a crash, saves it as
// crash-<sha1> and CI fails) with a message saying which rule broke, and
// the text rules several parsers promise (plain decimal numbers, errors at
// "FILE:LINE:COL: text" within the input). These came from the retired
// hand-written mutator of the unit tests (test/fuzz_mutator.h).
#ifndef COMPASSD_TEST_FUZZ_FUZZ_CHECK_H_
#define COMPASSD_TEST_FUZZ_FUZZ_CHECK_H_

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#define FUZZ_CHECK(condition, message)                                              \
  do {                                                                              \
    if (!(condition)) {                                                             \
      std::fprintf(stderr, "%s:%d: invariant broken: %s (%s)\n", __FILE__, __LINE__, \
                   #condition, message);                                            \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)

namespace compassd::fuzz {

// True when text is a plain decimal number, as the parsers of untrusted
// numbers promise to accept and nothing else: one optional sign, digits, and
// unless `integer` an optional fraction and exponent ("1.5e-3", ".5", "5.").
inline bool IsPlainDecimal(std::string_view text, bool integer) {
  size_t i = 0;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
  size_t digits = 0;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9') ++i, ++digits;
  if (integer) return digits > 0 && i == text.size();
  if (i < text.size() && text[i] == '.') {
    ++i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') ++i, ++digits;
  }
  if (digits == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    size_t exponent_digits = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') ++i, ++exponent_digits;
    if (exponent_digits == 0) return false;
  }
  return i == text.size();
}

// The 1-based lines of text as the parsers count them ('\n' separated).
inline std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t begin = 0;
  while (begin <= text.size()) {
    const size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) {
      lines.push_back(text.substr(begin));
      break;
    }
    lines.push_back(text.substr(begin, end - begin));
    begin = end + 1;
  }
  return lines;
}

// "" if `error` is "NAME:LINE:COL: text" (LINE = `line`, or any line of
// the input when `line` is 0; COL within that line: 1 .. its length + 1),
// else what is wrong. `column_optional`: "NAME:LINE: text" passes too.
inline std::string CheckLocation(std::string_view error, std::string_view name, int64_t line,
                                 const std::vector<std::string_view>& lines,
                                 bool column_optional = false) {
  const std::string file = std::string(name) + ":";
  if (error.substr(0, file.size()) != file) return "does not start with " + file;
  size_t pos = file.size();
  auto number = [&](uint64_t* value) {
    const size_t begin = pos;
    *value = 0;
    while (pos < error.size() && error[pos] >= '0' && error[pos] <= '9' && pos - begin < 12) {
      *value = *value * 10 + static_cast<uint64_t>(error[pos] - '0');
      ++pos;
    }
    return pos > begin;
  };
  uint64_t found_line = 0;
  if (!number(&found_line)) return "has no line";
  if (line != 0 && found_line != static_cast<uint64_t>(line)) {
    return "names line " + std::to_string(found_line) + ", not " + std::to_string(line);
  }
  if (found_line < 1 || found_line > lines.size()) {
    return "names line " + std::to_string(found_line) + " of an input of " +
           std::to_string(lines.size()) + " lines";
  }
  if (pos >= error.size() || error[pos] != ':') return "has no ':' after the line";
  ++pos;
  uint64_t column = 0;
  if (number(&column)) {
    const size_t length = lines[found_line - 1].size();
    if (column < 1 || column > length + 1) {
      return "names column " + std::to_string(column) + " of a line of " +
             std::to_string(length) + " characters";
    }
    if (pos >= error.size() || error[pos] != ':') return "has no ':' after the column";
    ++pos;
  } else if (!column_optional) {
    return "has no column";
  }
  if (error.substr(pos, 1) != " " || error.size() <= pos + 1) {
    return "has no \": text\" after the location";
  }
  return "";
}

}  // namespace compassd::fuzz

#endif  // COMPASSD_TEST_FUZZ_FUZZ_CHECK_H_
