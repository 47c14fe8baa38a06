#include "ddfsam_sim/load_local_map.hpp"

#include <set>
#include <vector>

namespace ddfsam::sim {

Status loadIntoLocalMap(const CircleScenario& scenario, local::LocalMap& map) {
  std::size_t next = 0;
  const auto& meas = scenario.measurements;
  for (int k = 0; k < static_cast<int>(scenario.truth_poses.size()); ++k) {
    if (k > 0) {
      const Odometry& o = scenario.odometry[k - 1];
      Mat3 info;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) info(r, c) = static_cast<Scalar>(o.info[r][c]);
      const auto added = map.addPose(geometry::Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info);
      if (!added.ok()) return added.status();
    }
    for (; next < meas.size() && meas[next].pose == k; ++next) {
      const BearingRangeMeasurement& m = meas[next];
      DDF_TRY(map.addBearingRange(static_cast<local::PoseIndex>(k), m.landmark, Scalar(m.bearing), Scalar(m.range),
                                  Scalar(m.sigma_bearing), Scalar(m.sigma_range)));
    }
  }
  return Status::kOk;
}

Config configFor(const CircleScenario& scenario) {
  Config c;
  c.max_poses = static_cast<std::uint32_t>(scenario.truth_poses.size());
  c.max_landmarks = static_cast<std::uint32_t>(scenario.landmarks.size());
  c.max_measurements = static_cast<std::uint32_t>(scenario.measurements.size());
  return c;
}

Status loadRobotIntoLocalMap(const RobotData& robot, local::LocalMap& map, std::string* why, const Config* config,
                             CapacityExceeded* exceeded) {
  auto named = [&](const CapacityExceeded& what) {
    *why = "robot " + std::to_string(robot.id) + ": " + what.message;
    if (exceeded != nullptr) *exceeded = what;
  };
  const int n = static_cast<int>(robot.initial.size());
  std::vector<const Odometry*> next(n > 0 ? n : 0, nullptr);
  for (const Odometry& o : robot.odometry) {
    if (o.from < 0 || o.from + 1 != o.to || o.to >= n || next[o.from] != nullptr) {
      *why = "robot " + std::to_string(robot.id) + ": odometry " + std::to_string(o.from) + "->" + std::to_string(o.to) +
             " is not part of the chain 0->1->...->N-1 a local map holds";
      return Status::kInvalidArgument;
    }
    next[o.from] = &o;
  }
  for (int k = 0; k + 1 < n; ++k)
    if (next[k] == nullptr) {
      *why = "robot " + std::to_string(robot.id) + ": no odometry from pose " + std::to_string(k);
      return Status::kInvalidArgument;
    }
  std::size_t m = 0;
  for (int k = 0; k < n; ++k) {
    if (k > 0) {
      const Odometry& o = *next[k - 1];
      Mat3 info;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) info(r, c) = static_cast<Scalar>(o.info[r][c]);
      const auto added = map.addPose(geometry::Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info);
      if (!added.ok()) {
        if (config != nullptr && added.status() == Status::kCapacityExceeded) named(poseCapacityExceeded(*config, map, k));
        else *why = "robot " + std::to_string(robot.id) + ": pose " + std::to_string(k) + ": " + statusName(added.status());
        return added.status();
      }
    }
    const PoseXYT& x = robot.initial[k];
    DDF_TRY(map.setPoseEstimate(static_cast<local::PoseIndex>(k), geometry::Pose2(Scalar(x.x), Scalar(x.y), Scalar(x.theta))));
    std::uint32_t of_pose = 0;  // measurements added to pose k
    for (; m < robot.measurements.size() && robot.measurements[m].pose == k; ++m) {
      const BearingRangeMeasurement& b = robot.measurements[m];
      if (!(b.range > 0)) continue;  // a non-positive range says nothing; the naive solve skips it too
      const Status st = map.addBearingRange(static_cast<local::PoseIndex>(k), b.landmark, Scalar(b.bearing), Scalar(b.range),
                                            Scalar(b.sigma_bearing), Scalar(b.sigma_range));
      if (st != Status::kOk) {
        if (config != nullptr && st == Status::kCapacityExceeded)
          named(measurementCapacityExceeded(*config, map, static_cast<LandmarkId>(b.landmark), of_pose, k));
        else
          *why = "robot " + std::to_string(robot.id) + ": measurement from pose " + std::to_string(k) + ": " + statusName(st);
        return st;
      }
      ++of_pose;
    }
  }
  if (m != robot.measurements.size()) {
    *why = "robot " + std::to_string(robot.id) + ": measurements are not sorted by pose";
    return Status::kInvalidArgument;
  }
  return Status::kOk;
}

Config configFor(const RobotData& robot) {
  std::set<int> landmarks;
  for (const BearingRangeMeasurement& m : robot.measurements) landmarks.insert(m.landmark);
  Config c;
  c.max_poses = static_cast<std::uint32_t>(robot.initial.size() > 0 ? robot.initial.size() : 1);
  c.max_landmarks = static_cast<std::uint32_t>(landmarks.size());
  c.max_measurements = static_cast<std::uint32_t>(robot.measurements.size());
  return c;
}

}  // namespace ddfsam::sim
