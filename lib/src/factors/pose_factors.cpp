#include "ddfsam/factors/pose_factors.hpp"

namespace ddfsam::factors {

using geometry::Pose2;

Vec3 PriorPose2::evaluate(const Pose2& x, Mat3* J_r_x) const {
  const Pose2 error = measured.between(x);
  if (J_r_x != nullptr) *J_r_x = sqrt_information * geometry::localCoordinatesJacobian(error);
  return sqrt_information * error.vector();
}

Vec3 BetweenPose2::evaluate(const Pose2& xi, const Pose2& xj, Mat3* J_r_xi, Mat3* J_r_xj) const {
  Mat3 J_b_xi;
  const Pose2 predicted = xi.between(xj, J_r_xi != nullptr ? &J_b_xi : nullptr, nullptr);
  const Pose2 error = measured.between(predicted);
  if (J_r_xi != nullptr || J_r_xj != nullptr) {
    // error = Z^-1 B; a right perturbation of B is a right perturbation of the error pose.
    const Mat3 J_e = sqrt_information * geometry::localCoordinatesJacobian(error);
    if (J_r_xi != nullptr) *J_r_xi = J_e * J_b_xi;
    if (J_r_xj != nullptr) *J_r_xj = J_e;
  }
  return sqrt_information * error.vector();
}

}  // namespace ddfsam::factors
