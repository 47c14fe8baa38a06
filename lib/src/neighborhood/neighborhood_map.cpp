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

std::uint64_t maxU64(std::uint64_t a, std::uint64_t b) { return a > b ? a : b; }
std::uint64_t minU64(std::uint64_t a, std::uint64_t b) { return a < b ? a : b; }

}  // namespace

// The workspace the fallback ordering (every graph's private landmark blocks, then the frames,
// then the shared landmarks) needs at most, damped or not, for any K graphs within the capacities
// (docs/memory.md derives it):
//   private steps: a block's front is its graph's factor, at most 3 + 2m columns and 2m rows
//     (+ the damping rows, + the pending factor of the graph's previous block); afterwards each
//     graph leaves one pending factor of at most 3 + 2m rows and columns: K of them alive.
//   shared steps: frames and landmarks shared by two or more graphs, D = 3(K-1) + 2S unknowns
//     with S <= min(L, K m / 2), eliminated as if dense; the pending factors alive descend from
//     disjoint sets of the K graphs, so their rows sum to at most K (3 + 2m) and each has at most
//     the remaining columns.
std::uint64_t NeighborhoodMap::fallbackWorkspaceBound(const NeighborhoodConfig& config) {
  const std::uint64_t K = config.max_graphs;
  const std::uint64_t m = config.max_graph_landmarks;
  const std::uint64_t L = landmarkCapacity(config);
  const std::uint32_t graph_cols = static_cast<std::uint32_t>(3 + 2 * m);
  const std::uint64_t scales = linear::SparseQr::columnScaleBytes(static_cast<std::uint32_t>(3 * K + 2 * L));
  const std::uint64_t pending = linear::SparseQr::pendingBytes(static_cast<std::uint32_t>(m + 1), graph_cols, graph_cols);
  const std::uint64_t key_bytes = 4 * (m + 2) + 16;  // a block's keys, aligned
  std::uint64_t peak = 0;
  // Private steps. Every private landmark is one of the L distinct ones: their conditionals hold
  // at most 2 min(L, K m) rows of at most 3 + 2m + 1 scalars, in at most K ceil(m / 127) blocks of
  // at most min(m, 127) landmarks. A block's step stacks its damping rows, its graph's factor (2m
  // rows) and, for a graph of more than one block, the previous block's pending factor; alive
  // meanwhile: one pending factor per graph done, that one, and the step's own.
  const std::uint64_t block_dim = 2 * minU64(m, 127);
  const bool chained_blocks = m > 127;
  const std::uint64_t private_rows = 2 * minU64(L, K * m);
  const std::uint64_t blocks = K * ((m + 126) / 127);
  const std::uint64_t private_conds =
      sizeof(Scalar) * private_rows * (graph_cols + 1) + blocks * (key_bytes + 4 * block_dim + 3 * 16);
  {
    const std::uint64_t rows = block_dim + 2 * m + (chained_blocks ? graph_cols : 0);
    const std::uint64_t tallest = chained_blocks ? maxU64(2 * m, graph_cols) : 2 * m;
    const std::uint64_t stack_rows = minU64(rows, graph_cols + tallest + block_dim);
    const std::uint64_t pendings = K + (chained_blocks ? 1 : 0);
    peak = scales + private_conds + pendings * pending +
           linear::SparseQr::stackBytes(static_cast<std::uint32_t>(stack_rows), graph_cols);
  }
  // Shared steps: at most S shared landmarks (each in two graphs or more, all distinct).
  const std::uint64_t S = minU64(L, K * m / 2);
  const std::uint64_t frames = K > 0 ? K - 1 : 0;
  const std::uint64_t D = 3 * frames + 2 * S;
  const std::uint64_t w = 3 + 2 * minU64(m, S);  // columns one graph brings to the shared phase
  std::uint64_t conds = private_conds;
  std::uint64_t n = D, vars = frames + S;
  for (std::uint64_t v = 0; v < frames + S; ++v) {
    const std::uint64_t dv = v < frames ? 3 : 2;
    // The pending factors alive descend from disjoint groups of the K graphs; one from g graphs
    // has at most c = min(n, g w) columns and as many rows, stored packed: c (c + 3) / 2 scalars
    // at most. The worst grouping: g graphs per factor, K / g of them (the largest over g).
    std::uint64_t alive = 0;
    for (std::uint64_t g = 1; g <= K; ++g) {
      const std::uint64_t c = minU64(n, g * w);
      const std::uint64_t groups = K / g;
      const std::uint64_t rest = minU64(n, (K % g) * w);
      alive = maxU64(alive, sizeof(Scalar) * (groups * c * (c + 3) / 2 + rest * (rest + 3) / 2));
    }
    alive += K * (key_bytes + 4 * n + 3 * 16);
    const std::uint64_t cond = linear::SparseQr::conditionalBytes(static_cast<std::uint32_t>(vars), static_cast<std::uint32_t>(dv), static_cast<std::uint32_t>(n));
    const std::uint64_t out = n > dv ? linear::SparseQr::pendingBytes(static_cast<std::uint32_t>(vars - 1), static_cast<std::uint32_t>(n - dv), static_cast<std::uint32_t>(n - dv)) : 0;
    const std::uint64_t rows = dv + minU64(K * w, K * n);
    const std::uint64_t stack_rows = minU64(rows, n + maxU64(w, n) + dv);
    peak = maxU64(peak, scales + conds + alive + cond + out + linear::SparseQr::stackBytes(static_cast<std::uint32_t>(stack_rows), static_cast<std::uint32_t>(n)));
    conds += cond;
    n -= dv;
    --vars;
  }
  return peak;
}

