// compassd — CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), the same
// checksum as zlib's crc32() and Python's zlib.crc32(), used to detect torn or
// edited state files.
#ifndef COMPASSD_DAEMON_CRC32_H_
#define COMPASSD_DAEMON_CRC32_H_

#include <cstdint>
#include <string_view>

namespace compassd {

uint32_t Crc32(std::string_view bytes) noexcept;

}  // namespace compassd

#endif  // COMPASSD_DAEMON_CRC32_H_
