// Local SAM benchmark (issue: foundations). One robot, 200 poses on a 14 m circle (60 poses per
// loop), ~40 landmarks in range, ~1,600 bearing-range measurements; optimize from dead reckoning
// to convergence. Prints the median over repeats of the optimize() wall time, with iterations,
// final cost and memory, and writes the same as JSON (--json FILE).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/linear/householder.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/load_local_map.hpp"

int main(int argc, char** argv) {
  int repeats = 31;
  int poses = 200;
  std::uint64_t seed = 1;
  const char* json_path = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--poses") && i + 1 < argc) poses = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--json") && i + 1 < argc) json_path = argv[++i];
    else {
      std::printf("usage: bench_local_sam [--repeats N] [--poses N] [--seed S] [--json FILE]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (repeats < 1 || poses < 2) return 2;
  ddfsam::sim::CircleScenarioParams params;
  params.poses = poses;
  params.seed = seed;
  const auto scenario = ddfsam::sim::generateCircleScenario(params);
  const ddfsam::Config config = ddfsam::sim::configFor(scenario);
  // Uninitialized, as a malloc'd buffer on a robot would be (the library must never rely on zeros).
  const std::size_t buffer_bytes = ddfsam::local::LocalMap::requiredBytes(config);
  std::unique_ptr<unsigned char[]> buffer(new unsigned char[buffer_bytes]);

  std::vector<double> times;
  ddfsam::nonlinear::LmSummary summary;
  std::size_t high_water = 0;
  std::uint32_t landmarks = 0, measurements = 0;
  for (int r = 0; r < repeats; ++r) {
    ddfsam::local::LocalMap map;
    if (map.init(config, buffer.get(), buffer_bytes) != ddfsam::Status::kOk ||
        ddfsam::sim::loadIntoLocalMap(scenario, map) != ddfsam::Status::kOk) {
      std::fprintf(stderr, "setup failed\n");
      return 1;
    }
    const auto start = std::chrono::steady_clock::now();
    summary = map.optimize();
    times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    high_water = map.solverWorkspaceHighWater();
    landmarks = map.numLandmarks();
    measurements = map.numMeasurements();
    if (summary.status != ddfsam::Status::kOk) {
      std::fprintf(stderr, "optimize failed: %s\n", ddfsam::statusName(summary.status));
      return 1;
    }
  }
  // Condense at the optimum (relinearize, eliminate every pose, landmarks last), timed on its own.
  std::vector<double> condense_times;
  struct BlobSize {
    const char* precision;
    std::size_t bytes;
    double percent_of_dense;
    double deflation;
    bool ok;
  };
  std::vector<BlobSize> blob_sizes;
  std::size_t dense_blob_reference = 0;
  std::uint32_t condensed_landmarks = 0;
  {
    ddfsam::local::LocalMap map;
    if (map.init(config, buffer.get(), buffer_bytes) != ddfsam::Status::kOk ||
        ddfsam::sim::loadIntoLocalMap(scenario, map) != ddfsam::Status::kOk || map.optimize().status != ddfsam::Status::kOk) {
      std::fprintf(stderr, "setup for condense failed\n");
      return 1;
    }
    std::vector<unsigned char> graph_buffer(ddfsam::condensed::CondensedGraph::requiredBytes(map.numLandmarks()));
    ddfsam::Arena arena(graph_buffer.data(), graph_buffer.size());
    ddfsam::condensed::CondensedGraph graph;
    if (graph.init(arena, map.numLandmarks()) != ddfsam::Status::kOk) return 1;
    for (int r = 0; r < repeats; ++r) {
      const auto start = std::chrono::steady_clock::now();
      if (map.condense(0, 0, &graph) != ddfsam::Status::kOk) {
        std::fprintf(stderr, "condense failed\n");
        return 1;
      }
      condense_times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    }
    condensed_landmarks = graph.numLandmarks();
    // The condensed map as a blob, at every precision: bytes against dense float32 [R|d].
    const std::size_t dim = graph.dim();
    const std::size_t dense = 4 * (dim * (dim + 1) / 2 + dim);
    for (ddfsam::wire::Precision precision :
         {ddfsam::wire::Precision::kFloat32, ddfsam::wire::Precision::kFloat16, ddfsam::wire::Precision::kQuant16}) {
      std::vector<std::uint8_t> bytes(ddfsam::wire::encodedSize(graph.numLandmarks(), precision));
      std::size_t written = 0;
      ddfsam::wire::EncodeInfo info;
      const auto st = ddfsam::wire::encode(graph, precision, ddfsam::Span<std::uint8_t>(bytes.data(), bytes.size()),
                                           &written, &info);
      BlobSize size{ddfsam::wire::precisionName(precision), written, 100.0 * double(written) / double(dense),
                    double(info.deflation), st == ddfsam::Status::kOk};
      blob_sizes.push_back(size);
    }
    dense_blob_reference = dense;
  }
  std::sort(condense_times.begin(), condense_times.end());
  const double condense_median = condense_times[condense_times.size() / 2];

  std::vector<double> sorted = times;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  std::printf("local SAM: %d poses, %u landmarks, %u measurements, Scalar=%s, Householder kernel %s\n", poses,
              landmarks, measurements, sizeof(ddfsam::Scalar) == 8 ? "double" : "float",
              ddfsam::linear::householderKernelName());
  std::printf("  optimize median %.3f ms (min %.3f, max %.3f, %d repeats)\n", median, sorted.front(), sorted.back(),
              repeats);
  std::printf("  iterations %u accepted / %u linear solves, cost %.9g -> %.9g\n", summary.iterations,
              summary.linear_solves, double(summary.initial_cost), double(summary.final_cost));
  std::printf("  memory: caller buffer %zu bytes, solver workspace high water %zu bytes\n", buffer_bytes, high_water);
  std::printf("  condense median %.3f ms (min %.3f, %d repeats), %u landmarks\n", condense_median, condense_times.front(),
              repeats, condensed_landmarks);
  std::printf("  blob bytes (dense float32 [R|d] = %zu):", dense_blob_reference);
  for (const BlobSize& b : blob_sizes) {
    if (b.ok) std::printf(" %s %zu (%.1f%%, deflation %.2g)", b.precision, b.bytes, b.percent_of_dense, b.deflation);
    else std::printf(" %s failed", b.precision);
  }
  std::printf("\n");
  if (json_path != nullptr) {
    FILE* f = std::fopen(json_path, "w");
    if (f == nullptr) return 1;
    std::fprintf(f,
                 "{\"benchmark\": \"local_sam\", \"kernel\": \"%s\", \"poses\": %d, \"landmarks\": %u, \"measurements\": %u, "
                 "\"median_ms\": %.4f, \"min_ms\": %.4f, \"repeats\": %d, \"iterations\": %u, \"linear_solves\": %u, "
                 "\"final_cost\": %.12g, \"buffer_bytes\": %zu, \"solver_high_water_bytes\": %zu, \"condense_median_ms\": %.4f",
                 ddfsam::linear::householderKernelName(), poses, landmarks, measurements, median, sorted.front(), repeats,
                 summary.iterations,
                 summary.linear_solves, double(summary.final_cost), buffer_bytes, high_water, condense_median);
    for (const BlobSize& b : blob_sizes)
      std::fprintf(f, ", \"blob_%s_bytes\": %zu", b.precision, b.ok ? b.bytes : std::size_t(0));
    std::fprintf(f, "}\n");
    std::fclose(f);
  }
  return 0;
}
