// Feeds a generated one-robot scenario into a LocalMap, in time order, through its public API.
#pragma once

#include <string>

#include "ddfsam/core/status.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/capacities.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

/// Adds every pose, odometry and measurement of `scenario` to `map` (pose 0 is the map's own).
Status loadIntoLocalMap(const CircleScenario& scenario, local::LocalMap& map);

/// A Config sized for `scenario`.
Config configFor(const CircleScenario& scenario);

/// Adds one robot of a scenario directory to `map`: its odometry must be the chain 0->1->...->N-1
/// (what a LocalMap holds); the initial estimates are its VERTEX_SE2 values, landmarks start
/// from their first sighting. kInvalidArgument with `*why` for data a LocalMap cannot hold.
/// Given the map's `config`, a kCapacityExceeded names the capacity in `*why` (and `*exceeded`).
Status loadRobotIntoLocalMap(const RobotData& robot, local::LocalMap& map, std::string* why,
                             const Config* config = nullptr, CapacityExceeded* exceeded = nullptr);

/// A Config sized for one robot of a scenario.
Config configFor(const RobotData& robot);

}  // namespace ddfsam::sim
