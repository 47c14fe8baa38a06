#include "float_codecs.hpp"

#include <cfloat>
#include <cmath>
#include <limits>

#include "ieee_math.hpp"
#include "wire_graph.hpp"

namespace ddfsam::wire {
namespace detail {

bool codeFloat32(Scalar x, Coded* out) {
  if (!(absolute(x) <= static_cast<Scalar>(FLT_MAX))) return false;  // NaN too
  const float f = static_cast<float>(x);
  out->value = static_cast<Scalar>(f);
  out->bits = floatBits(f);
  return true;
}

bool codeFloat16(Scalar x, Coded* out) {
  std::uint16_t h = 0;
  if (!toFloat16(x, &h)) return false;
  out->value = fromFloat16(h);
  out->bits = h;
  return true;
}

Status writeFloatValues(ByteWriter& w, const WireGraph& graph, Scalar scale, bool half) {
  const std::uint32_t m = graph.dim();
  for (std::uint32_t i = 0; i <= m; ++i) {  // rows of R, then (i == m) d
    const std::uint32_t count = i < m ? m - i : m;
    for (std::uint32_t j = 0; j < count; ++j) {
      Coded c;
      DDF_TRY(graph.code(i < m ? graph.r(i, i + j) * scale : graph.rhs(j) * scale, 0, &c));
      if (i < m && j == 0 && !(c.value > 0)) return Status::kSingular;
      if (half) w.u16(static_cast<std::uint16_t>(c.bits));
      else w.u32(c.bits);
    }
  }
  return Status::kOk;
}

DecodeError readFloatValues(ByteReader& reader, std::uint32_t m, bool half, condensed::CondensedGraph* sink) {
  Scalar* packed = sink != nullptr ? sink->packedR() : nullptr;
  std::size_t index = 0;
  for (std::uint32_t i = 0; i <= m; ++i) {  // rows of R, then (i == m) d
    const std::uint32_t count = i < m ? m - i : m;
    for (std::uint32_t j = 0; j < count; ++j) {
      Scalar x = 0;
      if (half) {
        std::uint16_t bits = 0;
        if (!reader.u16(&bits)) return DecodeError::kBadLength;
        x = fromFloat16(bits);
      } else {
        std::uint32_t bits = 0;
        if (!reader.u32(&bits)) return DecodeError::kBadLength;
        x = static_cast<Scalar>(floatFromBits(bits));
      }
      if (!finiteValue(x)) return DecodeError::kNonFinite;
      if (i < m && j == 0 && !(x > 0)) return DecodeError::kBadDiagonal;
      if (sink != nullptr) {
        if (i < m) packed[index++] = x;
        else sink->d()[j] = x;
      }
    }
  }
  return DecodeError::kNone;
}

}  // namespace detail

bool toFloat16(Scalar value, std::uint16_t* bits) {
  if (!detail::finiteValue(value)) return false;
  const std::uint16_t sign = std::signbit(value) ? 0x8000u : 0u;
  const Scalar a = detail::absolute(value);
  if (a == 0) {
    *bits = sign;
    return true;
  }
  // 65520 = 65504 + half its ulp: it and everything above round to infinity.
  if (!(a < Scalar(65520))) return false;
  int k = 0;
  (void)std::frexp(a, &k);
  const int exponent = k - 1;                              // 2^exponent <= a < 2^(exponent + 1)
  const bool subnormal = exponent < -14;
  const int quantum = subnormal ? -24 : exponent - 10;     // ulp of the result
  std::int32_t mantissa = detail::roundHalfEven(std::ldexp(a, -quantum));  // exact scaling, < 2^11 + 1
  if (subnormal) {
    // 0..1024; 1024 is the smallest normal, whose bits are exactly 0x0400.
    *bits = static_cast<std::uint16_t>(sign | static_cast<std::uint16_t>(mantissa));
    return true;
  }
  int biased = exponent + 15;
  if (mantissa == 2048) {  // rounded up to the next binade
    mantissa = 1024;
    ++biased;
  }
  if (biased >= 31) return false;
  *bits = static_cast<std::uint16_t>(sign | (biased << 10) | (mantissa - 1024));
  return true;
}

Scalar fromFloat16(std::uint16_t bits) {
  const int biased = (bits >> 10) & 0x1F;
  const int fraction = bits & 0x3FF;
  Scalar magnitude;
  if (biased == 31) {
    magnitude = fraction == 0 ? std::numeric_limits<Scalar>::infinity() : std::numeric_limits<Scalar>::quiet_NaN();
  } else if (biased == 0) {
    magnitude = std::ldexp(static_cast<Scalar>(fraction), -24);
  } else {
    magnitude = std::ldexp(static_cast<Scalar>(1024 + fraction), biased - 25);
  }
  return (bits & 0x8000u) != 0 ? -magnitude : magnitude;
}

}  // namespace ddfsam::wire
