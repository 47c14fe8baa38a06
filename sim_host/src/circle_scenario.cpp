#include "ddfsam_sim/circle_scenario.hpp"

#include <cmath>

#include "ddfsam_sim/pose_math.hpp"
#include "ddfsam_sim/random.hpp"
#include "ddfsam_sim/simulate.hpp"

namespace ddfsam::sim {

CircleScenario generateCircleScenario(const CircleScenarioParams& p) {
  CircleScenario out;
  Random rng(p.seed);
  // Circle centred at (0, radius): pose 0 at the origin heading +x, driving counter-clockwise.
  for (int k = 0; k < p.poses; ++k) {
    const double phi = 2 * kPiDouble * k / p.poses_per_loop;
    out.truth_poses.push_back(PoseXYT{p.radius * std::sin(phi), p.radius * (1 - std::cos(phi)), wrapAngle(phi)});
  }
  for (int j = 0; j < p.landmarks; ++j) {
    LandmarkTruth l;
    l.id = static_cast<std::uint16_t>(j);
    l.x = rng.uniform(-p.field_half_size, p.field_half_size);
    l.y = p.radius + rng.uniform(-p.field_half_size, p.field_half_size);
    out.landmarks.push_back(l);
  }
  const double noise = p.add_noise ? 1.0 : 0.0;
  for (int k = 0; k + 1 < p.poses; ++k) {
    out.odometry.push_back(simulateOdometry(k, out.truth_poses[k], out.truth_poses[k + 1], p.sigma_odometry_xy,
                                            p.sigma_odometry_theta, noise, rng));
  }
  for (int k = 0; k < p.poses; ++k) {
    const PoseXYT& x = out.truth_poses[k];
    for (const LandmarkTruth& l : out.landmarks) {
      double qx, qy;
      pointInFrame(x, l.x, l.y, &qx, &qy);
      const double range = std::sqrt(qx * qx + qy * qy);
      if (range > p.max_range || range < 1e-3) continue;
      BearingRangeMeasurement m;
      m.pose = k;
      m.landmark = l.id;
      m.bearing = wrapAngle(std::atan2(qy, qx) + noise * rng.normal(p.sigma_bearing));
      m.range = range + noise * rng.normal(p.sigma_range);
      m.sigma_bearing = p.sigma_bearing;
      m.sigma_range = p.sigma_range;
      out.measurements.push_back(m);
    }
  }
  return out;
}

}  // namespace ddfsam::sim
