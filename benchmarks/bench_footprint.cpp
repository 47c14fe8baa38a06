// Memory footprint benchmark (issue: memory you can plan). For two team configurations, (a) K = 5
// slots, 64 landmarks per robot, a 200-pose sliding window, 1,800 measurements and (b) K = 4, 32
// landmarks, a 100-pose window, 800 measurements (the float target), each with the default
// neighbourhood bound (K x landmarks) and with one team area (neighbourhood landmarks = landmarks):
// Robot::footprint() region by region, then a team mission several windows long in which every
// robot is a ddfsam::Robot in a buffer of exactly requiredBytes(), fed step by step from the
// sim_host team scenario, sharing every --share-every poses over a protocol exchange run until
// every robot holds every robot's latest blob, and refreshing its neighbourhood map after each
// round. Per robot: persistent bytes, the scratch's live high water, their sum (the live peak)
// and requiredBytes / live peak. Any status other than kOk is recorded; a kOutOfMemory fails the
// run (exit 1). --json FILE writes the same figures (benchmarks/README.md lists the keys).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "ddfsam/robot.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace {

using ddfsam::Robot;
using ddfsam::RobotConfig;
using ddfsam::RobotFootprint;
using ddfsam::Status;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

constexpr std::size_t kKiB = 1024;

// One configuration of the issue, with its targets (bytes) and the mission length.
struct Case {
  const char* name;
  std::uint32_t slots;
  std::uint32_t landmarks;
  std::uint32_t window;
  std::uint32_t measurements;
  int poses;               // mission length, per robot
  std::size_t target;      // robot_bytes guaranteed at most this (the issue's)
  std::size_t stretch;
  const char* target_note; // which build the target is stated for
};

// A team scenario of sim_host (generateTeamScenario) chosen to fill the case's capacities.
struct Mission {
  const char* name;
  ddfsam::sim::TeamScenarioParams params;
};

ddfsam::sim::TeamScenarioParams teamParams(int robots, int poses, int landmarks, double half, double radius,
                                           std::uint64_t seed) {
  ddfsam::sim::TeamScenarioParams p;
  p.robots = robots;
  p.poses = poses;
  p.landmarks = landmarks;
  p.field_half_size = half;
  p.radius = radius;
  p.seed = seed;
  return p;
}

// What the scenario asks of a robot's capacities, measured on its data.
struct Demand {
  std::uint32_t max_robot_landmarks = 0;     // distinct landmarks one robot ever sees
  std::uint32_t max_window_measurements = 0;  // measurements within any `window` consecutive poses
  std::uint32_t max_pose_measurements = 0;
  std::uint32_t team_landmarks = 0;           // distinct landmarks of the whole team
};

Demand demandOf(const ddfsam::sim::Scenario& scenario, std::uint32_t window) {
  Demand d;
  std::set<int> team;
  for (const ddfsam::sim::RobotData& robot : scenario.robots) {
    std::set<int> seen;
    std::vector<std::uint32_t> per_pose(robot.initial.size(), 0);
    for (const ddfsam::sim::BearingRangeMeasurement& m : robot.measurements) {
      if (!(m.range > 0)) continue;  // never fed (the loaders skip it too)
      seen.insert(m.landmark);
      team.insert(m.landmark);
      ++per_pose[static_cast<std::size_t>(m.pose)];
    }
    d.max_robot_landmarks = std::max<std::uint32_t>(d.max_robot_landmarks, static_cast<std::uint32_t>(seen.size()));
    std::uint32_t in_window = 0;
    for (std::size_t k = 0; k < per_pose.size(); ++k) {
      in_window += per_pose[k];
      if (k >= window) in_window -= per_pose[k - window];
      d.max_window_measurements = std::max(d.max_window_measurements, in_window);
      d.max_pose_measurements = std::max(d.max_pose_measurements, per_pose[k]);
    }
  }
  d.team_landmarks = static_cast<std::uint32_t>(team.size());
  return d;
}

// Config::max_measurements_per_pose for every case (--per-pose; 0, no limit, by default).
std::uint32_t g_per_pose = 0;

