#include "engine/crc32.h"

#include <array>
#include <bit>
#include <cstring>

namespace mondi {
namespace {

// Slicing-by-8 tables: T[0] is the classic byte table, T[j][i] = (T[j-1][i] >> 8) ^ T[0][T[j-1][i] & 0xFF]
// advances a byte by j more zero bytes, so 8 input bytes are folded per step with 8 independent lookups.
using CrcTables = std::array<std::array<uint32_t, 256>, 8>;
const CrcTables& crc_tables() {
  static const CrcTables t = [] {
    CrcTables a{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      a[0][i] = c;
    }
    for (int j = 1; j < 8; ++j)
      for (uint32_t i = 0; i < 256; ++i) a[j][i] = (a[j - 1][i] >> 8) ^ a[0][a[j - 1][i] & 0xFF];
    return a;
  }();
  return t;
}

}  // namespace

uint32_t crc32(const void* data, std::size_t n, uint32_t crc) {
  const CrcTables& t = crc_tables();
  const uint8_t* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  std::size_t i = 0;
  static_assert(std::endian::native == std::endian::little, "the 8-byte fold reads little-endian words");
  for (; i + 8 <= n; i += 8) {
    uint32_t lo, hi;
    std::memcpy(&lo, p + i, 4);
    std::memcpy(&hi, p + i + 4, 4);
    lo ^= crc;
    crc = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFF] ^ t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
  }
  for (; i < n; ++i) crc = t[0][(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

}  // namespace mondi
