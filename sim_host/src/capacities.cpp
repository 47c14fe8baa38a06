#include "ddfsam_sim/capacities.hpp"

#include "ddfsam_sim/load_local_map.hpp"

namespace ddfsam::sim {

namespace {

CapacityExceeded exceeded(const char* capacity, std::uint32_t value, const std::string& what) {
  return CapacityExceeded{capacity, std::string("capacity exceeded: ") + capacity + " = " + std::to_string(value) + " (" +
                                        what + ")"};
}

}  // namespace

Config configFor(const RobotData& robot, const Capacities& capacities) {
  Config c = configFor(robot);
  if (capacities.window > 0) {
    c.sliding_window = true;
    c.max_poses = capacities.window;
  } else if (capacities.poses > 0) {
    c.max_poses = capacities.poses;
  }
  if (capacities.landmarks > 0) c.max_landmarks = capacities.landmarks;
  if (capacities.measurements > 0) c.max_measurements = capacities.measurements;
  c.max_measurements_per_pose = capacities.measurements_per_pose;
  return c;
}

CapacityExceeded poseCapacityExceeded(const Config& config, const local::LocalMap& map, int step) {
  const std::string at = " at step " + std::to_string(step);
  if (!config.sliding_window)
    return exceeded("max_poses", config.max_poses, "pose " + std::to_string(map.numPoses() + 1) + " of this robot" + at);
  // A full window marginalizes its oldest pose first; only the prior's landmark bound can refuse.
  const std::uint32_t prior = config.max_prior_landmarks != 0 ? config.max_prior_landmarks : config.max_landmarks;
  return exceeded("max_prior_landmarks", prior,
                  "marginalizing pose " + std::to_string(map.firstPose()) + " into the window's prior" + at);
}

CapacityExceeded measurementCapacityExceeded(const Config& config, const local::LocalMap& map, LandmarkId id,
                                             std::uint32_t of_pose, int step) {
  const std::string at = " at step " + std::to_string(step);
  if (map.numMeasurements() == config.max_measurements)
    return exceeded("max_measurements", config.max_measurements,
                    "measurement " + std::to_string(map.numMeasurements() + 1) +
                        (config.sliding_window ? " held in the window" : " of this robot") + at);
  if (config.max_measurements_per_pose != 0 && of_pose == config.max_measurements_per_pose)
    return exceeded("max_measurements_per_pose", config.max_measurements_per_pose,
                    "measurement " + std::to_string(of_pose + 1) + " of pose " + std::to_string(step) + at);
  if (!map.hasLandmark(id) && map.numLandmarks() == config.max_landmarks)
    return exceeded("max_landmarks", config.max_landmarks,
                    "landmark " + std::to_string(map.numLandmarks() + 1) + " of this robot" + at + ", id " + std::to_string(id));
  return CapacityExceeded{"unknown", "capacity exceeded (no capacity of the robot's Config is full)" + at};
}

}  // namespace ddfsam::sim
