// Bounded, seeded mutation fuzzing of the IIO sysfs text parsers: scan
// element types (hardware/iio_scan.h), mount matrices
// (hardware/iio_mount_matrix.h), and the numbers and *_available lists of
// hardware/iio_sysfs.h. A sysfs attribute is untrusted input (an unusual or
// buggy driver, a fake tree). Seed, iteration count and overrides: see
// test/fuzz_mutator.h.
//
// Invariants:
//   * no crash, no UB (the sanitizer build runs this too);
//   * ParseIioScanType: accepted ⇒ storage 8/16/32/64 bits, 1 <= realbits,
//     realbits + shift <= storage, 1 <= repeat <= 255 (the kernel's
//     struct iio_scan_type holds u8 fields), bytes() = storage/8 × repeat,
//     the canonical spelling parses to the same type, and
//     DecodeIioScanElement agrees bit for bit with a reference decoder and
//     stays within [min_raw, max_raw]; rejected ⇒ the message quotes the
//     text;
//   * ParseIioMountMatrix: accepted ⇒ 9 finite numbers, R·Rᵀ within 1e-2 of
//     I, and FormatIioMountMatrix parses back to the same matrix; rejected ⇒
//     the message quotes the text;
//   * ParseIioInteger / ParseIioDouble: accepted ⇒ the trimmed text is a
//     plain decimal number with at most one sign ("nothing else") and the
//     value is finite (and equals strtoll's / from_chars' reading);
//   * ParseIioAvailable: accepted ⇒ finite values; a range has 3, step > 0
//     and min <= max.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "fuzz_mutator.h"
#include "hardware/iio_mount_matrix.h"
#include "hardware/iio_scan.h"
#include "hardware/iio_sysfs.h"

