// A multi-robot scenario as the host harness holds it: per robot, its initial estimates, odometry
// and bearing-range measurements in its own frame; optionally the ground truth and initial
// guesses of the robot frames, all expressed in robot 0's frame. Host-only (std::vector).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ddfsam_sim/circle_scenario.hpp"

namespace ddfsam::sim {

struct RobotData {
  int id = 0;
  std::vector<PoseXYT> initial;                       ///< initial estimate of pose i (own frame)
  std::vector<Odometry> odometry;                     ///< in any order; from/to are pose indices
  std::vector<BearingRangeMeasurement> measurements;  ///< landmark ids are global
};

struct FramePose {
  int robot = 0;
  PoseXYT pose;  ///< robot's frame origin in robot 0's frame
};

struct ScenarioTruth {
  std::vector<FramePose> frames;                ///< may be empty
  std::vector<std::vector<PoseXYT>> poses;      ///< per robot (index = robot index); may be empty
  std::vector<LandmarkTruth> landmarks;         ///< may be empty
  bool empty() const { return frames.empty() && poses.empty() && landmarks.empty(); }
};

struct Scenario {
  std::vector<RobotData> robots;     ///< robots[k].id need not equal k
  ScenarioTruth truth;
  std::vector<FramePose> frames_init;  ///< optional initial guesses of the frames
};

/// Parameters of the paper's simulation. Defaults: 5 robots x 200 poses, 120 landmarks in an
/// 80 m square, 14 m circles with 60 poses per loop, 12 m range, odometry sigmas (0.05 m, 0.05 m,
/// 0.01 rad), bearing 0.02 rad, range 0.10 m.
struct TeamScenarioParams {
  int robots = 5;
  int poses = 200;                 ///< per robot
  int landmarks = 120;
  double field_half_size = 40.0;   ///< landmarks uniform in [-h, h]^2
  double radius = 14.0;            ///< circle radius
  int poses_per_loop = 60;
  double max_range = 12.0;
  double sigma_odometry_xy = 0.05;
  double sigma_odometry_theta = 0.01;
  double sigma_bearing = 0.02;
  double sigma_range = 0.10;
  double frame_sigma_xy = 0.5;     ///< perturbation of frames_init, metres
  double frame_sigma_theta = 0.05; ///< radians
  double outlier_rate = 0.0;       ///< fraction of measurements replaced by random ones
  bool add_noise = true;           ///< false: exact measurements (sigmas still weight them)
  std::uint64_t seed = 1;
};

/// Robots drive circles whose centres sit on a ring, so that neighbours share landmarks. Same
/// parameters, same scenario, on every platform.
Scenario generateTeamScenario(const TeamScenarioParams& params);

}  // namespace ddfsam::sim
