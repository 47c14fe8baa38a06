// Options shared by several commands: the generator's parameters and the robust kernel.
#pragma once

#include <string>

#include "args.hpp"
#include "ddfsam/factors/robust.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/capacities.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim::cli {

/// Declares the generator's options on `args` (before Args::parse()).
void declareGeneratorOptions(Args& args);
/// Reads them into `params`; false with args.error() on a bad value.
bool readGeneratorOptions(Args& args, TeamScenarioParams* params);
const char* generatorOptionsHelp();

/// "huber:K", "cauchy:K" or "none"; false with `*error` otherwise.
bool parseRobust(const std::string& text, factors::RobustKernel* out, std::string* error);

/// The team-over-radio options of `run` and the default command: --radio, --share-every,
/// --slots, --kill (repeatable).
void declareRadioOptions(Args& args);

/// The planned capacities of `run` and `footprint`: --window W | --poses P, --landmarks L,
/// --measurements M, --measurements-per-pose N, --neighborhood-landmarks N.
void declareCapacityOptions(Args& args);
/// Reads them (absent ones stay 0). False with `*error` for a bad number or both --window and
/// --poses; `need_poses`: also for neither.
bool readCapacityOptions(Args& args, bool need_poses, Capacities* out, std::string* error);

/// "f32", "f16" or "q16"; false otherwise.
bool parsePrecision(const std::string& text, wire::Precision* out);

}  // namespace ddfsam::sim::cli
