// libFuzzer target: arbitrary bytes into the scenario file parsers (parseRobotFile,
// parseTruthFile, parseFramesFile). Besides "no crash, no sanitizer report, no huge allocation",
// it checks what a successful parse promises, and that formatting a parsed robot and parsing it
// again gives the same doubles. Built and run by tests/fuzz/run_fuzzers.sh, not by CMake.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "ddfsam_sim/scenario_io.hpp"

using namespace ddfsam::sim;

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_scenario_reader: broken promise: %s\n", what);
    std::abort();
  }
}

bool finite(const PoseXYT& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta); }

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool sameBits(const PoseXYT& a, const PoseXYT& b) {
  return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.theta, b.theta);
}

void checkRobot(const RobotData& robot) {
  const int n = static_cast<int>(robot.initial.size());
  check(n > 0 && n <= kMaxPoseId + 1, "pose count");
  for (const PoseXYT& p : robot.initial) check(finite(p), "finite initial estimate");
  for (const Odometry& o : robot.odometry) {
    check(o.from >= 0 && o.from < n && o.to >= 0 && o.to < n && o.from != o.to, "odometry refers to poses");
    check(finite(o.delta), "finite odometry");
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) check(std::isfinite(o.info[i][j]) && o.info[i][j] == o.info[j][i], "symmetric info");
    check(o.info[0][0] > 0 && o.info[1][1] > 0 && o.info[2][2] > 0, "positive diagonal");
  }
  for (std::size_t k = 0; k < robot.measurements.size(); ++k) {
    const BearingRangeMeasurement& m = robot.measurements[k];
    check(m.pose >= 0 && m.pose < n, "measurement refers to a pose");
    check(k == 0 || robot.measurements[k - 1].pose <= m.pose, "measurements sorted by pose");
    check(std::isfinite(m.bearing) && std::isfinite(m.range), "finite measurement");
    check(m.sigma_bearing > 0 && m.sigma_range > 0 && std::isfinite(m.sigma_bearing) && std::isfinite(m.sigma_range),
          "positive sigmas");
  }
}

void checkRoundTrip(const RobotData& robot) {
  RobotData again;
  ParseError error;
  check(parseRobotFile(formatRobotFile(robot), "again.g2o", &again, &error), "formatted robot parses");
  check(again.initial.size() == robot.initial.size() && again.odometry.size() == robot.odometry.size() &&
            again.measurements.size() == robot.measurements.size(),
        "round trip sizes");
  for (std::size_t i = 0; i < robot.initial.size(); ++i) check(sameBits(robot.initial[i], again.initial[i]), "poses");
  for (std::size_t k = 0; k < robot.odometry.size(); ++k) {
    const Odometry& a = robot.odometry[k];
    const Odometry& b = again.odometry[k];
    check(a.from == b.from && a.to == b.to && sameBits(a.delta, b.delta), "odometry");
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) check(sameBits(a.info[i][j], b.info[i][j]), "information");
  }
  for (std::size_t k = 0; k < robot.measurements.size(); ++k) {
    const BearingRangeMeasurement& a = robot.measurements[k];
    const BearingRangeMeasurement& b = again.measurements[k];
    check(a.pose == b.pose && a.landmark == b.landmark && sameBits(a.bearing, b.bearing) &&
              sameBits(a.range, b.range) && sameBits(a.sigma_bearing, b.sigma_bearing) &&
              sameBits(a.sigma_range, b.sigma_range),
          "measurements");
  }
}

void checkTruth(const ScenarioTruth& truth, const std::vector<int>* pose_counts) {
  for (std::size_t k = 0; k < truth.frames.size(); ++k) {
    check(finite(truth.frames[k].pose), "finite frame");
    check(k == 0 || truth.frames[k - 1].robot < truth.frames[k].robot, "frames sorted, distinct");
  }
  for (std::size_t k = 1; k < truth.landmarks.size(); ++k)
    check(truth.landmarks[k - 1].id < truth.landmarks[k].id, "landmarks sorted, distinct");
  if (pose_counts != nullptr && !truth.poses.empty()) {
    check(truth.poses.size() == pose_counts->size(), "poses per robot");
    for (std::size_t r = 0; r < truth.poses.size(); ++r)
      check(truth.poses[r].empty() || truth.poses[r].size() == static_cast<std::size_t>((*pose_counts)[r]),
            "truth poses sized to the robot");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ParseError error;
  ReadStats stats;

  RobotData robot;
  const bool robot_ok = parseRobotFile(text, "fuzz.g2o", &robot, &error, &stats);
  if (robot_ok) {
    checkRobot(robot);
    checkRoundTrip(robot);
  } else {
    check(!error.reason.empty() && error.line >= 0, "error has a reason");
  }

  ScenarioTruth truth;
  if (parseTruthFile(text, "truth.txt", &truth, &error, &stats)) checkTruth(truth, nullptr);
  // With a known shape: the parsed robot's pose count (or a fixed one) for robots 0 and 1.
  const std::vector<int> pose_counts = {robot_ok ? static_cast<int>(robot.initial.size()) : 3, 2};
  ScenarioTruth shaped;
  if (parseTruthFile(text, "truth.txt", pose_counts, &shaped, &error, &stats)) checkTruth(shaped, &pose_counts);

  std::vector<FramePose> frames;
  if (parseFramesFile(text, "frames_init.txt", &frames, &error, &stats))
    for (const FramePose& f : frames) check(finite(f.pose) && f.robot >= 0 && f.robot <= kMaxRobotIndex, "frame");
  if (parseFramesFile(text, "frames_init.txt", 4, &frames, &error, &stats))
    for (const FramePose& f : frames) check(f.robot >= 0 && f.robot < 4, "frame robot in range");
  return 0;
}
