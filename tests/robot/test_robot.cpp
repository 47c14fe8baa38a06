// The Robot facade end to end: robots fed from a generated team scenario share condensed graphs
// over an in-test network (the protocol's bytes, moved by adjacency), and each ends with the same
// neighbourhood map that direct delivery of the same blobs gives.
#include <catch2/catch.hpp>

#include <memory>
#include <vector>

#include "ddfsam/robot.hpp"
#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/load_local_map.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "test_support/team_robot_config.hpp"

using namespace ddfsam;

namespace {

struct OwnedRobot {
  std::vector<unsigned char> buffer;
  Robot robot;
  explicit OwnedRobot(const RobotConfig& config) : buffer(Robot::requiredBytes(config)) {
    REQUIRE(!buffer.empty());
    REQUIRE(robot.init(config, buffer.data(), buffer.size()) == Status::kOk);
  }
};

sim::Scenario smallTeam() {
  sim::TeamScenarioParams p;
  p.robots = 3;
  p.poses = 40;
  p.landmarks = 50;
  p.field_half_size = 25;
  p.seed = 6;
  return sim::generateTeamScenario(p);
}

RobotConfig configFor(const sim::Scenario& scenario, std::size_t r) {
  RobotConfig config = test::teamRobotConfig(scenario, r);
  config.max_slots = 4;
  config.protocol.mtu = 200;
  config.protocol.announce_interval_us = 100000;
  return config;
}

// Moves every message each robot emits to its linked peers, in a fixed order, until quiet.
void exchange(std::vector<std::unique_ptr<OwnedRobot>>& robots, const std::vector<std::vector<int>>& links,
              std::uint64_t start, std::uint64_t duration) {
  std::vector<std::uint8_t> buffer(512);
  for (std::uint64_t now = start; now < start + duration; now += 10000) {
    for (std::size_t r = 0; r < robots.size(); ++r) {
      while (true) {
        std::size_t written = 0;
        REQUIRE(robots[r]->robot.tick(now, Span<std::uint8_t>(buffer.data(), buffer.size()), &written) == Status::kOk);
        if (written == 0) break;
        for (int peer : links[r])
          REQUIRE(robots[peer]->robot.onMessage(Span<const std::uint8_t>(buffer.data(), written), now) == Status::kOk);
      }
    }
  }
}

}  // namespace

TEST_CASE("Robots in a chain share condensed graphs and reach the maps direct delivery gives", "[robot]") {
  const sim::Scenario scenario = smallTeam();
  std::vector<std::unique_ptr<OwnedRobot>> robots;
  for (std::size_t r = 0; r < scenario.robots.size(); ++r) {
    robots.push_back(std::make_unique<OwnedRobot>(configFor(scenario, r)));
    Robot& robot = robots.back()->robot;
    CHECK(robot.refreshNeighborhood() == Status::kNotFound);  // no own graph yet: no gauge
    std::string why;
    REQUIRE(sim::loadRobotIntoLocalMap(scenario.robots[r], robot.localMap(), &why) == Status::kOk);
    REQUIRE(robot.share(1000) == Status::kOk);
    CHECK(robot.ownBlobBytes() > 0);
  }
  // 0 - 1 - 2: robots 0 and 2 never hear each other; robot 1 relays.
  exchange(robots, {{1}, {0, 2}, {1}}, 1000, 3000000);
  const sim::DdfResult direct = sim::runDdfDirect(scenario);
  REQUIRE(direct.status == Status::kOk);
  for (std::size_t r = 0; r < robots.size(); ++r) {
    Robot& robot = robots[r]->robot;
    INFO("robot " << robot.id());
    CHECK(robot.protocol().slots().count() == 3);
    CHECK(robot.protocol().stats().blobs_rejected == 0);
    REQUIRE(robot.neighborhoodStale());
    REQUIRE(robot.refreshNeighborhood() == Status::kOk);
    CHECK(!robot.neighborhoodStale());
    const neighborhood::NeighborhoodMap& map = robot.neighborhoodMap();
    CHECK(map.summary().graphs_fused == 3);
    // The same blobs as direct delivery (same local solve, same precision): the same map.
    const std::vector<sim::LandmarkTruth>& expected = direct.robots[r].landmarks;
    REQUIRE(map.numLandmarks() == expected.size());
    for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
      CHECK(map.landmarkId(k) == expected[k].id);
      CHECK(std::fabs(double(map.landmarkAt(k).x) - expected[k].x) < 1e-9);
      CHECK(std::fabs(double(map.landmarkAt(k).y) - expected[k].y) < 1e-9);
    }
  }
  // A newer share by robot 2 reaches robot 0 through robot 1 and makes robot 0's map stale again.
  REQUIRE(robots[2]->robot.share(5000000) == Status::kOk);
  exchange(robots, {{1}, {0, 2}, {1}}, 5000000, 3000000);
  CHECK(robots[0]->robot.neighborhoodStale());
  CHECK(robots[0]->robot.protocol().slots().find(robots[2]->robot.id())->timestamp == 5000000);
}

