// Feeds a generated one-robot scenario into a LocalMap, in time order, through its public API.
#pragma once

#include "ddfsam/core/status.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/circle_scenario.hpp"

namespace ddfsam::sim {

/// Adds every pose, odometry and measurement of `scenario` to `map` (pose 0 is the map's own).
Status loadIntoLocalMap(const CircleScenario& scenario, local::LocalMap& map);

/// A Config sized for `scenario`.
Config configFor(const CircleScenario& scenario);

}  // namespace ddfsam::sim
