#include "hardware/iio_scan.h"

#include <algorithm>
#include <charconv>
#include <numeric>

namespace compassd {
namespace {

bool IsPowerOfTwo(size_t value) { return value != 0 && (value & (value - 1)) == 0; }

// Parses an unsigned decimal at the front of *text and consumes it.
bool ConsumeNumber(std::string_view* text, int* value) {
  const char* end = text->data() + text->size();
  const auto [ptr, ec] = std::from_chars(text->data(), end, *value);
  if (ec != std::errc() || *value < 0) return false;
  text->remove_prefix(static_cast<size_t>(ptr - text->data()));
  return true;
}

bool Consume(std::string_view* text, std::string_view literal) {
  if (text->substr(0, literal.size()) != literal) return false;
  text->remove_prefix(literal.size());
  return true;
}

}  // namespace

int64_t IioScanType::min_raw() const noexcept {
  if (!is_signed) return 0;
  return realbits >= 64 ? INT64_MIN : -(int64_t{1} << (realbits - 1));
}

int64_t IioScanType::max_raw() const noexcept {
  if (realbits >= 64) return INT64_MAX;  // u64 beyond INT64_MAX is not representable anyway
  if (is_signed) return (int64_t{1} << (realbits - 1)) - 1;
  // In unsigned arithmetic: for u63, 2^63 - 1 computed as int64_t overflows
  // (found by test/fuzz/iio_fuzzer, "le:u63/64>>0").
  return static_cast<int64_t>((uint64_t{1} << realbits) - 1);
}

bool ParseIioScanType(std::string_view text, IioScanType* type, std::string* error) {
  const std::string original(text);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.remove_suffix(1);
  auto fail = [&](const std::string& why) {
    *error = "scan element type '" + original + "' " + why +
             " (expected [be|le]:[s|u]BITS/STORAGE[Xrepeat]>>SHIFT, e.g. le:s16/16>>0)";
    return false;
  };
  IioScanType parsed;
  if (Consume(&text, "be:")) {
    parsed.big_endian = true;
  } else if (Consume(&text, "le:")) {
    parsed.big_endian = false;
  } else {
    return fail("has no byte order 'be:' or 'le:'");
  }
  if (Consume(&text, "s")) {
    parsed.is_signed = true;
  } else if (Consume(&text, "u")) {
    parsed.is_signed = false;
  } else {
    return fail("has no sign 's' or 'u'");
  }
  if (!ConsumeNumber(&text, &parsed.realbits) || !Consume(&text, "/") ||
      !ConsumeNumber(&text, &parsed.storagebits)) {
    return fail("has no BITS/STORAGE");
  }
  if (Consume(&text, "X")) {
    // The kernel's struct iio_scan_type holds repeat in a u8 (and a larger
    // count would overflow bytes()).
    if (!ConsumeNumber(&text, &parsed.repeat) || parsed.repeat < 1 || parsed.repeat > 255) {
      return fail("has a bad repeat count");
    }
  }
  if (!Consume(&text, ">>") || !ConsumeNumber(&text, &parsed.shift) || !text.empty()) {
    return fail("has no '>>SHIFT' at its end");
  }
  if (parsed.storagebits != 8 && parsed.storagebits != 16 && parsed.storagebits != 32 &&
      parsed.storagebits != 64) {
    return fail("has a storage size that is not 8, 16, 32 or 64 bits");
  }
  // realbits + shift <= storagebits, written so that huge values cannot overflow.
  if (parsed.realbits < 1 || parsed.realbits > parsed.storagebits ||
      parsed.shift > parsed.storagebits - parsed.realbits) {
    return fail("has bits + shift larger than its storage");
  }
  *type = parsed;
  return true;
}

int64_t DecodeIioScanElement(const uint8_t* element, const IioScanType& type,
                             int repeat_index) noexcept {
  const int bytes = type.storagebits / 8;
  const uint8_t* p = element + static_cast<ptrdiff_t>(repeat_index) * bytes;
  uint64_t word = 0;
  if (type.big_endian) {
    for (int i = 0; i < bytes; ++i) word = (word << 8) | p[i];
  } else {
    for (int i = bytes - 1; i >= 0; --i) word = (word << 8) | p[i];
  }
  word >>= type.shift;
  if (type.realbits < 64) {
    const uint64_t mask = (uint64_t{1} << type.realbits) - 1;
    word &= mask;
    if (type.is_signed && (word >> (type.realbits - 1)) != 0) word |= ~mask;
  } else if (!type.is_signed && word > static_cast<uint64_t>(INT64_MAX)) {
    // A u64 value past INT64_MAX is not representable: saturate (as max_raw
    // says) instead of wrapping negative (found by test/fuzz/iio_fuzzer).
    return INT64_MAX;
  }
  return static_cast<int64_t>(word);
}

int IioScanLayout::Add(int scan_index, const IioScanType& type) {
  elements_.push_back({scan_index, type, 0});
  scan_bytes_ = 0;
  return static_cast<int>(elements_.size()) - 1;
}

bool IioScanLayout::Finalize(std::string* error) {
  std::vector<size_t> order(elements_.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [this](size_t a, size_t b) {
    return elements_[a].scan_index < elements_[b].scan_index;
  });
  size_t bytes = 0;
  size_t largest = 1;
  for (size_t i = 0; i < order.size(); ++i) {
    Element& element = elements_[order[i]];
    if (i > 0 && elements_[order[i - 1]].scan_index == element.scan_index) {
      *error = "two scan elements share index " + std::to_string(element.scan_index);
      return false;
    }
    const size_t length = element.type.bytes();
    if (!IsPowerOfTwo(length)) {
      *error = "scan element with index " + std::to_string(element.scan_index) + " takes " +
               std::to_string(length) + " bytes (storage " +
               std::to_string(element.type.storagebits) + " bits × repeat " +
               std::to_string(element.type.repeat) +
               "), which the IIO alignment rule cannot place; compassd reads only "
               "channels whose element size is a power of two";
      return false;
    }
    bytes = (bytes + length - 1) / length * length;
    element.offset = bytes;
    bytes += length;
    largest = std::max(largest, length);
  }
  scan_bytes_ = (bytes + largest - 1) / largest * largest;
  return true;
}

}  // namespace compassd
