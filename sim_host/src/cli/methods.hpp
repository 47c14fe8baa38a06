// The methods `ddfsam_sim run` compares, each turned into a MethodOutcome: naive (one solve, or
// flooded over the radio) and DDF-SAM (direct delivery, or the team over the radio).
#pragma once

#include <string>

#include "ddfsam/factors/robust.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "ddfsam_sim/team_runner.hpp"
#include "report.hpp"

namespace ddfsam::sim::cli {

/// What `run` and the default command were asked for.
struct RunOptions {
  std::string scenario_name;
  std::string out_dir;
  bool naive = true;
  bool ddf = false;
  factors::RobustKernel robust;
  wire::Precision precision = wire::kDefaultPrecision;
  bool ddf_frames_init = false;  // --frames init: start ddf frames from frames_init.txt
  bool radio = false;            // --radio given: the team runs over the simulated radio
  TeamRunOptions team;           // --radio, --share-every, --slots, --kill, --seed
  Capacities capacities;         // ddf robots: --window | --poses, --landmarks, --measurements, ...
};

/// Naive: one solve of every measurement, or (options.radio) flooded to every robot over the
/// radio and solved by each.
MethodOutcome runNaive(const Scenario& scenario, const RunOptions& options);
/// DDF-SAM: direct delivery, or (options.radio) the team over the radio.
MethodOutcome runDdf(const Scenario& scenario, const RunOptions& options);

}  // namespace ddfsam::sim::cli
