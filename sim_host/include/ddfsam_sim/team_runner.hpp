// The team in motion: every robot steps through its scenario with the others, each a
// ddfsam::Robot (lib/robot.hpp) exchanging condensed graphs over the simulated radio
// (radio.hpp): range-limited links from true positions, bandwidth, mtu, latency, loss, deaths.
// Time: step k of every robot's mission happens at k * step_seconds; between steps the radio and
// the protocols run in ticks_per_step ticks; after the longest mission the radio keeps running
// for drain_seconds so the last blobs can spread. A robot whose slots changed re-solves its
// neighbourhood map at the end of the step, at most once per share_every steps (and once more at
// the end): a refresh per arriving blob would cost K solves per share round for little gain.
// Deterministic for a seed.
#pragma once

#include <string>
#include <vector>

#include "ddfsam/robot.hpp"
#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/radio.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

/// Robot `robot` (scenario id) dies, or rejoins, at the start of step `step` (CLI: --kill R@STEP,
/// --rejoin R@STEP).
struct KillEvent {
  int robot = 0;
  int step = 0;
};

/// "R@STEP" -> KillEvent; false with a one-line message naming `option` otherwise.
bool parseRobotAtStep(const std::string& text, const char* option, KillEvent* out, std::string* error);
/// parseRobotAtStep for --kill.
bool parseKill(const std::string& text, KillEvent* out, std::string* error);
/// True if `events` holds (robot, step).
bool hasEvent(const std::vector<KillEvent>& events, int robot, int step);

struct TeamRunOptions {
  RadioParams radio;
  std::uint64_t seed = 1;         ///< the radio's loss draws
  int share_every = 10;           ///< steps between two condense + publish of a robot
  int slots = 0;                  ///< K; 0 means the team size
  /// A dead robot is off the air and halted: it neither sends, receives nor computes, and keeps
  /// its memory. If it rejoins, its sensors kept logging meanwhile: it first takes in what it
  /// logged, then goes on with the team.
  std::vector<KillEvent> kills;
  std::vector<KillEvent> rejoins;
  double step_seconds = 1.0;
  int ticks_per_step = 10;
  double drain_seconds = 30.0;
  std::uint64_t announce_interval_us = 2000000;
  DdfOptions ddf;                 ///< precision, robust kernel, neighbourhood parameters, capacities
};

struct TeamRunResult {
  Status status = Status::kOk;    ///< kInvalidArgument (with message) for a scenario it cannot run
  std::string message;
  std::vector<DdfRobotOutcome> robots;   ///< in scenario order
  /// The configuration each Robot was built with, in scenario order (its buffer is
  /// Robot::requiredBytes of it: robots[r].buffer_bytes).
  std::vector<RobotConfig> configs;
  std::uint64_t bytes_total = 0;         ///< every byte on the air
  std::uint64_t air_hash = 0;            ///< FNV-1a over every message sent, in order
  std::vector<LinkRecord> links;         ///< linked pairs once per step (robot indices)
  double mission_seconds = 0;            ///< simulated time, drain included
};

/// Runs DDF-SAM over the radio. Needs truth poses for every robot (they place the radio).
/// Each robot's local capacities are options.ddf.capacities, the omitted ones sized from its
/// data; the team's landmark capacity is the largest robot's. A robot whose mission exceeds a
/// capacity stops there (status capacity_exceeded, exceeded_capacity and message naming it) and
/// the others go on.
TeamRunResult runDdfTeam(const Scenario& scenario, const TeamRunOptions& options);

/// One robot of the naive baseline over the radio: what it received, and its solve of it.
struct NaiveRobotOutcome {
  int id = 0;
  Status status = Status::kOk;
  std::string message;
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_received = 0;
  std::uint64_t messages_dropped = 0;     ///< malformed
  std::uint64_t messages_lost = 0;        ///< copies to it the radio lost
  std::size_t records_held = 0;           ///< raw measurements (odometry + bearing-range) it holds
  std::size_t records_total = 0;          ///< ... of the whole team's mission
  double solve_ms = 0;                    ///< its naive solve of what it holds, at the end
  unsigned iterations = 0;
  double final_cost = 0;
  int killed_at_step = -1;
  int rejoined_at_step = -1;
  std::vector<LandmarkTruth> landmarks;   ///< robot 0's frame (the naive gauge), by id
};

struct NaiveTeamResult {
  Status status = Status::kOk;
  std::string message;
  std::vector<NaiveRobotOutcome> robots;  ///< in scenario order
  std::uint64_t bytes_total = 0;
  std::uint64_t air_hash = 0;
  double mission_seconds = 0;
};

/// The naive baseline in the same runner: every raw measurement flooded to every robot and
/// relayed (naive_flood.hpp) over the same radio, timing, kills and seed as runDdfTeam, so the
/// bytes compare fairly; at the end every robot alive solves the whole graph it holds
/// (`solve_every_robot` false: only the first robot, for speed).
NaiveTeamResult runNaiveTeam(const Scenario& scenario, const TeamRunOptions& options, bool solve_every_robot = true);

}  // namespace ddfsam::sim
