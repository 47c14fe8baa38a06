// The team runner with planned capacities (capacities.hpp, `ddfsam_sim run --window/--landmarks/
// --measurements ...`): each robot's buffer is what Robot::footprint plans for a configuration
// built here from the documented rules, its scratch peak fits the planned scratch, and a mission
// that exceeds a capacity stops that robot with the capacity named while the others go on.
#include <catch2/catch.hpp>

#include <algorithm>
#include <set>
#include <string>
#include <vector>

#include "ddfsam/robot.hpp"
#include "ddfsam_sim/capacities.hpp"
#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "ddfsam_sim/team_runner.hpp"

using namespace ddfsam;
using namespace ddfsam::sim;

namespace {

Scenario smallTeam(int robots, int poses, std::uint64_t seed) {
  TeamScenarioParams p;
  p.robots = robots;
  p.poses = poses;
  p.landmarks = 60;
  p.field_half_size = 30;
  p.seed = seed;
  return generateTeamScenario(p);
}

TeamRunOptions fastRadio() {
  TeamRunOptions options;
  options.radio.range_m = 1000;
  options.radio.bandwidth_bytes_per_s = 20000;
  options.radio.mtu = 200;  // not the default: the protocol's share depends on it
  options.share_every = 10;
  options.drain_seconds = 20;
  return options;
}

// Landmark ids of a robot's usable measurements (range > 0), in the order it first sees them.
std::vector<int> firstSightings(const RobotData& robot, std::vector<int>* at_pose) {
  std::vector<int> ids;
  for (const BearingRangeMeasurement& m : robot.measurements) {
    if (!(m.range > 0) || std::find(ids.begin(), ids.end(), m.landmark) != ids.end()) continue;
    ids.push_back(m.landmark);
    at_pose->push_back(m.pose);
  }
  return ids;
}

// A RobotConfig from the rules the CLI documents for planned capacities, written out here rather
// than taken from the runner: window W, L landmarks for the robot and the team, M measurements,
// K slots, the library's default neighbourhood (K x L), the run's precision and radio mtu.
RobotConfig plannedConfig(int id, const Capacities& c, std::uint32_t slots, const TeamRunOptions& options) {
  RobotConfig config;
  config.robot_id = static_cast<std::uint16_t>(id);
  config.local.sliding_window = true;
  config.local.max_poses = c.window;
  config.local.max_landmarks = c.landmarks;
  config.local.max_measurements = c.measurements;
  config.max_slots = slots;
  config.team_max_landmarks = c.landmarks;
  config.precision = options.ddf.precision;
  config.protocol.mtu = static_cast<std::uint32_t>(options.radio.mtu);
  return config;
}

}  // namespace

TEST_CASE("Team capacities: each robot's buffer is the footprint of its planned config, its scratch peak fits",
          "[sim][team][capacities]") {
  const Scenario scenario = smallTeam(3, 40, 3);
  TeamRunOptions options = fastRadio();
  Capacities& c = options.ddf.capacities;
  c.window = 15;
  c.landmarks = 40;
  c.measurements = 300;
  for (const RobotData& r : scenario.robots) {
    std::vector<int> poses;
    REQUIRE(firstSightings(r, &poses).size() <= c.landmarks);  // the mission fits: nothing is exceeded
  }
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  REQUIRE(run.configs.size() == scenario.robots.size());
  for (std::size_t r = 0; r < run.robots.size(); ++r) {
    const DdfRobotOutcome& robot = run.robots[r];
    INFO("robot " << robot.id);
    const RobotConfig planned = plannedConfig(robot.id, c, 3, options);
    RobotFootprint footprint;
    REQUIRE(Robot::footprint(planned, &footprint) == Status::kOk);
    CHECK(robot.buffer_bytes == footprint.total);
    CHECK(robot.buffer_bytes == Robot::requiredBytes(run.configs[r]));
    // The same capacities give the same buffer whatever the robot's own data: the plan is the team's.
    CHECK(robot.buffer_bytes == run.robots[0].buffer_bytes);
    CHECK(run.configs[r].local.sliding_window);
    CHECK(run.configs[r].local.max_poses == c.window);
    CHECK(run.configs[r].local.max_landmarks == c.landmarks);
    CHECK(run.configs[r].local.max_measurements == c.measurements);
    CHECK(robot.scratch_high_water > 0);
    CHECK(robot.scratch_high_water <= Robot::scratchBytes(run.configs[r]));
    CHECK(robot.scratch_high_water <= footprint.scratch);
    CHECK(robot.local_poses.size() == c.window);  // the window's poses, the last ones of the mission
    CHECK(robot.shares == 4);
  }
}