RobotConfig robotConfig(const Case& c, std::uint32_t neighborhood_landmarks, std::uint16_t id) {
  RobotConfig config;
  config.robot_id = id;
  config.local.max_poses = c.window;
  config.local.max_landmarks = c.landmarks;
  config.local.max_measurements = c.measurements;
  config.local.max_measurements_per_pose = g_per_pose;
  config.local.sliding_window = true;
  config.max_slots = c.slots;
  config.team_max_landmarks = c.landmarks;
  config.neighborhood_max_landmarks = neighborhood_landmarks;
  return config;
}

// What Robot gives its NeighborhoodMap (robot.cpp's neighborhoodConfig, which is private there).
ddfsam::neighborhood::NeighborhoodConfig neighborhoodConfig(const RobotConfig& config) {
  ddfsam::neighborhood::NeighborhoodConfig n;
  n.self_robot_id = config.robot_id;
  n.max_graphs = config.max_slots;
  n.max_graph_landmarks = config.team_max_landmarks != 0 ? config.team_max_landmarks : config.local.max_landmarks;
  n.max_landmarks = config.neighborhood_max_landmarks;
  n.solver_workspace_bytes = config.neighborhood_workspace_bytes;
  return n;
}

struct StatusEvent {
  int robot;
  int step;
  const char* op;
  Status status;
};

struct RobotFigures {
  int id = 0;
  std::size_t persistent = 0;      // laid out at init (capacity-sized, alive all mission long)
  std::size_t scratch_high_water = 0;
  std::size_t live_peak = 0;
  double ratio = 0;                // robot_bytes / live_peak
  std::size_t local_scratch_high_water = 0;
  std::size_t local_solver_high_water = 0;
  std::uint32_t chain_fallbacks = 0;
  std::size_t neighborhood_scratch_high_water = 0;
  std::size_t neighborhood_solver_high_water = 0;
  std::uint32_t ordering_fallbacks = 0;
  std::uint32_t landmarks = 0;             // local map, at the end
  std::uint32_t measurements_peak = 0;     // most measurements the local map held
  std::uint32_t neighborhood_landmarks = 0;  // at the last refresh
  std::uint32_t graphs_fused = 0;
  std::size_t blob_bytes_max = 0;          // its largest own blob (a slot holds encodedSize(landmarks))
  std::uint32_t shares_ok = 0;
  std::uint32_t refreshes_ok = 0;
  std::uint32_t blobs_accepted = 0;
  std::uint32_t blobs_rejected = 0;
  std::uint32_t messages_dropped = 0;
};

struct MissionResult {
  const Mission* mission = nullptr;
  int share_every = 0;
  Demand demand;
  bool fits = true;
  std::vector<RobotFigures> robots;
  std::vector<StatusEvent> events;
  std::uint32_t rounds = 0;
  std::uint32_t exchanges_incomplete = 0;  // rounds whose exchange hit the time cap
  double exchange_seconds_max = 0;         // simulated protocol time of the slowest round
  std::uint32_t out_of_memory = 0;
  double wall_ms = 0;
};

struct Member {
  std::vector<unsigned char> buffer;
  Robot robot;
  const ddfsam::sim::RobotData* data = nullptr;
  std::size_t next_measurement = 0;
};

void note(MissionResult* out, int robot, int step, const char* op, Status st) {
  if (st == Status::kOk) return;
  out->events.push_back(StatusEvent{robot, step, op, st});
  if (st == Status::kOutOfMemory) ++out->out_of_memory;
}

// Pose k of member m (its odometry from k - 1 first) and the measurements taken there. The team
// generator writes odometry[i] as pose i -> i + 1 and measurements in pose order.
void feed(Member& m, int k, MissionResult* out) {
  if (k > 0) {
    const ddfsam::sim::Odometry& o = m.data->odometry[static_cast<std::size_t>(k - 1)];
    ddfsam::Mat3 info;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) info(r, c) = static_cast<ddfsam::Scalar>(o.info[r][c]);
    const auto added = m.robot.addPose(
        ddfsam::geometry::Pose2(ddfsam::Scalar(o.delta.x), ddfsam::Scalar(o.delta.y), ddfsam::Scalar(o.delta.theta)), info);
    note(out, m.data->id, k, "addPose", added.status());
    if (!added.ok()) return;
  }
  const std::vector<ddfsam::sim::BearingRangeMeasurement>& ms = m.data->measurements;
  for (; m.next_measurement < ms.size() && ms[m.next_measurement].pose == k; ++m.next_measurement) {
    const ddfsam::sim::BearingRangeMeasurement& b = ms[m.next_measurement];
    if (!(b.range > 0)) continue;
    note(out, m.data->id, k, "addBearingRange",
         m.robot.addBearingRange(static_cast<ddfsam::local::PoseIndex>(k), b.landmark, ddfsam::Scalar(b.bearing),
                                 ddfsam::Scalar(b.range), ddfsam::Scalar(b.sigma_bearing), ddfsam::Scalar(b.sigma_range)));
  }
}

