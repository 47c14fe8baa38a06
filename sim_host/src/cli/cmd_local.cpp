// `ddfsam_sim local`: one robot's local SAM on a generated circle, against ground truth.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/load_local_map.hpp"

namespace ddfsam::sim::cli {

int cmdLocal(int argc, char** argv) {
  Args args(argc, argv, 2);
  args.option("poses");
  args.option("seed");
  args.flag("noise-free");
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim local: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    std::printf(
        "usage: ddfsam_sim local [--poses N] [--seed S] [--noise-free]\n"
        "  One robot driving 14 m circles (60 poses per loop) through a landmark field: optimizes its\n"
        "  local SAM from dead reckoning and prints the result against truth.\n");
    return 0;
  }
  CircleScenarioParams params;
  long long poses = params.poses, seed = static_cast<long long>(params.seed);
  if (!args.integer("poses", 2, 100000, &poses) || !args.integer("seed", 0, 1LL << 62, &seed) || !args.positionals().empty()) {
    std::fprintf(stderr, "ddfsam_sim local: %s\n", args.error().empty() ? "unexpected argument" : args.error().c_str());
    return 2;
  }
  params.poses = static_cast<int>(poses);
  params.seed = static_cast<std::uint64_t>(seed);
  params.add_noise = !args.has("noise-free");
  const CircleScenario scenario = generateCircleScenario(params);
  const Config config = configFor(scenario);
  std::vector<unsigned char> buffer(local::LocalMap::requiredBytes(config));
  local::LocalMap map;
  Status st = map.init(config, buffer.data(), buffer.size());
  if (st == Status::kOk) st = loadIntoLocalMap(scenario, map);
  if (st != Status::kOk) {
    std::fprintf(stderr, "ddfsam_sim local: loading failed: %s\n", statusName(st));
    return 1;
  }
  auto errors = [&](double* pose_rms, double* landmark_rms) {
    double sp = 0, sl = 0;
    for (std::uint32_t k = 0; k < map.numPoses(); ++k) {
      const auto p = map.pose(k).value();
      sp += std::pow(p.x() - scenario.truth_poses[k].x, 2) + std::pow(p.y() - scenario.truth_poses[k].y, 2);
    }
    for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
      const auto id = map.landmarkIdAt(k);
      const auto l = map.landmark(id).value();
      sl += std::pow(l.x - scenario.landmarks[id].x, 2) + std::pow(l.y - scenario.landmarks[id].y, 2);
    }
    *pose_rms = std::sqrt(sp / map.numPoses());
    *landmark_rms = map.numLandmarks() > 0 ? std::sqrt(sl / map.numLandmarks()) : 0.0;
  };
  double pose_rms0, lm_rms0;
  errors(&pose_rms0, &lm_rms0);
  const auto start = std::chrono::steady_clock::now();
  const auto summary = map.optimize();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  double pose_rms, lm_rms;
  errors(&pose_rms, &lm_rms);
  std::printf("local SAM: one robot, %u poses, %u landmarks, %u bearing-range measurements\n", map.numPoses(),
              map.numLandmarks(), map.numMeasurements());
  std::printf("  status           %s\n", statusName(summary.status));
  std::printf("  iterations       %u accepted, %u linear solves\n", summary.iterations, summary.linear_solves);
  std::printf("  cost             %.6g -> %.6g\n", double(summary.initial_cost), double(summary.final_cost));
  std::printf("  pose RMS error   %.4f m (dead reckoning) -> %.4f m\n", pose_rms0, pose_rms);
  std::printf("  landmark RMS     %.4f m (first sighting) -> %.4f m\n", lm_rms0, lm_rms);
  std::printf("  time             %.2f ms (one run; benchmarks/ gives medians)\n", ms);
  std::printf("  memory           %zu bytes in the caller buffer, solver high water %zu bytes\n", buffer.size(),
              map.solverWorkspaceHighWater());
  return summary.status == Status::kOk ? 0 : 1;
}

}  // namespace ddfsam::sim::cli
