// Options shared by several commands: the generator's parameters and the robust kernel.
#pragma once

#include <string>

#include "args.hpp"
#include "ddfsam/factors/robust.hpp"
#include "ddfsam/wire/blob.hpp"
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

/// "f32", "f16" or "q16"; false otherwise.
bool parsePrecision(const std::string& text, wire::Precision* out);

}  // namespace ddfsam::sim::cli
