// compassd — IIO buffered-mode scans: element types, layout, decoding.
//
// In buffered mode the kernel pushes "scans" into /dev/iio:deviceN: one
// record per trigger holding every enabled channel, ordered by its
// scan_elements/*_index. The IIO ABI (Documentation/ABI/testing/
// sysfs-bus-iio, "scan_elements/*_type"; Documentation/iio/iio_devbuf.rst
// in newer kernels; iio_compute_scan_bytes() in
// drivers/iio/industrialio-buffer.c) fixes the layout:
//
//   * each element takes storagebits/8 bytes (× repeat) and starts at an
//     offset that is a multiple of its own size;
//   * the timestamp (an s64, "le:s64/64>>0") follows the same rule, so it is
//     8-byte aligned;
//   * the scan's total size is padded to a multiple of its largest element.
//
// An element's type reads  [be|le]:[s|u]realbits/storagebits[Xrepeat]>>shift
// and its value is: load `storagebits` in the given byte order, shift right
// by `shift`, keep the low `realbits` bits and sign-extend them if 's'.
//
// Decoding (DecodeIioScanElement) does not allocate and is used in the
// realtime loop; parsing and layout run in Open().
#ifndef COMPASSD_HARDWARE_IIO_SCAN_H_
#define COMPASSD_HARDWARE_IIO_SCAN_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace compassd {

struct IioScanType {
  bool big_endian = false;
  bool is_signed = true;
  int realbits = 16;     // 1..64, <= storagebits
  int storagebits = 16;  // 8, 16, 32 or 64
  int shift = 0;         // realbits + shift <= storagebits
  int repeat = 1;        // >1: several values of one channel in one element

  // Bytes one element occupies in a scan (storagebits/8 × repeat).
  size_t bytes() const noexcept { return static_cast<size_t>(storagebits / 8 * repeat); }
  // Smallest and largest raw value the element can hold: a raw value at one
  // of these limits is treated as saturated by the sources.
  int64_t min_raw() const noexcept;
  int64_t max_raw() const noexcept;
};

// Parses a scan_elements *_type string ("be:s12/16>>4", "le:s16/16X3>>0").
// *error quotes the text and says which part is wrong.
bool ParseIioScanType(std::string_view text, IioScanType* type, std::string* error);

// Loads one element of `type` at `element` and returns the sign- or
// zero-extended value (for repeat > 1, value `repeat_index`).
int64_t DecodeIioScanElement(const uint8_t* element, const IioScanType& type,
                             int repeat_index = 0) noexcept;

// Byte layout of a scan: add the enabled elements (any order), then
// Finalize() sorts them by scan index and assigns offsets.
class IioScanLayout {
 public:
  // Returns the element's handle (position in insertion order).
  int Add(int scan_index, const IioScanType& type);
  // Computes offsets; false (with *error) when a type cannot be laid out
  // (storage not a power of two bytes, e.g. a repeat of 3 × 16 bits — the
  // kernel's ALIGN() is undefined for it).
  bool Finalize(std::string* error);

  size_t offset(int handle) const { return elements_[static_cast<size_t>(handle)].offset; }
  const IioScanType& type(int handle) const { return elements_[static_cast<size_t>(handle)].type; }
  size_t scan_bytes() const { return scan_bytes_; }

 private:
  struct Element {
    int scan_index;
    IioScanType type;
    size_t offset;
  };
  std::vector<Element> elements_;
  size_t scan_bytes_ = 0;
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_SCAN_H_
