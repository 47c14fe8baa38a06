// Exact IEEE helpers shared by the codecs, the encoder's view of the graph and the deflation
// bound: bit casts, a finiteness test, rounding to an integer, power-of-two exponents. Private to
// lib/src/wire. Inline because the deflation bound calls some of them O(m^3) times.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "ddfsam/core/scalar.hpp"

namespace ddfsam::wire::detail {

static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4, "float must be IEEE binary32");
static_assert(std::numeric_limits<Scalar>::is_iec559, "Scalar must be an IEEE type");

inline std::uint32_t floatBits(float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  return bits;
}
inline float floatFromBits(std::uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

inline Scalar absolute(Scalar x) { return x < 0 ? -x : x; }
// NaN - NaN and inf - inf are NaN (core/matrix.hpp has the same test, but pulls in Eigen).
inline bool finiteValue(Scalar x) { return x - x == x - x; }

// |x| <= 2^24: the nearest integer, ties to even.
inline std::int32_t roundHalfEven(Scalar x) {
  const bool negative = x < 0;
  const Scalar a = negative ? -x : x;
  std::int32_t i = static_cast<std::int32_t>(a);  // truncation
  const Scalar fraction = a - static_cast<Scalar>(i);  // exact
  if (fraction > Scalar(0.5) || (fraction == Scalar(0.5) && (i & 1) != 0)) ++i;
  return negative ? -i : i;
}

// The smallest t with a <= 2^t, for finite a > 0.
inline int ceilLog2(Scalar a) {
  int k = 0;
  const Scalar f = std::frexp(a, &k);  // a = f 2^k, f in [1/2, 1)
  return f == Scalar(0.5) ? k - 1 : k;
}

// floor(log2 a) for a normal, positive, finite a (read off the exponent bits).
inline int floorLog2(Scalar a) {
  if (sizeof(Scalar) == 8) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &a, sizeof bits);
    return static_cast<int>((bits >> 52) & 0x7FFu) - 1023;
  }
  std::uint32_t bits = 0;
  std::memcpy(&bits, &a, sizeof bits);
  return static_cast<int>((bits >> 23) & 0xFFu) - 127;
}

// 2^e, or the smallest positive Scalar if 2^e is below it (never rounds down to 0). Built from
// bits in the normal range: it runs in the encoder's innermost loop.
inline Scalar powerOfTwoAtLeast(int e) {
  Scalar x;
  if (sizeof(Scalar) == 8 && e >= -1022 && e <= 1023) {
    const std::uint64_t bits = static_cast<std::uint64_t>(e + 1023) << 52;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  }
  if (sizeof(Scalar) == 4 && e >= -126 && e <= 127) {
    const std::uint32_t bits = static_cast<std::uint32_t>(e + 127) << 23;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  }
  x = std::ldexp(Scalar(1), e);
  return x > 0 ? x : std::numeric_limits<Scalar>::denorm_min();
}

}  // namespace ddfsam::wire::detail