namespace compassd {
namespace {

constexpr uint64_t kSeed = 0x110;
constexpr int kIterations = 20000;

std::string Canonical(const IioScanType& type) {
  std::string text = std::string(type.big_endian ? "be:" : "le:") + (type.is_signed ? "s" : "u") +
                     std::to_string(type.realbits) + "/" + std::to_string(type.storagebits);
  if (type.repeat > 1) text += "X" + std::to_string(type.repeat);
  return text + ">>" + std::to_string(type.shift);
}

// Bit-by-bit reference: bit k of the value is bit (shift + k) of the
// storage word, whose byte order the type gives.
int64_t ReferenceDecode(const uint8_t* element, const IioScanType& type, int repeat_index) {
  const int bytes = type.storagebits / 8;
  const uint8_t* p = element + repeat_index * bytes;
  uint64_t value = 0;
  for (int k = 0; k < type.realbits; ++k) {
    const int bit = type.shift + k;  // bit of the storage word, 0 = least significant
    const int byte = type.big_endian ? bytes - 1 - bit / 8 : bit / 8;
    if ((p[byte] >> (bit % 8)) & 1) value |= uint64_t{1} << k;
  }
  if (type.is_signed && type.realbits < 64 && ((value >> (type.realbits - 1)) & 1)) {
    value |= ~((uint64_t{1} << type.realbits) - 1);
  }
  // u64 past INT64_MAX is not representable in the decoder's int64_t: it
  // saturates (iio_scan.cc).
  if (!type.is_signed && value > static_cast<uint64_t>(INT64_MAX)) return INT64_MAX;
  return static_cast<int64_t>(value);
}

void CheckScanType(const std::string& text, fuzz::Mutator* m, const std::string& trace) {
  SCOPED_TRACE(trace);
  IioScanType type;
  type.repeat = -7;  // must stay untouched on failure
  std::string error;
  if (!ParseIioScanType(text, &type, &error)) {
    EXPECT_EQ(type.repeat, -7) << "a rejected type was written";
    EXPECT_EQ(error.rfind("scan element type '" + text + "' ", 0), 0u) << error;
    return;
  }
  ASSERT_TRUE(type.storagebits == 8 || type.storagebits == 16 || type.storagebits == 32 ||
              type.storagebits == 64)
      << type.storagebits;
  ASSERT_GE(type.realbits, 1);
  ASSERT_GE(type.shift, 0);
  ASSERT_LE(static_cast<int64_t>(type.realbits) + type.shift, type.storagebits);
  ASSERT_GE(type.repeat, 1);
  ASSERT_LE(type.repeat, 255) << "the kernel's repeat is a u8";
  ASSERT_EQ(static_cast<int64_t>(type.bytes()), int64_t{type.storagebits} / 8 * type.repeat);
  IioScanType again;
  ASSERT_TRUE(ParseIioScanType(Canonical(type), &again, &error)) << error;
  EXPECT_EQ(Canonical(again), Canonical(type));
  const std::string element = m->RandomBytes(type.bytes());
  const auto* bytes = reinterpret_cast<const uint8_t*>(element.data());
  for (int r = 0; r < type.repeat; ++r) {
    const int64_t value = DecodeIioScanElement(bytes, type, r);
    EXPECT_EQ(value, ReferenceDecode(bytes, type, r)) << Canonical(type) << " repeat " << r;
    EXPECT_GE(value, type.min_raw());  // u64 above INT64_MAX saturates (iio_scan.cc)
    EXPECT_LE(value, type.max_raw());
  }
}

TEST(IioParsersFuzz, ScanTypes) {
  const uint64_t seed = fuzz::Seed(kSeed);
  const int iterations = fuzz::Iterations(kIterations);
  const std::vector<std::string> corpus = {"le:s16/16>>0", "be:s12/16>>4",  "le:s16/16X3>>0",
                                           "le:u32/32>>0\n", "le:s64/64>>0", "be:u8/8>>0",
                                           "le:s24/32>>8",  "le:u64/64X2>>0", "be:s1/8>>7"};
  const std::vector<std::string> tokens = {
      "le:", "be:", "s", "u", "/", "X", ">>", ">", "0", "1", "7", "8", "16", "32", "63", "64",
      "255", "256", "65536", "2147483647", "4294967296", "-1", "+1", " ", "\n", "X2147483647",
      ">>2147483647", "X268435456", "X1073741824"};
  int accepted = 0;
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator m(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), tokens);
    const std::string text = m.Mutate(m.Pick(corpus), 3);
    IioScanType probe;
    std::string ignored;
    if (ParseIioScanType(text, &probe, &ignored)) ++accepted;
    CheckScanType(text, &m, fuzz::Trace(seed, i, text));
    if (::testing::Test::HasFailure()) break;
  }
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, iterations);
}

// The values that overflowed int arithmetic (found by ScanTypes above):
// "storagebits/8 × repeat" and "realbits + shift" must not overflow.
TEST(IioParsersFuzz, ScanTypeRegressionHugeRepeatAndShift) {
  fuzz::Mutator m(kSeed, {});
  for (const char* text : {"le:s16/64X2147483647>>0", "le:s16/16X1073741824>>0",
                           "le:s16/64X268435456>>0", "le:s16/16X256>>0", "le:s16/16>>2147483647",
                           "le:s2147483647/16>>2147483647", "le:s2147483647/64>>0"}) {
    CheckScanType(text, &m, text);
    IioScanType type;
    std::string error;
    EXPECT_FALSE(ParseIioScanType(text, &type, &error)) << text;
  }
  // The kernel's largest repeat is still fine.
  IioScanType type;
  std::string error;
  ASSERT_TRUE(ParseIioScanType("le:s16/16X255>>0", &type, &error)) << error;
  EXPECT_EQ(type.bytes(), 510u);
}