TEST_CASE("Team capacities: sized from the scenario, each buffer is still requiredBytes of the config built",
          "[sim][team][capacities]") {
  const Scenario scenario = smallTeam(3, 30, 5);
  const TeamRunOptions options = fastRadio();
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  REQUIRE(run.configs.size() == scenario.robots.size());
  std::set<int> all;
  std::uint32_t most = 0;
  for (const RobotData& r : scenario.robots) {
    std::set<int> own;
    for (const BearingRangeMeasurement& m : r.measurements) own.insert(m.landmark), all.insert(m.landmark);
    most = std::max(most, static_cast<std::uint32_t>(own.size()));
  }
  for (std::size_t r = 0; r < run.robots.size(); ++r) {
    const RobotData& data = scenario.robots[r];
    const RobotConfig& config = run.configs[r];
    INFO("robot " << data.id);
    // Today's sizing: the whole mission in a batch map, the team's largest landmark count, the
    // scenario's landmarks in the neighbourhood map.
    CHECK_FALSE(config.local.sliding_window);
    CHECK(config.local.max_poses == data.initial.size());
    CHECK(config.local.max_measurements == data.measurements.size());
    CHECK(config.local.max_landmarks == most);
    CHECK(config.team_max_landmarks == most);
    CHECK(config.neighborhood_max_landmarks == all.size());
    CHECK(run.robots[r].buffer_bytes == Robot::requiredBytes(config));
    CHECK(run.robots[r].scratch_high_water > 0);
    CHECK(run.robots[r].scratch_high_water <= Robot::scratchBytes(config));
  }
}

TEST_CASE("Team capacities: more landmarks than planned stops that robot with max_landmarks named, the others go on",
          "[sim][team][capacities]") {
  const Scenario scenario = smallTeam(3, 40, 3);
  // The robot that sees the most landmarks, and L one below its count but at or above the others'.
  std::vector<std::size_t> counts;
  for (const RobotData& r : scenario.robots) {
    std::vector<int> poses;
    counts.push_back(firstSightings(r, &poses).size());
  }
  const std::size_t victim = static_cast<std::size_t>(std::max_element(counts.begin(), counts.end()) - counts.begin());
  std::vector<std::size_t> others = counts;
  others.erase(others.begin() + static_cast<long>(victim));
  const std::uint32_t L = static_cast<std::uint32_t>(counts[victim] - 1);
  REQUIRE(*std::max_element(others.begin(), others.end()) <= L);  // only the victim overflows
  std::vector<int> first_seen_at;
  const std::vector<int> ids = firstSightings(scenario.robots[victim], &first_seen_at);
  const int step = first_seen_at[L];  // where its (L + 1)-th landmark shows up
  REQUIRE(step >= 10);                // after its first share: its blob lives on in the others

  TeamRunOptions options = fastRadio();
  options.ddf.capacities.landmarks = L;
  const TeamRunResult run = runDdfTeam(scenario, options);
  CHECK(run.status == Status::kCapacityExceeded);
  const DdfRobotOutcome& stopped = run.robots[victim];
  CHECK(stopped.status == Status::kCapacityExceeded);
  CHECK(stopped.exceeded_capacity == "max_landmarks");
  const std::string expected = "robot " + std::to_string(stopped.id) + ": capacity exceeded: max_landmarks = " +
                               std::to_string(L) + " (landmark " + std::to_string(L + 1) + " of this robot at step " +
                               std::to_string(step) + ", id " + std::to_string(ids[L]) + ")";
  CHECK(stopped.message == expected);
  CHECK(stopped.shares == static_cast<std::uint32_t>(step / 10));  // every share before the stop, none after
  CHECK(stopped.buffer_bytes == Robot::requiredBytes(run.configs[victim]));
  for (std::size_t r = 0; r < run.robots.size(); ++r) {
    if (r == victim) continue;
    INFO("robot " << run.robots[r].id);
    CHECK(run.robots[r].status == Status::kOk);
    CHECK(run.robots[r].exceeded_capacity.empty());
    CHECK(run.robots[r].graphs_fused == 3);  // the stopped robot's last blob still counts
    CHECK(run.robots[r].shares == 4);
  }
}

