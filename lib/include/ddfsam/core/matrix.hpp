// Small fixed-size Eigen types used across the library. They are unaligned (DontAlign) so they can
// live in arena memory, in packed structs and on any target without alignment rules.
#pragma once

#include <Eigen/Core>

#include "ddfsam/core/scalar.hpp"

namespace ddfsam {

template <int Rows, int Cols>
using Mat = Eigen::Matrix<Scalar, Rows, Cols, (Cols == 1 ? Eigen::ColMajor : Eigen::RowMajor) | Eigen::DontAlign>;

using Vec2 = Mat<2, 1>;
using Vec3 = Mat<3, 1>;
using Mat2 = Mat<2, 2>;
using Mat3 = Mat<3, 3>;
using Mat23 = Mat<2, 3>;
using Mat32 = Mat<3, 2>;

/// True if every element is finite (no NaN, no infinity).
template <typename Derived>
bool allFinite(const Eigen::MatrixBase<Derived>& m) {
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Scalar v = m(r, c);
      if (!(v - v == v - v)) return false;  // NaN - NaN and inf - inf are NaN
    }
  return true;
}

inline bool isFinite(Scalar v) { return v - v == v - v; }

}  // namespace ddfsam
