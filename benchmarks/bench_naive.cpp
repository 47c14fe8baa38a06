// Naive multi-robot SAM benchmark (issue: sim_host). The default team scenario (5 robots x 200
// poses, 120 landmarks), every measurement in one graph, solved by the library's optimizer from
// frames_init. Prints the median over repeats of the whole solve (build + order + optimize), the
// iterations, final cost and aligned landmark error; --json FILE writes the same.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "ddfsam_sim/scenario_io.hpp"

#include <string>

int main(int argc, char** argv) {
  int repeats = 11;
  ddfsam::sim::TeamScenarioParams params;
  const char* json_path = nullptr;
  const char* scenario_dir = nullptr;  // a scenario directory instead of the generated one
  ddfsam::sim::NaiveOptions options;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--poses") && i + 1 < argc) params.poses = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--robots") && i + 1 < argc) params.robots = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--json") && i + 1 < argc) json_path = argv[++i];
    else if (!std::strcmp(argv[i], "--scenario") && i + 1 < argc) scenario_dir = argv[++i];
    else if (!std::strcmp(argv[i], "--huber") && i + 1 < argc) {
      if (ddfsam::factors::RobustKernel::make(ddfsam::factors::RobustType::kHuber, ddfsam::Scalar(std::atof(argv[++i])),
                                              &options.robust) != ddfsam::Status::kOk)
        return 2;
    }
    else {
      std::printf("usage: bench_naive [--repeats N] [--poses N] [--robots N] [--scenario DIR] [--huber K] [--json FILE]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (repeats < 1 || params.poses < 2 || params.robots < 1) return 2;
  ddfsam::sim::Scenario scenario;
  if (scenario_dir != nullptr) {
    ddfsam::sim::ParseError error;
    if (!ddfsam::sim::readScenarioDir(scenario_dir, &scenario, &error)) {
      std::fprintf(stderr, "%s\n", error.str().c_str());
      return 2;
    }
    params.robots = static_cast<int>(scenario.robots.size());
    params.poses = scenario.robots.empty() ? 0 : static_cast<int>(scenario.robots[0].initial.size());
  } else {
    scenario = ddfsam::sim::generateTeamScenario(params);
  }
  std::vector<double> times;
  ddfsam::sim::NaiveResult result;
  for (int r = 0; r < repeats; ++r) {
    result = ddfsam::sim::solveNaive(scenario, options);
    if (result.status != ddfsam::Status::kOk) {
      std::fprintf(stderr, "naive failed: %s (%s)\n", ddfsam::statusName(result.status), result.message.c_str());
      return 1;
    }
    times.push_back(result.total_ms);
  }
  std::sort(times.begin(), times.end());
  const double median = times[times.size() / 2];
  const auto error = ddfsam::sim::landmarkErrorAligned(result.landmarks, scenario.truth.landmarks);
  std::printf("naive: %s, %d robots (robot 0: %d poses), %zu variables, %zu rows, %zu landmarks\n",
              scenario_dir != nullptr ? scenario_dir : "generated team scenario", params.robots, params.poses,
              result.variables, result.rows, result.landmarks.size());
  std::printf("  solve median %.2f ms (min %.2f, max %.2f, %d repeats)\n", median, times.front(), times.back(), repeats);
  std::printf("  iterations %u accepted / %u linear solves, cost %.9g -> %.9g\n", result.summary.iterations,
              result.summary.linear_solves, double(result.summary.initial_cost), double(result.summary.final_cost));
  std::printf("  landmark error after alignment: mean %.4f m, rms %.4f m, max %.4f m\n", error.mean, error.rms, error.max);
  std::printf("  solver workspace high water %zu bytes\n", result.solver_high_water_bytes);
  if (json_path != nullptr) {
    FILE* f = std::fopen(json_path, "w");
    if (f == nullptr) return 1;
    std::fprintf(f,
                 "{\"benchmark\": \"naive\", \"robots\": %d, \"poses\": %d, \"variables\": %zu, \"rows\": %zu, "
                 "\"median_ms\": %.4f, \"min_ms\": %.4f, \"repeats\": %d, \"iterations\": %u, \"final_cost\": %.12g, "
                 "\"landmark_error_aligned\": %.6f}\n",
                 params.robots, params.poses, result.variables, result.rows, median, times.front(), repeats,
                 result.summary.iterations, double(result.summary.final_cost), error.mean);
    std::fclose(f);
  }
  return 0;
}
