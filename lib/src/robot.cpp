#include "ddfsam/robot.hpp"

#include <cstddef>

namespace ddfsam {

namespace {

std::uint32_t teamLandmarks(const RobotConfig& config) {
  return config.team_max_landmarks != 0 ? config.team_max_landmarks : config.local.max_landmarks;
}

// The largest blob of `landmarks` landmarks in any precision: peers choose their own.
std::size_t largestBlob(std::uint32_t landmarks) {
  std::size_t bytes = 0;
  for (wire::Precision p : {wire::Precision::kFloat32, wire::Precision::kFloat16, wire::Precision::kQuant16}) {
    const std::size_t b = wire::encodedSize(landmarks, p);
    if (b > bytes) bytes = b;
  }
  return bytes;
}

comms::ProtocolConfig protocolConfig(const RobotConfig& config) {
  comms::ProtocolConfig p = config.protocol;
  p.own_robot_id = config.robot_id;
  p.max_slots = config.max_slots;
  p.max_blob_bytes = static_cast<std::uint32_t>(largestBlob(teamLandmarks(config)));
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

std::size_t Robot::requiredBytes(const RobotConfig& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  Robot probe;
  (void)probe.layOut(counter, config);
  return counter.used();
}

Status Robot::init(const RobotConfig& config, void* buffer, std::size_t bytes) {
  initialized_ = false;
  if (buffer == nullptr || !validConfig(config)) return Status::kInvalidArgument;
  Arena arena(buffer, bytes);
  DDF_TRY(layOut(arena, config));
  bytes_used_ = arena.used();
  own_blob_bytes_ = 0;
  local_summary_ = nonlinear::LmSummary{};
  ever_refreshed_ = false;
  refreshed_version_ = 0;
  initialized_ = true;
  return Status::kOk;
}

// The one layout; on a counting arena it only measures.
Status Robot::layOut(Arena& arena, const RobotConfig& config) {
  config_ = config;
  const comms::ProtocolConfig protocol = protocolConfig(config);
  const neighborhood::NeighborhoodConfig hood = neighborhoodConfig(config);
  const std::size_t local_bytes = local::LocalMap::requiredBytes(config.local);
  const std::size_t protocol_bytes = comms::Protocol::requiredBytes(protocol);
  const std::size_t hood_bytes = neighborhood::NeighborhoodMap::requiredBytes(hood);
  void* local_region = region(arena, local_bytes);
  void* protocol_region = region(arena, protocol_bytes);
  void* hood_region = region(arena, hood_bytes);
  condensed::CondensedGraph counted;
  DDF_TRY((arena.counting() ? counted : own_graph_).init(arena, config.local.max_landmarks));
  DDF_TRY((arena.counting() ? counted : peer_graph_).init(arena, teamLandmarks(config)));
  own_blob_capacity_ = wire::encodedSize(config.local.max_landmarks, config.precision);
  own_blob_ = arena.allocate<std::uint8_t>(own_blob_capacity_);
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  DDF_TRY(local_.init(config.local, local_region, local_bytes));
  comms::ProtocolConfig with_validator = protocol;
  with_validator.validate_blob = &Robot::validateBlob;
  with_validator.validate_context = this;
  DDF_TRY(protocol_.init(with_validator, protocol_region, protocol_bytes));
  return neighborhood_.init(hood, hood_region, hood_bytes);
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