// Every robot holds every robot's latest own blob and no transfer is in progress.
bool settled(const std::vector<std::unique_ptr<Member>>& team) {
  for (const auto& holder : team) {
    const Robot& r = holder->robot;
    if (r.protocol().inboundActive() != 0 || r.protocol().outboundActive() != 0) return false;
    for (const auto& source : team) {
      const ddfsam::comms::Slot* own = source->robot.protocol().slots().find(source->robot.id());
      if (own == nullptr) continue;  // never published
      const ddfsam::comms::Slot* held = r.protocol().slots().find(source->robot.id());
      if (held == nullptr || held->sequence != own->sequence) return false;
    }
  }
  return true;
}

// Direct delivery over the protocol: every message a robot emits reaches every other robot, in
// a fixed order, in 1 ms ticks of simulated time, until settled() (at most 60 s).
void exchange(std::vector<std::unique_ptr<Member>>& team, std::uint64_t* now, int step, MissionResult* out) {
  constexpr std::uint64_t kTick = 1000, kCap = 60000000;
  std::vector<std::uint8_t> message(team.front()->robot.protocol().config().mtu);
  const std::uint64_t start = *now;
  while (!settled(team)) {
    if (*now - start >= kCap) {
      ++out->exchanges_incomplete;
      break;
    }
    for (std::size_t r = 0; r < team.size(); ++r) {
      for (;;) {
        std::size_t written = 0;
        const Status st = team[r]->robot.tick(*now, ddfsam::Span<std::uint8_t>(message.data(), message.size()), &written);
        note(out, team[r]->data->id, step, "tick", st);
        if (st != Status::kOk || written == 0) break;
        for (std::size_t peer = 0; peer < team.size(); ++peer)
          if (peer != r)
            note(out, team[peer]->data->id, step, "onMessage",
                 team[peer]->robot.onMessage(ddfsam::Span<const std::uint8_t>(message.data(), written), *now));
      }
    }
    *now += kTick;
  }
  out->exchange_seconds_max = std::max(out->exchange_seconds_max, double(*now - start) * 1e-6);
}

