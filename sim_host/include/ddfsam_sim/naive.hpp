// The naive multi-robot SAM the paper compares against: every robot's odometry and measurements in
// one graph (one gauge prior on robot 0's first pose), solved with the library's optimizer.
// Host-only: it sizes its buffers from the scenario with std::vector.
#pragma once

#include <string>
#include <vector>

#include "ddfsam/core/status.hpp"
#include "ddfsam/factors/robust.hpp"
#include "ddfsam/nonlinear/levenberg_marquardt.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct NaiveOptions {
  factors::RobustKernel robust;  ///< on every bearing-range measurement
  nonlinear::LmParams lm;
  bool use_frames_init = true;   ///< place robots by frames_init when the scenario has it
};

struct NaiveResult {
  Status status = Status::kOk;
  std::string message;                       ///< what failed, for a person
  nonlinear::LmSummary summary;
  double total_ms = 0;                       ///< build + order + optimize
  std::vector<FramePose> frames_used;        ///< the initial frames the solve started from
  std::vector<std::vector<PoseXYT>> poses;   ///< per robot index, robot 0's frame
  std::vector<LandmarkTruth> landmarks;      ///< estimates, robot 0's frame, sorted by id
  std::size_t variables = 0;
  std::size_t factors = 0;
  std::size_t rows = 0;
  std::size_t solver_high_water_bytes = 0;
};

NaiveResult solveNaive(const Scenario& scenario, const NaiveOptions& options = {});

/// Initial frames of every robot in robot 0's frame: frames_init when present (and wanted), else
/// closed-form alignment of first-sighting landmark positions, robot by robot in order of overlap
/// with those already placed. A robot sharing fewer than 2 landmarks cannot be placed: its entry
/// is missing from the result and `unplaced` lists it.
std::vector<FramePose> initialFrames(const Scenario& scenario, bool use_frames_init, std::vector<int>* unplaced);

}  // namespace ddfsam::sim
