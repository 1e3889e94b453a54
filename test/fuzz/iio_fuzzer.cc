// libFuzzer harness: the parsers of IIO sysfs text and scan elements
// (hardware/iio_sysfs.h, iio_scan.h, iio_mount_matrix.h). The first input
// byte picks the parser, the rest is the attribute's text (for scan types,
// the input's bytes repeated are also the scan element decoded with it):
//   0  scan_elements/*_type ("le:s16/16>>0"): ParseIioScanType. Accepted ⇒
//      storage 8/16/32/64 bits, 1 <= realbits, realbits + shift <= storage,
//      1 <= repeat <= 255 (the kernel's struct iio_scan_type holds u8
//      fields), bytes() = storage/8 × repeat, the canonical spelling parses
//      to the same type, and DecodeIioScanElement agrees bit for bit with a
//      reference decoder and stays within [min_raw, max_raw]. Rejected ⇒ the
//      message quotes the text and the output is untouched;
//   1  in_*_scale, in_*_raw, *_sampling_frequency: ParseIioInteger /
//      ParseIioDouble accept only a plain decimal number with at most one
//      sign ("nothing else"), finite, equal to strtoll's / strtod's reading;
//   2  *_available lists and ranges: ParseIioAvailable gives finite values,
//      a range has 3 with step > 0 and min <= max; ChooseNearestIioValue
//      gives a finite choice;
//   3  mount_matrix: ParseIioMountMatrix accepts 9 finite numbers with R·Rᵀ
//      within 1e-2 of I, and FormatIioMountMatrix parses back to the same
//      matrix; rejected ⇒ the message quotes the text, the output untouched.
// These are the invariants of the retired mutation test
// iio_parsers_fuzz_test (its regression cases stay in
// test/hardware/iio_parsers_regression_test.cc).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "fuzz_check.h"
#include "hardware/iio_mount_matrix.h"
#include "hardware/iio_scan.h"
#include "hardware/iio_sysfs.h"

