// CRC-32C (Castagnoli), the checksum of every byte format the library emits: wire blobs and comms
// messages. Shared here so that neither module has to include the other.
#pragma once

#include <cstdint>

#include "ddfsam/core/span.hpp"

namespace ddfsam {

/// Reflected polynomial 0x82F63B78, initial value and final xor 0xFFFFFFFF: "123456789" gives
/// 0xE3069283, the empty input 0.
std::uint32_t crc32c(Span<const std::uint8_t> bytes);

/// Incremental form: start from kCrc32cInit, feed the pieces in order through crc32cUpdate, then
/// crc32cFinish. crc32cFinish(crc32cUpdate(kCrc32cInit, b)) == crc32c(b).
constexpr std::uint32_t kCrc32cInit = 0xFFFFFFFFu;
std::uint32_t crc32cUpdate(std::uint32_t state, Span<const std::uint8_t> bytes);
inline std::uint32_t crc32cFinish(std::uint32_t state) { return state ^ 0xFFFFFFFFu; }

}  // namespace ddfsam
