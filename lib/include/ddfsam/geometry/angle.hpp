// Angle helpers. Every angle the library stores or returns is wrapped into [-pi, pi).
#pragma once

#include <cmath>

#include "ddfsam/core/scalar.hpp"

namespace ddfsam::geometry {

/// `angle` wrapped into [-pi, pi). Exact for |angle| < 3*pi; larger inputs use fmod.
inline Scalar wrapAngle(Scalar angle) {
  if (angle >= -kPi && angle < kPi) return angle;
  const Scalar two_pi = 2 * kPi;
  if (angle >= kPi && angle < 3 * kPi) return angle - two_pi;
  if (angle < -kPi && angle >= -3 * kPi) return angle + two_pi;
  Scalar wrapped = std::fmod(angle + kPi, two_pi);
  if (wrapped < 0) wrapped += two_pi;
  wrapped -= kPi;
  return wrapped >= kPi ? wrapped - two_pi : wrapped;
}

}  // namespace ddfsam::geometry
