// Bearing-range: a pose observes a point landmark at a bearing (in the pose's frame, radians)
// and a range (metres). Whitened residual ( wrap(bearing_pred - bearing) / sigma_bearing,
// (range_pred - range) / sigma_range ).
#pragma once

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/geometry/pose2.hpp"

namespace ddfsam::factors {

struct BearingRange {
  Scalar bearing = 0;
  Scalar range = 0;
  Scalar inv_sigma_bearing = 1;
  Scalar inv_sigma_range = 1;

  /// Validates a measurement: finite values, range >= 0, sigmas > 0.
  static Status make(Scalar bearing, Scalar range, Scalar sigma_bearing, Scalar sigma_range,
                     BearingRange* out);

  /// Whitened residual and Jacobians. kDegenerate when the landmark sits on the pose (the bearing
  /// is undefined there); the outputs are then untouched.
  Status evaluate(const geometry::Pose2& pose, const geometry::Point2& landmark, Vec2* residual,
                  Mat23* J_r_pose = nullptr, Mat2* J_r_landmark = nullptr) const;

  /// The landmark position this measurement implies from `pose` (its initial estimate).
  geometry::Point2 landmarkFrom(const geometry::Pose2& pose) const;
};

}  // namespace ddfsam::factors
