#include "ddfsam/robot.hpp"

#include <cstddef>

namespace ddfsam {

namespace {

std::uint32_t teamLandmarks(const RobotConfig& config) {
  return config.team_max_landmarks != 0 ? config.team_max_landmarks : config.local.max_landmarks;
}

// The largest blob a slot must hold: the team's precision (every robot of a team codes its graphs
// the same way, RobotConfig::precision), at the team's landmark capacity. A larger blob is
// refused by the protocol like any oversized one.
std::size_t largestBlob(const RobotConfig& config) { return wire::encodedSize(teamLandmarks(config), config.precision); }

comms::ProtocolConfig protocolConfig(const RobotConfig& config) {
  comms::ProtocolConfig p = config.protocol;
  p.own_robot_id = config.robot_id;
  p.max_slots = config.max_slots;
  p.max_blob_bytes = static_cast<std::uint32_t>(largestBlob(config));
  return p;
}

neighborhood::NeighborhoodConfig neighborhoodConfig(const RobotConfig& config) {
  neighborhood::NeighborhoodConfig n;
  n.self_robot_id = config.robot_id;
  n.max_graphs = config.max_slots;
  n.max_graph_landmarks = teamLandmarks(config);
  n.max_landmarks = config.neighborhood_max_landmarks;
  n.solver_workspace_bytes = config.neighborhood_workspace_bytes;
  return n;
}

bool validConfig(const RobotConfig& config) {
  const Config& local = config.local;
  if (local.max_poses == 0 || local.max_landmarks == 0 || local.max_landmarks > 0xFFFEu) return false;
  if (local.sliding_window && local.max_poses < 2) return false;
  if (teamLandmarks(config) < local.max_landmarks || teamLandmarks(config) > wire::kMaxBlobLandmarks) return false;
  if (wire::encodedSize(1, config.precision) == 0) return false;
  return comms::Protocol::requiredBytes(protocolConfig(config)) != 0 &&
         neighborhood::NeighborhoodMap::requiredBytes(neighborhoodConfig(config)) != 0;
}

// Each module gets its own region of the buffer, at the alignment any of them may need.
void* region(Arena& arena, std::size_t bytes) { return arena.allocateBytes(bytes, alignof(std::max_align_t)); }

}  // namespace

Status Robot::footprint(const RobotConfig& config, RobotFootprint* out) {
  if (out == nullptr) return Status::kInvalidArgument;
  *out = RobotFootprint{};
  if (!validConfig(config)) return Status::kInvalidArgument;
  RobotFootprint f;
  f.local_persistent = local::LocalMap::persistentBytes(config.local);
  f.protocol = comms::Protocol::requiredBytes(protocolConfig(config));
  f.neighborhood_persistent = neighborhood::NeighborhoodMap::persistentBytes(neighborhoodConfig(config));
  f.local_scratch = local::LocalMap::scratchBytes(config.local);
  f.neighborhood_scratch = neighborhood::NeighborhoodMap::scratchBytes(neighborhoodConfig(config));
  Arena graphs;
  condensed::CondensedGraph counted;
  (void)counted.init(graphs, config.local.max_landmarks);
  (void)counted.init(graphs, teamLandmarks(config));
  (void)graphs.allocate<std::uint8_t>(wire::encodedSize(config.local.max_landmarks, config.precision));
  f.graphs = graphs.used();
  if (f.local_persistent == 0 || f.protocol == 0 || f.neighborhood_persistent == 0 || f.local_scratch == 0 ||
      f.neighborhood_scratch == 0 || graphs.failed())
    return Status::kInvalidArgument;
  // Each region starts at max_align_t: count its worst-case padding, as the Arena does.
  const std::uint64_t pad = alignof(std::max_align_t) - 1;
  const std::uint64_t persistent = std::uint64_t(f.local_persistent) + f.protocol + f.neighborhood_persistent + f.graphs + 4 * pad;
  const std::uint64_t scratch = (f.local_scratch > f.neighborhood_scratch ? f.local_scratch : f.neighborhood_scratch) + pad;
  if (persistent + scratch > static_cast<std::size_t>(-1)) return Status::kInvalidArgument;
  f.persistent = static_cast<std::size_t>(persistent);
  f.scratch = static_cast<std::size_t>(scratch);
  f.total = f.persistent + f.scratch;
  *out = f;
  return Status::kOk;
}

std::size_t Robot::requiredBytes(const RobotConfig& config) {
  RobotFootprint f;
  return footprint(config, &f) == Status::kOk ? f.total : 0;
}

std::size_t Robot::persistentBytes(const RobotConfig& config) {
  RobotFootprint f;
  return footprint(config, &f) == Status::kOk ? f.persistent : 0;
}

std::size_t Robot::scratchBytes(const RobotConfig& config) {
  RobotFootprint f;
  return footprint(config, &f) == Status::kOk ? f.scratch : 0;
}

Status Robot::init(const RobotConfig& config, void* buffer, std::size_t bytes) {
  initialized_ = false;
  RobotFootprint f;
  if (buffer == nullptr || footprint(config, &f) != Status::kOk) return Status::kInvalidArgument;
  if (bytes < f.total) return Status::kOutOfMemory;
  return init(config, buffer, f.persistent, static_cast<unsigned char*>(buffer) + f.persistent, bytes - f.persistent);
}

Status Robot::init(const RobotConfig& config, void* persistent, std::size_t persistent_bytes, void* scratch,
                   std::size_t scratch_bytes) {
  initialized_ = false;
  RobotFootprint f;
  if (persistent == nullptr || scratch == nullptr || footprint(config, &f) != Status::kOk) return Status::kInvalidArgument;
  if (persistent_bytes < f.persistent || scratch_bytes < f.scratch) return Status::kOutOfMemory;
  // The scratch region at max_align_t, as every module's layout assumes.
  const std::uintptr_t at = reinterpret_cast<std::uintptr_t>(scratch);
  const std::size_t skip = (alignof(std::max_align_t) - (at & (alignof(std::max_align_t) - 1))) & (alignof(std::max_align_t) - 1);
  scratch_ = Scratch(static_cast<unsigned char*>(scratch) + skip, scratch_bytes - skip);
  Arena arena(persistent, persistent_bytes);
  DDF_TRY(layOut(arena, config, f));
  bytes_used_ = arena.used() + scratch_bytes;
  own_blob_bytes_ = 0;
  local_summary_ = nonlinear::LmSummary{};
  ever_refreshed_ = false;
  refreshed_version_ = 0;
  initialized_ = true;
  return Status::kOk;
}

// The persistent layout; both solvers take turns in scratch_.
Status Robot::layOut(Arena& arena, const RobotConfig& config, const RobotFootprint& f) {
  config_ = config;
  void* local_region = region(arena, f.local_persistent);
  void* protocol_region = region(arena, f.protocol);
  void* hood_region = region(arena, f.neighborhood_persistent);
  void* graphs_region = region(arena, f.graphs);
  if (arena.failed()) return Status::kOutOfMemory;
  Arena graphs(graphs_region, f.graphs);
  DDF_TRY(own_graph_.init(graphs, config.local.max_landmarks));
  DDF_TRY(peer_graph_.init(graphs, teamLandmarks(config)));
  own_blob_capacity_ = wire::encodedSize(config.local.max_landmarks, config.precision);
  own_blob_ = graphs.allocate<std::uint8_t>(own_blob_capacity_);
  if (graphs.failed()) return Status::kOutOfMemory;
  DDF_TRY(local_.init(config.local, local_region, f.local_persistent, &scratch_));
  comms::ProtocolConfig with_validator = protocolConfig(config);
  with_validator.validate_blob = &Robot::validateBlob;
  with_validator.validate_context = this;
  DDF_TRY(protocol_.init(with_validator, protocol_region, f.protocol));
  return neighborhood_.init(neighborhoodConfig(config), hood_region, f.neighborhood_persistent, &scratch_);
}

Result<local::PoseIndex> Robot::addPose(const geometry::Pose2& odometry, const Mat3& information) {
  if (!initialized_) return Status::kNotInitialized;
  return local_.addPose(odometry, information);
}

Status Robot::addBearingRange(local::PoseIndex pose, LandmarkId id, Scalar bearing, Scalar range, Scalar sigma_bearing,
                              Scalar sigma_range) {
  if (!initialized_) return Status::kNotInitialized;
  return local_.addBearingRange(pose, id, bearing, range, sigma_bearing, sigma_range);
}

Status Robot::share(std::uint64_t now) {
  DDF_TRY(optimizeLocal());
  return publish(now);
}

Status Robot::optimizeLocal() {
  if (!initialized_) return Status::kNotInitialized;
  local_summary_ = local_.optimize(config_.local_lm);
  return local_summary_.status;
}

Status Robot::publish(std::uint64_t now) {
  if (!initialized_) return Status::kNotInitialized;
  DDF_TRY(local_.condense(config_.robot_id, now, &own_graph_));
  std::size_t written = 0;
  DDF_TRY(wire::encode(own_graph_, config_.precision, Span<std::uint8_t>(own_blob_, own_blob_capacity_), &written));
  DDF_TRY(protocol_.publishOwn(own_graph_.sequence, now, Span<const std::uint8_t>(own_blob_, written), now));
  own_blob_bytes_ = written;
  return Status::kOk;
}

Status Robot::tick(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written) {
  if (!initialized_) return Status::kNotInitialized;
  return protocol_.poll(now, out, written);
}

Status Robot::onMessage(Span<const std::uint8_t> bytes, std::uint64_t now) {
  if (!initialized_) return Status::kNotInitialized;
  return protocol_.onMessage(bytes, now);
}

// A blob enters a slot only if it decodes completely (every check of wire::decode, the CRC
// included) and its header says what the announce said: a robot cannot be impersonated by a
// blob relayed under another id, nor can a stale blob pose as a newer sequence.
bool Robot::validateBlob(void* context, std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                         Span<const std::uint8_t> blob) {
  Robot* self = static_cast<Robot*>(context);
  if (wire::decode(blob, &self->peer_graph_) != Status::kOk) return false;
  const condensed::CondensedGraph& g = self->peer_graph_;
  return g.robot_id == robot && g.sequence == sequence && g.timestamp == timestamp;
}

bool Robot::neighborhoodStale() const {
  return initialized_ && (!ever_refreshed_ || protocol_.slots().version() != refreshed_version_);
}

Status Robot::refreshNeighborhood(const neighborhood::NeighborhoodParams& params) {
  if (!initialized_) return Status::kNotInitialized;
  const comms::SlotCache& slots = protocol_.slots();
  refreshed_version_ = slots.version();
  ever_refreshed_ = true;
  neighborhood_.clear();
  for (std::uint32_t i = 0; i < slots.count(); ++i) {
    // Every slot passed the validator on entry (the own one is ours): decoding cannot fail here
    // short of memory corruption, and a failure leaves that robot out rather than the map.
    if (wire::decode(slots.slot(i).blob(), &peer_graph_) != Status::kOk) continue;
    DDF_TRY(neighborhood_.addGraph(peer_graph_));
  }
  return neighborhood_.solve(params);
}


}  // namespace ddfsam
