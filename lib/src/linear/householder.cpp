#include "ddfsam/linear/householder.hpp"

#include <cmath>

namespace ddfsam::linear {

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