// Returns false if a Robot cannot be set up (a bug here or there: the run stops).
bool runMission(const Case& c, std::uint32_t neighborhood_landmarks, const Mission& mission, int share_every,
                std::size_t robot_bytes, MissionResult* out) {
  const Clock::time_point start = Clock::now();
  out->mission = &mission;
  out->share_every = share_every;
  const ddfsam::sim::Scenario scenario = ddfsam::sim::generateTeamScenario(mission.params);
  out->demand = demandOf(scenario, c.window);
  const std::uint32_t hood = neighborhood_landmarks != 0 ? neighborhood_landmarks : c.slots * c.landmarks;
  out->fits = out->demand.max_robot_landmarks <= c.landmarks && out->demand.max_window_measurements <= c.measurements &&
              out->demand.team_landmarks <= hood && scenario.robots.size() <= c.slots &&
              (g_per_pose == 0 || out->demand.max_pose_measurements <= g_per_pose);
  if (!out->fits) return true;
  std::vector<std::unique_ptr<Member>> team;
  for (const ddfsam::sim::RobotData& data : scenario.robots) {
    auto m = std::make_unique<Member>();
    m->data = &data;
    const RobotConfig config = robotConfig(c, neighborhood_landmarks, static_cast<std::uint16_t>(data.id));
    m->buffer.assign(Robot::requiredBytes(config), 0);
    if (m->buffer.size() != robot_bytes || m->robot.init(config, m->buffer.data(), m->buffer.size()) != Status::kOk) {
      std::fprintf(stderr, "bench_footprint: robot %d: Robot::init refused a buffer of requiredBytes\n", data.id);
      return false;
    }
    team.push_back(std::move(m));
  }
  std::vector<RobotFigures> figures(team.size());
  std::uint64_t now = 0;  // microseconds: one pose per second, plus the exchanges' time
  const int poses = mission.params.poses;
  for (int k = 0; k < poses; ++k) {
    now = std::max<std::uint64_t>(now, std::uint64_t(k) * 1000000u);
    for (std::size_t r = 0; r < team.size(); ++r) {
      feed(*team[r], k, out);
      figures[r].measurements_peak = std::max(figures[r].measurements_peak, team[r]->robot.localMap().numMeasurements());
    }
    if ((k + 1) % share_every != 0 && k != poses - 1) continue;
    ++out->rounds;
    for (std::size_t r = 0; r < team.size(); ++r) {
      const Status st = team[r]->robot.share(now);
      note(out, team[r]->data->id, k, "share", st);
      if (st == Status::kOk) ++figures[r].shares_ok;
      figures[r].blob_bytes_max = std::max(figures[r].blob_bytes_max, team[r]->robot.ownBlobBytes());
    }
    exchange(team, &now, k, out);
    for (std::size_t r = 0; r < team.size(); ++r) {
      Robot& robot = team[r]->robot;
      const Status st = robot.refreshNeighborhood();
      note(out, team[r]->data->id, k, "refreshNeighborhood", st);
      if (st != Status::kOk) continue;
      ++figures[r].refreshes_ok;
      figures[r].neighborhood_landmarks = robot.neighborhoodMap().numLandmarks();
      figures[r].graphs_fused = robot.neighborhoodMap().summary().graphs_fused;
    }
  }
  for (std::size_t r = 0; r < team.size(); ++r) {
    const Robot& robot = team[r]->robot;
    RobotFigures& f = figures[r];
    f.id = team[r]->data->id;
    // bytesUsed() is the persistent layout at this address plus the scratch region handed over.
    f.persistent = robot.bytesUsed() - Robot::scratchBytes(robotConfig(c, neighborhood_landmarks, robot.id()));
    f.scratch_high_water = robot.scratchHighWater();
    f.live_peak = f.persistent + f.scratch_high_water;
    f.ratio = f.live_peak > 0 ? double(robot_bytes) / double(f.live_peak) : 0;
    f.local_scratch_high_water = robot.localMap().scratchHighWater();
    f.local_solver_high_water = robot.localMap().solverWorkspaceHighWater();
    f.chain_fallbacks = robot.localMap().chainFallbacks();
    f.neighborhood_scratch_high_water = robot.neighborhoodMap().scratchHighWater();
    f.neighborhood_solver_high_water = robot.neighborhoodMap().solverWorkspaceHighWater();
    f.ordering_fallbacks = robot.neighborhoodMap().orderingFallbacks();
    f.landmarks = robot.localMap().numLandmarks();
    f.blobs_accepted = robot.protocol().stats().blobs_accepted;
    f.blobs_rejected = robot.protocol().stats().blobs_rejected;
    f.messages_dropped = robot.protocol().stats().messages_dropped;
  }
  out->robots = figures;
  out->wall_ms = msSince(start);
  return true;
}

struct Variant {
  const Case* c = nullptr;
  const char* name = nullptr;      // "team" (default bound) or "area" (one shared area)
  std::uint32_t neighborhood_landmarks = 0;  // as configured (0: K x landmarks)
  RobotFootprint footprint;
  // The solver workspace bounds inside the two scratch needs (the rest is each phase's layout:
  // linear system, ordering, LM vectors, sized by the capacities).
  std::size_t local_workspace_bound = 0;
  std::size_t neighborhood_workspace_bound = 0;
  std::vector<MissionResult> missions;
};

double kib(std::size_t bytes) { return double(bytes) / double(kKiB); }

