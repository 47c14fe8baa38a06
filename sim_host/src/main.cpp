// ddfsam_sim: the host harness's command-line entry point. For now it generates one robot's
// circle scenario, solves its local SAM and reports what it found against ground truth.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/load_local_map.hpp"

namespace {

void printHelp() {
  std::printf(
      "usage: ddfsam_sim [--poses N] [--seed S] [--noise-free]\n"
      "  Generates one robot driving 14 m circles (60 poses per loop) through a landmark field,\n"
      "  optimizes its local SAM from dead reckoning and prints the result against truth.\n");
}

}  // namespace

int main(int argc, char** argv) {
  ddfsam::sim::CircleScenarioParams params;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      printHelp();
      return 0;
    } else if (std::strcmp(argv[i], "--poses") == 0 && i + 1 < argc) {
      params.poses = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      params.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--noise-free") == 0) {
      params.add_noise = false;
    } else {
      std::fprintf(stderr, "ddfsam_sim: unknown argument '%s' (try --help)\n", argv[i]);
      return 2;
    }
  }
  if (params.poses < 2 || params.poses > 100000) {
    std::fprintf(stderr, "ddfsam_sim: --poses must be in [2, 100000]\n");
    return 2;
  }
  const auto scenario = ddfsam::sim::generateCircleScenario(params);
  const ddfsam::Config config = ddfsam::sim::configFor(scenario);
  std::vector<unsigned char> buffer(ddfsam::local::LocalMap::requiredBytes(config));
  ddfsam::local::LocalMap map;
  ddfsam::Status st = map.init(config, buffer.data(), buffer.size());
  if (st == ddfsam::Status::kOk) st = ddfsam::sim::loadIntoLocalMap(scenario, map);
  if (st != ddfsam::Status::kOk) {
    std::fprintf(stderr, "ddfsam_sim: loading failed: %s\n", ddfsam::statusName(st));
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
    *landmark_rms = std::sqrt(sl / map.numLandmarks());
  };
  double pose_rms0, lm_rms0;
  errors(&pose_rms0, &lm_rms0);
  const auto start = std::chrono::steady_clock::now();
  const auto summary = map.optimize();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  double pose_rms, lm_rms;
  errors(&pose_rms, &lm_rms);
  std::printf("ddfsam local SAM demo: one robot, %u poses, %u landmarks, %u bearing-range measurements\n",
              map.numPoses(), map.numLandmarks(), map.numMeasurements());
  std::printf("  status           %s\n", ddfsam::statusName(summary.status));
  std::printf("  iterations       %u accepted, %u linear solves\n", summary.iterations, summary.linear_solves);
  std::printf("  cost             %.6g -> %.6g\n", double(summary.initial_cost), double(summary.final_cost));
  std::printf("  pose RMS error   %.4f m (dead reckoning) -> %.4f m\n", pose_rms0, pose_rms);
  std::printf("  landmark RMS     %.4f m (first sighting) -> %.4f m\n", lm_rms0, lm_rms);
  std::printf("  time             %.2f ms (one run; see benchmarks/ for medians)\n", ms);
  std::printf("  memory           %zu bytes in the caller buffer, solver high water %zu bytes\n",
              buffer.size(), map.solverWorkspaceHighWater());
  return summary.status == ddfsam::Status::kOk ? 0 : 1;
}
