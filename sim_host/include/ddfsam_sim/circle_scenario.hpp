// A generated one-robot scenario: a robot driving circles through a field of point landmarks,
// with odometry and range-bearing measurements and their ground truth. Host-only (std::vector).
#pragma once

#include <cstdint>
#include <vector>

namespace ddfsam::sim {

struct PoseXYT {
  double x = 0;
  double y = 0;
  double theta = 0;
};

struct LandmarkTruth {
  std::uint16_t id = 0;
  double x = 0;
  double y = 0;
};

struct Odometry {
  int from = 0;
  int to = 0;
  PoseXYT delta;       ///< from^-1 * to, as measured
  double info[3][3];   ///< information matrix (inverse covariance)
};

struct BearingRangeMeasurement {
  int pose = 0;
  std::uint16_t landmark = 0;
  double bearing = 0;
  double range = 0;
  double sigma_bearing = 0;
  double sigma_range = 0;
};

struct CircleScenarioParams {
  int poses = 200;
  int poses_per_loop = 60;
  double radius = 14.0;        ///< metres
  int landmarks = 48;
  double field_half_size = 26.0;  ///< landmarks uniform in a square of this half size around the circle's centre
  double max_range = 12.0;
  double sigma_odometry_xy = 0.05;
  double sigma_odometry_theta = 0.01;
  double sigma_bearing = 0.02;
  double sigma_range = 0.10;
  bool add_noise = true;
  std::uint64_t seed = 1;
};

struct CircleScenario {
  std::vector<PoseXYT> truth_poses;  ///< pose 0 at the origin, heading +x
  std::vector<LandmarkTruth> landmarks;
  std::vector<Odometry> odometry;    ///< odometry[i]: pose i -> pose i + 1
  std::vector<BearingRangeMeasurement> measurements;  ///< in pose order
};

CircleScenario generateCircleScenario(const CircleScenarioParams& params);

}  // namespace ddfsam::sim