void printFootprint(const Variant& v) {
  const RobotFootprint& f = v.footprint;
  const std::uint32_t hood = v.neighborhood_landmarks != 0 ? v.neighborhood_landmarks : v.c->slots * v.c->landmarks;
  std::printf("\n(%s) %s: K=%u, %u landmarks, %u-pose window, %u measurements, neighbourhood %u landmarks%s\n", v.c->name,
              v.name, v.c->slots, v.c->landmarks, v.c->window, v.c->measurements, hood,
              v.neighborhood_landmarks == 0 ? " (default K x landmarks)" : " (one shared area)");
  const struct {
    const char* name;
    std::size_t bytes;
  } rows[] = {{"local_persistent", f.local_persistent},   {"protocol", f.protocol},
              {"neighborhood_persistent", f.neighborhood_persistent}, {"graphs", f.graphs},
              {"local_scratch", f.local_scratch},         {"neighborhood_scratch", f.neighborhood_scratch},
              {"persistent", f.persistent},               {"scratch", f.scratch},
              {"total = robot_bytes", f.total}};
  for (const auto& row : rows) std::printf("  %-24s %10zu B %9.1f KiB\n", row.name, row.bytes, kib(row.bytes));
  std::printf("  local_scratch = layout %zu + solver workspace bound %zu; neighborhood_scratch = layout %zu + workspace "
              "bound %zu\n",
              f.local_scratch - v.local_workspace_bound, v.local_workspace_bound,
              f.neighborhood_scratch - v.neighborhood_workspace_bound, v.neighborhood_workspace_bound);
  std::printf("  largest blob a slot holds (wire::encodedSize(%u, %s)): %zu B\n", v.c->landmarks,
              ddfsam::wire::precisionName(ddfsam::wire::kDefaultPrecision),
              ddfsam::wire::encodedSize(v.c->landmarks, ddfsam::wire::kDefaultPrecision));
  std::printf("  target (%s): <= %zu KiB %s, stretch <= %zu KiB %s\n", v.c->target_note, v.c->target / kKiB,
              f.total <= v.c->target ? "met" : "MISSED", v.c->stretch / kKiB, f.total <= v.c->stretch ? "met" : "missed");
}

void printMission(const Variant& v, const MissionResult& m) {
  const ddfsam::sim::TeamScenarioParams& p = m.mission->params;
  std::printf("  mission '%s': %d robots x %d poses, %d landmarks in +-%.0f m, %.0f m circles, seed %llu, share every %d\n",
              m.mission->name, p.robots, p.poses, p.landmarks, p.field_half_size, p.radius,
              static_cast<unsigned long long>(p.seed), m.share_every);
  std::printf("    demand: robot landmarks <= %u (cap %u), measurements in any %u poses <= %u (cap %u), per pose <= %u, "
              "team landmarks %u\n",
              m.demand.max_robot_landmarks, v.c->landmarks, v.c->window, m.demand.max_window_measurements,
              v.c->measurements, m.demand.max_pose_measurements, m.demand.team_landmarks);
  if (!m.fits) {
    std::printf("    NOT RUN: the scenario exceeds the capacities\n");
    return;
  }
  std::printf("    %5s %10s %10s %10s %6s %10s %10s %10s %10s %4s %5s %4s %5s %6s %6s\n", "robot", "persist B",
              "scratchHW", "live peak", "ratio", "local HW", "solver HW", "hood HW", "hsolvHW", "lm", "meas", "hood", "fused",
              "shares", "refr");
  for (const RobotFigures& f : m.robots)
    std::printf("    %5d %10zu %10zu %10zu %6.2f %10zu %10zu %10zu %10zu %4u %5u %4u %5u %6u %6u\n", f.id, f.persistent,
                f.scratch_high_water, f.live_peak, f.ratio, f.local_scratch_high_water, f.local_solver_high_water,
                f.neighborhood_scratch_high_water, f.neighborhood_solver_high_water, f.landmarks, f.measurements_peak,
                f.neighborhood_landmarks, f.graphs_fused, f.shares_ok, f.refreshes_ok);
  std::size_t peak = 0, scratch_peak = 0, blob = 0;
  std::uint32_t fallbacks = 0, orderings = 0;
  for (const RobotFigures& f : m.robots) {
    peak = std::max(peak, f.live_peak);
    blob = std::max(blob, f.blob_bytes_max);
    scratch_peak = std::max(scratch_peak, f.scratch_high_water);
    fallbacks += f.chain_fallbacks;
    orderings += f.ordering_fallbacks;
  }
  const double ratio = peak > 0 ? double(v.footprint.total) / double(peak) : 0;
  std::printf("    largest live peak %zu B (%.1f KiB): robot_bytes / live peak = %.2f (target <= 2: %s); scratch %zu B, "
              "the largest scratch high water %.0f%% of it\n",
              peak, kib(peak), ratio, ratio <= 2.0 ? "met" : "MISSED", v.footprint.scratch,
              100.0 * double(scratch_peak) / double(v.footprint.scratch));
  std::printf("    %u rounds (slowest exchange %.3f s simulated, %u incomplete), largest blob sent %zu B, chain fallbacks %u, "
              "ordering fallbacks %u, wall %.0f ms\n",
              m.rounds, m.exchange_seconds_max, m.exchanges_incomplete, blob, fallbacks, orderings, m.wall_ms);
  if (m.events.empty()) {
    std::printf("    every status kOk\n");
  } else {
    std::printf("    %zu statuses other than kOk (%u kOutOfMemory):\n", m.events.size(), m.out_of_memory);
    for (std::size_t i = 0; i < m.events.size() && i < 20; ++i)
      std::printf("      robot %d, pose %d, %s: %s\n", m.events[i].robot, m.events[i].step, m.events[i].op,
                  ddfsam::statusName(m.events[i].status));
    if (m.events.size() > 20) std::printf("      ... (%zu more in the JSON)\n", m.events.size() - 20);
  }
}

