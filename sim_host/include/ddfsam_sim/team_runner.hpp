// The team in motion: every robot steps through its scenario with the others, each a
// ddfsam::Robot (lib/robot.hpp) exchanging condensed graphs over the simulated radio
// (radio.hpp): range-limited links from true positions, bandwidth, mtu, latency, loss, deaths.
// Time: step k of every robot's mission happens at k * step_seconds; between steps the radio and
// the protocols run in ticks_per_step ticks; after the longest mission the radio keeps running
// for drain_seconds so the last blobs can spread. Deterministic for a seed.
#pragma once

#include <string>
#include <vector>

#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/radio.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

/// Robot `robot` (scenario id) dies at the start of step `step` (CLI: --kill R@STEP).
struct KillEvent {
  int robot = 0;
  int step = 0;
};

/// "R@STEP" -> KillEvent; false with a one-line message otherwise.
bool parseKill(const std::string& text, KillEvent* out, std::string* error);

struct TeamRunOptions {
  RadioParams radio;
  std::uint64_t seed = 1;         ///< the radio's loss draws
  int share_every = 10;           ///< steps between two condense + publish of a robot
  int slots = 0;                  ///< K; 0 means the team size
  std::vector<KillEvent> kills;
  double step_seconds = 1.0;
  int ticks_per_step = 10;
  double drain_seconds = 30.0;
  std::uint64_t announce_interval_us = 2000000;
  DdfOptions ddf;                 ///< precision, robust kernel, neighbourhood parameters
};

struct TeamRunResult {
  Status status = Status::kOk;    ///< kInvalidArgument (with message) for a scenario it cannot run
  std::string message;
  std::vector<DdfRobotOutcome> robots;   ///< in scenario order
  std::uint64_t bytes_total = 0;         ///< every byte on the air
  std::uint64_t air_hash = 0;            ///< FNV-1a over every message sent, in order
  std::vector<LinkRecord> links;         ///< linked pairs once per step (robot indices)
  double mission_seconds = 0;            ///< simulated time, drain included
};

/// Runs DDF-SAM over the radio. Needs truth poses for every robot (they place the radio).
TeamRunResult runDdfTeam(const Scenario& scenario, const TeamRunOptions& options);

}  // namespace ddfsam::sim
