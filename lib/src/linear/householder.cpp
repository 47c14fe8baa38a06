#include "ddfsam/linear/householder.hpp"

#include <cmath>

#include <Eigen/Core>

namespace ddfsam::linear {

namespace {

// Dot products and axpys on Eigen::Map views: Eigen vectorizes the reduction with its packet
// math (a plain loop needs reassociation to), and neither operation has a heap path. Dynamic-size
// products (GEMV) are avoided on purpose: they keep a malloc fallback.
using VectorMap = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
using ConstVectorMap = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;

inline Scalar dot(const Scalar* x, const Scalar* y, int count) {
  return ConstVectorMap(x, count).dot(ConstVectorMap(y, count));
}

inline void axpy(Scalar alpha, const Scalar* x, Scalar* y, int count) {
  VectorMap(y, count) += alpha * ConstVectorMap(x, count);
}

// Reflects rows [p, end) so that column j becomes beta * e_p there; applies it to columns j+1..n-1.
// Returns false if the column is already zero on those rows.
bool reflect(Scalar* a, int n, int lda, int j, int p, int end) {
  Scalar* col = a + static_cast<long>(j) * lda;
  // Scale by the largest entry so that the sum of squares cannot overflow or underflow, which
  // matters in float builds.
  Scalar scale = 0;
  for (int i = p; i < end; ++i) {
    const Scalar v = std::abs(col[i]);
    if (v > scale) scale = v;
  }
  if (scale == 0) return false;
  const Scalar inv_scale = Scalar(1) / scale;
  Scalar sum = 0;
  for (int i = p; i < end; ++i) {
    const Scalar v = col[i] * inv_scale;
    sum += v * v;
  }
  const Scalar norm = scale * std::sqrt(sum);
  const Scalar alpha = col[p];
  const Scalar beta = alpha >= 0 ? -norm : norm;  // opposite sign of alpha: no cancellation
  if (end - p == 1) return true;  // a single row is already triangular
  // H = I - tau v v^T with v(p) = 1, v(i) = col[i] / (alpha - beta); H x = beta e_p.
  const Scalar tau = (beta - alpha) / beta;
  const Scalar inv_v0 = Scalar(1) / (alpha - beta);
  for (int i = p + 1; i < end; ++i) col[i] *= inv_v0;
  // Apply H to the columns to the right: target -= tau * (v^T target) * v.
  for (int c = j + 1; c < n; ++c) {
    Scalar* target = a + static_cast<long>(c) * lda;
    const Scalar w = tau * (target[p] + dot(col + p + 1, target + p + 1, end - p - 1));
    target[p] -= w;
    axpy(-w, col + p + 1, target + p + 1, end - p - 1);
  }
  col[p] = beta;
  for (int i = p + 1; i < end; ++i) col[i] = 0;
  return true;
}

}  // namespace

int householderStaircase(Scalar* a, int m, int n, int lda, int k, const int* row_end, int* pivot_of_column) {
  int p = 0;
  for (int j = 0; j < k; ++j) {
    int end = row_end != nullptr ? row_end[j] : m;
    if (end > m) end = m;
    const bool pivoted = p < end && reflect(a, n, lda, j, p, end);
    if (pivot_of_column != nullptr) pivot_of_column[j] = pivoted ? p : -1;
    if (pivoted) ++p;
  }
  return p;
}

void householderTriangularize(Scalar* a, int m, int n, int lda, int k) {
  for (int j = 0; j < k; ++j) {
    Scalar* col = a + static_cast<long>(j) * lda;
    // Scale by the largest entry so that the sum of squares cannot overflow or underflow, which
    // matters in float builds.
    Scalar scale = 0;
    for (int i = j; i < m; ++i) {
      const Scalar v = std::abs(col[i]);
      if (v > scale) scale = v;
    }
    if (scale == 0) continue;  // nothing to annihilate; R(j,j) = 0 is left for the caller to see
    const Scalar inv_scale = Scalar(1) / scale;
    Scalar sum = 0;
    for (int i = j; i < m; ++i) {
      const Scalar v = col[i] * inv_scale;
      sum += v * v;
    }
    const Scalar norm = scale * std::sqrt(sum);
    const Scalar alpha = col[j];
    const Scalar beta = alpha >= 0 ? -norm : norm;  // opposite sign of alpha: no cancellation
    // H = I - tau v v^T with v(j) = 1, v(i) = col[i] / (alpha - beta); H x = beta e_j.
    const Scalar tau = (beta - alpha) / beta;
    const Scalar inv_v0 = Scalar(1) / (alpha - beta);
    for (int i = j + 1; i < m; ++i) col[i] *= inv_v0;
    for (int c = j + 1; c < n; ++c) {
      Scalar* target = a + static_cast<long>(c) * lda;
      Scalar w = target[j];
      for (int i = j + 1; i < m; ++i) w += col[i] * target[i];
      w *= tau;
      target[j] -= w;
      for (int i = j + 1; i < m; ++i) target[i] -= w * col[i];
    }
    col[j] = beta;
    for (int i = j + 1; i < m; ++i) col[i] = 0;
  }
}

}  // namespace ddfsam::linear
