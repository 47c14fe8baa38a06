#include "ddfsam/nonlinear/factor_linearization.hpp"

#include <cmath>

namespace ddfsam::nonlinear {

using geometry::Point2;
using geometry::Pose2;

Status addPriorPose2(linear::LinearSystem& system, linear::VarIndex pose_var, const factors::PriorPose2& factor,
                     const Pose2& pose, Scalar* cost) {
  linear::FactorView f;
  const linear::VarIndex keys[1] = {pose_var};
  DDF_TRY(system.addFactor(Span<const linear::VarIndex>(keys, 1), 3, &f));
  Mat3 J;
  const Vec3 r = factor.evaluate(pose, &J);
  if (cost != nullptr) *cost += Scalar(0.5) * r.squaredNorm();
  for (std::uint32_t i = 0; i < 3; ++i) {
    for (std::uint32_t j = 0; j < 3; ++j) f.at(i, j) = J(i, j);
    f.rhs(i) = -r(i);
  }
  return Status::kOk;
}

Status addBetweenPose2(linear::LinearSystem& system, linear::VarIndex from_var, linear::VarIndex to_var,
                       const factors::BetweenPose2& factor, const Pose2& from, const Pose2& to, Scalar* cost) {
  linear::FactorView f;
  const linear::VarIndex keys[2] = {from_var, to_var};
  DDF_TRY(system.addFactor(Span<const linear::VarIndex>(keys, 2), 3, &f));
  Mat3 Ji;
  Mat3 Jj;
  const Vec3 r = factor.evaluate(from, to, &Ji, &Jj);
  if (cost != nullptr) *cost += Scalar(0.5) * r.squaredNorm();
  for (std::uint32_t i = 0; i < 3; ++i) {
    for (std::uint32_t j = 0; j < 3; ++j) {
      f.at(i, j) = Ji(i, j);
      f.at(i, 3 + j) = Jj(i, j);
    }
    f.rhs(i) = -r(i);
  }
  return Status::kOk;
}

Status addBearingRange(linear::LinearSystem& system, linear::VarIndex pose_var, linear::VarIndex landmark_var,
                       const factors::BearingRange& factor, const factors::RobustKernel& robust, const Pose2& pose,
                       const Point2& landmark, Scalar* cost) {
  Vec2 r;
  Mat23 Jp;
  Mat2 Jl;
  DDF_TRY(factor.evaluate(pose, landmark, &r, &Jp, &Jl));
  if (cost != nullptr) *cost += robust.cost(r.squaredNorm());
  const Scalar sqrt_w = std::sqrt(robust.weight(r.squaredNorm()));
  linear::FactorView f;
  const linear::VarIndex keys[2] = {pose_var, landmark_var};
  DDF_TRY(system.addFactor(Span<const linear::VarIndex>(keys, 2), 2, &f));
  for (std::uint32_t i = 0; i < 2; ++i) {
    for (std::uint32_t j = 0; j < 3; ++j) f.at(i, j) = sqrt_w * Jp(i, j);
    for (std::uint32_t j = 0; j < 2; ++j) f.at(i, 3 + j) = sqrt_w * Jl(i, j);
    f.rhs(i) = -sqrt_w * r(i);
  }
  return Status::kOk;
}

Scalar bearingRangeCost(const factors::BearingRange& factor, const factors::RobustKernel& robust, const Pose2& pose,
                        const Point2& landmark) {
  Vec2 r;
  if (factor.evaluate(pose, landmark, &r) != Status::kOk) return Scalar(NAN);
  return robust.cost(r.squaredNorm());
}

}  // namespace ddfsam::nonlinear
