// DDF-SAM over direct delivery (no radio): every robot optimizes its local map, condenses and
// encodes it; every blob reaches every robot; each robot decodes what it received and solves its
// neighbourhood map. The library's public API end to end, with each robot's work timed apart.
// Host-only: buffers are sized from the scenario with std::vector.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "ddfsam/core/status.hpp"
#include "ddfsam/factors/robust.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/capacities.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct DdfOptions {
  factors::RobustKernel robust;            ///< on every robot's bearing-range measurements
  wire::Precision precision = wire::kDefaultPrecision;
  /// Initialize frames from the scenario's frames_init (relative to each robot) instead of the
  /// library's alignment on shared landmarks.
  bool use_frames_init = false;
  neighborhood::NeighborhoodParams neighborhood;
  /// Every robot's local capacities (0: sized from the scenario).
  Capacities capacities;
};

/// One robot's side of the run. Times are milliseconds of that robot's own computation.
struct DdfRobotOutcome {
  int id = 0;
  Status status = Status::kOk;
  std::string message;                    ///< what failed, for a person
  /// Status capacity_exceeded: the Config field the mission exceeded ("max_landmarks", ...).
  std::string exceeded_capacity;
  double local_ms = 0;                    ///< build the local map + optimize
  double condense_ms = 0;
  double encode_ms = 0;
  double decode_ms = 0;                   ///< decoding every blob it received
  double neighborhood_ms = 0;             ///< build + solve the neighbourhood map
  std::size_t blob_bytes = 0;             ///< its own blob
  unsigned local_iterations = 0;
  unsigned neighborhood_iterations = 0;
  double neighborhood_cost = 0;           ///< final cost of its neighbourhood solve
  double max_constraint_violation = 0;
  unsigned graphs_fused = 0;
  unsigned graphs_unanchored = 0;
  // Radio runs only (team_runner.hpp); zero with direct delivery.
  std::uint64_t bytes_sent = 0;           ///< on the air, by this robot
  std::uint64_t bytes_received = 0;       ///< copies delivered to it
  std::uint32_t messages_dropped = 0;     ///< malformed messages its protocol dropped
  std::uint64_t messages_lost = 0;        ///< copies to it the radio lost
  std::uint32_t slots_held = 0;           ///< at the end (or at its death)
  std::uint32_t shares = 0;               ///< blobs it published
  std::uint32_t refreshes = 0;            ///< neighbourhood solves
  int killed_at_step = -1;                ///< its last death (-1: never died)
  int rejoined_at_step = -1;              ///< its last rejoin (-1: never rejoined)
  struct HeldSlot {
    int robot = 0;
    std::uint32_t sequence = 0;
    std::uint64_t timestamp = 0;           ///< the blob's, microseconds of mission time
  };
  std::vector<HeldSlot> slots;            ///< what it held at the end (or at its death)
  std::uint32_t last_sequence = 0;        ///< of its own last published blob
  std::size_t buffer_bytes = 0;           ///< its ddfsam::Robot's buffer: Robot::requiredBytes(config)
  std::size_t scratch_high_water = 0;     ///< Robot::scratchHighWater() at the end of the run
  std::vector<LandmarkTruth> landmarks;   ///< its neighbourhood map, in its own frame, by id
  std::vector<FramePose> frames;          ///< the other robots' frames in its map (fused ones)
  std::vector<PoseXYT> local_poses;       ///< its optimized trajectory, own frame (a window: its last poses)
};

struct DdfResult {
  Status status = Status::kOk;            ///< the first robot failure, if any
  std::vector<DdfRobotOutcome> robots;    ///< in scenario order
};

DdfResult runDdfDirect(const Scenario& scenario, const DdfOptions& options = {});

}  // namespace ddfsam::sim
