#include "ddfsam/linear/householder.hpp"

#include <cmath>

namespace ddfsam::linear {

namespace {

// y += alpha * x over `count` contiguous scalars; distinct rows never overlap.
// Unrolled: the rows are short (tens of scalars), so loop overhead would otherwise rival the
// arithmetic.
inline void axpy(Scalar alpha, const Scalar* __restrict x, Scalar* __restrict y, int count) {
#pragma GCC unroll 4
  for (int i = 0; i < count; ++i) y[i] += alpha * x[i];
}

// Reflects rows [p, end) so that column j becomes beta * e_p there and applies the reflection to
// columns j+1..n-1. Returns false if the column is already zero on those rows.
bool reflect(Scalar* a, int n, int stride, int j, int p, int end, Scalar* w) {
  auto at = [&](int i, int c) -> Scalar& { return a[static_cast<long>(i) * stride + c]; };
  // Scale by the largest entry so that the sum of squares cannot overflow or underflow, which
  // matters in float builds.
  Scalar scale = 0;
  for (int i = p; i < end; ++i) {
    const Scalar v = std::abs(at(i, j));
    if (v > scale) scale = v;
  }
  if (scale == 0) return false;
  if (end - p == 1) return true;  // a single row is already triangular
  const Scalar inv_scale = Scalar(1) / scale;
  Scalar sum = 0;
  for (int i = p; i < end; ++i) {
    const Scalar v = at(i, j) * inv_scale;
    sum += v * v;
  }
  const Scalar norm = scale * std::sqrt(sum);
  const Scalar alpha = at(p, j);
  const Scalar beta = alpha >= 0 ? -norm : norm;  // opposite sign of alpha: no cancellation
  // H = I - tau v v^T with v_p = 1, v_i = a(i, j) / (alpha - beta); H x = beta e_p.
  const Scalar tau = (beta - alpha) / beta;
  const Scalar inv_v0 = Scalar(1) / (alpha - beta);
  const int first = j + 1;
  const int count = n - first;
  // w = tau * v^T A(p:end, first:n), accumulated row by row.
  Scalar* row_p = &at(p, first);
  for (int c = 0; c < count; ++c) w[c] = row_p[c];
  for (int i = p + 1; i < end; ++i) {
    at(i, j) *= inv_v0;
    axpy(at(i, j), &at(i, first), w, count);
  }
  for (int c = 0; c < count; ++c) w[c] *= tau;
  // A -= v w^T.
  for (int c = 0; c < count; ++c) row_p[c] -= w[c];
  for (int i = p + 1; i < end; ++i) {
    axpy(-at(i, j), w, &at(i, first), count);
    at(i, j) = 0;
  }
  at(p, j) = beta;
  return true;
}

}  // namespace

int householderTriangularize(Scalar* a, int m, int n, int stride, int k, const int* row_end,
                             int* pivot_of_column, Scalar* work) {
  int p = 0;
  for (int j = 0; j < k; ++j) {
    int end = row_end != nullptr ? row_end[j] : m;
    if (end > m) end = m;
    const bool pivoted = p < end && reflect(a, n, stride, j, p, end, work);
    if (pivot_of_column != nullptr) pivot_of_column[j] = pivoted ? p : -1;
    if (pivoted) ++p;
  }
  return p;
}

}  // namespace ddfsam::linear