namespace {

using compassd::IioScanType;

std::string Canonical(const IioScanType& type) {
  std::string text = std::string(type.big_endian ? "be:" : "le:") + (type.is_signed ? "s" : "u") +
                     std::to_string(type.realbits) + "/" + std::to_string(type.storagebits);
  if (type.repeat > 1) text += "X" + std::to_string(type.repeat);
  return text + ">>" + std::to_string(type.shift);
}

// Bit-by-bit reference: bit k of the value is bit (shift + k) of the
// storage word, whose byte order the type gives; u64 past INT64_MAX
// saturates (iio_scan.cc).
int64_t ReferenceDecode(const uint8_t* element, const IioScanType& type, int repeat_index) {
  const int bytes = type.storagebits / 8;
  const uint8_t* p = element + repeat_index * bytes;
  uint64_t value = 0;
  for (int k = 0; k < type.realbits; ++k) {
    const int bit = type.shift + k;
    const int byte = type.big_endian ? bytes - 1 - bit / 8 : bit / 8;
    if ((p[byte] >> (bit % 8)) & 1) value |= uint64_t{1} << k;
  }
  if (type.is_signed && type.realbits < 64 && ((value >> (type.realbits - 1)) & 1)) {
    value |= ~((uint64_t{1} << type.realbits) - 1);
  }
  if (!type.is_signed && value > static_cast<uint64_t>(INT64_MAX)) return INT64_MAX;
  return static_cast<int64_t>(value);
}

void ScanType(std::string_view text, std::string_view element_bytes) {
  IioScanType type;
  type.repeat = -7;  // must stay untouched on failure
  std::string error;
  if (!compassd::ParseIioScanType(text, &type, &error)) {
    FUZZ_CHECK(type.repeat == -7, "a rejected type is not written");
    FUZZ_CHECK(error.rfind("scan element type '" + std::string(text) + "' ", 0) == 0,
               "a rejection quotes the text");
    return;
  }
  FUZZ_CHECK(type.storagebits == 8 || type.storagebits == 16 || type.storagebits == 32 ||
                 type.storagebits == 64,
             "storagebits");
  FUZZ_CHECK(type.realbits >= 1 && type.shift >= 0 &&
                 int64_t{type.realbits} + type.shift <= type.storagebits,
             "realbits and shift");
  FUZZ_CHECK(type.repeat >= 1 && type.repeat <= 255, "repeat is the kernel's u8, at least 1");
  FUZZ_CHECK(static_cast<int64_t>(type.bytes()) == int64_t{type.storagebits} / 8 * type.repeat,
             "bytes()");
  IioScanType again;
  FUZZ_CHECK(compassd::ParseIioScanType(Canonical(type), &again, &error), error.c_str());
  FUZZ_CHECK(Canonical(again) == Canonical(type), "the canonical spelling round-trips");
  std::vector<uint8_t> element(type.bytes(), 0);
  for (size_t i = 0; i < element.size(); ++i) {
    element[i] = static_cast<uint8_t>(element_bytes[i % element_bytes.size()]);
  }
  for (int r = 0; r < type.repeat; ++r) {
    const int64_t value = compassd::DecodeIioScanElement(element.data(), type, r);
    FUZZ_CHECK(value == ReferenceDecode(element.data(), type, r), "decoder = reference");
    FUZZ_CHECK(value >= type.min_raw() && value <= type.max_raw(), "decoded value in range");
  }
}

void Numbers(std::string_view text) {
  const std::string_view trimmed = compassd::TrimIioValue(text);
  int64_t integer = 0;
  if (compassd::ParseIioInteger(text, &integer)) {
    FUZZ_CHECK(compassd::fuzz::IsPlainDecimal(trimmed, true), "only plain integers");
    FUZZ_CHECK(integer == std::strtoll(std::string(trimmed).c_str(), nullptr, 10), "= strtoll");
  }
  double number = 0.0;
  if (compassd::ParseIioDouble(text, &number)) {
    FUZZ_CHECK(compassd::fuzz::IsPlainDecimal(trimmed, false), "only plain numbers");
    FUZZ_CHECK(std::isfinite(number), "finite doubles only");
    FUZZ_CHECK(number == std::strtod(std::string(trimmed).c_str(), nullptr), "= strtod");
  }
}

void Available(std::string_view text) {
  std::vector<double> values;
  bool is_range = false;
  if (!compassd::ParseIioAvailable(text, &values, &is_range)) return;
  FUZZ_CHECK(!values.empty(), "an accepted list has values");
  for (const double v : values) FUZZ_CHECK(std::isfinite(v), "finite available values");
  if (is_range) {
    FUZZ_CHECK(values.size() == 3 && values[1] > 0.0 && values[0] <= values[2],
               "a range is [min step max], step > 0, min <= max");
  }
  const double chosen = compassd::ChooseNearestIioValue(values, is_range, 100.0);
  FUZZ_CHECK(std::isfinite(chosen), "a finite choice");
  compassd::FormatIioNumber(chosen);
}

void MountMatrix(std::string_view text) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Constant(7.0);
  std::string error;
  if (!compassd::ParseIioMountMatrix(text, &R, &error)) {
    FUZZ_CHECK(error.rfind("mount matrix '", 0) == 0, "a rejection quotes the text");
    FUZZ_CHECK(R == Eigen::Matrix3d::Constant(7.0), "a rejected matrix is not written");
    return;
  }
  FUZZ_CHECK(R.allFinite(), "finite matrix");
  FUZZ_CHECK((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-2,
             "a rotation within 1e-2");
  Eigen::Matrix3d again;
  FUZZ_CHECK(compassd::ParseIioMountMatrix(compassd::FormatIioMountMatrix(R), &again, &error),
             error.c_str());
  FUZZ_CHECK(again == R, "FormatIioMountMatrix round trip");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 4) {
    case 0:
      ScanType(text, std::string_view(reinterpret_cast<const char*>(data), size));
      break;
    case 1: Numbers(text); break;
    case 2: Available(text); break;
    default: MountMatrix(text); break;
  }
  return 0;
}
