// `ddfsam_sim run` and the default (no command) run: solve a scenario with every requested method,
// score it against truth, write metrics.json, map_<method>.txt and report.svg, print a summary.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "ddfsam_sim/scenario_io.hpp"
#include "methods.hpp"
#include "options.hpp"
#include "report.hpp"

namespace ddfsam::sim::cli {

namespace {

// A status column as wide as its longest entry (capacity_exceeded), at least `min` characters.
template <typename Items, typename StatusOf>
int statusWidth(int min, const Items& items, StatusOf status_of) {
  int width = min;
  for (const auto& item : items) width = std::max(width, static_cast<int>(std::strlen(statusName(status_of(item)))));
  return width;
}

void printDdfRobots(const MethodOutcome& o) {
  const int sw = statusWidth(12, o.ddf_robots, [](const DdfRobotOutcome& r) { return r.status; });
  std::printf("\n%-6s %-*s %9s %11s %15s %10s %10s %15s", "robot", sw, "status", "local_ms", "condense_ms",
              "neighborhood_ms", "blob_bytes", "landmarks", "landmark_err_m");
  if (o.radio) std::printf(" %12s %18s", "buffer_bytes", "scratch_high_water");
  std::printf("\n");
  for (std::size_t r = 0; r < o.ddf_robots.size(); ++r) {
    const DdfRobotOutcome& robot = o.ddf_robots[r];
    char err[32] = "n/a";
    if (o.ddf_robot_errors[r].ok) std::snprintf(err, sizeof err, "%.4f", o.ddf_robot_errors[r].mean);
    std::printf("%-6d %-*s %9.2f %11.2f %15.2f %10zu %10zu %15s", robot.id, sw, statusName(robot.status), robot.local_ms,
                robot.condense_ms, robot.neighborhood_ms, robot.blob_bytes, robot.landmarks.size(), err);
    if (o.radio) std::printf(" %12zu %18zu", robot.buffer_bytes, robot.scratch_high_water);
    std::printf("\n");
  }
  // Capacities exceeded, named (a local one stopped that robot; the rest of the team went on).
  for (const DdfRobotOutcome& robot : o.ddf_robots)
    if (robot.status == Status::kCapacityExceeded) std::printf("%s\n", robot.message.c_str());
}

void printSummary(const std::vector<MethodOutcome>& outcomes) {
  const int sw = statusWidth(14, outcomes, [](const MethodOutcome& o) { return o.status; });
  std::printf("\n%-8s %-*s %10s %6s %14s %16s %10s\n", "method", sw, "status", "time_ms", "iters", "final_cost",
              "landmark_err_m", "landmarks");
  for (const MethodOutcome& o : outcomes) {
    char err[32] = "n/a";
    if (o.error_aligned.ok) std::snprintf(err, sizeof err, "%.4f", o.error_aligned.mean);
    std::printf("%-8s %-*s %10.1f %6u %14.6g %16s %10zu\n", o.name.c_str(), sw, statusName(o.status), o.total_ms,
                o.iterations, o.final_cost, err, o.landmarks.size());
  }
  for (const MethodOutcome& o : outcomes)
    if (!o.ddf_robots.empty()) printDdfRobots(o);
  for (const MethodOutcome& o : outcomes)
    if (o.radio) std::printf("\n%-6s bytes on the air: %llu\n", o.name.c_str(), static_cast<unsigned long long>(o.bytes_total));
}

int runScenario(const Scenario& scenario, const RunOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "ddfsam_sim: cannot create %s: %s\n", options.out_dir.c_str(), ec.message().c_str());
    return 2;
  }
  std::vector<MethodOutcome> outcomes;
  if (options.naive) outcomes.push_back(runNaive(scenario, options));
  if (options.ddf) outcomes.push_back(runDdf(scenario, options));
  const std::string dir = options.out_dir + "/";
  bool io_ok = writeMetricsJson(dir + "metrics.json", options.scenario_name, scenario, outcomes);
  for (const MethodOutcome& o : outcomes) {
    io_ok = writeMapFile(dir + "map_" + o.name + ".txt", o.landmarks) && io_ok;
    for (const DdfRobotOutcome& robot : o.ddf_robots)
      io_ok = writeMapFile(dir + "map_ddf_robot" + std::to_string(robot.id) + ".txt", robot.landmarks) && io_ok;
  }
  io_ok = writeReportSvg(dir + "report.svg", scenario, outcomes) && io_ok;
  if (!io_ok) {
    std::fprintf(stderr, "ddfsam_sim: could not write the results under %s\n", options.out_dir.c_str());
    return 2;
  }
  printSummary(outcomes);
  std::printf("\nwrote %smetrics.json, %sreport.svg and the maps\n", dir.c_str(), dir.c_str());
  for (const MethodOutcome& o : outcomes)
    if (o.status != Status::kOk) return 1;
  return 0;
}

