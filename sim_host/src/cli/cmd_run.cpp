// `ddfsam_sim run` and the default (no command) run: solve a scenario with every requested method,
// score it against truth, write metrics.json, map_<method>.txt and report.svg, print a summary.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/team_runner.hpp"
#include "ddfsam_sim/scenario_io.hpp"
#include "options.hpp"
#include "report.hpp"

namespace ddfsam::sim::cli {

namespace {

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
};

// Naive over the radio: every raw measurement flooded and relayed; each robot then solves what it
// holds. The method line shows robot 0's solve, the slowest robot's solve time and the mean error.
MethodOutcome runNaiveOverRadio(const Scenario& scenario, const RunOptions& options) {
  std::printf("[naive] over the radio: every measurement flooded to every robot ...\n");
  std::fflush(stdout);
  TeamRunOptions team = options.team;
  team.ddf.robust = options.robust;
  NaiveTeamResult run = runNaiveTeam(scenario, team);
  MethodOutcome o;
  o.name = "naive";
  o.status = run.status;
  o.radio = true;
  o.bytes_total = run.bytes_total;
  o.mission_seconds = run.mission_seconds;
  if (!run.message.empty()) std::fprintf(stderr, "[naive] %s\n", run.message.c_str());
  double error_sum = 0;
  int error_count = 0;
  for (const NaiveRobotOutcome& robot : run.robots) {
    o.total_ms = std::max(o.total_ms, robot.solve_ms);
    const MapError error = landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks);
    o.naive_robot_errors.push_back(error);
    if (error.ok) error_sum += error.mean, ++error_count;
    if (robot.status != Status::kOk)
      std::fprintf(stderr, "[naive] robot %d: %s %s\n", robot.id, statusName(robot.status), robot.message.c_str());
  }
  if (!run.robots.empty()) {
    o.landmarks = run.robots.front().landmarks;
    o.iterations = run.robots.front().iterations;
    o.final_cost = run.robots.front().final_cost;
  }
  if (error_count > 0) {
    o.error_aligned = o.naive_robot_errors.front();
    o.error_aligned.mean = error_sum / error_count;
  }
  o.naive_robots = std::move(run.robots);
  return o;
}

MethodOutcome runNaive(const Scenario& scenario, const RunOptions& options) {
  std::size_t poses = 0;
  for (const RobotData& r : scenario.robots) poses += r.initial.size();
  std::printf("[naive] solving %zu robots, %zu poses in one graph ...\n", scenario.robots.size(), poses);
  std::fflush(stdout);
  if (options.radio) return runNaiveOverRadio(scenario, options);
  NaiveOptions naive_options;
  naive_options.robust = options.robust;
  const NaiveResult result = solveNaive(scenario, naive_options);
  MethodOutcome o;
  o.name = "naive";
  o.status = result.status;
  o.total_ms = result.total_ms;
  o.iterations = result.summary.iterations;
  o.final_cost = double(result.summary.final_cost);
  o.landmarks = result.landmarks;
  o.poses = result.poses;
  o.error_aligned = landmarkErrorAligned(result.landmarks, scenario.truth.landmarks);
  if (result.status != Status::kOk)
    std::fprintf(stderr, "[naive] failed: %s (%s)\n", statusName(result.status), result.message.c_str());
  return o;
}

