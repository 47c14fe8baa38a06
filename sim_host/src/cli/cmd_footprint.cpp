// `ddfsam_sim footprint`: the memory one ddfsam::Robot needs for given capacities, region by region
// (Robot::footprint), before any mission runs: what to reserve on a robot's board.
#include <cstdio>
#include <string>

#include "args.hpp"
#include "commands.hpp"
#include "ddfsam/comms/messages.hpp"
#include "ddfsam/robot.hpp"
#include "options.hpp"

namespace ddfsam::sim::cli {

namespace {

// Measurements per pose when --measurements is omitted (the paper's scenario sees about 8.5
// landmarks per pose at its 12 m range).
constexpr std::uint32_t kDefaultMeasurementsPerPose = 10;

const char* scalarName() { return sizeof(Scalar) == sizeof(double) ? "double" : "float"; }

struct Region {
  const char* name;
  std::size_t bytes;
  const char* what;
};

void printText(const RobotConfig& config, const RobotFootprint& f) {
  const Config& local = config.local;
  const std::uint64_t hood = config.neighborhood_max_landmarks != 0
                                 ? config.neighborhood_max_landmarks
                                 : std::uint64_t(config.max_slots) * config.team_max_landmarks;
  std::printf("Robot footprint (ddfsam::Robot::footprint), scalar %s\n", scalarName());
  std::printf("  K = %u slots, L = %u landmarks, %s of %u poses, %u measurements", config.max_slots, local.max_landmarks,
              local.sliding_window ? "sliding window" : "batch map", local.max_poses, local.max_measurements);
  if (local.max_measurements_per_pose != 0) std::printf(" (at most %u per pose)", local.max_measurements_per_pose);
  std::printf(",\n  neighbourhood %llu landmarks, precision %s, mtu %u\n\n", static_cast<unsigned long long>(hood),
              wire::precisionName(config.precision), config.protocol.mtu);
  const Region persistent[] = {
      {"local_persistent", f.local_persistent, "estimate, measurements, the window's prior"},
      {"protocol", f.protocol, "the K slots and transfer state"},
      {"neighborhood_persistent", f.neighborhood_persistent, "the fused graphs, frames, the map"},
      {"graphs", f.graphs, "own condensed graph, a decode buffer, own blob"},
  };
  const Region scratch[] = {
      {"local_scratch", f.local_scratch, "one local solve (optimize, condense, marginalize)"},
      {"neighborhood_scratch", f.neighborhood_scratch, "one neighbourhood solve or covariance query"},
  };
  auto row = [](const char* indent, const char* name, std::size_t bytes, const char* what) {
    std::printf("%s%-*s %12zu %11.2f   %s\n", indent, int(26 - std::string(indent).size()), name, bytes,
                double(bytes) / 1024.0, what);
  };
  std::printf("%-26s %12s %11s\n", "region", "bytes", "KiB");
  std::printf("persistent (for the robot's life)\n");
  for (const Region& r : persistent) row("  ", r.name, r.bytes, r.what);
  std::printf("scratch, per phase (the phases take turns in one region)\n");
  for (const Region& r : scratch) row("  ", r.name, r.bytes, r.what);
  std::printf("\n");
  row("", "persistent_bytes", f.persistent, "the persistent regions, each aligned");
  row("", "scratch_bytes", f.scratch, "the larger phase, aligned");
  row("", "robot_bytes", f.total, "persistent + scratch = Robot::requiredBytes");
}

// Why Robot::footprint refused `c`, for the limits a person can act on.
std::string refusalHint(const RobotConfig& c) {
  const std::uint64_t hood = c.neighborhood_max_landmarks != 0 ? c.neighborhood_max_landmarks
                                                               : std::uint64_t(c.max_slots) * c.team_max_landmarks;
  if (c.team_max_landmarks > wire::kMaxBlobLandmarks)
    return "--landmarks " + std::to_string(c.team_max_landmarks) + " is above a blob's " +
           std::to_string(wire::kMaxBlobLandmarks) + " landmarks";
  if (hood > 65536)
    return "a neighbourhood map of K x L = " + std::to_string(hood) +
           " landmarks is above 65536 (give --neighborhood-landmarks N)";
  if (c.protocol.mtu < comms::kMinMtu || c.protocol.mtu > comms::kMaxMtu)
    return "--mtu must be in [" + std::to_string(comms::kMinMtu) + ", " + std::to_string(comms::kMaxMtu) + "]";
  return "its sizes do not fit the library's limits (core/config.hpp, robot.hpp)";
}

void printJson(const RobotFootprint& f) {
  std::printf(
      "{\n  \"robot_bytes\": %zu,\n  \"persistent_bytes\": %zu,\n  \"scratch_bytes\": %zu,\n  \"scalar\": \"%s\",\n"
      "  \"regions\": {\n    \"local_persistent\": %zu,\n    \"protocol\": %zu,\n    \"neighborhood_persistent\": %zu,\n"
      "    \"graphs\": %zu,\n    \"local_scratch\": %zu,\n    \"neighborhood_scratch\": %zu\n  }\n}\n",
      f.total, f.persistent, f.scratch, scalarName(), f.local_persistent, f.protocol, f.neighborhood_persistent, f.graphs,
      f.local_scratch, f.neighborhood_scratch);
}

}  // namespace

int cmdFootprint(int argc, char** argv) {
  Args args(argc, argv, 2);
  args.option("slots");
  declareCapacityOptions(args);
  args.option("precision");
  args.option("mtu");
  args.flag("json");
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim footprint: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    std::printf(
        "usage: ddfsam_sim footprint --slots K --landmarks L (--window W | --poses P) [--measurements M]\n"
        "                            [--measurements-per-pose N] [--neighborhood-landmarks N]\n"
        "                            [--precision f32|f16|q16] [--mtu BYTES] [--json]\n"
        "  The memory one ddfsam::Robot needs (Robot::footprint), region by region, for these capacities:\n"
        "  --slots K                    condensed graphs held and fused, own included\n"
        "  --landmarks L                landmarks of the robot's local map, and of any peer's graph\n"
        "  --window W                   a sliding-window local map of W poses (>= 2), or\n"
        "  --poses P                    a batch local map of P poses (exactly one of the two)\n"
        "  --measurements M             bearing-range measurements the local map holds\n"
        "                               (default %u per pose: %u x W or %u x P)\n"
        "  --measurements-per-pose N    at most N on one pose (default 0: no limit but M)\n"
        "  --neighborhood-landmarks N   distinct landmarks of the neighbourhood map (default 0: K x L)\n"
        "  --precision P                how the own graph is coded (default %s, the library's)\n"
        "  --mtu BYTES                  the radio's mtu (default 256, as run --radio's)\n"
        "  --json                       one JSON object: robot_bytes, persistent_bytes, scratch_bytes,\n"
        "                               scalar (\"double\" or \"float\"), regions {name: bytes}\n"
        "  The same capacities given to `run --radio` give its robots buffers of robot_bytes\n"
        "  (metrics.json: ddf.robots[].buffer_bytes).\n"
        "  Exit codes: 0 success, 2 bad arguments or a configuration the library refuses.\n",
        kDefaultMeasurementsPerPose, kDefaultMeasurementsPerPose, kDefaultMeasurementsPerPose,
        wire::precisionName(wire::kDefaultPrecision));
    return 0;
  }
  auto fail = [](const std::string& message) {
    std::fprintf(stderr, "ddfsam_sim footprint: %s\n", message.c_str());
    return 2;
  };
  if (!args.positionals().empty()) return fail("unexpected argument '" + args.positionals().front() + "' (try --help)");
  if (!args.has("slots") || !args.has("landmarks"))
    return fail("needs --slots K, --landmarks L and --window W or --poses P (try --help)");
  Capacities capacities;
  std::string error;
  if (!readCapacityOptions(args, true, &capacities, &error)) return fail(error);
  long long slots = 0, mtu = 256;
  if (!args.integer("slots", 1, 1024, &slots) || !args.integer("mtu", 1, 1 << 20, &mtu)) return fail(args.error());
  RobotConfig config;
  if (!parsePrecision(args.str("precision", wire::precisionName(config.precision)), &config.precision))
    return fail("--precision expects f32, f16 or q16, got '" + args.str("precision", "") + "'");
  const std::uint32_t poses = capacities.window > 0 ? capacities.window : capacities.poses;
  config.local.sliding_window = capacities.window > 0;
  config.local.max_poses = poses;
  config.local.max_landmarks = capacities.landmarks;
  config.local.max_measurements =
      capacities.measurements > 0 ? capacities.measurements : kDefaultMeasurementsPerPose * poses;
  config.local.max_measurements_per_pose = capacities.measurements_per_pose;
  config.max_slots = static_cast<std::uint32_t>(slots);
  config.team_max_landmarks = capacities.landmarks;
  config.neighborhood_max_landmarks = capacities.neighborhood_landmarks;
  config.protocol.mtu = static_cast<std::uint32_t>(mtu);
  RobotFootprint footprint;
  const Status st = Robot::footprint(config, &footprint);
  if (st != Status::kOk)
    return fail(std::string("the library refuses this configuration (Robot::footprint: ") + statusName(st) +
                "): " + refusalHint(config));
  if (args.has("json")) printJson(footprint);
  else printText(config, footprint);
  return 0;
}

}  // namespace ddfsam::sim::cli
