#include "ddfsam/nonlinear/levenberg_marquardt.hpp"

namespace ddfsam::nonlinear {

void jacobianColumnSquares(const linear::LinearSystem& system, Scalar* out) {
  for (std::uint32_t i = 0; i < system.totalDim(); ++i) out[i] = 0;
  for (std::uint32_t f = 0; f < system.numFactors(); ++f) {
    const linear::FactorView view = system.factor(f);
    std::uint32_t col = 0;
    for (std::uint32_t k = 0; k < view.num_keys; ++k) {
      const linear::VarIndex v = view.keys[k];
      Scalar* o = out + system.offset(v);
      for (std::uint32_t j = 0; j < system.dim(v); ++j)
        for (std::uint32_t r = 0; r < view.rows; ++r) o[j] += view.at(r, col + j) * view.at(r, col + j);
      col += system.dim(v);
    }
  }
}

Scalar rhsSquaredNorm(const linear::LinearSystem& system) {
  Scalar total = 0;
  for (std::uint32_t f = 0; f < system.numFactors(); ++f) {
    const linear::FactorView view = system.factor(f);
    for (std::uint32_t r = 0; r < view.rows; ++r) total += view.rhs(r) * view.rhs(r);
  }
  return total;
}

}  // namespace ddfsam::nonlinear
