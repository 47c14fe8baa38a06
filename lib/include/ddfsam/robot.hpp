// Robot: the facade that wires one robot's modules (METHOD.md): measurements -> local map ->
// condensed graph -> blob -> protocol and slots -> neighbourhood map, in one caller buffer
// (requiredBytes(config)). The host (a robot's main loop, or the simulation) owns time and the
// radio: it feeds measurements, calls share() when the robot should publish a new condensed
// graph, moves the bytes of tick() and onMessage() over its link, and calls
// refreshNeighborhood() when neighborhoodStale() says the slots changed.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/comms/protocol.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/config.hpp"
#include "ddfsam/core/result.hpp"
#include "ddfsam/core/scratch.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"
#include "ddfsam/nonlinear/levenberg_marquardt.hpp"
#include "ddfsam/wire/blob.hpp"

namespace ddfsam {

struct RobotConfig {
  std::uint16_t robot_id = 0;
  /// Capacities and window mode of the local map.
  Config local;
  /// K: condensed graphs held (own included) and fused.
  std::uint32_t max_slots = 8;
  /// Landmarks a peer's condensed graph may carry (the team's largest Config::max_landmarks);
  /// 0 means local.max_landmarks. Larger blobs are refused by the validator.
  std::uint32_t team_max_landmarks = 0;
  /// Distinct landmarks of the neighbourhood map; 0 means max_slots * team_max_landmarks.
  std::uint32_t neighborhood_max_landmarks = 0;
  /// Sparse solver workspace of the neighbourhood map (0: the guaranteed bound, docs/memory.md).
  std::size_t neighborhood_workspace_bytes = 0;
  /// How the own condensed graph is coded on the wire, and the team's: the slots hold blobs of
  /// this precision at team_max_landmarks (a peer's larger blob, say in a finer precision, is
  /// refused like any oversized one). Every robot of a team uses the same.
  wire::Precision precision = wire::kDefaultPrecision;
  /// Radio protocol settings: mtu, tables, intervals and retries. own_robot_id, max_slots,
  /// max_blob_bytes and the validator are filled in by the Robot and ignored here.
  comms::ProtocolConfig protocol;
  /// Local optimization before each share().
  nonlinear::LmParams local_lm;
};

/// Where a Robot's memory goes (bytes; docs/memory.md). Persistent regions live as long as the
/// robot; the scratch is one region that the local solves and the neighbourhood solve take turns
/// in, so it is the larger of the two, not their sum.
struct RobotFootprint {
  std::size_t local_persistent = 0;         ///< estimate, measurements, the window's prior
  std::size_t protocol = 0;                 ///< the K slots (team precision) and transfer state
  std::size_t neighborhood_persistent = 0;  ///< the fused graphs, frames, the map
  std::size_t graphs = 0;                   ///< own condensed graph, a decode buffer, own blob
  std::size_t local_scratch = 0;            ///< one local solve (optimize, condense, marginalize)
  std::size_t neighborhood_scratch = 0;     ///< one neighbourhood solve or covariance query
  std::size_t persistent = 0;               ///< the persistent regions, aligned
  std::size_t scratch = 0;                  ///< max of the two scratch needs, aligned
  std::size_t total = 0;                    ///< persistent + scratch = requiredBytes()
};

/// A Robot stays where init() put it: its protocol calls back into it (the blob validator), so
/// it is neither copied nor moved.
class Robot {
 public:
  Robot() = default;
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;

  /// Bytes init() needs (exact at any alignment); 0 for a configuration init() would refuse.
  /// Enough for every mission within the capacities: no operation can fail with kOutOfMemory
  /// (capacities exceeded are kCapacityExceeded).
  static std::size_t requiredBytes(const RobotConfig& config);
  /// The regions behind requiredBytes(); kInvalidArgument for a configuration init() would refuse.
  static Status footprint(const RobotConfig& config, RobotFootprint* out);
  static std::size_t persistentBytes(const RobotConfig& config);
  static std::size_t scratchBytes(const RobotConfig& config);
  /// One buffer of at least requiredBytes(): persistent state first, the scratch after it.
  Status init(const RobotConfig& config, void* buffer, std::size_t bytes);
  /// Placement: the persistent state and the scratch in separate regions (say, the scratch in
  /// tightly coupled RAM), of at least persistentBytes() and scratchBytes().
  Status init(const RobotConfig& config, void* persistent, std::size_t persistent_bytes, void* scratch,
              std::size_t scratch_bytes);

