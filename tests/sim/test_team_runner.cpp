// The team in motion over the simulated radio (team_runner.hpp): relaying along a chain, loss,
// a robot's death, fewer slots than robots, and bit-for-bit determinism.
#include <catch2/catch.hpp>

#include <algorithm>

#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "ddfsam_sim/team_runner.hpp"

using namespace ddfsam;
using namespace ddfsam::sim;

namespace {

Scenario smallTeam(int robots, int poses, std::uint64_t seed = 3) {
  TeamScenarioParams p;
  p.robots = robots;
  p.poses = poses;
  p.landmarks = 60;
  p.field_half_size = 30;
  p.seed = seed;
  return generateTeamScenario(p);
}

// Places robot r, for the radio only, at (spacing * r, 0) for the whole mission: a line where
// only neighbours hear each other when range < 2 * spacing.
void placeOnALine(Scenario* scenario, double spacing) {
  for (std::size_t r = 0; r < scenario->truth.poses.size(); ++r)
    for (PoseXYT& p : scenario->truth.poses[r]) p = PoseXYT{spacing * double(r), 0, 0};
}

const DdfRobotOutcome::HeldSlot* slotOf(const DdfRobotOutcome& robot, int id) {
  for (const DdfRobotOutcome::HeldSlot& s : robot.slots)
    if (s.robot == id) return &s;
  return nullptr;
}

TeamRunOptions fastRadio() {
  TeamRunOptions options;
  options.radio.range_m = 1000;
  options.radio.bandwidth_bytes_per_s = 20000;
  options.share_every = 10;
  options.drain_seconds = 20;
  return options;
}

}  // namespace

TEST_CASE("Team runner: on a chain r - k - j, r ends with j's latest blob and j with r's", "[sim][team]") {
  Scenario scenario = smallTeam(3, 40);
  placeOnALine(&scenario, 20);
  TeamRunOptions options = fastRadio();
  options.radio.range_m = 25;  // 0 - 1 and 1 - 2 linked, 0 - 2 never
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  for (const LinkRecord& link : run.links) CHECK(!(link.a == 0 && link.b == 2));
  const DdfRobotOutcome& r = run.robots[0];
  const DdfRobotOutcome& j = run.robots[2];
  REQUIRE(slotOf(r, j.id) != nullptr);
  CHECK(slotOf(r, j.id)->sequence == j.last_sequence);
  REQUIRE(slotOf(j, r.id) != nullptr);
  CHECK(slotOf(j, r.id)->sequence == r.last_sequence);
  CHECK(r.graphs_fused == 3);
  CHECK(j.graphs_fused == 3);
}

TEST_CASE("Team runner: with 50 percent loss every robot still ends with every latest blob and the direct map", "[sim][team]") {
  const Scenario scenario = smallTeam(3, 40, 5);
  TeamRunOptions options = fastRadio();
  options.radio.loss = 0.5;
  options.drain_seconds = 40;
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  const DdfResult direct = runDdfDirect(scenario);
  REQUIRE(direct.status == Status::kOk);
  for (std::size_t r = 0; r < run.robots.size(); ++r) {
    const DdfRobotOutcome& robot = run.robots[r];
    INFO("robot " << robot.id);
    CHECK(robot.messages_lost > 0);
    CHECK(robot.messages_dropped == 0);  // the radio loses, it never corrupts
    for (const DdfRobotOutcome& other : run.robots) {
      REQUIRE(slotOf(robot, other.id) != nullptr);
      CHECK(slotOf(robot, other.id)->sequence == other.last_sequence);
    }
    // The last blobs are those of the whole mission: the map of direct delivery, up to where the
    // local solves stop (the runner re-optimizes every 10 steps from its last estimate, direct
    // delivery once from the initial guess; both stop at a relative cost change of 1e-6).
    // In float a relative change of 1e-6 is ~8 eps, inside the float cost's own rounding noise,
    // so where a solve stops is several times less determined (3e-4 seen): float allows 1e-3,
    // still 100 times below the maps' error against the truth (0.11 m mean).
    const double tolerance = sizeof(Scalar) == 8 ? 1e-4 : 1e-3;
    REQUIRE(robot.landmarks.size() == direct.robots[r].landmarks.size());
    for (std::size_t k = 0; k < robot.landmarks.size(); ++k) {
      CHECK(std::fabs(robot.landmarks[k].x - direct.robots[r].landmarks[k].x) < tolerance);
      CHECK(std::fabs(robot.landmarks[k].y - direct.robots[r].landmarks[k].y) < tolerance);
    }
  }
}

