// Central finite differences for the Jacobian tests, in the chart documented in
// ddfsam/geometry/pose2.hpp:
//   * a pose perturbs on the right: X (+) xi = X * Pose2(xi) = (t + R(theta) [dx; dy], theta + dtheta),
//     and local(A, B) is its inverse: (R_A^T (t_B - t_A), wrap(theta_B - theta_A));
//   * points and vectors perturb additively.
// The chart is implemented here from that documentation (not by calling Pose2::retract or
// Pose2::localCoordinates), so a Jacobian test checks the library against the documented
// convention rather than against itself.
//
// Not a test file: it lives outside the tests/<module>/ directories the CMake glob collects.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <type_traits>

#include <Eigen/Core>

#include "ddfsam/core/scalar.hpp"
#include "ddfsam/geometry/pose2.hpp"

namespace ddfsam::test {

/// Finite-difference step and tolerance. The tests are written for double (step 1e-6, tolerance
/// 1e-7 relative to max(1, |J|)); for a float build the step moves to ~cbrt(eps) and the tolerance
/// to what central differences can deliver there.
constexpr Scalar kFdStep = sizeof(Scalar) == 8 ? Scalar(1e-6) : Scalar(4e-3);
constexpr Scalar kFdTol = sizeof(Scalar) == 8 ? Scalar(1e-7) : Scalar(4e-3);

/// An angle wrapped to (-pi, pi] by a route independent of geometry::wrapAngle.
inline Scalar refWrap(Scalar a) { return std::atan2(std::sin(a), std::cos(a)); }

/// Chart<T>: kDim, Tangent, retract(x, d), local(a, b).
template <typename T, typename Enable = void>
struct Chart;

template <>
struct Chart<geometry::Pose2> {
  static constexpr int kDim = 3;
  using Tangent = Eigen::Matrix<Scalar, 3, 1>;
  static geometry::Pose2 retract(const geometry::Pose2& x, const Tangent& d) {
    const Scalar c = std::cos(x.theta());
    const Scalar s = std::sin(x.theta());
    return geometry::Pose2(x.x() + c * d(0) - s * d(1), x.y() + s * d(0) + c * d(1), x.theta() + d(2));
  }
  static Tangent local(const geometry::Pose2& a, const geometry::Pose2& b) {
    const Scalar c = std::cos(a.theta());
    const Scalar s = std::sin(a.theta());
    const Scalar dx = b.x() - a.x();
    const Scalar dy = b.y() - a.y();
    return Tangent(c * dx + s * dy, -s * dx + c * dy, refWrap(b.theta() - a.theta()));
  }
};

template <>
struct Chart<geometry::Point2> {
  static constexpr int kDim = 2;
  using Tangent = Eigen::Matrix<Scalar, 2, 1>;
  static geometry::Point2 retract(const geometry::Point2& p, const Tangent& d) {
    return geometry::Point2(p.x + d(0), p.y + d(1));
  }
  static Tangent local(const geometry::Point2& a, const geometry::Point2& b) {
    return Tangent(b.x - a.x, b.y - a.y);
  }
};

/// Any fixed-size Eigen column vector (whatever its storage options) is a vector space.
template <int N, int Options, int MaxRows, int MaxCols>
struct Chart<Eigen::Matrix<Scalar, N, 1, Options, MaxRows, MaxCols>> {
  using Vector = Eigen::Matrix<Scalar, N, 1, Options, MaxRows, MaxCols>;
  static constexpr int kDim = N;
  using Tangent = Eigen::Matrix<Scalar, N, 1>;
  static Vector retract(const Vector& v, const Tangent& d) { return Vector(v + d); }
  static Tangent local(const Vector& a, const Vector& b) { return Tangent(b - a); }
};

/// d local(f(x), f(x (+) delta)) / d delta at delta = 0, by central differences.
template <typename F, typename In>
auto numericalDerivative(F&& f, const In& x, Scalar h = kFdStep) {
  using Out = std::decay_t<decltype(f(x))>;
  constexpr int kRows = Chart<Out>::kDim;
  constexpr int kCols = Chart<In>::kDim;
  Eigen::Matrix<Scalar, kRows, kCols> J;
  const Out y0 = f(x);
  for (int j = 0; j < kCols; ++j) {
    typename Chart<In>::Tangent d = Chart<In>::Tangent::Zero();
    d(j) = h;
    const Out plus = f(Chart<In>::retract(x, d));
    d(j) = -h;
    const Out minus = f(Chart<In>::retract(x, d));
    J.col(j) = (Chart<Out>::local(y0, plus) - Chart<Out>::local(y0, minus)) / (2 * h);
  }
  return J;
}

/// Max element-wise difference, relative to max(1, max |analytic|).
template <typename A, typename B>
Scalar relativeError(const Eigen::MatrixBase<A>& analytic, const Eigen::MatrixBase<B>& numeric) {
  const Scalar scale = std::max(Scalar(1), analytic.cwiseAbs().maxCoeff());
  return (analytic - numeric).cwiseAbs().maxCoeff() / scale;
}

// --- Random inputs (fixed seeds in the tests) ------------------------------------------------

inline Scalar uniform(std::mt19937& rng, Scalar lo, Scalar hi) {
  return std::uniform_real_distribution<Scalar>(lo, hi)(rng);
}

inline geometry::Pose2 randomPose(std::mt19937& rng, Scalar extent = 10) {
  return geometry::Pose2(uniform(rng, -extent, extent), uniform(rng, -extent, extent),
                         uniform(rng, -kPi, kPi));
}

inline geometry::Point2 randomPoint(std::mt19937& rng, Scalar extent = 10) {
  return geometry::Point2(uniform(rng, -extent, extent), uniform(rng, -extent, extent));
}

}  // namespace ddfsam::test