// The team's DDF result as one method line: its map and cost are robot 0's (the naive solve's
// frame too), its time the slowest robot's own work (robots compute in parallel), its error the
// mean of every robot's map error. Every robot's side goes to metrics.json under ddf.robots[].
MethodOutcome runDdf(const Scenario& scenario, const RunOptions& options) {
  std::printf("[ddf] %zu robots: local SAM, condense, %s blobs to every robot, neighbourhood maps ...\n",
              scenario.robots.size(), wire::precisionName(options.precision));
  std::fflush(stdout);
  DdfOptions ddf_options;
  ddf_options.robust = options.robust;
  ddf_options.precision = options.precision;
  ddf_options.use_frames_init = options.ddf_frames_init;
  DdfResult result;
  MethodOutcome o;
  if (options.radio) {
    TeamRunOptions team = options.team;
    team.ddf = ddf_options;
    std::printf("[ddf] over the radio: range %g m, %g B/s, mtu %zu, loss %g, latency %g s; share every %d steps, K = %d\n",
                team.radio.range_m, team.radio.bandwidth_bytes_per_s, team.radio.mtu, team.radio.loss,
                team.radio.latency_s, team.share_every, team.slots > 0 ? team.slots : int(scenario.robots.size()));
    std::fflush(stdout);
    TeamRunResult run = runDdfTeam(scenario, team);
    if (!run.message.empty()) std::fprintf(stderr, "[ddf] %s\n", run.message.c_str());
    result.status = run.status;
    result.robots = std::move(run.robots);
    o.bytes_total = run.bytes_total;
    o.links = std::move(run.links);
    o.mission_seconds = run.mission_seconds;
    o.radio = true;
  } else {
    result = runDdfDirect(scenario, ddf_options);
  }
  o.name = "ddf";
  o.status = result.status;
  double error_sum = 0;
  int error_count = 0;
  for (DdfRobotOutcome& robot : result.robots) {
    const double robot_ms = robot.local_ms + robot.condense_ms + robot.encode_ms + robot.decode_ms + robot.neighborhood_ms;
    o.total_ms = std::max(o.total_ms, robot_ms);
    o.iterations = std::max(o.iterations, robot.neighborhood_iterations);
    const MapError error = landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks);
    if (error.ok) {
      error_sum += error.mean;
      ++error_count;
    }
    o.ddf_robot_errors.push_back(error);
    if (robot.status != Status::kOk) std::fprintf(stderr, "[ddf] %s\n", robot.message.c_str());
  }
  if (!result.robots.empty()) {
    const DdfRobotOutcome& first = result.robots.front();
    o.landmarks = first.landmarks;
    o.final_cost = first.neighborhood_cost;
    // Trajectories in robot 0's map: each fused robot's local poses through its frame there.
    for (std::size_t r = 0; r < result.robots.size(); ++r) {
      std::vector<PoseXYT> poses;
      for (const FramePose& frame : first.frames) {
        if (frame.robot != result.robots[r].id) continue;
        const geometry::Pose2 f(Scalar(frame.pose.x), Scalar(frame.pose.y), Scalar(frame.pose.theta));
        for (const PoseXYT& p : result.robots[r].local_poses) {
          const geometry::Pose2 world = f.compose(geometry::Pose2(Scalar(p.x), Scalar(p.y), Scalar(p.theta)));
          poses.push_back(PoseXYT{double(world.x()), double(world.y()), double(world.theta())});
        }
      }
      o.poses.push_back(poses);
    }
  }
  if (error_count > 0) {
    // The method's error: mean over robots of each robot's mean (rms and max: the worst robot).
    o.error_aligned.ok = true;
    o.error_aligned.mean = error_sum / error_count;
    for (const MapError& e : o.ddf_robot_errors) {
      if (!e.ok) continue;
      o.error_aligned.rms = std::max(o.error_aligned.rms, e.rms);
      o.error_aligned.max = std::max(o.error_aligned.max, e.max);
      o.error_aligned.matched = std::max(o.error_aligned.matched, e.matched);
    }
  }
  o.ddf_robots = std::move(result.robots);
  return o;
}

void printDdfRobots(const MethodOutcome& o) {
  std::printf("\n%-6s %-12s %9s %11s %15s %10s %10s %15s\n", "robot", "status", "local_ms", "condense_ms",
              "neighborhood_ms", "blob_bytes", "landmarks", "landmark_err_m");
  for (std::size_t r = 0; r < o.ddf_robots.size(); ++r) {
    const DdfRobotOutcome& robot = o.ddf_robots[r];
    char err[32] = "n/a";
    if (o.ddf_robot_errors[r].ok) std::snprintf(err, sizeof err, "%.4f", o.ddf_robot_errors[r].mean);
    std::printf("%-6d %-12s %9.2f %11.2f %15.2f %10zu %10zu %15s\n", robot.id, statusName(robot.status), robot.local_ms,
                robot.condense_ms, robot.neighborhood_ms, robot.blob_bytes, robot.landmarks.size(), err);
  }
}

void printSummary(const std::vector<MethodOutcome>& outcomes) {
  std::printf("\n%-8s %-14s %10s %6s %14s %16s %10s\n", "method", "status", "time_ms", "iters", "final_cost",
              "landmark_err_m", "landmarks");
  for (const MethodOutcome& o : outcomes) {
    char err[32] = "n/a";
    if (o.error_aligned.ok) std::snprintf(err, sizeof err, "%.4f", o.error_aligned.mean);
    std::printf("%-8s %-14s %10.1f %6u %14.6g %16s %10zu\n", o.name.c_str(), statusName(o.status), o.total_ms,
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
        "  Solves the scenario directory with each method and writes metrics.json, map_<method>.txt\n"
        "  (lines LANDMARK l x y, robot 0's frame), map_ddf_robot<r>.txt (robot r's neighbourhood map,\n"
        "  its own frame) and report.svg under --out. ddf: blobs at --precision (default q16), frames\n"
        "  from alignment on shared landmarks (--frames align, default) or frames_init.txt (init).\n"
        "  Without --radio every blob reaches every robot directly; with it the robots run their\n"
        "  missions together (1 s per step) over the simulated radio, condensing and announcing every\n"
        "  --share-every steps (default 10), holding K slots (default: the team), robot R dying at\n"
        "  step STEP (off the air and halted, memory kept) and rejoining at a later one (catching up\n"
        "  with what its sensors logged meanwhile); --seed sets the radio's loss draws (default 1).\n");
    return 0;
  }
  if (!args.has("scenario") || !args.has("out") || !args.positionals().empty()) {
    std::fprintf(stderr, "ddfsam_sim run: needs --scenario DIR and --out DIR (try --help)\n");
    return 2;
  }
  RunOptions options;
  std::string error;
  if (!readMethod(args, &options, &error)) {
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