TEST_CASE("Team runner: a robot killed mid-mission lives on in the others' slots and maps", "[sim][team]") {
  const Scenario scenario = smallTeam(3, 60, 7);
  TeamRunOptions options = fastRadio();
  const int victim = scenario.robots[1].id;
  options.kills.push_back(KillEvent{victim, 35});
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  const DdfRobotOutcome& dead = run.robots[1];
  CHECK(dead.killed_at_step == 35);
  CHECK(dead.shares == 3);  // steps 9, 19, 29
  for (std::size_t r : {std::size_t(0), std::size_t(2)}) {
    const DdfRobotOutcome& robot = run.robots[r];
    INFO("robot " << robot.id);
    REQUIRE(slotOf(robot, victim) != nullptr);
    CHECK(slotOf(robot, victim)->sequence == dead.last_sequence);
    CHECK(robot.graphs_fused == 3);
    // Every landmark of the dead robot's last blob is still in this robot's map.
    std::vector<int> ids;
    for (const LandmarkTruth& l : robot.landmarks) ids.push_back(l.id);
    for (const BearingRangeMeasurement& m : scenario.robots[1].measurements)
      if (m.pose <= 29) CHECK(std::find(ids.begin(), ids.end(), m.landmark) != ids.end());
  }
}

TEST_CASE("Team runner: a robot that rejoins catches up with its logged data and shares again", "[sim][team]") {
  const Scenario scenario = smallTeam(3, 60, 7);
  TeamRunOptions options = fastRadio();
  const int id = scenario.robots[1].id;
  options.kills.push_back(KillEvent{id, 25});
  options.rejoins.push_back(KillEvent{id, 45});
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  const DdfRobotOutcome& robot = run.robots[1];
  CHECK(robot.killed_at_step == 25);
  CHECK(robot.rejoined_at_step == 45);
  CHECK(robot.local_poses.size() == scenario.robots[1].initial.size());  // nothing of its mission lost
  CHECK(robot.shares == 4);  // steps 9, 19, then 49, 59 (29 and 39 were missed while dead)
  for (std::size_t r : {std::size_t(0), std::size_t(2)}) {
    REQUIRE(slotOf(run.robots[r], id) != nullptr);
    CHECK(slotOf(run.robots[r], id)->sequence == robot.last_sequence);
  }
  CHECK(robot.graphs_fused == 3);
  const NaiveTeamResult naive = runNaiveTeam(scenario, options, false);
  REQUIRE(naive.status == Status::kOk);
  CHECK(naive.robots[1].rejoined_at_step == 45);
  CHECK(naive.robots[0].records_held == naive.robots[0].records_total);
}

TEST_CASE("Team runner: a robot killed before its first share fails nothing and leaves no map", "[sim][team]") {
  const Scenario scenario = smallTeam(3, 30, 17);
  TeamRunOptions options = fastRadio();
  options.kills.push_back(KillEvent{scenario.robots[2].id, 5});  // its first share would be at step 9
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  CHECK(run.robots[2].shares == 0);
  CHECK(run.robots[2].landmarks.empty());
  CHECK(run.robots[2].message.find("died before") != std::string::npos);
  for (std::size_t r : {std::size_t(0), std::size_t(1)}) {
    CHECK(run.robots[r].graphs_fused == 2);
    CHECK(slotOf(run.robots[r], run.robots[2].id) == nullptr);
  }
}

TEST_CASE("Team runner: with K smaller than the team no robot holds or fuses more than K graphs", "[sim][team]") {
  const Scenario scenario = smallTeam(5, 30, 9);
  TeamRunOptions options = fastRadio();
  options.slots = 3;
  const TeamRunResult run = runDdfTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  for (const DdfRobotOutcome& robot : run.robots) {
    INFO("robot " << robot.id);
    CHECK(robot.slots_held <= 3);
    CHECK(robot.slots_held >= 2);
    CHECK(robot.graphs_fused <= 3);
    CHECK(slotOf(robot, robot.id) != nullptr);  // the own slot is never evicted
  }
}

