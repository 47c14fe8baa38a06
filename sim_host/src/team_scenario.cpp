#include <cmath>

#include "ddfsam_sim/pose_math.hpp"
#include "ddfsam_sim/random.hpp"
#include "ddfsam_sim/simulate.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

Scenario generateTeamScenario(const TeamScenarioParams& p) {
  Scenario out;
  Random rng(p.seed);
  // Everything is generated in a field frame centred on the landmark square, then expressed in
  // robot 0's frame (the frame of its first pose), the convention of truth.txt.
  std::vector<LandmarkTruth> field_landmarks;
  for (int j = 0; j < p.landmarks; ++j) {
    LandmarkTruth l;
    l.id = static_cast<std::uint16_t>(j);
    l.x = rng.uniform(-p.field_half_size, p.field_half_size);
    l.y = rng.uniform(-p.field_half_size, p.field_half_size);
    field_landmarks.push_back(l);
  }
  // Circle centres on a ring sized so that neighbouring circles are one sensing reach apart:
  // chord = radius + max_range, so what one robot sees at its outer edge the next sees too.
  const double chord = p.radius + p.max_range;
  const double ring = p.robots > 1 ? chord / (2 * std::sin(kPiDouble / p.robots)) : 0.0;
  std::vector<std::vector<PoseXYT>> field_poses(p.robots);
  for (int r = 0; r < p.robots; ++r) {
    const double phi = 2 * kPiDouble * r / p.robots;
    const double cx = ring * std::cos(phi), cy = ring * std::sin(phi);
    // Start on the circle's point nearest the field centre, heading counter-clockwise.
    const double start = phi + kPiDouble;
    for (int k = 0; k < p.poses; ++k) {
      const double a = start + 2 * kPiDouble * k / p.poses_per_loop;
      field_poses[r].push_back(PoseXYT{cx + p.radius * std::cos(a), cy + p.radius * std::sin(a), wrapAngle(a + kPiDouble / 2)});
    }
  }
  const PoseXYT world_to_r0 = inverse(field_poses[0][0]);
  const double noise = p.add_noise ? 1.0 : 0.0;  // the stream is drawn either way
  for (int r = 0; r < p.robots; ++r) {
    RobotData robot;
    robot.id = r;
    const std::vector<PoseXYT>& truth = field_poses[r];
    PoseXYT dead_reckoning{0, 0, 0};
    robot.initial.push_back(dead_reckoning);
    for (int k = 0; k + 1 < p.poses; ++k) {
      const Odometry o =
          simulateOdometry(k, truth[k], truth[k + 1], p.sigma_odometry_xy, p.sigma_odometry_theta, noise, rng);
      robot.odometry.push_back(o);
      dead_reckoning = compose(dead_reckoning, o.delta);
      robot.initial.push_back(dead_reckoning);
    }
    for (int k = 0; k < p.poses; ++k) {
      for (const LandmarkTruth& l : field_landmarks) {
        double qx, qy;
        pointInFrame(truth[k], l.x, l.y, &qx, &qy);
        const double range = std::sqrt(qx * qx + qy * qy);
        if (range > p.max_range || range < 1e-3) continue;
        BearingRangeMeasurement m;
        m.pose = k;
        m.landmark = l.id;
        m.sigma_bearing = p.sigma_bearing;
        m.sigma_range = p.sigma_range;
        // Draw the noise first so that the outlier decision does not shift the stream.
        const double nb = noise * rng.normal(p.sigma_bearing), nr = noise * rng.normal(p.sigma_range);
        if (p.outlier_rate > 0 && rng.uniform() < p.outlier_rate) {
          m.bearing = rng.uniform(-kPiDouble, kPiDouble);
          m.range = rng.uniform(0.1, p.max_range);
        } else {
          m.bearing = wrapAngle(std::atan2(qy, qx) + nb);
          m.range = range + nr;
        }
        robot.measurements.push_back(m);
      }
    }
    out.robots.push_back(robot);
    // Truth in robot 0's frame.
    FramePose frame;
    frame.robot = r;
    frame.pose = compose(world_to_r0, truth[0]);
    out.truth.frames.push_back(frame);
    std::vector<PoseXYT> poses;
    for (const PoseXYT& x : truth) poses.push_back(compose(world_to_r0, x));
    out.truth.poses.push_back(poses);
    FramePose guess = frame;
    if (r != 0) {
      guess.pose = compose(frame.pose, PoseXYT{rng.normal(p.frame_sigma_xy), rng.normal(p.frame_sigma_xy),
                                              rng.normal(p.frame_sigma_theta)});
    }
    out.frames_init.push_back(guess);
  }
  for (const LandmarkTruth& l : field_landmarks) {
    double qx, qy;
    pointInFrame(field_poses[0][0], l.x, l.y, &qx, &qy);
    out.truth.landmarks.push_back(LandmarkTruth{l.id, qx, qy});
  }
  return out;
}

}  // namespace ddfsam::sim
