#include "blob_header.hpp"

namespace ddfsam::wire {
namespace detail {
namespace {

// Field offsets (docs/wire-format.md, "Header"); magic at 0.
constexpr std::size_t kOffsetVersion = 4;
constexpr std::size_t kOffsetFlags = 5;
constexpr std::size_t kOffsetRobot = 6;
constexpr std::size_t kOffsetSequence = 8;
constexpr std::size_t kOffsetTimestamp = 12;
constexpr std::size_t kOffsetCount = 20;
constexpr std::size_t kOffsetPrecision = 22;
constexpr std::size_t kOffsetReserved = 23;
constexpr std::size_t kOffsetPayloadBytes = 24;

struct Sizes {
  std::uint64_t n = 0;       // landmarks
  std::uint64_t m = 0;       // unknowns, 2n
  std::uint64_t values = 0;  // entries of R (packed) and d
};

Sizes sizesFor(std::uint64_t n) {
  Sizes s;
  s.n = n;
  s.m = 2 * n;
  s.values = s.m * (s.m + 1) / 2 + s.m;
  return s;
}

// Payload bytes, smallest and largest, for `n` landmarks (ids: 2 bytes, point: 8 bytes each).
void payloadRange(std::uint64_t n, Precision p, std::uint64_t* lo, std::uint64_t* hi) {
  const Sizes s = sizesFor(n);
  const std::uint64_t fixed = 10 * s.n;
  switch (p) {
    case Precision::kFloat32: *lo = *hi = fixed + 4 * s.values; return;
    case Precision::kFloat16: *lo = *hi = fixed + 2 * s.values; return;
    case Precision::kQuant16:
      *lo = fixed + s.m + s.values;
      *hi = fixed + s.m + kMaxVarintBytes * s.values;
      return;
  }
  *lo = *hi = 0;
}

}  // namespace

bool validPrecision(Precision p) {
  return p == Precision::kFloat32 || p == Precision::kFloat16 || p == Precision::kQuant16;
}

void writeHeader(ByteWriter& w, const condensed::CondensedGraph& graph, Precision precision) {
  for (int k = 0; k < 4; ++k) w.u8(kMagic[k]);
  w.u8(kVersion);
  w.u8(0);  // flags
  w.u16(graph.robot_id);
  w.u32(graph.sequence);
  w.u64(graph.timestamp);
  w.u16(static_cast<std::uint16_t>(graph.numLandmarks()));
  w.u8(static_cast<std::uint8_t>(precision));
  w.u8(0);  // reserved
  w.u32(0);  // payload length, patched by patchPayloadLength()
}

void patchPayloadLength(ByteWriter& w, std::uint32_t payload_bytes) {
  w.patchU32(kOffsetPayloadBytes, payload_bytes);
}

DecodeError parseHeader(Span<const std::uint8_t> in, BlobHeader* h) {
  if (in.size() < kHeaderBytes) return DecodeError::kTruncated;
  const std::uint8_t* p = in.data();
  for (int k = 0; k < 4; ++k)
    if (p[k] != kMagic[k]) return DecodeError::kBadMagic;
  if (p[kOffsetVersion] != kVersion) return DecodeError::kBadVersion;
  if (p[kOffsetFlags] != 0 || p[kOffsetReserved] != 0) return DecodeError::kBadFlags;
  const Precision precision = static_cast<Precision>(p[kOffsetPrecision]);
  if (!validPrecision(precision)) return DecodeError::kBadPrecision;
  const std::uint16_t count = static_cast<std::uint16_t>(readLittle(p + kOffsetCount, 2));
  const std::uint32_t payload = static_cast<std::uint32_t>(readLittle(p + kOffsetPayloadBytes, 4));
  if (count > kMaxBlobLandmarks) return DecodeError::kBadLength;
  std::uint64_t lo = 0, hi = 0;
  payloadRange(count, precision, &lo, &hi);
  if (payload < lo || payload > hi) return DecodeError::kBadLength;
  h->version = p[kOffsetVersion];
  h->precision = precision;
  h->robot_id = static_cast<std::uint16_t>(readLittle(p + kOffsetRobot, 2));
  h->sequence = static_cast<std::uint32_t>(readLittle(p + kOffsetSequence, 4));
  h->timestamp = readLittle(p + kOffsetTimestamp, 8);
  h->num_landmarks = count;
  h->payload_bytes = payload;
  h->total_bytes = kHeaderBytes + static_cast<std::size_t>(payload) + kChecksumBytes;
  return DecodeError::kNone;
}

}  // namespace detail

const char* precisionName(Precision precision) {
  switch (precision) {
    case Precision::kFloat32: return "f32";
    case Precision::kFloat16: return "f16";
    case Precision::kQuant16: return "q16";
  }
  return "unknown";
}

std::size_t encodedSize(std::uint32_t num_landmarks, Precision precision) {
  if (!detail::validPrecision(precision) || num_landmarks > kMaxBlobLandmarks) return 0;
  std::uint64_t lo = 0, hi = 0;
  detail::payloadRange(num_landmarks, precision, &lo, &hi);
  return static_cast<std::size_t>(kHeaderBytes + hi + kChecksumBytes);
}

}  // namespace ddfsam::wire
