#include "ddfsam/core/crc32c.hpp"

namespace ddfsam {
namespace {

// A 256-entry table built at compile time (1 KiB of read-only data): one lookup per byte is fast
// enough for radio-sized inputs and needs no CPU extension.
constexpr std::uint32_t kCrc32cPolynomial = 0x82F63B78u;  // reflected Castagnoli

struct CrcTable {
  std::uint32_t entries[256];
  constexpr CrcTable() : entries() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int bit = 0; bit < 8; ++bit) c = (c & 1u) != 0 ? (c >> 1) ^ kCrc32cPolynomial : c >> 1;
      entries[i] = c;
    }
  }
};
constexpr CrcTable kCrcTable{};

}  // namespace

std::uint32_t crc32cUpdate(std::uint32_t state, Span<const std::uint8_t> bytes) {
  for (std::size_t k = 0; k < bytes.size(); ++k)
    state = kCrcTable.entries[(state ^ bytes.data()[k]) & 0xFFu] ^ (state >> 8);
  return state;
}

std::uint32_t crc32c(Span<const std::uint8_t> bytes) { return crc32cFinish(crc32cUpdate(kCrc32cInit, bytes)); }

}  // namespace ddfsam
