// One value of R or d as a codec codes it. Private to lib/src/wire.
#pragma once

#include <cstdint>

#include "ddfsam/core/scalar.hpp"

namespace ddfsam::wire::detail {

// Its bits on the wire (float32 bits, float16 bits or the zigzag of the q16 integer) and the
// value a decoder will read back: the encoder's rounding error is value - x, exactly.
struct Coded {
  Scalar value = 0;
  std::uint32_t bits = 0;
};

}  // namespace ddfsam::wire::detail
