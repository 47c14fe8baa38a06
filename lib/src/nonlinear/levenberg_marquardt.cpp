#include "ddfsam/nonlinear/levenberg_marquardt.hpp"

#include <cmath>

namespace ddfsam::nonlinear {

Scalar rhsSquaredNorm(const linear::LinearSystem& system) {
  Scalar total = 0;
  for (std::uint32_t f = 0; f < system.numFactors(); ++f) {
    const linear::FactorView view = system.factor(f);
    for (std::uint32_t r = 0; r < view.rows; ++r) total += view.rhs(r) * view.rhs(r);
  }
  return total;
}

void dampingDiagonal(const LmParams& params, const Scalar* diagonal, std::uint32_t n, Scalar lambda, Scalar* damping) {
  for (std::uint32_t i = 0; i < n; ++i) {
    Scalar d = 1;
    if (params.scale_by_diagonal) {
      d = diagonal[i];
      if (d < Scalar(1e-6)) d = Scalar(1e-6);
      if (d > Scalar(1e32)) d = Scalar(1e32);
    }
    damping[i] = std::sqrt(lambda * d);
  }
}

void lambdaAfterAccept(Scalar rho, Scalar* lambda, Scalar* nu) {
  const Scalar t = 2 * rho - 1;
  Scalar factor = 1 - t * t * t;
  if (factor < Scalar(1) / 3) factor = Scalar(1) / 3;
  *lambda *= factor;
  *nu = 2;
}

}  // namespace ddfsam::nonlinear
