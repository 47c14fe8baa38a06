// NeighborhoodMap: layout, the graphs held, and the results. Frame initialization is in
// frame_initialization.cpp, the constrained solver in constrained_solver.cpp.
#include "ddfsam/neighborhood/neighborhood_map.hpp"

namespace ddfsam::neighborhood {

namespace {

std::uint32_t landmarkCapacity(const NeighborhoodConfig& config) {
  return config.max_landmarks != 0 ? config.max_landmarks : config.max_graphs * config.max_graph_landmarks;
}

// The reduced system (copies eliminated): a frame of 3 per graph and 2 per landmark.
std::uint32_t maxTotalDim(const NeighborhoodConfig& config) {
  return 3 * config.max_graphs + 2 * landmarkCapacity(config);
}

linear::LinearSystemCapacity systemCapacity(const NeighborhoodConfig& config) {
  const std::size_t rows = 2 * static_cast<std::size_t>(config.max_graph_landmarks);
  linear::LinearSystemCapacity capacity;
  capacity.max_variables = config.max_graphs + landmarkCapacity(config);
  capacity.max_factors = config.max_graphs;
  capacity.max_keys = config.max_graphs * (config.max_graph_landmarks + 1);
  capacity.max_scalars = config.max_graphs * rows * (rows + 3 + 1);
  return capacity;
}

bool validConfig(const NeighborhoodConfig& config) {
  if (config.max_graphs == 0 || config.max_graph_landmarks == 0) return false;
  // Keep every index and size within 32 bits (and the variable dims within the system's limits).
  if (config.max_graphs > 1024 || config.max_graph_landmarks > 8192) return false;
  const std::uint64_t landmarks = config.max_landmarks != 0
                                      ? config.max_landmarks
                                      : std::uint64_t(config.max_graphs) * config.max_graph_landmarks;
  return landmarks <= 65536;
}

}  // namespace

std::size_t NeighborhoodMap::requiredBytes(const NeighborhoodConfig& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  NeighborhoodMap probe;
  (void)probe.layOut(counter, config);
  return counter.used();
}

Status NeighborhoodMap::init(const NeighborhoodConfig& config, void* buffer, std::size_t bytes) {
  initialized_ = false;
  if (buffer == nullptr || !validConfig(config)) return Status::kInvalidArgument;
  Arena arena(buffer, bytes);
  DDF_TRY(layOut(arena, config));
  bytes_used_ = arena.used();
  initialized_ = true;
  clear();
  return Status::kOk;
}

// The one layout of the map; on a counting arena it only measures (every pointer stays null).
Status NeighborhoodMap::layOut(Arena& arena, const NeighborhoodConfig& config) {
  config_ = config;
  max_landmarks_ = landmarkCapacity(config);
  const std::uint32_t k = config.max_graphs;
  const std::uint32_t m = config.max_graph_landmarks;
  const std::uint32_t l = max_landmarks_;
  const std::size_t copies = static_cast<std::size_t>(k) * m;
  graphs_ = arena.allocate<condensed::CondensedGraph>(k);
  for (std::uint32_t g = 0; g < k; ++g) {
    condensed::CondensedGraph counted;
    DDF_TRY((graphs_ != nullptr ? graphs_[g] : counted).init(arena, m));
  }
  frames_ = arena.allocate<FrameInfo>(k);
  candidate_frames_ = arena.allocate<geometry::Pose2>(k);
  guesses_ = arena.allocate<geometry::Pose2>(k);
  has_guess_ = arena.allocate<std::uint8_t>(k);
  frame_variable_ = arena.allocate<std::int32_t>(k);
  merge_cursor_ = arena.allocate<std::uint32_t>(k);
  decided_ = arena.allocate<std::uint8_t>(k);
  copies_ = arena.allocate<geometry::Point2>(copies);
  candidate_copies_ = arena.allocate<geometry::Point2>(copies);
  copy_landmark_ = arena.allocate<std::uint32_t>(copies);
  copy_lin_ = arena.allocate<CopyLinearization>(copies);
  table_ids_ = arena.allocate<LandmarkId>(l);
  table_points_ = arena.allocate<geometry::Point2>(l);
  candidate_points_ = arena.allocate<geometry::Point2>(l);
  table_state_ = arena.allocate<std::uint8_t>(l);
  landmark_variable_ = arena.allocate<std::int32_t>(l);
  landmark_slot_ = arena.allocate<std::uint8_t>(l);
  landmark_offset_ = arena.allocate<std::uint32_t>(l);
  fused_count_ = arena.allocate<std::uint16_t>(l);
  landmark_ids_ = arena.allocate<LandmarkId>(l);
  landmarks_ = arena.allocate<geometry::Point2>(l);
  align_a_ = arena.allocate<geometry::Point2>(m);
  align_b_ = arena.allocate<geometry::Point2>(m);
  row_scratch_ = arena.allocate<Scalar>(2 * static_cast<std::size_t>(m));
  variable_dims_ = arena.allocate<std::uint8_t>(k + l);
  factor_keys_ = arena.allocate<linear::VarIndex>(m + 1);
  copy_column_ = arena.allocate<std::uint32_t>(m);
  key_mark_ = arena.allocate<std::uint32_t>(k + l);
  key_column_ = arena.allocate<std::uint32_t>(k + l);
  DDF_TRY(system_.init(arena, systemCapacity(config)));
  DDF_TRY(ordering_.init(arena, k + l));
  DDF_TRY(minimum_degree_.init(arena, k + l));
  linear::SparseQrCapacity qr;
  qr.max_variables = k + l;
  qr.max_factors = k;
  qr.workspace_bytes = config.solver_workspace_bytes != 0
                           ? config.solver_workspace_bytes
                           : linear::SparseQr::denseWorkspaceBound(maxTotalDim(config), 2 * m);
  DDF_TRY(solver_.init(arena, qr));
  DDF_TRY(lm_workspace_.init(arena, maxTotalDim(config)));
  covariance_scratch_ = arena.allocate<Scalar>(maxTotalDim(config));
  if (arena.counting()) return Status::kOk;
  return arena.failed() ? Status::kOutOfMemory : Status::kOk;
}

void NeighborhoodMap::clear() {
  num_graphs_ = 0;
  table_size_ = 0;
  num_landmarks_ = 0;
  num_variables_ = 0;
  covariance_ready_ = false;
  summary_ = NeighborhoodSummary{};
}

int NeighborhoodMap::findGraph(std::uint16_t robot_id) const {
  for (std::uint32_t g = 0; g < num_graphs_; ++g)
    if (graphs_[g].robot_id == robot_id) return static_cast<int>(g);
  return -1;
}

Status NeighborhoodMap::checkGraph(const condensed::CondensedGraph& graph) const {
  const std::uint32_t n = graph.numLandmarks();
  if (n == 0) return Status::kInvalidArgument;
  if (n > config_.max_graph_landmarks) return Status::kCapacityExceeded;
  for (std::uint32_t k = 1; k < n; ++k)
    if (graph.ids()[k] <= graph.ids()[k - 1]) return Status::kInvalidArgument;
  for (std::uint32_t i = 0; i < graph.dim(); ++i)
    if (!isFinite(graph.linearizationPoint()[i]) || !isFinite(graph.d()[i])) return Status::kNonFinite;
  for (std::size_t i = 0; i < condensed::CondensedGraph::packedSize(n); ++i)
    if (!isFinite(graph.packedR()[i])) return Status::kNonFinite;
  return Status::kOk;
}

Status NeighborhoodMap::addGraph(const condensed::CondensedGraph& graph) {
  if (!initialized_) return Status::kNotInitialized;
  if (findGraph(graph.robot_id) >= 0) return Status::kAlreadyExists;
  return replaceGraph(graph);
}

Status NeighborhoodMap::replaceGraph(const condensed::CondensedGraph& graph) {
  if (!initialized_) return Status::kNotInitialized;
  DDF_TRY(checkGraph(graph));
  const int existing = findGraph(graph.robot_id);
  if (existing < 0 && num_graphs_ == config_.max_graphs) return Status::kCapacityExceeded;
  const std::uint32_t g = existing >= 0 ? static_cast<std::uint32_t>(existing) : num_graphs_;
  DDF_TRY(graphs_[g].copyFrom(graph));
  if (existing < 0) {
    has_guess_[g] = 0;
    ++num_graphs_;
  }
  frames_[g] = FrameInfo{};
  frames_[g].robot_id = graph.robot_id;
  covariance_ready_ = false;
  return Status::kOk;
}

Status NeighborhoodMap::setFrameGuess(std::uint16_t robot_id, const geometry::Pose2& frame) {
  if (!initialized_) return Status::kNotInitialized;
  const int g = findGraph(robot_id);
  if (g < 0) return Status::kNotFound;
  if (robot_id == config_.self_robot_id) return Status::kInvalidArgument;
  if (!allFinite(frame.vector())) return Status::kNonFinite;
  guesses_[g] = frame;
  has_guess_[g] = 1;
  return Status::kOk;
}

FrameInfo NeighborhoodMap::frame(std::uint32_t index) const {
  DDF_ASSERT(index < num_graphs_);
  return frames_[index];
}

Result<geometry::Pose2> NeighborhoodMap::frameOf(std::uint16_t robot_id) const {
  const int g = findGraph(robot_id);
  if (g < 0) return Status::kNotFound;
  if (frames_[g].state == FrameState::kUnanchored) return Status::kDegenerate;
  return frames_[g].frame;
}

Result<geometry::Point2> NeighborhoodMap::landmark(LandmarkId id) const {
  std::uint32_t lo = 0, hi = num_landmarks_;
  while (lo < hi) {
    const std::uint32_t mid = (lo + hi) / 2;
    if (landmark_ids_[mid] < id) lo = mid + 1;
    else hi = mid;
  }
  if (lo == num_landmarks_ || landmark_ids_[lo] != id) return Status::kNotFound;
  return landmarks_[lo];
}

Status NeighborhoodMap::solve(const NeighborhoodParams& params) {
  if (!initialized_) return Status::kNotInitialized;
  summary_ = NeighborhoodSummary{};
  num_landmarks_ = 0;
  covariance_ready_ = false;
  const Status st = [&]() {
    if (findGraph(config_.self_robot_id) < 0) return Status::kNotFound;
    if (params.min_shared_landmarks < 2) return Status::kInvalidArgument;
    DDF_TRY(buildLandmarkTable());
    DDF_TRY(initializeFrames(params));
    DDF_TRY(buildVariables());
    return optimize(params);
  }();
  summary_.status = st;
  return st;
}

}  // namespace ddfsam::neighborhood
