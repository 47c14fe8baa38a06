// Bytes of a blob, little-endian and one at a time whatever the host (no struct copies, no
// unaligned loads), and the varints of q16 (docs/wire-format.md, "Conventions"). Private to
// lib/src/wire.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/wire/blob.hpp"

namespace ddfsam::wire::detail {

constexpr int kMaxVarintBytes = 4;  // zigzag(|k| <= 2^23) < 2^25 needs at most 4 x 7 bits

class ByteWriter {
 public:
  ByteWriter(std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  // Past the end nothing is written; the position keeps counting so overflow is detectable.
  void u8(std::uint8_t v) {
    if (pos_ < size_) data_[pos_] = v;
    else overflow_ = true;
    ++pos_;
  }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v));
    u8(static_cast<std::uint8_t>(v >> 8));
  }
  void u32(std::uint32_t v) {
    for (int k = 0; k < 4; ++k) u8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void u64(std::uint64_t v) {
    for (int k = 0; k < 8; ++k) u8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void varint(std::uint32_t v) {
    while (v >= 0x80u) {
      u8(static_cast<std::uint8_t>((v & 0x7Fu) | 0x80u));
      v >>= 7;
    }
    u8(static_cast<std::uint8_t>(v));
  }
  void patchU32(std::size_t at, std::uint32_t v) {
    for (std::size_t k = 0; k < 4; ++k)
      if (at + k < size_) data_[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
  }
  std::size_t position() const { return pos_; }
  bool overflowed() const { return overflow_; }

 private:
  std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  bool overflow_ = false;
};

class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  bool u8(std::uint8_t* v) {
    if (pos_ >= size_) return false;
    *v = data_[pos_++];
    return true;
  }
  bool u16(std::uint16_t* v) {
    std::uint64_t x = 0;
    if (!little(2, &x)) return false;
    *v = static_cast<std::uint16_t>(x);
    return true;
  }
  bool u32(std::uint32_t* v) {
    std::uint64_t x = 0;
    if (!little(4, &x)) return false;
    *v = static_cast<std::uint32_t>(x);
    return true;
  }
  /// LEB128, at most kMaxVarintBytes, shortest form only.
  DecodeError varint(std::uint32_t* v) {
    std::uint32_t x = 0;
    for (int k = 0; k < kMaxVarintBytes; ++k) {
      std::uint8_t byte = 0;
      if (!u8(&byte)) return DecodeError::kBadLength;  // the payload ends inside a varint
      x |= static_cast<std::uint32_t>(byte & 0x7Fu) << (7 * k);
      if ((byte & 0x80u) == 0) {
        if (k > 0 && byte == 0) return DecodeError::kBadEncoding;  // overlong
        *v = x;
        return DecodeError::kNone;
      }
    }
    return DecodeError::kBadEncoding;
  }
  std::size_t remaining() const { return size_ - pos_; }

 private:
  bool little(int bytes, std::uint64_t* v) {
    if (size_ - pos_ < static_cast<std::size_t>(bytes)) return false;
    std::uint64_t x = 0;
    for (int k = 0; k < bytes; ++k) x |= static_cast<std::uint64_t>(data_[pos_ + k]) << (8 * k);
    pos_ += static_cast<std::size_t>(bytes);
    *v = x;
    return true;
  }
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// `bytes` little-endian bytes at p, for fields read in place (the header, the checksum).
inline std::uint64_t readLittle(const std::uint8_t* p, int bytes) {
  std::uint64_t x = 0;
  for (int k = 0; k < bytes; ++k) x |= static_cast<std::uint64_t>(p[k]) << (8 * k);
  return x;
}

}  // namespace ddfsam::wire::detail