  // --- measurements in (LocalMap's contract: see local/local_map.hpp)
  Result<local::PoseIndex> addPose(const geometry::Pose2& odometry, const Mat3& information);
  Status addBearingRange(local::PoseIndex pose, LandmarkId id, Scalar bearing, Scalar range, Scalar sigma_bearing,
                         Scalar sigma_range);

  /// optimizeLocal() then publish(now): the whole of "share my map now".
  Status share(std::uint64_t now);
  /// Optimizes the local map; its status (kNotConverged included: a blob from a half-solved map
  /// would spread its error, so share() stops there).
  Status optimizeLocal();
  /// Condenses the local map at its current estimate (timestamp `now`, microseconds), encodes
  /// the blob and publishes it as the own slot, to be announced on the next tick(). Condense's
  /// or encode's status on failure (the previous blob stays published).
  Status publish(std::uint64_t now);
  const nonlinear::LmSummary& lastLocalSummary() const { return local_summary_; }
  /// Bytes of the last blob share() published (0 before the first).
  std::size_t ownBlobBytes() const { return own_blob_bytes_; }

  // --- radio (the protocol's pull model: call tick() while the link can take a message)
  /// Writes the next message due at `now` into `out` (at least protocol.mtu bytes) and sets
  /// *written to its size, or to 0 when nothing is due.
  Status tick(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written);
  /// One received datagram. Malformed ones are dropped and counted (kInvalidArgument).
  Status onMessage(Span<const std::uint8_t> bytes, std::uint64_t now);

  // --- the neighbourhood map
  /// True when the slots changed since the last refreshNeighborhood().
  bool neighborhoodStale() const;
  /// Rebuilds the neighbourhood map from the slots held and solves it. kNotFound before the
  /// first share() (no own graph, no gauge); the solver's status otherwise.
  Status refreshNeighborhood(const neighborhood::NeighborhoodParams& params = {});
  const neighborhood::NeighborhoodMap& neighborhoodMap() const { return neighborhood_; }
  /// Mutable for covariance queries (NeighborhoodMap::landmarkCovariance), a phase of the scratch.
  neighborhood::NeighborhoodMap& neighborhoodMap() { return neighborhood_; }

  const local::LocalMap& localMap() const { return local_; }
  local::LocalMap& localMap() { return local_; }
  const comms::Protocol& protocol() const { return protocol_; }
  std::uint16_t id() const { return config_.robot_id; }
  std::size_t bytesUsed() const { return bytes_used_; }
  /// The largest live scratch use of any phase so far (<= scratchBytes()).
  std::size_t scratchHighWater() const { return scratch_.highWater(); }
  /// The last init() succeeded.
  bool initialized() const { return initialized_; }

 private:
  Status layOut(Arena& arena, const RobotConfig& config, const RobotFootprint& f);
  static bool validateBlob(void* context, std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                           Span<const std::uint8_t> blob);

  RobotConfig config_;
  Scratch scratch_;
  local::LocalMap local_;
  comms::Protocol protocol_;
  neighborhood::NeighborhoodMap neighborhood_;
  condensed::CondensedGraph own_graph_;
  condensed::CondensedGraph peer_graph_;  // decode scratch (validator and refresh)
  std::uint8_t* own_blob_ = nullptr;
  std::size_t own_blob_capacity_ = 0;
  std::size_t own_blob_bytes_ = 0;
  nonlinear::LmSummary local_summary_;
  std::uint32_t refreshed_version_ = 0;
  bool ever_refreshed_ = false;
  std::size_t bytes_used_ = 0;
  bool initialized_ = false;
};

}  // namespace ddfsam
