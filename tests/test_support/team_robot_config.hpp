// A Robot's configuration for robot r of a generated team scenario, sized as a team would be:
// every robot's local map holds the largest landmark count of any robot, and so does each fused
// graph. Tests then set the protocol and slot fields they exercise.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "ddfsam/robot.hpp"
#include "ddfsam_sim/load_local_map.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::test {

inline RobotConfig teamRobotConfig(const sim::Scenario& scenario, std::size_t r) {
  RobotConfig config;
  config.robot_id = static_cast<std::uint16_t>(scenario.robots[r].id);
  config.local = sim::configFor(scenario.robots[r]);
  std::uint32_t team = 0;
  for (const sim::RobotData& robot : scenario.robots) team = std::max(team, sim::configFor(robot).max_landmarks);
  config.local.max_landmarks = team;
  config.team_max_landmarks = team;
  return config;
}

}  // namespace ddfsam::test