bool readMethod(Args& args, RunOptions* options, std::string* error) {
  const std::string method = args.str("method", "all");
  if (method == "naive") options->naive = true, options->ddf = false;
  else if (method == "ddf") options->naive = false, options->ddf = true;
  else if (method == "all") options->naive = true, options->ddf = true;
  else {
    *error = "--method expects naive, ddf or all, got '" + method + "'";
    return false;
  }
  if (!parsePrecision(args.str("precision", "q16"), &options->precision)) {
    *error = "--precision expects f32, f16 or q16, got '" + args.str("precision", "") + "'";
    return false;
  }
  const std::string frames = args.str("frames", "align");
  if (frames != "align" && frames != "init") {
    *error = "--frames expects align or init, got '" + frames + "'";
    return false;
  }
  options->ddf_frames_init = frames == "init";
  if (args.has("radio")) {
    options->radio = true;
    if (!parseRadioParams(args.str("radio", ""), &options->team.radio, error)) return false;
  }
  long long value = 0;
  if (args.has("share-every")) {
    if (!args.integer("share-every", 1, 1000000, &value)) return *error = args.error(), false;
    options->team.share_every = static_cast<int>(value);
  }
  if (args.has("slots")) {
    if (!args.integer("slots", 1, 1024, &value)) return *error = args.error(), false;
    options->team.slots = static_cast<int>(value);
  }
  if (args.has("seed")) {
    if (!args.integer("seed", 0, (1ll << 53), &value)) return *error = args.error(), false;
    options->team.seed = static_cast<std::uint64_t>(value);
  }
  for (const std::string& kill : args.all("kill")) {
    KillEvent event;
    if (!parseKill(kill, &event, error)) return false;
    options->team.kills.push_back(event);
  }
  for (const std::string& rejoin : args.all("rejoin")) {
    KillEvent event;
    if (!parseRobotAtStep(rejoin, "--rejoin", &event, error)) return false;
    options->team.rejoins.push_back(event);
  }
  if (!options->radio && (args.has("share-every") || args.has("slots") || args.has("kill") || args.has("rejoin"))) {
    *error = "--share-every, --slots, --kill and --rejoin need --radio";
    return false;
  }
  return parseRobust(args.str("robust", "none"), &options->robust, error);
}

}  // namespace

int cmdRun(int argc, char** argv) {
  Args args(argc, argv, 2);
  args.option("scenario");
  args.option("out");
  args.option("method");
  args.option("robust");
  args.option("precision");
  args.option("frames");
  declareRadioOptions(args);
  declareCapacityOptions(args);
  args.option("seed");
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim run: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    std::printf(
        "usage: ddfsam_sim run --scenario DIR --out DIR [--method naive|ddf|all] [--robust huber:K|cauchy:K|none]\n"
        "                      [--precision f32|f16|q16] [--frames align|init]\n"
        "                      [--radio range=M,bw=BYTES_PER_S,mtu=BYTES,loss=P,latency=S [--share-every N]\n"
        "                       [--slots K] [--kill R@STEP]... [--rejoin R@STEP]... [--seed N]]\n"
        "                      [--window W | --poses P] [--landmarks L] [--measurements M]\n"
        "                      [--measurements-per-pose N] [--neighborhood-landmarks N]\n"
        "  Solves the scenario directory with each method and writes metrics.json, map_<method>.txt\n"
        "  (lines LANDMARK l x y, robot 0's frame), map_ddf_robot<r>.txt (robot r's neighbourhood map,\n"
        "  its own frame) and report.svg under --out. ddf: blobs at --precision (default q16), frames\n"
        "  from alignment on shared landmarks (--frames align, default) or frames_init.txt (init).\n"
        "  Without --radio every blob reaches every robot directly; with it the robots run their\n"
        "  missions together (1 s per step) over the simulated radio, condensing and announcing every\n"
        "  --share-every steps (default 10), holding K slots (default: the team), robot R dying at\n"
        "  step STEP (off the air and halted, memory kept) and rejoining at a later one (catching up\n"
        "  with what its sensors logged meanwhile); --seed sets the radio's loss draws (default 1).\n"
        "  Capacities of every ddf robot (each omitted one sized from the scenario: that robot's poses,\n"
        "  distinct landmarks and measurements, enough for its whole mission):\n"
        "    --window W | --poses P       a sliding-window local map of W poses, or a batch map of P\n"
        "    --landmarks L                its local map's landmarks, and the team's (peers' graphs)\n"
        "    --measurements M             measurements its local map holds\n"
        "    --measurements-per-pose N    at most N on one pose (default 0: no limit)\n"
        "    --neighborhood-landmarks N   its neighbourhood map's landmarks; default with --landmarks:\n"
        "                                 0, the library's K x L; without: the scenario's landmarks\n"
        "  Over the radio a robot's buffer is then what `ddfsam_sim footprint` prints for the same\n"
        "  capacities, --slots and mtu (metrics.json: buffer_bytes). A robot whose mission exceeds a\n"
        "  capacity stops with status capacity_exceeded and a message naming it; the others go on.\n"
        "  Exit codes: 0 success, 1 a solver failure or a robot stopped, 2 bad input.\n");
    return 0;
  }
  if (!args.has("scenario") || !args.has("out") || !args.positionals().empty()) {
    std::fprintf(stderr, "ddfsam_sim run: needs --scenario DIR and --out DIR (try --help)\n");
    return 2;
  }
  RunOptions options;
  std::string error;
  if (!readMethod(args, &options, &error) || !readCapacityOptions(args, false, &options.capacities, &error)) {
    std::fprintf(stderr, "ddfsam_sim run: %s\n", error.c_str());
    return 2;
  }
  options.scenario_name = args.str("scenario", "");
  options.out_dir = args.str("out", "");
  Scenario scenario;
  ParseError parse_error;
  ReadStats stats;
  if (!readScenarioDir(options.scenario_name, &scenario, &parse_error, &stats)) {
    std::fprintf(stderr, "ddfsam_sim run: %s\n", parse_error.str().c_str());
    return 2;
  }
  if (stats.unknown_tags_skipped > 0) std::printf("[read] skipped %d lines with unknown tags\n", stats.unknown_tags_skipped);
  return runScenario(scenario, options);
}

