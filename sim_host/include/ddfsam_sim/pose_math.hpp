// SE(2) arithmetic in double for the host's generators and importers, which must produce the same
// files whatever the library's Scalar is (the library's Pose2 may be float).
#pragma once

#include <cmath>

#include "ddfsam_sim/circle_scenario.hpp"

namespace ddfsam::sim {

constexpr double kPiDouble = 3.14159265358979323846;

/// Wrapped into [-pi, pi); non-finite input is returned unchanged.
inline double wrapAngle(double a) {
  if (!std::isfinite(a)) return a;
  a = std::fmod(a + kPiDouble, 2 * kPiDouble);
  if (a < 0) a += 2 * kPiDouble;
  return a - kPiDouble;
}

/// a * b.
inline PoseXYT compose(const PoseXYT& a, const PoseXYT& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return PoseXYT{a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrapAngle(a.theta + b.theta)};
}

inline PoseXYT inverse(const PoseXYT& a) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return PoseXYT{-c * a.x - s * a.y, s * a.x - c * a.y, wrapAngle(-a.theta)};
}

/// a^-1 * b.
inline PoseXYT between(const PoseXYT& a, const PoseXYT& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  const double dx = b.x - a.x, dy = b.y - a.y;
  return PoseXYT{c * dx + s * dy, -s * dx + c * dy, wrapAngle(b.theta - a.theta)};
}

/// The point (x, y), given in the world, expressed in `frame`.
inline void pointInFrame(const PoseXYT& frame, double x, double y, double* qx, double* qy) {
  const double c = std::cos(frame.theta), s = std::sin(frame.theta);
  *qx = c * (x - frame.x) + s * (y - frame.y);
  *qy = -s * (x - frame.x) + c * (y - frame.y);
}

}  // namespace ddfsam::sim
