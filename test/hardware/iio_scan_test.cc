// Tests of IIO scan types, scan layout (the kernel's alignment rules) and
// element decoding for every byte order / sign / storage / shift
// combination, from byte buffers built here independently of the decoder.
#include "hardware/iio_scan.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>

namespace compassd {
namespace {

TEST(IioScanType, ParsesWhatDriversPrint) {
  IioScanType type;
  std::string error;
  ASSERT_TRUE(ParseIioScanType("be:s12/16>>4\n", &type, &error)) << error;  // mxc4005
  EXPECT_TRUE(type.big_endian);
  EXPECT_TRUE(type.is_signed);
  EXPECT_EQ(type.realbits, 12);
  EXPECT_EQ(type.storagebits, 16);
  EXPECT_EQ(type.shift, 4);
  EXPECT_EQ(type.repeat, 1);
  EXPECT_EQ(type.min_raw(), -2048);
  EXPECT_EQ(type.max_raw(), 2047);

  ASSERT_TRUE(ParseIioScanType("le:u16/32>>0", &type, &error)) << error;
  EXPECT_FALSE(type.big_endian);
  EXPECT_FALSE(type.is_signed);
  EXPECT_EQ(type.min_raw(), 0);
  EXPECT_EQ(type.max_raw(), 65535);

  // The widest unsigned types: 2^63 - 1 must not be computed in int64_t
  // (found by test/fuzz/iio_fuzzer: UBSan, signed overflow).
  ASSERT_TRUE(ParseIioScanType("le:u63/64>>0", &type, &error)) << error;
  EXPECT_EQ(type.max_raw(), INT64_MAX);
  ASSERT_TRUE(ParseIioScanType("le:u62/64>>1", &type, &error)) << error;
  EXPECT_EQ(type.max_raw(), (int64_t{1} << 62) - 1);
  ASSERT_TRUE(ParseIioScanType("le:s63/64>>0", &type, &error)) << error;
  EXPECT_EQ(type.min_raw(), -(int64_t{1} << 62));
  EXPECT_EQ(type.max_raw(), (int64_t{1} << 62) - 1);
  // u64 past INT64_MAX saturates instead of decoding negative.
  ASSERT_TRUE(ParseIioScanType("le:u64/64>>0", &type, &error)) << error;
  const uint8_t all_ones[8] = {0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff};
  EXPECT_EQ(DecodeIioScanElement(all_ones, type, 0), INT64_MAX);
  EXPECT_EQ(type.min_raw(), 0);
  ASSERT_TRUE(ParseIioScanType("le:s64/64>>0", &type, &error)) << error;  // timestamp
  EXPECT_EQ(type.bytes(), 8u);
  ASSERT_TRUE(ParseIioScanType("le:s16/16X4>>0", &type, &error)) << error;  // quaternion
  EXPECT_EQ(type.repeat, 4);
  EXPECT_EQ(type.bytes(), 8u);
}

TEST(IioScanType, RejectsGarbageClearly) {
  IioScanType type;
  std::string error;
  struct Case {
    const char* text;
    const char* why;
  };
  for (const Case& c : {Case{"xe:s16/16>>0", "byte order"}, Case{"le:x16/16>>0", "sign"},
                        Case{"le:s16>>0", "BITS/STORAGE"}, Case{"le:s16/16", ">>SHIFT"},
                        Case{"le:s16/16>>0junk", ">>SHIFT"}, Case{"le:s16/24>>0", "not 8, 16"},
                        Case{"le:s16/16>>4", "larger than its storage"},
                        Case{"le:s16/16X0>>0", "repeat"}, Case{"", "byte order"}}) {
    EXPECT_FALSE(ParseIioScanType(c.text, &type, &error)) << c.text;
    EXPECT_NE(error.find(c.why), std::string::npos) << c.text << ": " << error;
    EXPECT_NE(error.find(std::string("'") + c.text + "'"), std::string::npos) << error;
  }
}

// Builds the bytes of one element independently of the decoder: the value's
// low realbits bits, shifted, with every bit outside them set to 1 (so a
// decoder that forgets to mask fails), written in the given byte order.
std::vector<uint8_t> Encode(const IioScanType& type, int64_t value) {
  const int bytes = type.storagebits / 8;
  const uint64_t field_mask =
      type.realbits >= 64 ? ~uint64_t{0} : ((uint64_t{1} << type.realbits) - 1);
  const uint64_t storage_mask =
      type.storagebits >= 64 ? ~uint64_t{0} : ((uint64_t{1} << type.storagebits) - 1);
  uint64_t word = (static_cast<uint64_t>(value) & field_mask) << type.shift;
  word |= storage_mask & ~(field_mask << type.shift);  // junk in the unused bits
  std::vector<uint8_t> out(static_cast<size_t>(bytes));
  for (int i = 0; i < bytes; ++i) {
    const uint8_t byte = static_cast<uint8_t>(word >> (8 * i));
    out[static_cast<size_t>(type.big_endian ? bytes - 1 - i : i)] = byte;
  }
  return out;
}

TEST(IioScanDecode, EveryTypeCombination) {
  std::mt19937_64 random(42);
  int cases = 0;
  for (const bool big_endian : {false, true}) {
    for (const bool is_signed : {false, true}) {
      for (const int storage : {8, 16, 32, 64}) {
        for (const int realbits : {storage, storage - 4, storage / 2 + 1, 1}) {
          if (realbits < 1 || (is_signed && realbits < 2)) continue;
          for (const int shift : {0, storage - realbits, (storage - realbits) / 2}) {
            IioScanType type;
            type.big_endian = big_endian;
            type.is_signed = is_signed;
            type.storagebits = storage;
            type.realbits = realbits;
            type.shift = shift;
            const std::string name = std::string(big_endian ? "be:" : "le:") +
                                     (is_signed ? "s" : "u") + std::to_string(realbits) + "/" +
                                     std::to_string(storage) + ">>" + std::to_string(shift);
            IioScanType parsed;
            std::string error;
            ASSERT_TRUE(ParseIioScanType(name, &parsed, &error)) << error;
            std::vector<int64_t> values = {type.min_raw(), type.max_raw(), 0, 1};
            if (is_signed) values.push_back(-1);
            for (int i = 0; i < 8; ++i) {
              const uint64_t r = random();
              const int64_t lo = type.min_raw(), hi = type.max_raw();
              if (realbits >= 63) {
                values.push_back(static_cast<int64_t>(is_signed ? r : r >> 1));
              } else {
                values.push_back(lo + static_cast<int64_t>(r % static_cast<uint64_t>(hi - lo + 1)));
              }
            }
            for (const int64_t value : values) {
              const std::vector<uint8_t> bytes = Encode(parsed, value);
              EXPECT_EQ(DecodeIioScanElement(bytes.data(), parsed), value) << name;
              ++cases;
            }
          }
        }
      }
    }
  }
  EXPECT_GT(cases, 500);
}

TEST(IioScanDecode, KnownDriverBytes) {
  IioScanType type;
  std::string error;
  // mxc4005: register pair 0xFF 0xF0 = -1 (12 bits left-justified).
  ASSERT_TRUE(ParseIioScanType("be:s12/16>>4", &type, &error));
  const uint8_t minus_one[] = {0xFF, 0xF0};
  EXPECT_EQ(DecodeIioScanElement(minus_one, type), -1);
  const uint8_t plus_512[] = {0x20, 0x00};
  EXPECT_EQ(DecodeIioScanElement(plus_512, type), 512);
  // hmc5883l overflow code 0xF000 = -4096.
  ASSERT_TRUE(ParseIioScanType("be:s16/16>>0", &type, &error));
  const uint8_t overflow[] = {0xF0, 0x00};
  EXPECT_EQ(DecodeIioScanElement(overflow, type), -4096);
  // Repeat: the second of four LE s16 values.
  ASSERT_TRUE(ParseIioScanType("le:s16/16X4>>0", &type, &error));
  const uint8_t quad[] = {1, 0, 0xFE, 0xFF, 3, 0, 4, 0};
  EXPECT_EQ(DecodeIioScanElement(quad, type, 1), -2);
  EXPECT_EQ(DecodeIioScanElement(quad, type, 3), 4);
}

IioScanType Type(const char* text) {
  IioScanType type;
  std::string error;
  EXPECT_TRUE(ParseIioScanType(text, &type, &error)) << error;
  return type;
}

TEST(IioScanLayout, KernelAlignmentRules) {
  {  // mxc4005 / hmc5883l: 3 × 16-bit + timestamp → ts at 8, 16 bytes.
    IioScanLayout layout;
    const int ts = layout.Add(3, Type("le:s64/64>>0"));
    const int x = layout.Add(0, Type("be:s12/16>>4"));
    const int y = layout.Add(1, Type("be:s12/16>>4"));
    const int z = layout.Add(2, Type("be:s12/16>>4"));
    std::string error;
    ASSERT_TRUE(layout.Finalize(&error)) << error;
    EXPECT_EQ(layout.offset(x), 0u);
    EXPECT_EQ(layout.offset(y), 2u);
    EXPECT_EQ(layout.offset(z), 4u);
    EXPECT_EQ(layout.offset(ts), 8u);
    EXPECT_EQ(layout.scan_bytes(), 16u);
  }
  {  // bmc150_magn: 3 × 32-bit + timestamp → ts at 16, 24 bytes.
    IioScanLayout layout;
    for (int i = 0; i < 3; ++i) layout.Add(i, Type("le:s32/32>>0"));
    const int ts = layout.Add(3, Type("le:s64/64>>0"));
    std::string error;
    ASSERT_TRUE(layout.Finalize(&error)) << error;
    EXPECT_EQ(layout.offset(2), 8u);
    EXPECT_EQ(layout.offset(ts), 16u);
    EXPECT_EQ(layout.scan_bytes(), 24u);
  }
  {  // mag3110 with temperature: 3 × s16, s8 at 6, ts at 8.
    IioScanLayout layout;
    for (int i = 0; i < 3; ++i) layout.Add(i, Type("be:s16/16>>0"));
    const int temp = layout.Add(3, Type("be:s8/8>>0"));
    const int ts = layout.Add(4, Type("le:s64/64>>0"));
    std::string error;
    ASSERT_TRUE(layout.Finalize(&error)) << error;
    EXPECT_EQ(layout.offset(temp), 6u);
    EXPECT_EQ(layout.offset(ts), 8u);
    EXPECT_EQ(layout.scan_bytes(), 16u);
  }
  {  // Without timestamp: 3 × s16 pads to 6; u8 + s32 + u8 → 0, 4, 8, size 12.
    IioScanLayout a;
    for (int i = 0; i < 3; ++i) a.Add(i, Type("le:s16/16>>0"));
    std::string error;
    ASSERT_TRUE(a.Finalize(&error));
    EXPECT_EQ(a.scan_bytes(), 6u);
    IioScanLayout b;
    b.Add(0, Type("le:u8/8>>0"));
    const int mid = b.Add(1, Type("le:s32/32>>0"));
    const int last = b.Add(2, Type("le:u8/8>>0"));
    ASSERT_TRUE(b.Finalize(&error));
    EXPECT_EQ(b.offset(mid), 4u);
    EXPECT_EQ(b.offset(last), 8u);
    EXPECT_EQ(b.scan_bytes(), 12u);
  }
  {  // Repeat X4 of 16 bits = 8-byte element, aligned to 8.
    IioScanLayout layout;
    layout.Add(0, Type("le:s16/16>>0"));
    const int quat = layout.Add(1, Type("le:s16/16X4>>0"));
    std::string error;
    ASSERT_TRUE(layout.Finalize(&error)) << error;
    EXPECT_EQ(layout.offset(quat), 8u);
    EXPECT_EQ(layout.scan_bytes(), 16u);
  }
  {  // Repeat X3 of 16 bits = 6 bytes: rejected with the reason.
    IioScanLayout layout;
    layout.Add(0, Type("le:s16/16X3>>0"));
    std::string error;
    EXPECT_FALSE(layout.Finalize(&error));
    EXPECT_NE(error.find("takes 6 bytes (storage 16 bits × repeat 3)"), std::string::npos)
        << error;
  }
  {  // Duplicate index.
    IioScanLayout layout;
    layout.Add(0, Type("le:s16/16>>0"));
    layout.Add(0, Type("le:s16/16>>0"));
    std::string error;
    EXPECT_FALSE(layout.Finalize(&error));
    EXPECT_NE(error.find("share index 0"), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace compassd
