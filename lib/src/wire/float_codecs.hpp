// The f32 and f16 precisions: R and d as IEEE binary32 or binary16 values, R row by row, then d
// (docs/wire-format.md, "Payload"). Private to lib/src/wire.
#pragma once

#include <cstdint>

#include "byte_io.hpp"
#include "coded_value.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::wire::detail {

class WireGraph;

// One value: false if it is NaN or beyond what the format represents (FLT_MAX; 65504 after
// rounding for binary16).
bool codeFloat32(Scalar x, Coded* out);
bool codeFloat16(Scalar x, Coded* out);

// Rows 0..m-1 of R (each R(i, i..m-1)), then d, of `graph` scaled by `scale`, as binary16 if
// `half`, else binary32. kNonFinite for a value out of range, kSingular for a diagonal that
// rounds to 0. Stops at the first failure (what was written stays).
Status writeFloatValues(ByteWriter& w, const WireGraph& graph, Scalar scale, bool half);

// Reads what writeFloatValues() writes for m unknowns and checks it: every value finite
// (kNonFinite), every diagonal > 0 (kBadDiagonal), the payload long enough (kBadLength).
// Writes R and d into `sink` unless it is null (validation only).
DecodeError readFloatValues(ByteReader& reader, std::uint32_t m, bool half, condensed::CondensedGraph* sink);

}  // namespace ddfsam::wire::detail