int cmdDefault(int argc, char** argv) {
  Args args(argc, argv, 1);
  args.option("out");
  args.option("robust");
  args.option("method");
  args.option("precision");
  args.option("frames");
  declareRadioOptions(args);
  declareGeneratorOptions(args);
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    std::printf(
        "usage: ddfsam_sim [--out DIR] [--method naive|ddf|all] [--robust huber:K|cauchy:K|none]\n"
        "                  [--precision f32|f16|q16] [--frames align|init] [generator options]\n"
        "                  [--radio SPEC [--share-every N] [--slots K] [--kill R@STEP]...]\n"
        "  Generates the paper's scenario (5 robots x 200 poses by default) into DIR/scenario, runs every\n"
        "  method on it and writes the results under DIR (default ./ddfsam_out). Generator options:\n%s"
        "  Other commands: ddfsam_sim --help\n",
        generatorOptionsHelp());
    return 0;
  }
  TeamScenarioParams params;
  RunOptions options;
  std::string error;
  if (!readGeneratorOptions(args, &params) || !readMethod(args, &options, &error) || !args.positionals().empty()) {
    std::fprintf(stderr, "ddfsam_sim: %s\n", !error.empty() ? error.c_str() : !args.error().empty() ? args.error().c_str() : "unexpected argument (try --help)");
    return 2;
  }
  options.out_dir = args.str("out", "ddfsam_out");
  options.scenario_name = options.out_dir + "/scenario";
  std::printf("[generate] %d robots x %d poses, %d landmarks, seed %llu -> %s\n", params.robots, params.poses,
              params.landmarks, static_cast<unsigned long long>(params.seed), options.scenario_name.c_str());
  const Scenario scenario = generateTeamScenario(params);
  if (!writeScenarioDir(scenario, options.scenario_name, &error)) {
    std::fprintf(stderr, "ddfsam_sim: %s\n", error.c_str());
    return 2;
  }
  return runScenario(scenario, options);
}

int cmdGenerate(int argc, char** argv) {
  Args args(argc, argv, 2);
  args.option("out");
  declareGeneratorOptions(args);
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim generate: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    std::printf("usage: ddfsam_sim generate --out DIR [options]\n  Writes robot_<r>.g2o, truth.txt and frames_init.txt.\n%s",
                generatorOptionsHelp());
    return 0;
  }
  TeamScenarioParams params;
  if (!args.has("out") || !args.positionals().empty() || !readGeneratorOptions(args, &params)) {
    std::fprintf(stderr, "ddfsam_sim generate: %s\n", !args.error().empty() ? args.error().c_str() : "needs --out DIR (try --help)");
    return 2;
  }
  std::string error;
  if (!writeScenarioDir(generateTeamScenario(params), args.str("out", ""), &error)) {
    std::fprintf(stderr, "ddfsam_sim generate: %s\n", error.c_str());
    return 2;
  }
  std::printf("wrote %d robots x %d poses to %s\n", params.robots, params.poses, args.str("out", "").c_str());
  return 0;
}

}  // namespace ddfsam::sim::cli