TEST_CASE("Team runner: the same seed gives the same bytes on the air, another seed other bytes", "[sim][team]") {
  const Scenario scenario = smallTeam(3, 30, 11);
  TeamRunOptions options = fastRadio();
  options.radio.loss = 0.2;
  const TeamRunResult a = runDdfTeam(scenario, options);
  const TeamRunResult b = runDdfTeam(scenario, options);
  options.seed = 2;
  const TeamRunResult c = runDdfTeam(scenario, options);
  REQUIRE(a.status == Status::kOk);
  CHECK(a.air_hash == b.air_hash);
  CHECK(a.bytes_total == b.bytes_total);
  for (std::size_t r = 0; r < a.robots.size(); ++r) {
    CHECK(a.robots[r].bytes_sent == b.robots[r].bytes_sent);
    REQUIRE(a.robots[r].landmarks.size() == b.robots[r].landmarks.size());
    for (std::size_t k = 0; k < a.robots[r].landmarks.size(); ++k) CHECK(a.robots[r].landmarks[k].x == b.robots[r].landmarks[k].x);
  }
  CHECK(a.air_hash != c.air_hash);
}

TEST_CASE("Team runner: bad options and kill specs are refused with a message", "[sim][team]") {
  const Scenario scenario = smallTeam(2, 10);
  TeamRunOptions options;
  options.kills.push_back(KillEvent{42, 3});
  TeamRunResult run = runDdfTeam(scenario, options);
  CHECK(run.status == Status::kInvalidArgument);
  CHECK(run.message.find("no such robot") != std::string::npos);
  options = TeamRunOptions{};
  options.share_every = 0;
  CHECK(runDdfTeam(scenario, options).status == Status::kInvalidArgument);
  Scenario no_truth = scenario;
  no_truth.truth.poses.clear();
  run = runDdfTeam(no_truth, TeamRunOptions{});
  CHECK(run.status == Status::kInvalidArgument);
  CHECK(run.message.find("truth") != std::string::npos);
  KillEvent kill;
  std::string error;
  CHECK(parseKill("3@120", &kill, &error));
  CHECK((kill.robot == 3 && kill.step == 120));
  for (const char* bad : {"3", "@4", "a@1", "3@", "3@-1", "1@2@3"}) {
    CHECK_FALSE(parseKill(bad, &kill, &error));
    CHECK(error.find("--kill expects ROBOT@STEP") != std::string::npos);
  }
  CHECK_FALSE(parseRobotAtStep("x", "--rejoin", &kill, &error));
  CHECK(error.find("--rejoin expects") != std::string::npos);
  options = TeamRunOptions{};
  options.rejoins.push_back(KillEvent{77, 3});
  run = runDdfTeam(scenario, options);
  CHECK(run.message.find("--rejoin 77@3: no such robot") != std::string::npos);
}

TEST_CASE("Naive over the radio: every robot receives every measurement and solves the full graph", "[sim][team]") {
  Scenario scenario = smallTeam(3, 30, 13);
  placeOnALine(&scenario, 20);
  TeamRunOptions options = fastRadio();
  options.radio.range_m = 25;  // a chain: robot 1 relays between 0 and 2
  options.radio.loss = 0.2;
  const NaiveTeamResult run = runNaiveTeam(scenario, options);
  REQUIRE(run.status == Status::kOk);
  const NaiveResult reference = solveNaive(scenario);
  REQUIRE(reference.status == Status::kOk);
  for (const NaiveRobotOutcome& robot : run.robots) {
    INFO("robot " << robot.id);
    CHECK(robot.records_held == robot.records_total);
    CHECK(robot.messages_dropped == 0);
    REQUIRE(robot.landmarks.size() == reference.landmarks.size());
    // Records travel as float32: the solve moves by the rounding, far below the map error.
    for (std::size_t k = 0; k < robot.landmarks.size(); ++k) {
      CHECK(std::fabs(robot.landmarks[k].x - reference.landmarks[k].x) < 1e-3);
      CHECK(std::fabs(robot.landmarks[k].y - reference.landmarks[k].y) < 1e-3);
    }
  }
  CHECK(run.bytes_total > 0);
  const NaiveTeamResult again = runNaiveTeam(scenario, options, false);
  CHECK(again.air_hash == run.air_hash);
}
