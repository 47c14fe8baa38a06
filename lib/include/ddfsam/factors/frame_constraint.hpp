// FrameConstraint: the hard equality that ties a robot's local copy of a landmark to the global
// landmark of the neighbourhood map through that robot's frame (module 4 of the method).
//
// Convention (the one used throughout neighborhood/): the frame F of robot i is the pose of robot
// i's map origin in the neighbourhood frame, so a point l of the neighbourhood is l = F (x) l^i.
// The constraint is written on the robot's side, where its condensed graph lives:
//   c(F, l, l^i) = F^-1 (x) l - l^i = 0          (2 rows, metres)
// Its Jacobian on the copy is exactly -I, which is what lets the solver eliminate each copy from
// its constraint alone (an exact null-space elimination: l^i = F^-1 (x) l is the only feasible
// copy), whatever the frame and the landmark.
#pragma once

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/geometry/pose2.hpp"

namespace ddfsam::factors {

/// c = F^-1 (x) landmark - copy, with the Jacobians on the frame (right perturbation, see
/// geometry/pose2.hpp) and on the landmark; dc/dcopy = -I.
inline Vec2 frameConstraint(const geometry::Pose2& frame, const geometry::Point2& landmark,
                            const geometry::Point2& copy, Mat23* J_c_frame = nullptr,
                            Mat2* J_c_landmark = nullptr) {
  const geometry::Point2 seen = frame.transformTo(landmark, J_c_frame, J_c_landmark);
  return Vec2(seen.x - copy.x, seen.y - copy.y);
}

}  // namespace ddfsam::factors
