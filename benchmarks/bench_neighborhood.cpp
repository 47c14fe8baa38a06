// Neighbourhood solve benchmark (issue: neighborhood). The default team scenario (5 robots x 200
// poses, 120 landmarks): every robot's local map is optimized, condensed and encoded once; robot 0
// decodes every blob once. Then, repeated, robot 0's NeighborhoodMap::clear + addGraph of every
// decoded graph + solve() is timed: the neighbourhood_ms of runDdfDirect (build + solve, decoding
// excluded). Frames start from the library's alignment on shared landmarks, as in runDdfDirect.
// Secondarily, landmarkCovariance() of every landmark of the solved map is timed (its first call
// relinearizes and refactorizes at the solution, so that is included). Prints medians and minima
// over repeats; --json FILE writes the same.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/graph_storage.hpp"
#include "ddfsam_sim/load_local_map.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace {

using ddfsam::sim::GraphStorage;

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

bool parsePrecision(const char* s, ddfsam::wire::Precision* p) {
  if (!std::strcmp(s, "f32")) *p = ddfsam::wire::Precision::kFloat32;
  else if (!std::strcmp(s, "f16")) *p = ddfsam::wire::Precision::kFloat16;
  else if (!std::strcmp(s, "q16")) *p = ddfsam::wire::Precision::kQuant16;
  else return false;
  return true;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using ddfsam::Status;
  int repeats = 21;
  ddfsam::sim::TeamScenarioParams params;
  ddfsam::wire::Precision precision = ddfsam::wire::kDefaultPrecision;
  const char* json_path = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--poses") && i + 1 < argc) params.poses = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--robots") && i + 1 < argc) params.robots = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--json") && i + 1 < argc) json_path = argv[++i];
    else if (!std::strcmp(argv[i], "--precision") && i + 1 < argc) {
      if (!parsePrecision(argv[++i], &precision)) {
        std::fprintf(stderr, "bench_neighborhood: --precision expects f32, f16 or q16\n");
        return 2;
      }
    } else {
      std::printf("usage: bench_neighborhood [--repeats N] [--poses N] [--robots N] [--precision f32|f16|q16] [--json FILE]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (repeats < 1 || params.poses < 2 || params.robots < 1) return 2;
  const ddfsam::sim::Scenario scenario = ddfsam::sim::generateTeamScenario(params);

  // Every robot: local map, optimize, condense, encode (once, untimed).
  std::vector<std::vector<std::uint8_t>> blobs;
  std::uint32_t max_graph_landmarks = 1;
  for (const ddfsam::sim::RobotData& robot : scenario.robots) {
    const ddfsam::Config config = ddfsam::sim::configFor(robot);
    max_graph_landmarks = std::max(max_graph_landmarks, config.max_landmarks);
    std::vector<unsigned char> buffer(ddfsam::local::LocalMap::requiredBytes(config));
    ddfsam::local::LocalMap map;
    std::string why;
    Status st = map.init(config, buffer.data(), buffer.size());
    if (st == Status::kOk) st = ddfsam::sim::loadRobotIntoLocalMap(robot, map, &why);
    if (st == Status::kOk) st = map.optimize().status;
    GraphStorage graph;
    if (st == Status::kOk) st = graph.init(map.numLandmarks());
    if (st == Status::kOk) st = map.condense(static_cast<std::uint16_t>(robot.id), 0, &graph.graph);
    std::vector<std::uint8_t> blob(ddfsam::wire::encodedSize(map.numLandmarks(), precision));
    std::size_t written = 0;
    if (st == Status::kOk)
      st = ddfsam::wire::encode(graph.graph, precision, ddfsam::Span<std::uint8_t>(blob.data(), blob.size()), &written);
    if (st != Status::kOk) {
      std::fprintf(stderr, "robot %d: setup failed: %s %s\n", robot.id, ddfsam::statusName(st), why.c_str());
      return 1;
    }
    blob.resize(written);
    blobs.push_back(std::move(blob));
  }

  // Robot 0 decodes every blob once.
  std::vector<GraphStorage> decoded(blobs.size());
  std::size_t blob_bytes_total = 0;
  double landmarks_per_graph = 0;
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    ddfsam::wire::DecodeError why = ddfsam::wire::DecodeError::kNone;
    Status st = decoded[i].init(max_graph_landmarks);
    if (st == Status::kOk)
      st = ddfsam::wire::decode(ddfsam::Span<const std::uint8_t>(blobs[i].data(), blobs[i].size()), &decoded[i].graph, &why);
    if (st != Status::kOk) {
      std::fprintf(stderr, "decode of blob %zu failed: %s\n", i, ddfsam::wire::decodeErrorName(why));
      return 1;
    }
    blob_bytes_total += blobs[i].size();
    landmarks_per_graph += decoded[i].graph.numLandmarks();
  }
  landmarks_per_graph /= double(decoded.size());

  ddfsam::neighborhood::NeighborhoodConfig config;
  config.self_robot_id = static_cast<std::uint16_t>(scenario.robots[0].id);
  config.max_graphs = static_cast<std::uint32_t>(scenario.robots.size());
  config.max_graph_landmarks = max_graph_landmarks;
  const std::size_t buffer_bytes = ddfsam::neighborhood::NeighborhoodMap::requiredBytes(config);
  std::vector<unsigned char> buffer(buffer_bytes);
  ddfsam::neighborhood::NeighborhoodMap map;
  if (map.init(config, buffer.data(), buffer.size()) != Status::kOk) {
    std::fprintf(stderr, "neighbourhood map init failed\n");
    return 1;
  }

  std::vector<double> times, covariance_times;
  ddfsam::neighborhood::NeighborhoodSummary summary;
  double max_variance = 0;  // largest marginal variance of any landmark, m^2 (a sanity figure)
  for (int r = 0; r < repeats; ++r) {
    Clock::time_point start = Clock::now();
    map.clear();
    Status st = Status::kOk;
    for (std::size_t i = 0; i < decoded.size() && st == Status::kOk; ++i) st = map.addGraph(decoded[i].graph);
    if (st == Status::kOk) st = map.solve();
    times.push_back(msSince(start));
    summary = map.summary();
    if (st != Status::kOk) {
      std::fprintf(stderr, "neighbourhood solve failed: %s\n", ddfsam::statusName(st));
      return 1;
    }
    start = Clock::now();
    for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
      ddfsam::Mat2 covariance;
      st = map.landmarkCovariance(map.landmarkId(k), &covariance);
      if (st != Status::kOk) {
        std::fprintf(stderr, "landmarkCovariance(%u) failed: %s\n", unsigned(map.landmarkId(k)), ddfsam::statusName(st));
        return 1;
      }
      max_variance = std::max({max_variance, double(covariance(0, 0)), double(covariance(1, 1))});
    }
    covariance_times.push_back(msSince(start));
  }
  const double solve_median = median(times);
  const double solve_min = *std::min_element(times.begin(), times.end());
  const double covariance_median = median(covariance_times);
  const double covariance_min = *std::min_element(covariance_times.begin(), covariance_times.end());

  std::printf("neighbourhood solve: robot 0 of %d robots x %d poses, %s blobs (%zu bytes in all), Scalar=%s\n",
              params.robots, params.poses, ddfsam::wire::precisionName(precision), blob_bytes_total,
              sizeof(ddfsam::Scalar) == 8 ? "double" : "float");
  std::printf("  clear + addGraph x%zu + solve: median %.3f ms (min %.3f, max %.3f, %d repeats)\n", decoded.size(),
              solve_median, solve_min, *std::max_element(times.begin(), times.end()), repeats);
  std::printf("  iterations %u accepted / %u linear solves, %u rejected steps, cost %.9g -> %.9g, %s\n",
              summary.iterations, summary.linear_solves, summary.rejected_steps, double(summary.initial_cost),
              double(summary.final_cost), ddfsam::statusName(summary.status));
  std::printf("  max constraint violation %.3g m, graphs fused %u, unanchored %u\n",
              double(summary.max_constraint_violation), summary.graphs_fused, summary.graphs_unanchored);
  std::printf("  landmarks per graph %.1f (mean), %u in the map\n", landmarks_per_graph, map.numLandmarks());
  std::printf("  memory: caller buffer %zu bytes, bytesUsed %zu, solver workspace high water %zu bytes\n", buffer_bytes,
              map.bytesUsed(), map.solverWorkspaceHighWater());
  std::printf("  landmarkCovariance of all %u landmarks: median %.3f ms (min %.3f), largest variance %.3g m^2\n",
              map.numLandmarks(), covariance_median, covariance_min, max_variance);
  if (json_path != nullptr) {
    FILE* f = std::fopen(json_path, "w");
    if (f == nullptr) return 1;
    std::fprintf(f,
                 "{\"benchmark\": \"neighborhood\", \"robots\": %d, \"poses\": %d, \"precision\": \"%s\", "
                 "\"median_ms\": %.4f, \"min_ms\": %.4f, \"repeats\": %d, \"iterations\": %u, \"linear_solves\": %u, "
                 "\"rejected_steps\": %u, \"final_cost\": %.12g, \"max_constraint_violation\": %.6g, "
                 "\"graphs_fused\": %u, \"landmarks_per_graph\": %.3f, \"landmarks\": %u, \"blob_bytes\": %zu, "
                 "\"buffer_bytes\": %zu, \"bytes_used\": %zu, \"solver_high_water_bytes\": %zu, "
                 "\"covariance_median_ms\": %.4f, \"covariance_min_ms\": %.4f}\n",
                 params.robots, params.poses, ddfsam::wire::precisionName(precision), solve_median, solve_min, repeats,
                 summary.iterations, summary.linear_solves, summary.rejected_steps, double(summary.final_cost),
                 double(summary.max_constraint_violation), summary.graphs_fused, landmarks_per_graph,
                 map.numLandmarks(), blob_bytes_total, buffer_bytes, map.bytesUsed(), map.solverWorkspaceHighWater(),
                 covariance_median, covariance_min);
    std::fclose(f);
  }
  return 0;
}
