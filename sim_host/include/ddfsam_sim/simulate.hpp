// Simulated sensors shared by the scenario generators.
#pragma once

#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/pose_math.hpp"
#include "ddfsam_sim/random.hpp"

namespace ddfsam::sim {

/// Odometry from pose `from` (truth a) to `from + 1` (truth b): the true motion with Gaussian
/// noise in the pose's own tangent space (the convention of the library's factor), and the
/// diagonal information matrix of those sigmas. `noise` scales the drawn noise (0: exact data;
/// the random stream advances the same either way).
inline Odometry simulateOdometry(int from, const PoseXYT& a, const PoseXYT& b, double sigma_xy, double sigma_theta,
                                 double noise, Random& rng) {
  Odometry o;
  o.from = from;
  o.to = from + 1;
  const double nx = rng.normal(sigma_xy), ny = rng.normal(sigma_xy), nt = rng.normal(sigma_theta);
  o.delta = compose(between(a, b), PoseXYT{noise * nx, noise * ny, noise * nt});
  for (auto& row : o.info)
    for (double& v : row) v = 0;
  o.info[0][0] = o.info[1][1] = 1.0 / (sigma_xy * sigma_xy);
  o.info[2][2] = 1.0 / (sigma_theta * sigma_theta);
  return o;
}

}  // namespace ddfsam::sim
