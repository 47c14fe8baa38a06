// Shared by the neighbourhood tests: condensed graphs built directly from dense matrices, a
// NeighborhoodMap on an exact-size heap buffer, and a dense Gauss-Newton with central-difference
// Jacobians as the independent solver everything is checked against.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"

namespace ddfsam::test {

using DenseMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
using DenseVector = Eigen::Matrix<double, Eigen::Dynamic, 1>;

/// A CondensedGraph with its own storage.
struct OwnedGraph {
  std::vector<unsigned char> buffer;
  condensed::CondensedGraph graph;

  explicit OwnedGraph(std::uint32_t capacity) : buffer(condensed::CondensedGraph::requiredBytes(capacity)) {
    Arena arena(buffer.data(), buffer.size());
    REQUIRE(graph.init(arena, capacity) == Status::kOk);
  }
  /// Fills robot `robot`'s graph: ids (increasing), linearization point, upper-triangular R, d.
  void set(std::uint16_t robot, const std::vector<LandmarkId>& ids, const DenseVector& point, const DenseMatrix& R,
           const DenseVector& d) {
    const std::uint32_t n = static_cast<std::uint32_t>(ids.size());
    REQUIRE(graph.resize(n) == Status::kOk);
    graph.robot_id = robot;
    for (std::uint32_t k = 0; k < n; ++k) graph.ids()[k] = ids[k];
    for (std::uint32_t i = 0; i < 2 * n; ++i) {
      graph.linearizationPoint()[i] = point(i);
      graph.d()[i] = d(i);
      for (std::uint32_t j = i; j < 2 * n; ++j) graph.R(i, j) = R(i, j);
    }
  }
};

/// A NeighborhoodMap on a heap buffer of exactly requiredBytes (ASan sees any overrun).
struct OwnedNeighborhood {
  std::vector<unsigned char> buffer;
  neighborhood::NeighborhoodMap map;

  explicit OwnedNeighborhood(const neighborhood::NeighborhoodConfig& config)
      : buffer(neighborhood::NeighborhoodMap::requiredBytes(config)) {
    REQUIRE(!buffer.empty());
    REQUIRE(map.init(config, buffer.data(), buffer.size()) == Status::kOk);
  }
};

/// F^-1 (x) p = R(theta)^T (p - t), Pose2::transformTo's formula, in double whatever Scalar is:
/// the dense references below must not round to Scalar (in a float build a Pose2 would swallow
/// their central differences' steps of 1e-6 and leave the reference short of its optimum).
inline Eigen::Vector2d transformToDouble(double x, double y, double theta, double px, double py) {
  const double c = std::cos(theta), s = std::sin(theta);
  const double dx = px - x, dy = py - y;
  return Eigen::Vector2d(c * dx + s * dy, -s * dx + c * dy);
}

/// Minimizes 1/2 ||residual(x)||^2 by Gauss-Newton with central-difference Jacobians and a
/// dense column-pivoting QR; returns the iterate once the step is below `tolerance`.
inline DenseVector denseGaussNewton(const std::function<DenseVector(const DenseVector&)>& residual, DenseVector x,
                                    double tolerance = 1e-12, int max_iterations = 100) {
  for (int it = 0; it < max_iterations; ++it) {
    const DenseVector r = residual(x);
    DenseMatrix J(r.size(), x.size());
    for (int c = 0; c < x.size(); ++c) {
      const double h = 1e-6 * std::max(1.0, std::fabs(x(c)));
      DenseVector plus = x, minus = x;
      plus(c) += h;
      minus(c) -= h;
      J.col(c) = (residual(plus) - residual(minus)) / (2 * h);
    }
    const DenseVector step = J.colPivHouseholderQr().solve(-r);
    x += step;
    if (step.norm() < tolerance) break;
  }
  return x;
}

/// Upper-triangular R with a positive diagonal in [lo, hi] and off-diagonal entries of a
/// comparable size, from a seeded generator (the graph's square-root information).
template <typename Rng>
DenseMatrix randomSqrtInformation(int n, double lo, double hi, Rng& rng) {
  std::uniform_real_distribution<double> diag(lo, hi), off(-0.3 * lo, 0.3 * lo);
  DenseMatrix R = DenseMatrix::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    R(i, i) = diag(rng);
    for (int j = i + 1; j < n; ++j) R(i, j) = off(rng);
  }
  return R;
}

}  // namespace ddfsam::test
