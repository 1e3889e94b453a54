// compassd — a tiny deterministic mutator for bounded fuzz tests. Its one
// remaining user is the command channel's differential test
// (test/lcm/command_listener_fuzz_test.cc: the listener against an
// independent reference decoder with HMAC, instance, time window and nonce
// cache, which libFuzzer's command_fuzzer does not check yet); every other
// parser is fuzzed by libFuzzer (test/fuzz), with the invariants these tests
// had.
//
// These are not coverage-guided fuzzers: each test starts from a few valid
// inputs (the "corpus"), applies 1..N random mutation operators per
// iteration and checks the parser's invariants on the result (no crash or UB
// — the suite also runs under ASan+UBSan —, a clear error on rejection, only
// valid values on acceptance). Everything is reproducible:
//
//   * Every iteration draws from its own std::mt19937_64 seeded with
//     IterationSeed(seed, iteration), so "seed S iteration I" (printed by
//     Trace() in every failure message, with the mutated input) names one
//     input exactly, independent of how many iterations ran before it.
//   * The iteration count is fixed per test (bounded so that each test takes
//     at most a few seconds in the sanitizer build). For long local runs set
//       COMPASSD_FUZZ_ITERATIONS=<count>   (replaces every test's count)
//       COMPASSD_FUZZ_SEED=<seed>          (replaces every test's seed)
//     e.g. COMPASSD_FUZZ_ITERATIONS=1000000 ctest -R fuzz --output-on-failure
//
// Operators (Mutate): flip a bit, replace a byte with a random one, delete a
// range, insert a random byte run, insert a dictionary token (the format's
// significant characters and extreme values, given by the test), duplicate,
// delete or swap lines, truncate, replace a number with an extreme value
// (1e308, -0, nan, inf, huge integers, ...), insert a very long run of one
// character, insert multi-byte (and invalid) UTF-8.
#ifndef COMPASSD_TEST_FUZZ_MUTATOR_H_
#define COMPASSD_TEST_FUZZ_MUTATOR_H_

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace compassd::fuzz {

// COMPASSD_FUZZ_ITERATIONS if set to a positive integer, else `fallback`.
inline int Iterations(int fallback) {
  const char* text = std::getenv("COMPASSD_FUZZ_ITERATIONS");
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  const long long value = std::strtoll(text, &end, 10);
  if (*end != '\0' || value <= 0 || value > 2000000000LL) return fallback;
  return static_cast<int>(value);
}

// COMPASSD_FUZZ_SEED if set to an unsigned integer, else `fallback`.
inline uint64_t Seed(uint64_t fallback) {
  const char* text = std::getenv("COMPASSD_FUZZ_SEED");
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  const unsigned long long value = std::strtoull(text, &end, 0);
  if (*end != '\0') return fallback;
  return static_cast<uint64_t>(value);
}

// The seed of one iteration (splitmix64 of seed and iteration).
inline uint64_t IterationSeed(uint64_t seed, uint64_t iteration) {
  uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (iteration + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Printable form of a (possibly binary) input for failure messages: C
// escapes, cut to `limit` characters.
inline std::string Escape(std::string_view bytes, size_t limit = 600) {
  std::string out;
  for (const char ch : bytes) {
    if (out.size() >= limit) {
      out += "...(" + std::to_string(bytes.size()) + " bytes)";
      break;
    }
    const auto byte = static_cast<unsigned char>(ch);
    if (ch == '\n') {
      out += "\\n";
    } else if (ch == '\\') {
      out += "\\\\";
    } else if (byte < 0x20 || byte >= 0x7f) {
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\x%02x", byte);
      out += escape;
    } else {
      out += ch;
    }
  }
  return out;
}

// "seed S iteration I (rerun: COMPASSD_FUZZ_SEED=S) input: ...", for
// SCOPED_TRACE / failure messages.
inline std::string Trace(uint64_t seed, int iteration, std::string_view input) {
  return "fuzz seed " + std::to_string(seed) + " iteration " + std::to_string(iteration) +
         " (reproduce with COMPASSD_FUZZ_SEED=" + std::to_string(seed) +
         " COMPASSD_FUZZ_ITERATIONS=" + std::to_string(iteration + 1) + "); input: \"" +
         Escape(input) + "\"";
}

// Numbers that break naive parsers (overflow, signed zero, non-finite,
// denormal, huge integers, many digits).
inline const std::vector<std::string>& ExtremeNumbers() {
  static const std::vector<std::string> numbers = {
      "1e308", "-1e308", "1e309", "-1e309", "4.9e-324", "1e-400", "-0", "-0.0", "+0", "nan",
      "-nan", "+nan", "inf", "-inf", "+inf", "NaN", "Infinity", "9223372036854775807",
      "9223372036854775808", "-9223372036854775808", "-9223372036854775809",
      "18446744073709551616", "99999999999999999999999999999", "2147483648", "-2147483649",
      "4294967296", "0x7fffffffffffffff", "0o777", "0b101", "1_000", "1e", ".5", "5.", "1.7976931348623157e308",
      "0.30000000000000004", "00012", "1e+", std::string(400, '9'), "0." + std::string(400, '1')};
  return numbers;
}

// Multi-byte, overlong and invalid UTF-8, BOM, line separators.
inline const std::vector<std::string>& UnicodeSnippets() {
  static const std::vector<std::string> snippets = {
      "\xc3\xa9", "\xe2\x80\xa8", "\xef\xbb\xbf", "\xf0\x9f\xa7\xad", "\xc0\xaf", "\xed\xa0\x80",
      "\xff", "\xfe\xff", "\x80", "\xe2\x82", "\xf4\x90\x80\x80", "\xce\xbc" "T"};
  return snippets;
}

class Mutator {
 public:
  // `tokens`: format-significant strings to insert (e.g. "[", "=", "\"").
  Mutator(uint64_t seed, std::vector<std::string> tokens)
      : random_(seed), tokens_(std::move(tokens)) {}

  std::mt19937_64& random() { return random_; }
  // Uniform in [0, n) (0 when n == 0).
  size_t Below(size_t n) {
    if (n == 0) return 0;
    return std::uniform_int_distribution<size_t>(0, n - 1)(random_);
  }
  bool OneIn(size_t n) { return Below(n) == 0; }
  template <typename T>
  const T& Pick(const std::vector<T>& items) {
    return items[Below(items.size())];
  }

  // `text` with 1..max_operations random operators applied.
  std::string Mutate(std::string text, int max_operations = 4) {
    const int count = 1 + static_cast<int>(Below(static_cast<size_t>(max_operations)));
    for (int i = 0; i < count; ++i) ApplyOne(&text);
    return text;
  }

  // `size` random bytes.
  std::string RandomBytes(size_t size) {
    std::string bytes(size, '\0');
    for (char& ch : bytes) ch = static_cast<char>(Below(256));
    return bytes;
  }

  void ApplyOne(std::string* text) {
    std::string& t = *text;
    switch (Below(13)) {
      case 0:  // flip one bit
        if (!t.empty()) t[Below(t.size())] ^= static_cast<char>(1u << Below(8));
        break;
      case 1:  // replace one byte
        if (!t.empty()) t[Below(t.size())] = static_cast<char>(Below(256));
        break;
      case 2: {  // delete a short range
        if (t.empty()) break;
        const size_t at = Below(t.size());
        t.erase(at, 1 + Below(std::min<size_t>(16, t.size() - at)));
        break;
      }
      case 3: {  // insert random bytes
        // Two draws: one statement each (a call's argument order is
        // unspecified; src/sim/sequenced_draws.h), in x86-64's former order.
        const std::string bytes = RandomBytes(1 + Below(8));
        t.insert(Below(t.size() + 1), bytes);
        break;
      }
      case 4:
      case 5:  // insert a format token (twice as likely)
        if (!tokens_.empty()) {
          const std::string& token = Pick(tokens_);  // drawn first, as on x86-64 before
          t.insert(Below(t.size() + 1), token);
        }
        break;
      case 6: {  // duplicate a line
        const auto [begin, end] = RandomLine(t);
        t.insert(end, t.substr(begin, end - begin));
        break;
      }
      case 7: {  // delete a line
        const auto [begin, end] = RandomLine(t);
        t.erase(begin, end - begin);
        break;
      }
      case 8: {  // swap a line with the next one
        const auto [begin, end] = RandomLine(t);
        if (end >= t.size()) break;
        size_t next_end = t.find('\n', end);
        next_end = next_end == std::string::npos ? t.size() : next_end + 1;
        const std::string first = t.substr(begin, end - begin);
        const std::string second = t.substr(end, next_end - end);
        t.replace(begin, next_end - begin, second + first);
        break;
      }
      case 9:  // truncate
        t.resize(Below(t.size() + 1));
        break;
      case 10:
      case 11:  // replace a number with an extreme one
        ReplaceNumber(&t);
        break;
      default: {  // a very long run of one character, or unicode
        const size_t at = Below(t.size() + 1);
        if (OneIn(2)) {
          const char fill = OneIn(2) ? 'a' : static_cast<char>(Below(256));
          t.insert(at, std::string(100 + Below(5000), fill));
        } else {
          t.insert(at, Pick(UnicodeSnippets()));
        }
        break;
      }
    }
  }

  // Replaces one run of number characters ([0-9.+-eE]) containing a digit
  // with an entry of ExtremeNumbers(); inserts one when there is none.
  void ReplaceNumber(std::string* text) {
    std::string& t = *text;
    std::vector<std::pair<size_t, size_t>> runs;
    for (size_t i = 0; i < t.size();) {
      if (t[i] >= '0' && t[i] <= '9') {
        size_t begin = i;
        while (begin > 0 && IsNumberChar(t[begin - 1])) --begin;
        size_t end = i;
        while (end < t.size() && IsNumberChar(t[end])) ++end;
        runs.emplace_back(begin, end);
        i = end;
      } else {
        ++i;
      }
    }
    const std::string& number = Pick(ExtremeNumbers());
    if (runs.empty()) {
      t.insert(Below(t.size() + 1), number);
      return;
    }
    const auto [begin, end] = runs[Below(runs.size())];
    t.replace(begin, end - begin, number);
  }

 private:
  static bool IsNumberChar(char ch) {
    return (ch >= '0' && ch <= '9') || ch == '.' || ch == '+' || ch == '-' || ch == 'e' ||
           ch == 'E';
  }
  // [begin, end) of a random line, end past its '\n' (if any).
  std::pair<size_t, size_t> RandomLine(const std::string& t) {
    if (t.empty()) return {0, 0};
    size_t begin = t.rfind('\n', Below(t.size()));
    begin = begin == std::string::npos ? 0 : begin + 1;
    if (begin > t.size()) begin = t.size();
    size_t end = t.find('\n', begin);
    end = end == std::string::npos ? t.size() : end + 1;
    return {begin, end};
  }

  std::mt19937_64 random_;
  std::vector<std::string> tokens_;
};

}  // namespace compassd::fuzz

#endif  // COMPASSD_TEST_FUZZ_MUTATOR_H_