TEST_CASE("Team capacities: a batch map of fewer poses, or fewer measurements, than the mission names them",
          "[sim][team][capacities]") {
  const Scenario scenario = smallTeam(2, 30, 3);
  TeamRunOptions options = fastRadio();
  options.ddf.capacities.poses = 20;
  TeamRunResult run = runDdfTeam(scenario, options);
  for (const DdfRobotOutcome& robot : run.robots) {
    INFO("robot " << robot.id);
    CHECK(robot.status == Status::kCapacityExceeded);
    CHECK(robot.exceeded_capacity == "max_poses");
    CHECK(robot.message.find("capacity exceeded: max_poses = 20 (pose 21 of this robot at step 20)") != std::string::npos);
  }

  // Measurements: the first robot's M-th usable measurement is its last one held.
  options = fastRadio();
  const RobotData& first = scenario.robots[0];
  const std::uint32_t M = 100;
  int count = 0, step = -1;
  for (const BearingRangeMeasurement& m : first.measurements)
    if (m.range > 0 && ++count == int(M) + 1) step = m.pose;
  REQUIRE(step > 0);
  options.ddf.capacities.measurements = M;
  run = runDdfTeam(scenario, options);
  CHECK(run.robots[0].status == Status::kCapacityExceeded);
  CHECK(run.robots[0].exceeded_capacity == "max_measurements");
  CHECK(run.robots[0].message == "robot " + std::to_string(first.id) + ": capacity exceeded: max_measurements = 100 (measurement 101 of this robot at step " +
                                     std::to_string(step) + ")");
  CHECK(run.robots[0].status != Status::kOutOfMemory);
}

TEST_CASE("Team capacities: a neighbourhood map too small for the graphs names neighborhood_max_landmarks",
          "[sim][team][capacities]") {
  const Scenario scenario = smallTeam(2, 30, 3);
  std::set<int> own;
  for (const BearingRangeMeasurement& m : scenario.robots[0].measurements) own.insert(m.landmark);
  DdfOptions direct;
  direct.capacities.neighborhood_landmarks = static_cast<std::uint32_t>(own.size() - 1);  // not even its own graph
  const DdfResult d = runDdfDirect(scenario, direct);
  TeamRunOptions options = fastRadio();
  options.ddf.capacities.neighborhood_landmarks = direct.capacities.neighborhood_landmarks;
  const TeamRunResult t = runDdfTeam(scenario, options);
  for (const DdfRobotOutcome* robot : {&d.robots[0], &t.robots[0]}) {
    CHECK(robot->status == Status::kCapacityExceeded);
    CHECK(robot->exceeded_capacity == "neighborhood_max_landmarks");
    CHECK(robot->message.find("capacity exceeded: neighborhood_max_landmarks = " + std::to_string(own.size() - 1)) !=
          std::string::npos);
  }
  CHECK(t.robots[0].shares == 3);  // the robot is not stopped: it goes on sharing its local map
}