namespace {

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

std::size_t NeighborhoodMap::persistentBytes(const NeighborhoodConfig& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  NeighborhoodMap probe;
  (void)probe.layOutPersistent(counter, config);
  return counter.failed() ? 0 : counter.used();
}

std::size_t NeighborhoodMap::scratchBytes(const NeighborhoodConfig& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  NeighborhoodMap probe;
  if (probe.layOutScratch(counter, config) != Status::kOk || counter.failed()) return 0;
  return counter.used();
}

std::size_t NeighborhoodMap::requiredBytes(const NeighborhoodConfig& config) {
  const std::size_t persistent = persistentBytes(config);
  const std::size_t scratch = scratchBytes(config);
  if (persistent == 0 || scratch == 0 || scratch > static_cast<std::size_t>(-1) - persistent) return 0;
  return persistent + scratch;
}

Status NeighborhoodMap::init(const NeighborhoodConfig& config, void* buffer, std::size_t bytes) {
  initialized_ = false;
  if (buffer == nullptr || !validConfig(config)) return Status::kInvalidArgument;
  const std::size_t persistent = persistentBytes(config);
  if (bytes < persistent) return Status::kOutOfMemory;
  own_scratch_ = Scratch(static_cast<unsigned char*>(buffer) + persistent, bytes - persistent);
  return initAt(config, buffer, persistent, nullptr);
}

Status NeighborhoodMap::init(const NeighborhoodConfig& config, void* persistent, std::size_t persistent_bytes,
                             Scratch* scratch) {
  initialized_ = false;
  if (persistent == nullptr || scratch == nullptr || !scratch->valid() || !validConfig(config))
    return Status::kInvalidArgument;
  return initAt(config, persistent, persistent_bytes, scratch);
}

Status NeighborhoodMap::initAt(const NeighborhoodConfig& config, void* persistent, std::size_t persistent_bytes,
                               Scratch* scratch) {
  external_scratch_ = scratch;
  if (this->scratch().bytes() < scratchBytes(config)) return Status::kOutOfMemory;
  Arena arena(persistent, persistent_bytes);
  DDF_TRY(layOutPersistent(arena, config));
  bytes_used_ = arena.used() + this->scratch().bytes();
  initialized_ = true;
  clear();
  return Status::kOk;
}

// What a solve leaves for later: the graphs, frames, copies, the landmark table and the map.
Status NeighborhoodMap::layOutPersistent(Arena& arena, const NeighborhoodConfig& config) {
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
  guesses_ = arena.allocate<geometry::Pose2>(k);
  has_guess_ = arena.allocate<std::uint8_t>(k);
  frame_variable_ = arena.allocate<std::int32_t>(k);
  copies_ = arena.allocate<geometry::Point2>(copies);
  copy_landmark_ = arena.allocate<std::uint32_t>(copies);
  table_ids_ = arena.allocate<LandmarkId>(l);
  table_points_ = arena.allocate<geometry::Point2>(l);
  table_state_ = arena.allocate<std::uint8_t>(l);
  landmark_variable_ = arena.allocate<std::int32_t>(l);
  landmark_slot_ = arena.allocate<std::uint8_t>(l);
  landmark_offset_ = arena.allocate<std::uint32_t>(l);
  fused_count_ = arena.allocate<std::uint16_t>(l);
  landmark_ids_ = arena.allocate<LandmarkId>(l);
  landmarks_ = arena.allocate<geometry::Point2>(l);
  variable_dims_ = arena.allocate<std::uint8_t>(k + l);
  if (arena.counting()) return Status::kOk;
  return arena.failed() ? Status::kOutOfMemory : Status::kOk;
}

// A solve's (or a covariance query's) working memory; the solver workspace takes the rest of the
// region, at least the guaranteed bound.
Status NeighborhoodMap::layOutScratch(Arena& arena, const NeighborhoodConfig& config) {
  const std::uint32_t k = config.max_graphs;
  const std::uint32_t m = config.max_graph_landmarks;
  const std::uint32_t l = landmarkCapacity(config);
  const std::size_t copies = static_cast<std::size_t>(k) * m;
  candidate_frames_ = arena.allocate<geometry::Pose2>(k);
  merge_cursor_ = arena.allocate<std::uint32_t>(k);
  decided_ = arena.allocate<std::uint8_t>(k);
  candidate_copies_ = arena.allocate<geometry::Point2>(copies);
  copy_lin_ = arena.allocate<CopyLinearization>(copies);
  candidate_points_ = arena.allocate<geometry::Point2>(l);
  align_a_ = arena.allocate<geometry::Point2>(m);
  align_b_ = arena.allocate<geometry::Point2>(m);
  row_scratch_ = arena.allocate<Scalar>(2 * static_cast<std::size_t>(m));
  factor_keys_ = arena.allocate<linear::VarIndex>(m + 1);
  copy_column_ = arena.allocate<std::uint32_t>(m);
  key_mark_ = arena.allocate<std::uint32_t>(k + l);
  key_column_ = arena.allocate<std::uint32_t>(k + l);
  order_scratch_ = arena.allocate<linear::VarIndex>(k + l);
  DDF_TRY(system_.init(arena, systemCapacity(config)));
  DDF_TRY(ordering_.init(arena, k + l));
  DDF_TRY(minimum_degree_.init(arena, systemCapacity(config)));
  DDF_TRY(lm_workspace_.init(arena, maxTotalDim(config)));
  covariance_scratch_ = arena.allocate<Scalar>(maxTotalDim(config));
  const std::uint64_t bound = config.solver_workspace_bytes != 0 ? config.solver_workspace_bytes
                                                                 : fallbackWorkspaceBound(config);
  if (bound > static_cast<std::size_t>(-1)) return Status::kInvalidArgument;
  linear::SparseQrCapacity qr;
  qr.max_variables = k + l;
  qr.max_factors = k;
  qr.workspace_bytes = static_cast<std::size_t>(bound);
  if (!arena.counting()) {
    linear::SparseQrCapacity arrays_only = qr;
    arrays_only.workspace_bytes = 0;
    const std::size_t arrays = linear::SparseQr::requiredBytes(arrays_only) + 16;
    if (arena.remaining() > arrays + qr.workspace_bytes) qr.workspace_bytes = arena.remaining() - arrays;
  }
  DDF_TRY(solver_.init(arena, qr));
  if (arena.counting()) return Status::kOk;
  return arena.failed() ? Status::kOutOfMemory : Status::kOk;
}

Status NeighborhoodMap::beginPhase() {
  Arena arena = scratch().begin();
  DDF_TRY(layOutScratch(arena, config_));
  phases_.begun(arena, solver_.workspaceCapacity(), scratch().epoch());
  return Status::kOk;
}

void NeighborhoodMap::endPhase() {
  phases_.ended(scratch(), solver_.workspaceHighWater());
}

// Minimum degree if its factorization fits the workspace, else the fallback ordering (private
// blocks, frames, shared landmarks), whose need fallbackWorkspaceBound() covers.
Status NeighborhoodMap::fitOrdering() {
  if (!config_.bounded_ordering) {
    std::size_t need = 0;
    const Status counted = solver_.countWorkspace(system_, ordering_, /*damped=*/true, &need);
    if (counted == Status::kOk && need <= solver_.workspaceCapacity()) return Status::kOk;
    if (counted != Status::kOk && counted != Status::kOutOfMemory) return counted;
    ++fallbacks_;
  }
  std::uint32_t n = 0;
  // buildVariables() creates the frames, then the private blocks, then the shared landmarks.
  for (std::uint32_t v = num_frame_variables_; v < first_shared_variable_; ++v) order_scratch_[n++] = v;
  for (std::uint32_t v = 0; v < num_frame_variables_; ++v) order_scratch_[n++] = v;
  for (std::uint32_t v = first_shared_variable_; v < num_variables_; ++v) order_scratch_[n++] = v;
  return ordering_.set(Span<const linear::VarIndex>(order_scratch_, n));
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
    DDF_TRY(beginPhase());
    PhaseEnd phase_end{this};
    DDF_TRY(buildLandmarkTable());
    DDF_TRY(initializeFrames(params));
    DDF_TRY(buildVariables());
    return optimize(params);
  }();
  summary_.status = st;
  return st;
}

}  // namespace ddfsam::neighborhood
