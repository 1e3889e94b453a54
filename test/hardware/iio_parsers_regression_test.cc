// Regression cases of the IIO sysfs text parsers (hardware/iio_scan.h,
// hardware/iio_sysfs.h), found by the bounded mutation test that
// libFuzzer's iio_fuzzer (test/fuzz) replaced; the fuzzer checks the same
// invariants on every input (type invariants, a reference decoder, plain
// decimal numbers only, mount matrix round trip).
#include <cstdint>
#include <string>

#include <gtest/gtest.h>

#include "hardware/iio_scan.h"
#include "hardware/iio_sysfs.h"

namespace compassd {
namespace {

// The values that overflowed int arithmetic: "storagebits/8 × repeat" and
// "realbits + shift" must not overflow; such types are rejected, quoting the
// text, and the output is untouched.
TEST(IioParsersRegression, ScanTypeHugeRepeatAndShift) {
  for (const char* text : {"le:s16/64X2147483647>>0", "le:s16/16X1073741824>>0",
                           "le:s16/64X268435456>>0", "le:s16/16X256>>0", "le:s16/16>>2147483647",
                           "le:s2147483647/16>>2147483647", "le:s2147483647/64>>0"}) {
    IioScanType type;
    type.repeat = -7;
    std::string error;
    EXPECT_FALSE(ParseIioScanType(text, &type, &error)) << text;
    EXPECT_EQ(type.repeat, -7) << text;
    EXPECT_EQ(error.rfind(std::string("scan element type '") + text + "' ", 0), 0u) << error;
  }
  // The kernel's largest repeat is still fine.
  IioScanType type;
  std::string error;
  ASSERT_TRUE(ParseIioScanType("le:s16/16X255>>0", &type, &error)) << error;
  EXPECT_EQ(type.bytes(), 510u);
}

// "+-17" was read as -17.
TEST(IioParsersRegression, NumberWithTwoSigns) {
  int64_t integer = 0;
  double number = 0.0;
  for (const char* text : {"+-17", "+-1.5", " +-0\n", "+", "+ 1"}) {
    EXPECT_FALSE(ParseIioInteger(text, &integer)) << text;
    EXPECT_FALSE(ParseIioDouble(text, &number)) << text;
  }
  EXPECT_TRUE(ParseIioInteger("+17", &integer));
  EXPECT_EQ(integer, 17);
  EXPECT_TRUE(ParseIioDouble("-1.5\n", &number));
  EXPECT_EQ(number, -1.5);
}

}  // namespace
}  // namespace compassd
