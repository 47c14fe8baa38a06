// The public entry points of the wire format: encode() and decode() in the order of their checks
// (docs/wire-format.md, "Encoding" and "Decoding"), and the payload's fixed part (ids and
// linearization point) around the values the codecs write.
//
//   blob_header.*    the 28-byte header, encodedSize(), precisionName()
//   wire_graph.*     the graph as coded: row signs, corrected d, validation, per-value dispatch
//   float_codecs.*   f32 and f16 values (toFloat16(), fromFloat16())
//   q16_codec.*      q16 rows: power-of-two steps and zigzag varints
//   deflation.*      how much lossy precisions shrink R so the receiver is never overconfident
//   byte_io.hpp, ieee_math.hpp, coded_value.hpp: what they share
#include "ddfsam/wire/blob.hpp"

#include "blob_header.hpp"
#include "byte_io.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/assert.hpp"
#include "deflation.hpp"
#include "float_codecs.hpp"
#include "ieee_math.hpp"
#include "q16_codec.hpp"
#include "wire_graph.hpp"

namespace ddfsam::wire {

using condensed::CondensedGraph;

namespace {

Status statusFor(DecodeError error) {
  switch (error) {
    case DecodeError::kNone: return Status::kOk;
    case DecodeError::kTooManyLandmarks: return Status::kCapacityExceeded;
    case DecodeError::kNonFinite: return Status::kNonFinite;
    case DecodeError::kBadDiagonal: return Status::kNonPositiveSigma;
    default: return Status::kInvalidArgument;
  }
}

// One routine validates (sink == nullptr) and, run again, writes (sink != nullptr): checks 11-15
// of docs/wire-format.md, "Decoding", in payload order.
DecodeError parsePayload(Span<const std::uint8_t> in, const BlobHeader& h, CondensedGraph* sink) {
  detail::ByteReader reader(in.data() + kHeaderBytes, h.payload_bytes);
  const std::uint32_t n = h.num_landmarks;
  const std::uint32_t m = 2 * n;
  if (sink != nullptr && sink->resize(n) != Status::kOk) return DecodeError::kTooManyLandmarks;

  std::uint16_t previous = 0;
  for (std::uint32_t k = 0; k < n; ++k) {
    std::uint16_t id = 0;
    if (!reader.u16(&id)) return DecodeError::kBadLength;
    if (k > 0 && !(previous < id)) return DecodeError::kIdsNotIncreasing;
    previous = id;
    if (sink != nullptr) sink->ids()[k] = id;
  }
  for (std::uint32_t j = 0; j < m; ++j) {
    std::uint32_t bits = 0;
    if (!reader.u32(&bits)) return DecodeError::kBadLength;
    const Scalar x = static_cast<Scalar>(detail::floatFromBits(bits));
    if (!detail::finiteValue(x)) return DecodeError::kNonFinite;
    if (sink != nullptr) sink->linearizationPoint()[j] = x;
  }

  const DecodeError values = h.precision == Precision::kQuant16
                                 ? detail::readQ16Values(reader, m, sink)
                                 : detail::readFloatValues(reader, m, h.precision == Precision::kFloat16, sink);
  if (values != DecodeError::kNone) return values;
  if (reader.remaining() != 0) return DecodeError::kBadLength;
  if (sink != nullptr) {
    sink->robot_id = h.robot_id;
    sink->sequence = h.sequence;
    sink->timestamp = h.timestamp;
  }
  return DecodeError::kNone;
}

}  // namespace

const char* decodeErrorName(DecodeError error) {
  switch (error) {
    case DecodeError::kNone: return "none";
    case DecodeError::kNullOutput: return "null_output";
    case DecodeError::kTruncated: return "truncated";
    case DecodeError::kBadMagic: return "bad_magic";
    case DecodeError::kBadVersion: return "bad_version";
    case DecodeError::kBadFlags: return "bad_flags";
    case DecodeError::kBadPrecision: return "bad_precision";
    case DecodeError::kBadLength: return "bad_length";
    case DecodeError::kBadChecksum: return "bad_checksum";
    case DecodeError::kTooManyLandmarks: return "too_many_landmarks";
    case DecodeError::kIdsNotIncreasing: return "ids_not_increasing";
    case DecodeError::kNonFinite: return "non_finite";
    case DecodeError::kBadDiagonal: return "bad_diagonal";
    case DecodeError::kBadEncoding: return "bad_encoding";
  }
  return "unknown_decode_error";
}

Status encode(const CondensedGraph& graph, Precision precision, Span<std::uint8_t> out, std::size_t* written,
              EncodeInfo* info) {
  if (written != nullptr) *written = 0;
  if (written == nullptr || !detail::validPrecision(precision)) return Status::kInvalidArgument;
  const std::uint32_t n = graph.numLandmarks();
  if (n > kMaxBlobLandmarks) return Status::kCapacityExceeded;
  if (precision != Precision::kQuant16 && out.size() < encodedSize(n, precision)) return Status::kOutOfMemory;

  detail::WireGraph enc(graph, precision);
  DDF_TRY(enc.validate());
  const std::uint32_t m = enc.dim();

  // Deflation, only if some entry of R does not survive the precision as it is. The caller's
  // output buffer serves as scratch until the blob is written over it.
  Scalar delta = 0, scale = 1, bound = 0;
  bool is_exact = true;
  DDF_TRY(enc.exact(&is_exact));
  if (!is_exact) {
    Arena scratch(out.data(), out.size());
    Scalar* z = scratch.allocate<Scalar>(m);
    Scalar* more = scratch.allocate<Scalar>(m);
    if (z == nullptr || more == nullptr) return Status::kOutOfMemory;
    DDF_TRY(detail::chooseDeflation(enc, z, more, &delta, &scale, &bound));
  }

  detail::ByteWriter w(out.data(), out.size());
  detail::writeHeader(w, graph, precision);
  for (std::uint32_t k = 0; k < n; ++k) w.u16(graph.ids()[k]);
  for (std::uint32_t j = 0; j < m; ++j) w.u32(detail::floatBits(enc.point(j)));
  if (precision == Precision::kQuant16) {
    DDF_TRY(detail::writeQ16Values(w, enc, scale));
  } else {
    DDF_TRY(detail::writeFloatValues(w, enc, scale, precision == Precision::kFloat16));
  }
  const std::size_t payload = w.position() - kHeaderBytes;
  detail::patchPayloadLength(w, static_cast<std::uint32_t>(payload));
  if (w.overflowed() || out.size() - w.position() < kChecksumBytes) return Status::kOutOfMemory;
  w.u32(crc32c(Span<const std::uint8_t>(out.data(), w.position())));

  *written = w.position();
  if (info != nullptr) {
    info->deflation = delta;
    info->error_bound = bound;
    info->bytes = w.position();
  }
  return Status::kOk;
}

Status peekHeader(Span<const std::uint8_t> in, BlobHeader* header, DecodeError* why) {
  BlobHeader h;
  DecodeError error = header == nullptr ? DecodeError::kNullOutput : detail::parseHeader(in, &h);
  if (why != nullptr) *why = error;
  if (error != DecodeError::kNone) return statusFor(error);
  *header = h;
  return Status::kOk;
}

Status decode(Span<const std::uint8_t> in, CondensedGraph* out, DecodeError* why) {
  BlobHeader h;
  DecodeError error = out == nullptr ? DecodeError::kNullOutput : detail::parseHeader(in, &h);
  if (error == DecodeError::kNone) {
    if (in.size() < h.total_bytes) error = DecodeError::kTruncated;
    else if (in.size() > h.total_bytes) error = DecodeError::kBadLength;
  }
  if (error == DecodeError::kNone) {
    const std::size_t body = h.total_bytes - kChecksumBytes;
    const std::uint32_t stored = static_cast<std::uint32_t>(detail::readLittle(in.data() + body, 4));
    if (crc32c(Span<const std::uint8_t>(in.data(), body)) != stored) error = DecodeError::kBadChecksum;
  }
  if (error == DecodeError::kNone && h.num_landmarks > out->capacity()) error = DecodeError::kTooManyLandmarks;
  if (error == DecodeError::kNone) error = parsePayload(in, h, nullptr);
  if (error == DecodeError::kNone) {
    const DecodeError written = parsePayload(in, h, out);
    DDF_ASSERT(written == DecodeError::kNone);  // the same checks passed a moment ago
  }
  if (why != nullptr) *why = error;
  return statusFor(error);
}

}  // namespace ddfsam::wire
