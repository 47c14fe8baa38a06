// LinearSystem: a Gaussian factor graph in Jacobian form, the input of the sparse solver.
// Each factor is a dense row block [A_1 .. A_k | b] on k variables; the system is
// min_x sum_f ||A_f x_f - b_f||^2. Storage is fixed at init; filling it never allocates.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/assert.hpp"
#include "ddfsam/core/scalar.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::linear {

using VarIndex = std::uint32_t;

/// Capacities of a LinearSystem.
struct LinearSystemCapacity {
  std::uint32_t max_variables = 0;
  std::uint32_t max_factors = 0;
  std::uint32_t max_keys = 0;      ///< Sum over factors of the variables each touches.
  std::size_t max_scalars = 0;     ///< Sum over factors of rows * (columns + 1).
};

/// A view of one factor: `rows` rows, row-major, `stride` = cols + 1 scalars per row, the blocks of
/// its keys side by side in key order, then the right-hand side b.
struct FactorView {
  const VarIndex* keys = nullptr;
  std::uint32_t num_keys = 0;
  std::uint32_t rows = 0;
  std::uint32_t cols = 0;  ///< Sum of the dims of the keys.
  Scalar* data = nullptr;
  std::uint32_t stride() const { return cols + 1; }
  Scalar& at(std::uint32_t row, std::uint32_t col) const { return data[row * stride() + col]; }
  Scalar& rhs(std::uint32_t row) const { return data[row * stride() + cols]; }
};

class LinearSystem {
 public:
  static std::size_t requiredBytes(const LinearSystemCapacity& capacity);
  Status init(Arena& arena, const LinearSystemCapacity& capacity);

  /// Declares the variables 0..count-1 and their dimensions (1..255). Clears all factors.
  Status setVariables(Span<const std::uint8_t> dims);
  /// Removes all factors, keeps the variables.
  void clearFactors();

  /// Appends a zero-filled factor on `keys` (distinct, each < numVariables()) with `rows` rows and
  /// returns a view to fill in. kCapacityExceeded if it does not fit; nothing changes then.
  Status addFactor(Span<const VarIndex> keys, std::uint32_t rows, FactorView* out);

  std::uint32_t numVariables() const { return num_variables_; }
  std::uint32_t numFactors() const { return num_factors_; }
  std::uint8_t dim(VarIndex v) const { return dims_[v]; }
  /// Offset of variable v in a stacked vector of all variables (in index order).
  std::uint32_t offset(VarIndex v) const { return offsets_[v]; }
  /// Total dimension: the length of the solution vector.
  std::uint32_t totalDim() const { return offsets_[num_variables_]; }
  FactorView factor(std::uint32_t f) const {
    DDF_ASSERT(f < num_factors_);
    const Header& h = headers_[f];
    FactorView view;
    view.keys = keys_ + h.first_key;
    view.num_keys = h.num_keys;
    view.rows = h.rows;
    view.cols = h.cols;
    view.data = scalars_ + h.data;
    return view;
  }

  /// Each column's sum of squares over all factors (the diagonal of A^T A, without forming it):
  /// totalDim() entries.
  void columnSquaredNorms(Scalar* out) const;

  /// r = A x - b over all factors; returns ||A x - b||^2. `x` has totalDim() entries.
  Scalar residualSquaredNorm(const Scalar* x) const;

 private:
  struct Header {
    std::uint32_t first_key;
    std::uint32_t num_keys;
    std::uint32_t rows;
    std::uint32_t cols;
    std::size_t data;
  };
  LinearSystemCapacity capacity_;
  std::uint8_t* dims_ = nullptr;
  std::uint32_t* offsets_ = nullptr;  // max_variables + 1
  Header* headers_ = nullptr;
  VarIndex* keys_ = nullptr;
  Scalar* scalars_ = nullptr;
  std::uint32_t num_variables_ = 0;
  std::uint32_t num_factors_ = 0;
  std::uint32_t num_keys_ = 0;
  std::size_t num_scalars_ = 0;
  bool initialized_ = false;
};

}  // namespace ddfsam::linear
