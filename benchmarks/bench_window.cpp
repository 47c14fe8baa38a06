// Sliding-window benchmark (issue: condense, bounded window). One robot on the 14 m circle for a
// mission many times longer than its window; the map keeps `--window` poses and marginalizes the
// oldest into its prior. Prints, for the first and the last fifth of the mission, the median time
// of addPose (which includes a marginalization once the window is full) and of optimize() (run
// every `--every` poses), and the caller buffer: flat cost means the two fifths agree.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/circle_scenario.hpp"

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int window = 50, poses = 1000, every = 25;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--window") && i + 1 < argc) window = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--poses") && i + 1 < argc) poses = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--every") && i + 1 < argc) every = std::atoi(argv[++i]);
    else {
      std::printf("usage: bench_window [--window N] [--poses N] [--every N]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (window < 2 || poses < 10 || every < 1) return 2;
  ddfsam::sim::CircleScenarioParams params;
  params.poses = poses;
  const auto scenario = ddfsam::sim::generateCircleScenario(params);
  ddfsam::Config config;
  config.max_poses = static_cast<std::uint32_t>(window);
  config.max_landmarks = static_cast<std::uint32_t>(scenario.landmarks.size());
  config.max_measurements = static_cast<std::uint32_t>(window) * 16;
  config.sliding_window = true;
  const std::size_t bytes = ddfsam::local::LocalMap::requiredBytes(config);
  std::unique_ptr<unsigned char[]> buffer(new unsigned char[bytes]);
  ddfsam::local::LocalMap map;
  if (map.init(config, buffer.get(), bytes) != ddfsam::Status::kOk) return 1;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::vector<double> add_first, add_last, opt_first, opt_last;
  std::size_t next = 0;
  const int fifth = poses / 5;
  for (int k = 0; k < poses; ++k) {
    const bool first = k < fifth, last = k >= poses - fifth;
    if (k > 0) {
      const auto& o = scenario.odometry[k - 1];
      ddfsam::Mat3 info;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) info(r, c) = ddfsam::Scalar(o.info[r][c]);
      const auto t0 = Clock::now();
      const auto added = map.addPose(ddfsam::geometry::Pose2(o.delta.x, o.delta.y, o.delta.theta), info);
      const auto t1 = Clock::now();
      if (!added.ok()) {
        std::fprintf(stderr, "addPose %d failed: %s\n", k, ddfsam::statusName(added.status()));
        return 1;
      }
      if (k >= window && first) add_first.push_back(ms(t0, t1));
      if (last) add_last.push_back(ms(t0, t1));
    }
    for (; next < scenario.measurements.size() && scenario.measurements[next].pose == k; ++next) {
      const auto& m = scenario.measurements[next];
      if (map.addBearingRange(static_cast<ddfsam::local::PoseIndex>(k), m.landmark, m.bearing, m.range, m.sigma_bearing,
                              m.sigma_range) != ddfsam::Status::kOk) {
        std::fprintf(stderr, "measurement at pose %d failed\n", k);
        return 1;
      }
    }
    if ((k + 1) % every == 0) {
      const auto t0 = Clock::now();
      const auto summary = map.optimize();
      const auto t1 = Clock::now();
      if (summary.status != ddfsam::Status::kOk) {
        std::fprintf(stderr, "optimize at pose %d failed: %s\n", k, ddfsam::statusName(summary.status));
        return 1;
      }
      if (first) opt_first.push_back(ms(t0, t1));
      if (last) opt_last.push_back(ms(t0, t1));
    }
  }
  std::printf("sliding window: %d poses kept of %d, optimize every %d, %u landmarks, Scalar=%s\n", window, poses, every,
              map.numLandmarks(), sizeof(ddfsam::Scalar) == 8 ? "double" : "float");
  std::printf("  addPose median: %.3f ms in the first fifth (window full), %.3f ms in the last fifth\n",
              median(add_first), median(add_last));
  std::printf("  optimize median: %.3f ms in the first fifth, %.3f ms in the last fifth\n", median(opt_first),
              median(opt_last));
  std::printf("  caller buffer %zu bytes, solver workspace high water %zu bytes\n", bytes, map.solverWorkspaceHighWater());
  return 0;
}
