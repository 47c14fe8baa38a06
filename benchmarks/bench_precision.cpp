// Blob precision vs the team's map (issue: condense/blob, "lossy precision must stay safe"):
// the default team scenario run with direct delivery once per wire precision; prints each
// precision's blob bytes (mean over robots) and the mean
// aligned landmark error of every robot's DDF map, against float32. Deterministic figures (no
// timing), so one run suffices; --json FILE writes the same.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/scenario.hpp"

int main(int argc, char** argv) {
  ddfsam::sim::TeamScenarioParams params;
  const char* json_path = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--poses") && i + 1 < argc) params.poses = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--robots") && i + 1 < argc) params.robots = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) params.seed = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--json") && i + 1 < argc) json_path = argv[++i];
    else {
      std::printf("usage: bench_precision [--poses N] [--robots N] [--seed N] [--json FILE]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (params.poses < 2 || params.robots < 1) return 2;
  const ddfsam::sim::Scenario scenario = ddfsam::sim::generateTeamScenario(params);
  struct Row {
    const char* name;
    double bytes = 0, error = 0, change = 0;
  };
  std::vector<Row> rows;
  for (ddfsam::wire::Precision precision :
       {ddfsam::wire::Precision::kFloat32, ddfsam::wire::Precision::kFloat16, ddfsam::wire::Precision::kQuant16}) {
    ddfsam::sim::DdfOptions options;
    options.precision = precision;
    const ddfsam::sim::DdfResult result = ddfsam::sim::runDdfDirect(scenario, options);
    if (result.status != ddfsam::Status::kOk) {
      std::fprintf(stderr, "bench_precision: %s: %s\n", ddfsam::wire::precisionName(precision),
                   ddfsam::statusName(result.status));
      return 1;
    }
    Row row{ddfsam::wire::precisionName(precision)};
    for (const ddfsam::sim::DdfRobotOutcome& robot : result.robots) {
      row.bytes += double(robot.blob_bytes) / double(result.robots.size());
      row.error += ddfsam::sim::landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks).mean /
                   double(result.robots.size());
    }
    rows.push_back(row);
  }
  for (Row& row : rows) row.change = (row.error - rows[0].error) / rows[0].error;
  std::printf("%-6s %12s %16s %14s\n", "prec", "blob_bytes", "team_error_m", "vs_f32");
  for (const Row& row : rows)
    std::printf("%-6s %12.0f %16.7f %13.4f%%\n", row.name, row.bytes, row.error, 100 * row.change);
  if (json_path != nullptr) {
    FILE* f = std::fopen(json_path, "w");
    if (f == nullptr) return 2;
    std::fprintf(f, "{\"robots\": %d, \"poses\": %d, \"precisions\": [", params.robots, params.poses);
    for (std::size_t i = 0; i < rows.size(); ++i)
      std::fprintf(f, "%s{\"precision\": \"%s\", \"blob_bytes_mean\": %.1f, \"team_error_m\": %.9f, \"relative_change\": %.6f}",
                   i ? ", " : "", rows[i].name, rows[i].bytes, rows[i].error, rows[i].change);
    std::fprintf(f, "]}\n");
    std::fclose(f);
  }
  return 0;
}