TEST_CASE("Robot requiredBytes is exact and bad configurations are refused", "[robot]") {
  const sim::Scenario scenario = smallTeam();
  const RobotConfig config = configFor(scenario, 0);
  const std::size_t bytes = Robot::requiredBytes(config);
  REQUIRE(bytes > 0);
  for (const std::size_t misalign : {0, 3, 8}) {
    std::vector<unsigned char> storage(bytes + misalign);
    Robot robot;
    CHECK(robot.init(config, storage.data() + misalign, bytes) == Status::kOk);
    CHECK(robot.bytesUsed() <= bytes);
    CHECK(robot.init(config, storage.data() + misalign, bytes / 2) == Status::kOutOfMemory);
  }
  RobotConfig bad = config;
  bad.team_max_landmarks = config.local.max_landmarks - 1;  // cannot hold its own graph's peers
  CHECK(Robot::requiredBytes(bad) == 0);
  bad = config;
  bad.max_slots = 0;
  CHECK(Robot::requiredBytes(bad) == 0);
  bad = config;
  bad.protocol.mtu = 10;
  CHECK(Robot::requiredBytes(bad) == 0);
  std::vector<unsigned char> storage(bytes);
  Robot robot;
  CHECK(robot.init(bad, storage.data(), storage.size()) == Status::kInvalidArgument);
  Robot uninitialized;
  std::size_t written = 0;
  std::uint8_t out[256];
  CHECK(uninitialized.tick(0, Span<std::uint8_t>(out, sizeof out), &written) == Status::kNotInitialized);
  CHECK(uninitialized.share(0) == Status::kNotInitialized);
}

TEST_CASE("Robot: one scratch for every phase, placement in two regions, and covariances across phases",
          "[robot][memory]") {
  const sim::Scenario scenario = smallTeam();
  RobotFootprint f;
  const RobotConfig config0 = configFor(scenario, 0);
  REQUIRE(Robot::footprint(config0, &f) == Status::kOk);
  // The scratch is the larger phase, not the sum; the total is what requiredBytes says.
  CHECK(f.scratch >= std::max(f.local_scratch, f.neighborhood_scratch));
  CHECK(f.scratch < f.local_scratch + f.neighborhood_scratch);
  CHECK(f.total == f.persistent + f.scratch);
  CHECK(f.total == Robot::requiredBytes(config0));
  CHECK(f.persistent >= f.local_persistent + f.protocol + f.neighborhood_persistent + f.graphs);

  // Robot 0 placed in two separate regions of exactly persistentBytes and scratchBytes; the others
  // in one buffer each.
  std::vector<unsigned char> persistent(Robot::persistentBytes(config0));
  std::vector<unsigned char> scratch(Robot::scratchBytes(config0));
  Robot placed;
  CHECK(placed.init(config0, persistent.data(), persistent.size(), scratch.data(), scratch.size() - 1) ==
        Status::kOutOfMemory);
  REQUIRE(placed.init(config0, persistent.data(), persistent.size(), scratch.data(), scratch.size()) == Status::kOk);
  std::string why;
  REQUIRE(sim::loadRobotIntoLocalMap(scenario.robots[0], placed.localMap(), &why) == Status::kOk);
  REQUIRE(placed.share(1000) == Status::kOk);
  std::vector<std::unique_ptr<OwnedRobot>> others;
  for (std::size_t r = 1; r < scenario.robots.size(); ++r) {
    others.push_back(std::make_unique<OwnedRobot>(configFor(scenario, r)));
    REQUIRE(sim::loadRobotIntoLocalMap(scenario.robots[r], others.back()->robot.localMap(), &why) == Status::kOk);
    REQUIRE(others.back()->robot.share(1000) == Status::kOk);
  }
  // Direct exchange: every robot hears every other.
  std::vector<std::uint8_t> buffer(512);
  for (std::uint64_t now = 1000; now < 3001000; now += 10000) {
    std::vector<Robot*> all = {&placed};
    for (auto& o : others) all.push_back(&o->robot);
    for (Robot* from : all) {
      while (true) {
        std::size_t written = 0;
        REQUIRE(from->tick(now, Span<std::uint8_t>(buffer.data(), buffer.size()), &written) == Status::kOk);
        if (written == 0) break;
        for (Robot* to : all)
          if (to != from) REQUIRE(to->onMessage(Span<const std::uint8_t>(buffer.data(), written), now) == Status::kOk);
      }
    }
  }
  REQUIRE(placed.refreshNeighborhood() == Status::kOk);
  neighborhood::NeighborhoodMap& map = placed.neighborhoodMap();
  CHECK(map.summary().graphs_fused == 3);
  const LandmarkId id = map.landmarkId(0);
  Mat2 before, after;
  REQUIRE(map.landmarkCovariance(id, &before) == Status::kOk);
  // A local phase takes the same scratch: the neighbourhood's factorization there is gone, and the
  // next covariance query rebuilds it at the same solution.
  REQUIRE(placed.optimizeLocal() == Status::kOk);
  REQUIRE(map.landmarkCovariance(id, &after) == Status::kOk);
  CHECK(after(0, 0) == Approx(before(0, 0)).epsilon(1e-6));
  CHECK(after(0, 1) == Approx(before(0, 1)).epsilon(1e-6).margin(1e-12));
  CHECK(after(1, 1) == Approx(before(1, 1)).epsilon(1e-6));
  CHECK(placed.scratchHighWater() > 0);
  CHECK(placed.scratchHighWater() <= Robot::scratchBytes(config0));
}
