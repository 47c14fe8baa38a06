#include "ddfsam_sim/ddf_direct.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/graph_storage.hpp"
#include "ddfsam_sim/load_local_map.hpp"

namespace ddfsam::sim {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// What one robot sends: its blob, or why it has none.
struct Sent {
  Status status = Status::kOk;
  std::vector<std::uint8_t> blob;
};

Sent localSide(const RobotData& robot, const DdfOptions& options, DdfRobotOutcome* out) {
  Sent sent;
  const Config config = configFor(robot, options.capacities);
  std::vector<unsigned char> buffer(local::LocalMap::requiredBytes(config));
  local::LocalMap map;
  auto fail = [&](Status st, const std::string& what) {
    out->status = sent.status = st;
    out->message = "robot " + std::to_string(robot.id) + ": " + what + ": " + statusName(st);
    return sent;
  };
  Clock::time_point start = Clock::now();
  Status st = map.init(config, buffer.data(), buffer.size());
  std::string why;
  CapacityExceeded exceeded;
  if (st == Status::kOk) st = loadRobotIntoLocalMap(robot, map, &why, &config, &exceeded);
  if (st == Status::kCapacityExceeded && !exceeded.capacity.empty()) {
    out->status = sent.status = st;
    out->message = why;  // "robot r: capacity exceeded: max_... = N (...)"
    out->exceeded_capacity = exceeded.capacity;
    return sent;
  }
  if (st != Status::kOk) return fail(st, why.empty() ? "local map" : why);
  map.setRobustKernel(options.robust);
  const nonlinear::LmSummary summary = map.optimize();
  out->local_ms = msSince(start);
  out->local_iterations = summary.iterations;
  if (summary.status != Status::kOk) return fail(summary.status, "local optimization");
  for (local::PoseIndex k = map.firstPose(); k < map.nextPoseIndex(); ++k) {  // a window: its last poses
    const geometry::Pose2 p = map.pose(k).value();
    out->local_poses.push_back(PoseXYT{double(p.x()), double(p.y()), double(p.theta())});
  }

  GraphStorage graph;
  if ((st = graph.init(map.numLandmarks())) != Status::kOk) return fail(st, "condensed graph storage");
  start = Clock::now();
  st = map.condense(static_cast<std::uint16_t>(robot.id), 0, &graph.graph);
  out->condense_ms = msSince(start);
  if (st != Status::kOk) return fail(st, "condense");

  sent.blob.resize(wire::encodedSize(graph.graph.numLandmarks(), options.precision));
  std::size_t written = 0;
  start = Clock::now();
  st = wire::encode(graph.graph, options.precision, Span<std::uint8_t>(sent.blob.data(), sent.blob.size()), &written);
  out->encode_ms = msSince(start);
  if (st != Status::kOk) return fail(st, "encode");
  sent.blob.resize(written);
  out->blob_bytes = written;
  return sent;
}

// frames_init gives every frame in robot 0's frame; robot r wants robot i's relative to itself.
bool relativeFrameGuess(const Scenario& scenario, int self, int other, geometry::Pose2* out) {
  const FramePose* a = nullptr;
  const FramePose* b = nullptr;
  for (const FramePose& f : scenario.frames_init) {
    if (f.robot == self) a = &f;
    if (f.robot == other) b = &f;
  }
  if (a == nullptr || b == nullptr) return false;
  const geometry::Pose2 fa(Scalar(a->pose.x), Scalar(a->pose.y), Scalar(a->pose.theta));
  const geometry::Pose2 fb(Scalar(b->pose.x), Scalar(b->pose.y), Scalar(b->pose.theta));
  *out = fa.between(fb);
  return true;
}

void neighborhoodSide(const Scenario& scenario, std::size_t self, const std::vector<Sent>& sent,
                      std::uint32_t max_graph_landmarks, const DdfOptions& options, DdfRobotOutcome* out) {
  const int self_id = scenario.robots[self].id;
  neighborhood::NeighborhoodConfig config;
  config.self_robot_id = static_cast<std::uint16_t>(self_id);
  config.max_graphs = static_cast<std::uint32_t>(scenario.robots.size());
  config.max_graph_landmarks = max_graph_landmarks;
  config.max_landmarks = options.capacities.neighborhood_landmarks;  // 0: max_graphs x max_graph_landmarks
  std::vector<unsigned char> buffer(neighborhood::NeighborhoodMap::requiredBytes(config));
  neighborhood::NeighborhoodMap map;
  GraphStorage received;
  Status st = map.init(config, buffer.data(), buffer.size());
  if (st == Status::kOk) st = received.init(max_graph_landmarks);
  if (st != Status::kOk) {
    out->status = st;
    out->message = "robot " + std::to_string(self_id) + ": neighbourhood map: " + statusName(st);
    return;
  }
  // Decoding is the receiver's work; it is timed apart from the map.
  double decode_ms = 0, build_ms = 0;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    if (sent[i].status != Status::kOk) continue;  // that robot had nothing to send
    Clock::time_point start = Clock::now();
    wire::DecodeError why = wire::DecodeError::kNone;
    st = wire::decode(Span<const std::uint8_t>(sent[i].blob.data(), sent[i].blob.size()), &received.graph, &why);
    decode_ms += msSince(start);
    if (st != Status::kOk) {
      out->status = st;
      out->message = "robot " + std::to_string(self_id) + ": blob of robot " + std::to_string(scenario.robots[i].id) +
                     ": " + wire::decodeErrorName(why);
      return;
    }
    start = Clock::now();
    st = map.addGraph(received.graph);
    geometry::Pose2 guess;
    if (st == Status::kOk && options.use_frames_init && i != self &&
        relativeFrameGuess(scenario, self_id, scenario.robots[i].id, &guess))
      st = map.setFrameGuess(static_cast<std::uint16_t>(scenario.robots[i].id), guess);
    build_ms += msSince(start);
    if (st != Status::kOk) {
      out->status = st;
      out->message = "robot " + std::to_string(self_id) + ": adding robot " + std::to_string(scenario.robots[i].id) +
                     "'s graph: " + statusName(st);
      return;
    }
  }
  const Clock::time_point start = Clock::now();
  st = map.solve(options.neighborhood);
  out->neighborhood_ms = build_ms + msSince(start);
  out->decode_ms = decode_ms;
  const neighborhood::NeighborhoodSummary& summary = map.summary();
  out->neighborhood_iterations = summary.iterations;
  out->neighborhood_cost = double(summary.final_cost);
  out->max_constraint_violation = double(summary.max_constraint_violation);
  out->graphs_fused = summary.graphs_fused;
  out->graphs_unanchored = summary.graphs_unanchored;
  if (st == Status::kCapacityExceeded) {
    // Every graph fits max_graphs and max_graph_landmarks (checked as it was added): what
    // overflowed is the table of distinct landmarks.
    const std::uint64_t capacity =
        config.max_landmarks != 0 ? config.max_landmarks : std::uint64_t(config.max_graphs) * config.max_graph_landmarks;
    out->status = st;
    out->exceeded_capacity = "neighborhood_max_landmarks";
    out->message = "robot " + std::to_string(self_id) + ": capacity exceeded: neighborhood_max_landmarks = " +
                   std::to_string(capacity) + " (the " + std::to_string(map.numGraphs()) +
                   " graphs fused have more distinct landmarks than that)";
  } else if (st != Status::kOk) {
    out->status = st;
    out->message = "robot " + std::to_string(self_id) + ": neighbourhood solve: " + statusName(st);
  }
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    const geometry::Point2 p = map.landmarkAt(k);
    out->landmarks.push_back(LandmarkTruth{map.landmarkId(k), double(p.x), double(p.y)});
  }
  for (std::uint32_t g = 0; g < map.numGraphs(); ++g) {
    const neighborhood::FrameInfo info = map.frame(g);
    if (info.state == neighborhood::FrameState::kUnanchored) continue;
    out->frames.push_back(FramePose{info.robot_id, PoseXYT{double(info.frame.x()), double(info.frame.y()), double(info.frame.theta())}});
  }
}

}  // namespace

DdfResult runDdfDirect(const Scenario& scenario, const DdfOptions& options) {
  DdfResult result;
  result.robots.resize(scenario.robots.size());
  std::vector<Sent> sent(scenario.robots.size());
  std::uint32_t max_graph_landmarks = 1;
  for (std::size_t r = 0; r < scenario.robots.size(); ++r) {
    result.robots[r].id = scenario.robots[r].id;
    sent[r] = localSide(scenario.robots[r], options, &result.robots[r]);
    max_graph_landmarks = std::max(max_graph_landmarks, configFor(scenario.robots[r], options.capacities).max_landmarks);
  }
  for (std::size_t r = 0; r < scenario.robots.size(); ++r) {
    // A robot with no graph of its own has no gauge: it has no neighbourhood map either.
    if (sent[r].status == Status::kOk) neighborhoodSide(scenario, r, sent, max_graph_landmarks, options, &result.robots[r]);
  }
  for (const DdfRobotOutcome& robot : result.robots)
    if (robot.status != Status::kOk && result.status == Status::kOk) result.status = robot.status;
  return result;
}

}  // namespace ddfsam::sim