void writeJson(std::FILE* f, const std::vector<Variant>& variants, double wall_ms) {
  std::fprintf(f, "{\n  \"benchmark\": \"bench_footprint\",\n  \"scalar\": \"%s\",\n  \"scalar_bytes\": %zu,\n",
               sizeof(ddfsam::Scalar) == 8 ? "double" : "float", sizeof(ddfsam::Scalar));
  std::fprintf(f, "  \"wall_ms\": %.1f,\n  \"cases\": [\n", wall_ms);
  for (std::size_t i = 0; i < variants.size(); ++i) {
    const Variant& v = variants[i];
    const RobotFootprint& fp = v.footprint;
    const std::uint32_t hood = v.neighborhood_landmarks != 0 ? v.neighborhood_landmarks : v.c->slots * v.c->landmarks;
    std::fprintf(f, "    { \"case\": \"%s\", \"variant\": \"%s\", \"slots\": %u, \"landmarks\": %u, \"team_max_landmarks\": %u,\n",
                 v.c->name, v.name, v.c->slots, v.c->landmarks, v.c->landmarks);
    std::fprintf(f, "      \"neighborhood_max_landmarks\": %u, \"neighborhood_landmarks_effective\": %u, \"window_poses\": %u,\n",
                 v.neighborhood_landmarks, hood, v.c->window);
    std::fprintf(f, "      \"max_measurements\": %u, \"max_measurements_per_pose\": %u, \"precision\": \"%s\",\n",
                 v.c->measurements, g_per_pose, ddfsam::wire::precisionName(ddfsam::wire::kDefaultPrecision));
    std::fprintf(f, "      \"robot_bytes\": %zu, \"target_bytes\": %zu, \"stretch_bytes\": %zu, \"target_build\": \"%s\",\n",
                 fp.total, v.c->target, v.c->stretch, v.c->target_note);
    std::fprintf(f, "      \"target_met\": %s, \"stretch_met\": %s,\n", fp.total <= v.c->target ? "true" : "false",
                 fp.total <= v.c->stretch ? "true" : "false");
    std::fprintf(f,
                 "      \"footprint\": { \"local_persistent\": %zu, \"protocol\": %zu, \"neighborhood_persistent\": %zu, "
                 "\"graphs\": %zu, \"local_scratch\": %zu, \"neighborhood_scratch\": %zu, \"persistent\": %zu, "
                 "\"scratch\": %zu, \"total\": %zu },\n",
                 fp.local_persistent, fp.protocol, fp.neighborhood_persistent, fp.graphs, fp.local_scratch,
                 fp.neighborhood_scratch, fp.persistent, fp.scratch, fp.total);
    std::fprintf(f, "      \"local_workspace_bound\": %zu, \"neighborhood_workspace_bound\": %zu, \"slot_blob_bytes\": %zu,\n",
                 v.local_workspace_bound, v.neighborhood_workspace_bound,
                 ddfsam::wire::encodedSize(v.c->landmarks, ddfsam::wire::kDefaultPrecision));
    std::fprintf(f, "      \"missions\": [\n");
    for (std::size_t j = 0; j < v.missions.size(); ++j) {
      const MissionResult& m = v.missions[j];
      const ddfsam::sim::TeamScenarioParams& p = m.mission->params;
      std::size_t peak = 0;
      for (const RobotFigures& r : m.robots) peak = std::max(peak, r.live_peak);
      std::fprintf(f, "        { \"mission\": \"%s\", \"run\": %s,\n", m.mission->name, m.fits ? "true" : "false");
      std::fprintf(f,
                   "          \"scenario\": { \"robots\": %d, \"poses\": %d, \"landmarks\": %d, \"field_half_size\": %.1f, "
                   "\"radius\": %.1f, \"max_range\": %.1f, \"poses_per_loop\": %d, \"seed\": %llu },\n",
                   p.robots, p.poses, p.landmarks, p.field_half_size, p.radius, p.max_range, p.poses_per_loop,
                   static_cast<unsigned long long>(p.seed));
      std::fprintf(f,
                   "          \"share_every\": %d, \"rounds\": %u, \"exchanges_incomplete\": %u, \"exchange_seconds_max\": %.3f, "
                   "\"wall_ms\": %.1f,\n",
                   m.share_every, m.rounds, m.exchanges_incomplete, m.exchange_seconds_max, m.wall_ms);
      std::fprintf(f,
                   "          \"max_robot_landmarks\": %u, \"max_window_measurements\": %u, \"max_pose_measurements\": %u, "
                   "\"team_landmarks\": %u,\n",
                   m.demand.max_robot_landmarks, m.demand.max_window_measurements, m.demand.max_pose_measurements,
                   m.demand.team_landmarks);
      std::fprintf(f, "          \"max_live_peak\": %zu, \"robot_bytes_over_max_live_peak\": %.4f, \"out_of_memory\": %u,\n",
                   peak, peak > 0 ? double(fp.total) / double(peak) : 0.0, m.out_of_memory);
      std::fprintf(f, "          \"robots\": [\n");
      for (std::size_t k = 0; k < m.robots.size(); ++k) {
        const RobotFigures& r = m.robots[k];
        std::fprintf(f,
                     "            { \"id\": %d, \"persistent_bytes\": %zu, \"scratch_high_water\": %zu, \"live_peak\": %zu, "
                     "\"ratio\": %.4f, \"local_scratch_high_water\": %zu, \"local_solver_high_water\": %zu, "
                     "\"chain_fallbacks\": %u, \"neighborhood_scratch_high_water\": %zu, "
                     "\"neighborhood_solver_high_water\": %zu, \"ordering_fallbacks\": %u, \"landmarks\": %u, "
                     "\"measurements_peak\": %u, \"neighborhood_landmarks\": %u, \"graphs_fused\": %u, \"blob_bytes_max\": %zu, "
                     "\"shares_ok\": %u, "
                     "\"refreshes_ok\": %u, \"blobs_accepted\": %u, \"blobs_rejected\": %u, \"messages_dropped\": %u }%s\n",
                     r.id, r.persistent, r.scratch_high_water, r.live_peak, r.ratio, r.local_scratch_high_water,
                     r.local_solver_high_water, r.chain_fallbacks, r.neighborhood_scratch_high_water,
                     r.neighborhood_solver_high_water, r.ordering_fallbacks, r.landmarks, r.measurements_peak,
                     r.neighborhood_landmarks, r.graphs_fused, r.blob_bytes_max, r.shares_ok, r.refreshes_ok, r.blobs_accepted,
                     r.blobs_rejected, r.messages_dropped, k + 1 < m.robots.size() ? "," : "");
      }
      std::fprintf(f, "          ],\n          \"statuses\": [");
      for (std::size_t k = 0; k < m.events.size(); ++k)
        std::fprintf(f, "%s{ \"robot\": %d, \"pose\": %d, \"op\": \"%s\", \"status\": \"%s\" }", k == 0 ? "" : ", ",
                     m.events[k].robot, m.events[k].step, m.events[k].op, ddfsam::statusName(m.events[k].status));
      std::fprintf(f, "] }%s\n", j + 1 < v.missions.size() ? "," : "");
    }
    std::fprintf(f, "      ] }%s\n", i + 1 < variants.size() ? "," : "");
  }
  std::fprintf(f, "  ]\n}\n");
}

}  // namespace

