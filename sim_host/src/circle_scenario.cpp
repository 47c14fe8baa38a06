#include "ddfsam_sim/circle_scenario.hpp"

#include <cmath>

#include "ddfsam_sim/pose_math.hpp"
#include "ddfsam_sim/random.hpp"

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
    Odometry o;
    o.from = k;
    o.to = k + 1;
    const PoseXYT exact = between(out.truth_poses[k], out.truth_poses[k + 1]);
    // Noise in the pose's own tangent space, the convention the library's factor uses.
    const PoseXYT n{noise * rng.normal(p.sigma_odometry_xy), noise * rng.normal(p.sigma_odometry_xy),
                    noise * rng.normal(p.sigma_odometry_theta)};
    o.delta = compose(exact, n);
    for (auto& row : o.info)
      for (double& v : row) v = 0;
    o.info[0][0] = o.info[1][1] = 1.0 / (p.sigma_odometry_xy * p.sigma_odometry_xy);
    o.info[2][2] = 1.0 / (p.sigma_odometry_theta * p.sigma_odometry_theta);
    out.odometry.push_back(o);
  }
  for (int k = 0; k < p.poses; ++k) {
    const PoseXYT& x = out.truth_poses[k];
    for (const LandmarkTruth& l : out.landmarks) {
      const double c = std::cos(x.theta), s = std::sin(x.theta);
      const double qx = c * (l.x - x.x) + s * (l.y - x.y);
      const double qy = -s * (l.x - x.x) + c * (l.y - x.y);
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
