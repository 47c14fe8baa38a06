// Planned capacities for the ddf robots of a run (`ddfsam_sim run --window/--poses/--landmarks/
// --measurements ...`), and the message that names the capacity a mission exceeded. A capacity left
// at 0 is sized from the scenario, as the sim always did: enough for that robot's whole mission.
#pragma once

#include <cstdint>
#include <string>

#include "ddfsam/core/config.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct Capacities {
  std::uint32_t window = 0;        ///< > 0: a sliding-window local map of this many poses
  std::uint32_t poses = 0;         ///< > 0 (and window 0): a batch local map of this many poses
  std::uint32_t landmarks = 0;     ///< > 0: every robot's max_landmarks, and the team's
  std::uint32_t measurements = 0;  ///< > 0: every robot's max_measurements
  std::uint32_t measurements_per_pose = 0;  ///< Config::max_measurements_per_pose (0: no limit)
  /// Distinct landmarks of a neighbourhood map (0: the library's default, slots x landmarks).
  /// Only read when `landmarks` or this is set; otherwise a team run sizes the neighbourhood map
  /// from the scenario's landmarks, as before.
  std::uint32_t neighborhood_landmarks = 0;
};

/// One robot's local Config: every capacity given in `capacities`, the others sized from `robot`
/// (configFor(robot): its poses, distinct landmarks and measurements).
Config configFor(const RobotData& robot, const Capacities& capacities);

/// What kCapacityExceeded meant, for a person and for metrics.json.
struct CapacityExceeded {
  std::string capacity;  ///< the Config field: "max_poses", "max_landmarks", ...
  std::string message;   ///< "capacity exceeded: max_landmarks = 20 (landmark 21 of this robot at step 140)"
};

/// After addPose(), on map step `step`, returned kCapacityExceeded: which capacity it was
/// (batch: max_poses; sliding window: max_prior_landmarks).
CapacityExceeded poseCapacityExceeded(const Config& config, const local::LocalMap& map, int step);

/// After addBearingRange(pose `step`, landmark `id`) returned kCapacityExceeded, with
/// `of_pose` measurements already added to that pose: which capacity it was, checked in the
/// library's order (max_measurements, max_measurements_per_pose, max_landmarks).
CapacityExceeded measurementCapacityExceeded(const Config& config, const local::LocalMap& map, LandmarkId id,
                                             std::uint32_t of_pose, int step);

}  // namespace ddfsam::sim
