// Dense Householder QR on one row-major block, in place: the kernel of the sparse solver, which
// stacks each frontal block row by row. It is hand-written (no Eigen decompositions) because
// Eigen's HouseholderQR keeps heap fallbacks and this must run on a microcontroller unchanged.
//
// Row-major is deliberate: applying a reflector is then two passes of contiguous axpys over rows
// (w = sum_i v_i row_i, row_i -= v_i w), which vectorize without reassociating a reduction, and
// the solver copies factor rows in and conditional rows out contiguously.
#pragma once

#include "ddfsam/core/scalar.hpp"

namespace ddfsam::linear {

/// Triangularizes the first `k` columns of the m x n row-major matrix `a` (row stride
/// `stride` >= n) by Householder reflections applied to all n columns, so that on return
/// a(i, j) == 0 for j < k and i > pivot row of j.
///
/// Staircase: if `row_end` is given, rows must be sorted by leading nonzero column and
/// `row_end[j]` is the number of rows whose leading column is <= j; the reflection for column j
/// then only spans those rows, which is what makes re-stacking triangular blocks cheap. Without it
/// every reflection spans all rows below the pivot.
///
/// A column with no nonzero at or below the next pivot row gets no pivot. Returns the number of
/// pivots p: rows 0..p-1 are the triangular result, rows p..m-1 are zero in the first k columns.
/// `pivot_of_column` (optional, k entries) receives each column's pivot row, or -1.
/// `work` must hold n scalars. The reflectors are not kept (the solver never needs Q); a pivot
/// may come out with either sign.
///
/// On x86-64 hosts with AVX a 32-byte-vector build of the same kernel runs (chosen at run time);
/// its results are bitwise those of the baseline build, only faster.
int householderTriangularize(Scalar* a, int m, int n, int stride, int k, const int* row_end,
                             int* pivot_of_column, Scalar* work);

/// The same, always with the kernel compiled for the build's baseline target (no run-time
/// choice): what the tests compare the dispatched kernel against.
int householderTriangularizePortable(Scalar* a, int m, int n, int stride, int k, const int* row_end,
                                     int* pivot_of_column, Scalar* work);

/// The kernel householderTriangularize runs here: "avx", "sse2", "neon" or "scalar".
const char* householderKernelName();

}  // namespace ddfsam::linear
