// How much a lossy precision must shrink R so that the coded information never exceeds the true
// one (docs/wire-format.md, "Deflation"). Private to lib/src/wire.
#pragma once

#include "ddfsam/core/scalar.hpp"
#include "ddfsam/core/status.hpp"
#include "wire_graph.hpp"

namespace ddfsam::wire::detail {

// Picks delta (and s = 1 / (1 + delta)) with  bound(s) <= 1 - s,  where bound(s) bounds
// ||(code(fl(s R)) - s R) R^-1||_2 from above. `z` and `scratch` hold m scalars each. Called
// only when some entry of R is inexact (WireGraph::exact() false). kSingular if R is too
// ill-conditioned for the bound to be reliable or no safe delta is found (the precision is too
// coarse for this R); a code's kNonFinite or kSingular passes through.
Status chooseDeflation(const WireGraph& enc, Scalar* z, Scalar* scratch, Scalar* delta_out, Scalar* scale_out,
                       Scalar* bound_out);

}  // namespace ddfsam::wire::detail
