// The q16 precision: per row of [R | d] a power-of-two step chosen from the row's diagonal and
// largest entry, then the row's values as zigzag varints of integer multiples of that step
// (docs/wire-format.md, "q16"). Private to lib/src/wire.
#pragma once

#include <cstdint>

#include "byte_io.hpp"
#include "coded_value.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::wire::detail {

class WireGraph;

// The exponent e of a row's step 2^e from its (positive) diagonal and its largest magnitude.
// False for a diagonal that is not > 0 or a step beyond 2^104.
bool q16Exponent(Scalar diagonal, Scalar max_abs, int* exponent);

// One value at row exponent e: false if |x| / 2^e exceeds 2^23 (or x is NaN).
bool codeQ16(Scalar x, int exponent, Coded* out);

// Per row i of `graph` scaled by `scale`: the exponent byte, then the varints of R(i, i..m-1) and
// d_i. kNonFinite for a value out of range, kSingular for a diagonal that rounds to 0. Stops at
// the first failure (what was written stays).
Status writeQ16Values(ByteWriter& w, const WireGraph& graph, Scalar scale);

// Reads what writeQ16Values() writes for m unknowns and checks it: exponent byte, varint form
// and range, 1 <= k_ii <= 2^15 (kBadEncoding, kBadDiagonal), the payload long enough
// (kBadLength). Writes R and d into `sink` unless it is null (validation only).
DecodeError readQ16Values(ByteReader& reader, std::uint32_t m, condensed::CondensedGraph* sink);

}  // namespace ddfsam::wire::detail
