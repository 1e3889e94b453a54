// The TOML config loader (config/config_loader.h) on hostile documents:
// the fuzz corpus (test/fuzz/corpus/config: the shipped config/compassd.toml
// and small valid documents) parses, every extreme number at every key of
// the schema, and the regression cases the bounded mutation test found
// before libFuzzer's config_fuzzer (test/fuzz) replaced it. Each document
// goes through the invariants of config_invariants.h (the fuzzer's), some
// also through LoadConfigFile, which must give the same verdict with the
// path as the FILE part.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "config/config_loader.h"
#include "config_invariants.h"
#include "test_bounds.h"

namespace compassd {
namespace {

std::string ShippedConfig() {
  std::ifstream in(std::string(COMPASSD_SOURCE_DIR) + "/config/compassd.toml", std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> Corpus() {
  return {ShippedConfig(),
          "",
          "[loop]\nrate_hz = 50\n[heading]\ndeclination_deg = 2.5\n",
          "[calibration]\nmode = \"buffered\"\n[calibration.buffered]\nbuffer_size = 400\n",
          "[calibration.rls]\nforgetting_factor = 0.98\ninitial_covariance = 1000.0\n",
          "[sensor]\nsource = \"iio\"\n[sensor.iio]\nmode = \"buffered\"\nbuffer_length = 128\n"
          "watermark = 4\n",
          "[frames]\nuse_kernel_mount_matrix = false\n"
          "mag_mount_matrix = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]\n",
          "[lcm]\nurl = \"udpm://239.255.76.67:7667?ttl=1\"\nheading_channel = \"H\"\n"
          "[heading.filter]\nenabled = 0\n",
          "[sensor.sim]\nseed = 7\nhard_iron_offset_uT = [1.0, 2.0, 3.0]\n"
          "[sensor.faults]\nretry_initial_ms = 10\nretry_max_ms = 20\n"};
}

using config_invariants::CheckErrorFormat;
using config_invariants::Sentinel;

class TempFile {
 public:
  TempFile() {
    char name[] = "/tmp/compassd-config-robustness-XXXXXX";
    const int fd = ::mkstemp(name);
    EXPECT_GE(fd, 0);
    if (fd >= 0) ::close(fd);
    path_ = name;
  }
  ~TempFile() { ::unlink(path_.c_str()); }
  void Write(const std::string& text) const {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out << text;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// One document through every invariant (config_invariants.h) and, with a
// file, through LoadConfigFile with the same verdict (the path as the FILE
// part); returns whether it parsed.
bool CheckDocument(const std::string& document, const std::string& trace, const TempFile* file) {
  SCOPED_TRACE(trace);
  const std::string sentinel_text = FormatConfig(Sentinel());
  DaemonConfig config;
  bool ok = false;
  EXPECT_EQ(config_invariants::CheckParsedDocument(document, &ok, &config), "");
  if (file != nullptr) {
    file->Write(document);
    DaemonConfig from_file = Sentinel();
    std::string file_error;
    const bool file_ok = LoadConfigFile(file->path(), &from_file, &file_error);
    EXPECT_EQ(file_ok, ok) << file_error;
    if (!file_ok) {
      EXPECT_EQ(CheckErrorFormat(file_error, file->path(), document), "") << file_error;
      EXPECT_EQ(FormatConfig(from_file), sentinel_text);
    } else {
      EXPECT_EQ(FormatConfig(from_file), FormatConfig(config));
    }
  }
  return ok;
}

// Numbers that break naive parsers (overflow, signed zero, non-finite,
// denormal, huge integers, many digits).
const std::vector<std::string>& ExtremeNumbers() {
  static const std::vector<std::string> numbers = {
      "1e308", "-1e308", "1e309", "-1e309", "4.9e-324", "1e-400", "-0", "-0.0", "+0", "nan",
      "-nan", "+nan", "inf", "-inf", "+inf", "NaN", "Infinity", "9223372036854775807",
      "9223372036854775808", "-9223372036854775808", "-9223372036854775809",
      "18446744073709551616", "99999999999999999999999999999", "2147483648", "-2147483649",
      "4294967296", "0x7fffffffffffffff", "0o777", "0b101", "1_000", "1e", ".5", "5.",
      "1.7976931348623157e308", "0.30000000000000004", "00012", "1e+", std::string(400, '9'),
      "0." + std::string(400, '1')};
  return numbers;
}

TEST(ConfigLoaderRobustness, CorpusIsValid) {
  // The fuzzer's starting points parse (else it would start from errors).
  for (const std::string& document : Corpus()) {
    DaemonConfig config;
    std::string error;
    EXPECT_TRUE(ParseConfigString(document, "t.toml", &config, &error)) << error << "\n" << document;
  }
  EXPECT_GT(ShippedConfig().size(), 1000u) << "config/compassd.toml not found";
}

// Regression (found by the retired mutation test with seed 1 iteration 761): toml++ quotes the
// offending text raw ("expected 'nan', saw '-n<newline>'"), which split one
// syntax error over two lines, the second without "FILE:LINE:". The same
// held for a quoted key holding an escaped control character ("rate\nhz"),
// added here from reading the code; the loader now escapes both.
TEST(ConfigLoaderRobustness, SyntaxErrorQuotingANewlineStaysOneLine) {
  const std::vector<std::string> documents = {
      "[calibration.rls]\nforgetting_factor = -n\nan\n",
      "[frames]\nuse_kernel_mount_matrix = fa\nlse\n", std::string("[loop]\nrate_hz = 1\x01\n"),
      "[loop]\n\"rate\\nhz\" = 1\n", "[\"lo\\u0001op\"]\nx = 1\n"};
  for (const std::string& document : documents) {
    DaemonConfig config = Sentinel();
    std::string error;
    EXPECT_FALSE(ParseConfigString(document, "t.toml", &config, &error));
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    EXPECT_EQ(error.rfind("t.toml:", 0), 0u) << error;
    CheckDocument(document, document, nullptr);
  }
}

// Every extreme number at every key of the schema, in the key's own shape
// (scalar, first element of a 3-vector or of a 3×3 matrix, as the default
// effective config spells it): each value is either accepted (and then
// valid, see CheckDocument) or named at its line, 2. Bounded runs
// (test/test_bounds.h: the emulated ARM runs in CI) try a quarter of the
// pairs, key i with the numbers j where (i + j) % 4 == 0: every key still
// meets 9 or 10 of the 39 numbers and every number a quarter of the keys, so a
// number the loader mishandles, or a key whose checks are off, is still met;
// the full run (native, `.ci/cross-test --full`) tries all of them.
TEST(ConfigLoaderRobustness, ExtremeNumbersAtEveryKey) {
  const size_t stride = test::FullOrBounded<size_t>(1, 4);
  // "[table]" → "key = value" of the defaults, to learn each key's shape.
  std::istringstream defaults(FormatConfig(DaemonConfig{}));
  std::vector<std::pair<std::string, std::string>> keys;  // {table line, "name = " + shape}
  std::string table;
  for (std::string line; std::getline(defaults, line);) {
    if (line.starts_with("[") && line.find(" = ") == std::string::npos) {
      table = line;
      continue;
    }
    const size_t eq = line.find(" = ");
    if (eq == std::string::npos) continue;
    const std::string value = line.substr(eq + 3);
    const std::string shape = value.starts_with("[[") ? "[[N, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]"
                              : value.starts_with("[") ? "[N, 0.0, 0.0]"
                                                       : "N";
    keys.emplace_back(table, line.substr(0, eq + 3) + shape);
  }
  ASSERT_EQ(keys.size(), ConfigKeys().size());
  int iteration = 0;
  int accepted = 0;
  for (size_t i = 0; i < keys.size(); ++i) {
    const auto& [table_line, key_line] = keys[i];
    for (size_t j = 0; j < ExtremeNumbers().size(); ++j) {
      if ((i + j) % stride != 0) continue;
      const std::string& number = ExtremeNumbers()[j];
      {
        std::string value = key_line;
        value.replace(value.find('N', value.find(" = ")), 1, number);
        const std::string document = table_line + "\n" + value + "\n";
        if (CheckDocument(document, document, nullptr)) ++accepted;
        ++iteration;
        if (::testing::Test::HasFailure()) return;
      }
    }
  }
  EXPECT_GT(accepted, 0);
}

}  // namespace
}  // namespace compassd