TEST(IioParsersFuzz, MountMatrices) {
  const uint64_t seed = fuzz::Seed(kSeed + 1);
  const int iterations = fuzz::Iterations(kIterations);
  const std::vector<std::string> corpus = {
      "1, 0, 0; 0, 1, 0; 0, 0, 1", "0, -1, 0; 1, 0, 0; 0, 0, 1",
      "0.7071, 0.7071, 0; -0.7071, 0.7071, 0; 0, 0, 1\n", "-1, 0, 0; 0, 1, 0; 0, 0, -1",
      "1,0,0;0,1,0;0,0,1"};
  const std::vector<std::string> tokens = {",", ";", " ", "\n", "\t", "-", "+", ".", "e",
                                           "e-5", "nan", "inf", "1", "0", "0.7071", "1e308",
                                           "0x1", "1,", "0;"};
  int accepted = 0;
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator m(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), tokens);
    const std::string text = m.Mutate(m.Pick(corpus), 3);
    SCOPED_TRACE(fuzz::Trace(seed, i, text));
    Eigen::Matrix3d R = Eigen::Matrix3d::Constant(7.0);
    std::string error;
    if (!ParseIioMountMatrix(text, &R, &error)) {
      EXPECT_EQ(error.rfind("mount matrix '", 0), 0u) << error;
      EXPECT_EQ(R, Eigen::Matrix3d::Constant(7.0)) << "a rejected matrix was written";
    } else {
      ++accepted;
      ASSERT_TRUE(R.allFinite()) << R;
      EXPECT_LE((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-2)
          << R;
      Eigen::Matrix3d again;
      ASSERT_TRUE(ParseIioMountMatrix(FormatIioMountMatrix(R), &again, &error)) << error;
      EXPECT_EQ(again, R);
    }
    if (::testing::Test::HasFailure()) break;
  }
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, iterations);
}

// Regression (found by NumbersAndAvailableLists): "+-17" was read as -17.
TEST(IioParsersFuzz, NumberRegressionTwoSigns) {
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

TEST(IioParsersFuzz, NumbersAndAvailableLists) {
  const uint64_t seed = fuzz::Seed(kSeed + 2);
  const int iterations = fuzz::Iterations(kIterations);
  const std::vector<std::string> corpus = {"42\n", "-17", "0.000390625\n", "1.5e-3", " 100 ",
                                           "0.75 1.5 3 7.5\n", "[0.5 0.5 100]\n", "[1 1 1]"};
  const std::vector<std::string> tokens = {"+", "-", ".", "e", "E", " ", "\n", "\t", "[", "]",
                                           "nan", "inf", "0x", "1e400", "9223372036854775808"};
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator m(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), tokens);
    const std::string text = m.Mutate(m.Pick(corpus), 3);
    SCOPED_TRACE(fuzz::Trace(seed, i, text));
    const std::string_view trimmed = TrimIioValue(text);
    int64_t integer = 0;
    if (ParseIioInteger(text, &integer)) {
      EXPECT_TRUE(fuzz::IsPlainDecimal(trimmed, true)) << "accepted as an integer";
      EXPECT_EQ(integer, std::strtoll(std::string(trimmed).c_str(), nullptr, 10));
    }
    double number = 0.0;
    if (ParseIioDouble(text, &number)) {
      EXPECT_TRUE(fuzz::IsPlainDecimal(trimmed, false)) << "accepted as a number";
      EXPECT_TRUE(std::isfinite(number));
      EXPECT_EQ(number, std::strtod(std::string(trimmed).c_str(), nullptr));
    }
    std::vector<double> values;
    bool is_range = false;
    if (ParseIioAvailable(text, &values, &is_range)) {
      ASSERT_FALSE(values.empty());
      for (const double value : values) EXPECT_TRUE(std::isfinite(value));
      if (is_range) {
        ASSERT_EQ(values.size(), 3u);
        EXPECT_GT(values[1], 0.0);
        EXPECT_LE(values[0], values[2]);
      }
      const double chosen = ChooseNearestIioValue(values, is_range, number);
      EXPECT_TRUE(std::isfinite(chosen));
    }
    if (::testing::Test::HasFailure()) break;
  }
}

}  // namespace
}  // namespace compassd
