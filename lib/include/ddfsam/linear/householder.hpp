// Dense Householder QR on one column-major block, in place. The sparse solver calls it on each
// frontal block it stacks; it is hand-written (no Eigen decompositions) because Eigen's
// HouseholderQR keeps heap fallbacks and this must run on a microcontroller unchanged.
#pragma once

#include "ddfsam/core/scalar.hpp"

namespace ddfsam::linear {

/// Triangularizes the first `k` columns of the m x n column-major matrix `a` (leading dimension
/// `lda` >= m) by k Householder reflections applied to all n columns, so that on return
/// a(i, j) == 0 for j < k and i > j. Requires k <= min(m, n). The reflectors are not kept (the
/// solver never needs Q). The diagonal a(j, j) may come out with either sign.
void householderTriangularize(Scalar* a, int m, int n, int lda, int k);

}  // namespace ddfsam::linear
