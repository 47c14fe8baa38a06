#include "ddfsam/factors/bearing_range.hpp"

#include <cmath>

namespace ddfsam::factors {

using geometry::Point2;
using geometry::Pose2;

Status BearingRange::make(Scalar bearing, Scalar range, Scalar sigma_bearing, Scalar sigma_range,
                          BearingRange* out) {
  if (out == nullptr) return Status::kInvalidArgument;
  if (!isFinite(bearing) || !isFinite(range) || !isFinite(sigma_bearing) || !isFinite(sigma_range))
    return Status::kNonFinite;
  if (!(sigma_bearing > 0) || !(sigma_range > 0)) return Status::kNonPositiveSigma;
  if (range < 0) return Status::kInvalidArgument;
  out->bearing = geometry::wrapAngle(bearing);
  out->range = range;
  out->inv_sigma_bearing = Scalar(1) / sigma_bearing;
  out->inv_sigma_range = Scalar(1) / sigma_range;
  return Status::kOk;
}

Status BearingRange::evaluate(const Pose2& pose, const Point2& landmark, Vec2* residual,
                              Mat23* J_r_pose, Mat2* J_r_landmark) const {
  Mat23 J_q_pose;
  Mat2 J_q_landmark;
  const Point2 q = pose.transformTo(landmark, J_r_pose != nullptr ? &J_q_pose : nullptr,
                                    J_r_landmark != nullptr ? &J_q_landmark : nullptr);
  const Scalar r2 = q.x * q.x + q.y * q.y;
  // Below this the bearing's derivative (1/r) is dominated by rounding of the pose itself.
  const Scalar min_range = Scalar(1e3) * kEpsilon * (Scalar(1) + std::abs(pose.x()) + std::abs(pose.y()));
  if (!(r2 > min_range * min_range)) return Status::kDegenerate;
  const Scalar r = std::sqrt(r2);
  if (residual != nullptr) {
    (*residual)(0) = geometry::wrapAngle(std::atan2(q.y, q.x) - bearing) * inv_sigma_bearing;
    (*residual)(1) = (r - range) * inv_sigma_range;
  }
  if (J_r_pose != nullptr || J_r_landmark != nullptr) {
    Mat2 J_r_q;
    J_r_q << -q.y / r2 * inv_sigma_bearing, q.x / r2 * inv_sigma_bearing,  //
        q.x / r * inv_sigma_range, q.y / r * inv_sigma_range;
    if (J_r_pose != nullptr) *J_r_pose = J_r_q * J_q_pose;
    if (J_r_landmark != nullptr) *J_r_landmark = J_r_q * J_q_landmark;
  }
  return Status::kOk;
}

Point2 BearingRange::landmarkFrom(const Pose2& pose) const {
  return pose.transformFrom(Point2(range * std::cos(bearing), range * std::sin(bearing)));
}

}  // namespace ddfsam::factors
