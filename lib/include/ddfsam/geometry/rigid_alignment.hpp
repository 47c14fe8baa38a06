// Closed-form least-squares rigid alignment in the plane: the SE(2) transform T minimizing
// sum_i w_i ||T(a_i) - b_i||^2 for point pairs (a_i, b_i). Used to initialize robot frames from
// shared landmarks and to score maps against ground truth.
#pragma once

#include <cstddef>

#include "ddfsam/core/status.hpp"
#include "ddfsam/geometry/pose2.hpp"

namespace ddfsam::geometry {

/// `a` and `b` hold `count` points each; `weights` may be null (all 1). On success `*out` maps
/// a's frame into b's: b_i ~ out->transformFrom(a_i). kInvalidArgument for fewer than 2 pairs or
/// non-positive weights, kNonFinite for NaN/Inf, kDegenerate when the a points coincide (the
/// rotation is undetermined).
Status alignRigid2(const Point2* a, const Point2* b, const Scalar* weights, std::size_t count, Pose2* out);

}  // namespace ddfsam::geometry