int main(int argc, char** argv) {
  const char* json_path = nullptr;
  const char* only = nullptr;
  int share_every = 25;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json") && i + 1 < argc) json_path = argv[++i];
    else if (!std::strcmp(argv[i], "--case") && i + 1 < argc) only = argv[++i];
    else if (!std::strcmp(argv[i], "--share-every") && i + 1 < argc) share_every = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--per-pose") && i + 1 < argc) g_per_pose = static_cast<std::uint32_t>(std::atoi(argv[++i]));
    else {
      std::printf("usage: bench_footprint [--case a|b] [--share-every N] [--per-pose N] [--json FILE]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (share_every < 1) return 2;
  const Clock::time_point start = Clock::now();

  static const Case kCases[] = {
      {"a", 5, 64, 200, 1800, 600, 1024 * kKiB, 512 * kKiB, "double build"},
      {"b", 4, 32, 100, 800, 300, 256 * kKiB, 192 * kKiB, "float build"},
  };
  // Missions: "spread" robots on the generator's ring over a field larger than one robot sees
  // (the team's landmarks exceed one robot's: what the default K x landmarks bound is for);
  // "area" a field of at most `landmarks` landmarks, so the whole team's fits one robot's count.
  // Field sizes, circle radii and seeds were picked (with demandOf) so that the busiest robot
  // comes close to its landmark or measurement capacity without exceeding either.
  static const Mission kMissionsA[] = {
      {"spread", teamParams(5, 600, 180, 50.0, 24.0, 5)},
      {"area", teamParams(5, 600, 64, 25.0, 14.0, 3)},
  };
  static const Mission kMissionsB[] = {
      {"spread", teamParams(4, 300, 60, 35.0, 14.0, 7)},
      {"area", teamParams(4, 300, 32, 20.0, 14.0, 3)},
  };

  std::printf("bench_footprint: Scalar = %s (sizeof %zu), wire precision %s, protocol defaults (mtu %u)\n",
              sizeof(ddfsam::Scalar) == 8 ? "double" : "float", sizeof(ddfsam::Scalar),
              ddfsam::wire::precisionName(ddfsam::wire::kDefaultPrecision), ddfsam::comms::ProtocolConfig{}.mtu);
  std::vector<Variant> variants;
  for (const Case& c : kCases) {
    if (only != nullptr && std::strcmp(only, c.name) != 0) continue;
    const Mission* missions = c.name[0] == 'a' ? kMissionsA : kMissionsB;
    for (const std::uint32_t hood : {0u, c.landmarks}) {
      Variant v;
      v.c = &c;
      v.name = hood == 0 ? "team" : "area";
      v.neighborhood_landmarks = hood;
      const RobotConfig config = robotConfig(c, hood, 0);
      if (Robot::footprint(config, &v.footprint) != Status::kOk) {
        std::fprintf(stderr, "bench_footprint: case %s: Robot::footprint refused the configuration\n", c.name);
        return 1;
      }
      v.local_workspace_bound = ddfsam::local::LocalMap::solverWorkspaceBound(config.local);
      v.neighborhood_workspace_bound =
          static_cast<std::size_t>(ddfsam::neighborhood::NeighborhoodMap::fallbackWorkspaceBound(neighborhoodConfig(config)));
      // The default bound runs both missions; one area's bound only the mission that fits it.
      for (int m = hood == 0 ? 0 : 1; m < 2; ++m) {
        MissionResult result;
        if (!runMission(c, hood, missions[m], share_every, v.footprint.total, &result)) return 1;
        v.missions.push_back(result);
      }
      printFootprint(v);
      for (const MissionResult& m : v.missions) printMission(v, m);
      variants.push_back(v);
    }
  }
  const double wall_ms = msSince(start);
  std::uint32_t oom = 0, not_run = 0;
  for (const Variant& v : variants)
    for (const MissionResult& m : v.missions) {
      oom += m.out_of_memory;
      not_run += m.fits ? 0 : 1;
    }
  std::printf("\nwall time %.1f s; kOutOfMemory: %u; missions not run (capacities exceeded): %u\n", wall_ms / 1000.0, oom,
              not_run);
  if (json_path != nullptr) {
    std::FILE* f = std::fopen(json_path, "w");
    if (f == nullptr) {
      std::fprintf(stderr, "bench_footprint: cannot write %s\n", json_path);
      return 2;
    }
    writeJson(f, variants, wall_ms);
    std::fclose(f);
  }
  return oom != 0 || not_run != 0 ? 1 : 0;
}
