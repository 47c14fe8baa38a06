// Wire format v1: a CondensedGraph as the bytes that cross the radio. Little-endian whatever the
// host, CRC-32C checksummed, sized up front; decode() validates every field before it writes.
// Layout, precisions and the proof that lossy precisions never make a receiver overconfident:
// docs/wire-format.md.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/crc32c.hpp"
#include "ddfsam/core/scalar.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::wire {

/// First four bytes of every blob: "DDFC".
constexpr std::uint8_t kMagic[4] = {0x44, 0x44, 0x46, 0x43};
constexpr std::uint8_t kVersion = 1;
/// Fixed header, then the payload, then the CRC-32C of everything before it.
constexpr std::size_t kHeaderBytes = 28;
constexpr std::size_t kChecksumBytes = 4;
/// Largest landmark count a v1 blob may carry (keeps every size below 2^32 bytes, so lengths fit
/// the header's u32 and a 32-bit size_t). A radio blob is far smaller in practice.
constexpr std::uint32_t kMaxBlobLandmarks = 8192;

/// How [R | d] is coded; chosen per blob, stored in the header. Ids are always u16 and the
/// linearization point always float32 (docs/wire-format.md).
enum class Precision : std::uint8_t {
  kFloat32 = 1,  ///< IEEE binary32 per value; exact for a float build.
  kFloat16 = 2,  ///< IEEE binary16 per value (round to nearest even; overflow is an error).
  kQuant16 = 3,  ///< "q16": per row a power-of-two step, about 2^-15 of the row's diagonal;
                 ///< values as zigzag varints (variable length: the compact default).
};
constexpr Precision kDefaultPrecision = Precision::kQuant16;

/// "f32", "f16", "q16" (or "unknown").
const char* precisionName(Precision precision);

/// Bytes of a blob with `num_landmarks` landmarks: exact for kFloat32 and kFloat16, the worst
/// case for kQuant16 (encode() reports the exact size). 0 for an unknown precision or more than
/// kMaxBlobLandmarks landmarks.
std::size_t encodedSize(std::uint32_t num_landmarks, Precision precision);

/// What a successful encode() did, for callers that log or test it.
struct EncodeInfo {
  /// delta: the coded R is the rounding of R / (1 + delta) (0 when R was exactly representable).
  Scalar deflation = 0;
  /// Bound on ||E R^-1||_2 for the rounding error E of the coded R (margin included); the
  /// encoder guarantees error_bound <= delta / (1 + delta), hence R_coded^T R_coded <= R^T R.
  Scalar error_bound = 0;
  std::size_t bytes = 0;
};

/// Encodes `graph` into `out` and sets *written to the blob's size (0 on failure). Rows with a
/// negative diagonal are negated together with their entry of d (the Gaussian is unchanged), so
/// the decoded diagonal is positive. Lossy precisions deflate R and d just enough that the coded
/// information never exceeds the true one. Until the blob is written, the front of `out` serves
/// as the encoder's scratch (2 scalars per unknown: 32 bytes per landmark in a double build,
/// less than any realistic blob); nothing is ever written past out.size(). For q16 a span of
/// the blob's exact size suffices, even below encodedSize().
///   kInvalidArgument   written is null, unknown precision, ids not strictly increasing
///   kCapacityExceeded  more than kMaxBlobLandmarks landmarks
///   kNonFinite         a value is NaN/inf, or outside what the precision can represent
///                      (float16 above 65504, float32 above FLT_MAX)
///   kSingular          a zero diagonal, or R too ill-conditioned for the precision (no
///                      deflation below 1 can be proven safe: use a finer precision)
///   kOutOfMemory       the blob does not fit in `out`
Status encode(const condensed::CondensedGraph& graph, Precision precision, Span<std::uint8_t> out,
              std::size_t* written, EncodeInfo* info = nullptr);

/// The first check a blob failed, in the order decode() runs them.
enum class DecodeError : std::uint8_t {
  kNone = 0,
  kNullOutput,         ///< out is null
  kTruncated,          ///< shorter than its header or than the length its header gives
  kBadMagic,
  kBadVersion,
  kBadFlags,           ///< a flag or reserved bit is set (none is defined in v1)
  kBadPrecision,
  kBadLength,          ///< payload length inconsistent with the landmark count and precision,
                       ///< trailing bytes, or a count above kMaxBlobLandmarks
  kBadChecksum,
  kTooManyLandmarks,   ///< more landmarks than the output graph's capacity
  kIdsNotIncreasing,
  kNonFinite,          ///< a NaN or infinite value
  kBadDiagonal,        ///< a diagonal entry of R that is not > 0
  kBadEncoding,        ///< q16 only: a bad row exponent, an overlong or out-of-range varint
};

/// Short, stable name ("bad_checksum", ...).
const char* decodeErrorName(DecodeError error);

/// Decodes one whole blob (in.size() must be its exact size) into `out`, whose capacity must
/// hold its landmarks. Every check runs before anything is written: on failure `out` is
/// unchanged and *why (if given) names the first failed check. Status per DecodeError:
/// kTooManyLandmarks -> kCapacityExceeded, kNonFinite -> kNonFinite, kBadDiagonal ->
/// kNonPositiveSigma, everything else -> kInvalidArgument.
Status decode(Span<const std::uint8_t> in, condensed::CondensedGraph* out, DecodeError* why = nullptr);

/// The header fields of a blob, read without its payload (for a transport that reassembles
/// fragments or routes by sender).
struct BlobHeader {
  std::uint8_t version = 0;
  Precision precision = Precision::kFloat32;
  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp = 0;
  std::uint16_t num_landmarks = 0;
  std::uint32_t payload_bytes = 0;
  std::size_t total_bytes = 0;  ///< header + payload + checksum
};

/// Reads and checks the header only (the first kHeaderBytes of `in`): magic, version, flags,
/// precision and the payload length against the count. The checksum is not checked.
Status peekHeader(Span<const std::uint8_t> in, BlobHeader* header, DecodeError* why = nullptr);

/// The blob checksum: CRC-32C, ddfsam::crc32c (ddfsam/core/crc32c.hpp), also reachable here.
using ddfsam::crc32c;

/// IEEE binary16 bits of `value`, rounded to nearest even (subnormals included). False, and
/// *bits untouched, for NaN, infinity or a value that rounds beyond 65504.
bool toFloat16(Scalar value, std::uint16_t* bits);
/// The value of binary16 `bits` (exact; infinity or NaN for exponent 31).
Scalar fromFloat16(std::uint16_t bits);

}  // namespace ddfsam::wire
