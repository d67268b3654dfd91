#pragma once
// CRC-32 as PNG chunks and the checkpoint file use it (IEEE 802.3 / ISO 3309: reflected polynomial
// 0xEDB88320, initial value and final XOR 0xFFFFFFFF). crc32(b, n, crc32(a, m)) is the CRC of a
// followed by b, so long inputs can be checked in pieces.
#include <cstddef>
#include <cstdint>

namespace mondi {

uint32_t crc32(const void* data, std::size_t n, uint32_t crc = 0);

}  // namespace mondi
