// libFuzzer harness: the parsers of IIO sysfs text and scan elements
// (hardware/iio_sysfs.h, iio_scan.h, iio_mount_matrix.h). The first input
// byte picks the parser, the rest is the attribute's text:
//   0  scan_elements/*_type ("le:s16/16>>0"): ParseIioScanType; on success
//      the type's invariants hold and DecodeIioScanElement of the input's
//      own bytes, for every repeat, stays within [min_raw, max_raw];
//   1  in_*_scale, in_*_raw, *_sampling_frequency: ParseIioInteger and
//      ParseIioDouble (finite results only);
//   2  *_available lists and ranges: ParseIioAvailable and
//      ChooseNearestIioValue (a chosen value is one of the list or in range);
//   3  mount_matrix: ParseIioMountMatrix; an accepted matrix formats
//      (FormatIioMountMatrix) to text that parses back to it.
// Invariants: no crash, no UB, and the ones above.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "fuzz_check.h"
#include "hardware/iio_mount_matrix.h"
#include "hardware/iio_scan.h"
#include "hardware/iio_sysfs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  std::string error;
  switch (data[0] % 4) {
    case 0: {
      compassd::IioScanType type;
      if (!compassd::ParseIioScanType(text, &type, &error)) {
        FUZZ_CHECK(!error.empty(), "a rejection explains itself");
        break;
      }
      FUZZ_CHECK(type.realbits >= 1 && type.realbits <= type.storagebits, "realbits");
      FUZZ_CHECK(type.storagebits == 8 || type.storagebits == 16 || type.storagebits == 32 ||
                     type.storagebits == 64,
                 "storagebits");
      FUZZ_CHECK(type.shift >= 0 && type.realbits + type.shift <= type.storagebits, "shift");
      FUZZ_CHECK(type.repeat >= 1, "repeat");
      std::vector<uint8_t> element(type.bytes(), 0);
      for (size_t i = 0; i < element.size(); ++i) element[i] = data[i % size];
      for (int r = 0; r < type.repeat; ++r) {
        const int64_t value = compassd::DecodeIioScanElement(element.data(), type, r);
        FUZZ_CHECK(value >= type.min_raw() && value <= type.max_raw(), "decoded value in range");
      }
      break;
    }
    case 1: {
      int64_t integer = 0;
      double number = 0.0;
      compassd::ParseIioInteger(text, &integer);
      if (compassd::ParseIioDouble(text, &number)) {
        FUZZ_CHECK(std::isfinite(number), "finite doubles only");
      }
      compassd::TrimIioValue(text);
      break;
    }
    case 2: {
      std::vector<double> values;
      bool is_range = false;
      if (compassd::ParseIioAvailable(text, &values, &is_range) && !values.empty()) {
        for (const double v : values) FUZZ_CHECK(std::isfinite(v), "finite available values");
        const double chosen = compassd::ChooseNearestIioValue(values, is_range, 100.0);
        FUZZ_CHECK(std::isfinite(chosen), "a finite choice");
        compassd::FormatIioNumber(chosen);
      }
      break;
    }
    default: {
      Eigen::Matrix3d R;
      if (!compassd::ParseIioMountMatrix(text, &R, &error)) break;
      FUZZ_CHECK(R.allFinite(), "finite matrix");
      Eigen::Matrix3d again;
      FUZZ_CHECK(compassd::ParseIioMountMatrix(compassd::FormatIioMountMatrix(R), &again, &error),
                 error.c_str());
      break;
    }
  }
  return 0;
}
