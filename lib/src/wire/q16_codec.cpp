#include "q16_codec.hpp"

#include <cmath>

#include "ieee_math.hpp"
#include "wire_graph.hpp"

namespace ddfsam::wire::detail {
namespace {

// q16: per row i a step 2^e_i with 2^14 < R_ii / 2^e_i <= 2^15 unless a larger entry of the row
// forces a coarser step (every |value| / 2^e_i <= 2^23, so it is exact in a float32), clamped to
// [2^-149, 2^104] so that every coded value k * 2^e is a finite float32 (subnormals included).
constexpr int kQ16DiagBits = 15;
constexpr int kQ16MantissaBits = 23;
constexpr int kQ16MinExponent = -149;
constexpr int kQ16MaxExponent = 104;
constexpr int kQ16ExponentBias = 149;  // byte = e + 149, so 0..253
constexpr std::int32_t kQ16MaxDiag = std::int32_t(1) << kQ16DiagBits;
constexpr std::int32_t kQ16MaxMagnitude = std::int32_t(1) << kQ16MantissaBits;

std::uint32_t zigzag(std::int32_t k) {
  return k >= 0 ? static_cast<std::uint32_t>(k) << 1 : (static_cast<std::uint32_t>(-(k + 1)) << 1) | 1u;
}
std::int32_t unzigzag(std::uint32_t z) {
  const std::int32_t half = static_cast<std::int32_t>(z >> 1);
  return (z & 1u) != 0 ? -half - 1 : half;
}

}  // namespace

bool q16Exponent(Scalar diagonal, Scalar max_abs, int* exponent) {
  if (!(diagonal > 0)) return false;
  int e = ceilLog2(diagonal) - kQ16DiagBits;
  const int e_max = ceilLog2(max_abs) - kQ16MantissaBits;
  if (e_max > e) e = e_max;
  if (e < kQ16MinExponent) e = kQ16MinExponent;
  if (e > kQ16MaxExponent) return false;
  *exponent = e;
  return true;
}

bool codeQ16(Scalar x, int exponent, Coded* out) {
  const Scalar t = std::ldexp(x, -exponent);  // exact (or far below 1/2)
  if (!(absolute(t) <= static_cast<Scalar>(kQ16MaxMagnitude))) return false;
  const std::int32_t k = roundHalfEven(t);
  out->value = std::ldexp(static_cast<Scalar>(k), exponent);
  out->bits = zigzag(k);
  return true;
}

Status writeQ16Values(ByteWriter& w, const WireGraph& graph, Scalar scale) {
  const std::uint32_t m = graph.dim();
  for (std::uint32_t i = 0; i < m; ++i) {
    int e = 0;
    DDF_TRY(graph.rowExponent(i, scale, &e));
    w.u8(static_cast<std::uint8_t>(e + kQ16ExponentBias));
    for (std::uint32_t j = i; j <= m; ++j) {  // j == m: d_i
      Coded c;
      DDF_TRY(graph.code(j < m ? graph.r(i, j) * scale : graph.rhs(i) * scale, e, &c));
      if (j == i && !(c.value > 0)) return Status::kSingular;
      w.varint(c.bits);
    }
  }
  return Status::kOk;
}

DecodeError readQ16Values(ByteReader& reader, std::uint32_t m, condensed::CondensedGraph* sink) {
  Scalar* packed = sink != nullptr ? sink->packedR() : nullptr;
  std::size_t index = 0;
  for (std::uint32_t i = 0; i < m; ++i) {
    std::uint8_t biased = 0;
    if (!reader.u8(&biased)) return DecodeError::kBadLength;
    if (biased > kQ16MaxExponent + kQ16ExponentBias) return DecodeError::kBadEncoding;
    const int e = static_cast<int>(biased) - kQ16ExponentBias;
    for (std::uint32_t j = i; j <= m; ++j) {  // j == m: d_i
      std::uint32_t z = 0;
      const DecodeError error = reader.varint(&z);
      if (error != DecodeError::kNone) return error;
      if (z > 2u * static_cast<std::uint32_t>(kQ16MaxMagnitude)) return DecodeError::kBadEncoding;
      const std::int32_t k = unzigzag(z);
      if (j == i) {
        if (k <= 0) return DecodeError::kBadDiagonal;
        if (k > kQ16MaxDiag) return DecodeError::kBadEncoding;
      }
      const Scalar x = std::ldexp(static_cast<Scalar>(k), e);
      if (sink != nullptr) {
        if (j < m) packed[index++] = x;
        else sink->d()[i] = x;
      }
    }
  }
  return DecodeError::kNone;
}

}  // namespace ddfsam::wire::detail
