#include "ddfsam_sim/load_local_map.hpp"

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

}  // namespace ddfsam::sim
