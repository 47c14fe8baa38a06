// Factors between poses: a prior on one pose, and odometry between two poses. Each evaluates its
// whitened residual U * local(measured, predicted) and the whitened Jacobians (convention: see
// geometry/pose2.hpp). The angle component of every residual is wrapped.
#pragma once

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/geometry/pose2.hpp"

namespace ddfsam::factors {

struct PriorPose2 {
  geometry::Pose2 measured;
  Mat3 sqrt_information = Mat3::Identity();  ///< Upper triangular U, U^T U = information.

  /// Whitened residual at `x`; J_r_x (optional) receives its Jacobian.
  Vec3 evaluate(const geometry::Pose2& x, Mat3* J_r_x = nullptr) const;
};

struct BetweenPose2 {
  geometry::Pose2 measured;                  ///< x_i^-1 * x_j as measured (odometry).
  Mat3 sqrt_information = Mat3::Identity();  ///< Upper triangular U, U^T U = information.

  Vec3 evaluate(const geometry::Pose2& xi, const geometry::Pose2& xj, Mat3* J_r_xi = nullptr,
                Mat3* J_r_xj = nullptr) const;
};

}  // namespace ddfsam::factors
