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

/// The same on a staircase: rows sorted by their leading nonzero column, `row_end[j]` being the
/// number of rows whose leading column is <= j. A reflection for column j then only spans the
/// rows that can be nonzero in it, which is what makes stacking already-triangular blocks cheap.
/// A column with no nonzero at or below the next pivot row gets no pivot. Returns the number of
/// pivots p: rows 0..p-1 are the triangular result, rows p..m-1 are zero in the first k columns.
/// `pivot_of_column` (optional, k entries) receives each column's pivot row, or -1.
int householderStaircase(Scalar* a, int m, int n, int lda, int k, const int* row_end, int* pivot_of_column);

}  // namespace ddfsam::linear
