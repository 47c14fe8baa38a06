// What `ddfsam_sim run` writes: metrics.json, map_<method>.txt and report.svg.
#pragma once

#include <string>
#include <vector>

#include "ddfsam/core/status.hpp"
#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/radio.hpp"
#include "ddfsam_sim/team_runner.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim::cli {

/// One method's result, as the report shows it. Poses and landmarks are in robot 0's frame.
struct MethodOutcome {
  std::string name;  ///< "naive", "ddf"
  Status status = Status::kOk;
  double total_ms = 0;
  unsigned iterations = 0;
  double final_cost = 0;
  MapError error_aligned;  ///< against truth landmarks, after rigid alignment (ok=false: no truth)
  std::vector<LandmarkTruth> landmarks;
  std::vector<std::vector<PoseXYT>> poses;
  /// ddf only: every robot's side (its map in its own frame) and that map's error.
  std::vector<DdfRobotOutcome> ddf_robots;
  std::vector<MapError> ddf_robot_errors;
  /// Runs over the simulated radio: every byte on the air, and the links once per step.
  bool radio = false;
  std::uint64_t bytes_total = 0;
  std::vector<LinkRecord> links;
  double mission_seconds = 0;
  /// naive over the radio: every robot's side and the error of its solve.
  std::vector<NaiveRobotOutcome> naive_robots;
  std::vector<MapError> naive_robot_errors;
};

/// metrics.json: {"scenario", "robots", "<method>": {total_ms, iterations, final_cost,
/// landmark_error_aligned, status, ...}}; "ddf" adds "robots": [{id, local_ms, condense_ms,
/// neighborhood_ms, blob_bytes, landmarks, landmark_error_aligned, message, exceeded_capacity, ...,
/// with the radio buffer_bytes, scratch_high_water}]. Returns false on an I/O error.
bool writeMetricsJson(const std::string& path, const std::string& scenario_dir, const Scenario& scenario,
                      const std::vector<MethodOutcome>& outcomes);

/// Lines `LANDMARK l x y`.
bool writeMapFile(const std::string& path, const std::vector<LandmarkTruth>& landmarks);

/// Truth and estimated landmarks and trajectories, one colour per robot, legend and scale bar.
bool writeReportSvg(const std::string& path, const Scenario& scenario, const std::vector<MethodOutcome>& outcomes);

}  // namespace ddfsam::sim::cli
