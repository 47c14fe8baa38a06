#include "ddfsam/local/local_map.hpp"

#include "ddfsam/core/assert.hpp"
#include "ddfsam/factors/noise.hpp"
#include "ddfsam/nonlinear/factor_linearization.hpp"

namespace ddfsam::local {

using geometry::Point2;
using geometry::Pose2;

namespace {

constexpr std::uint32_t kNoBlock = 0xFFFFFFFFu;

// Landmarks the marginal prior may cover (0 without a sliding window).
std::uint32_t priorLandmarks(const Config& c) {
  if (!c.sliding_window) return 0;
  return (c.max_prior_landmarks == 0 || c.max_prior_landmarks > c.max_landmarks) ? c.max_landmarks
                                                                                  : c.max_prior_landmarks;
}

std::uint32_t priorDim(const Config& c) { return 3 + 2 * priorLandmarks(c); }

// Poses and landmarks fit 32-bit indices and every buffer a 32-bit size_t (checked in 64 bits).
bool validConfig(const Config& c) {
  if (c.max_poses == 0 || c.max_landmarks > 0xFFFEu) return false;
  if (c.sliding_window && c.max_poses < 2) return false;  // nothing to slide to
  if (std::uint64_t(c.max_poses) + c.max_landmarks > 0x7FFFFFFFu) return false;
  if (std::uint64_t(c.max_measurements) * 2 + 2ull * c.max_poses + 1 + c.max_landmarks > 0xFFFFFFFFu) return false;
  return true;
}

// The window's factors (anchor, odometry, measurements) and, with a sliding window, the prior.
// The marginalization system (the factors on the oldest pose) is a subset of these, so it fits.
// Scalars in 64 bits: the caller checks they fit a size_t.
linear::LinearSystemCapacity systemCapacity(const Config& c, std::uint64_t* scalars) {
  linear::LinearSystemCapacity cap;
  const std::uint32_t odometry = c.max_poses > 0 ? c.max_poses - 1 : 0;
  cap.max_variables = c.max_poses + c.max_landmarks;
  cap.max_factors = 1 + odometry + c.max_measurements;
  cap.max_keys = 1 + 2 * odometry + 2 * c.max_measurements;
  std::uint64_t n_scalars = 3 * 4 + std::uint64_t(odometry) * 3 * 7 + std::uint64_t(c.max_measurements) * 2 * 6;
  if (c.sliding_window) {
    const std::uint64_t n = priorDim(c);
    cap.max_factors += 1;
    cap.max_keys += 1 + priorLandmarks(c);
    n_scalars += n * (n + 1);
  }
  *scalars = n_scalars;
  cap.max_scalars = static_cast<std::size_t>(n_scalars);
  return cap;
}

std::uint32_t totalDim(const Config& c) { return 3 * c.max_poses + 2 * c.max_landmarks; }

std::uint64_t maxU64(std::uint64_t a, std::uint64_t b) { return a > b ? a : b; }
std::uint64_t minU64(std::uint64_t a, std::uint64_t b) { return a < b ? a : b; }

// The workspace the chain ordering (poses in window order, then every landmark) needs at most,
// for any mission within the capacities, damped or not (docs/memory.md derives it). Every quantity
// is an upper bound of its counterpart in SparseQr's own accounting at the same step, so the
// real live peak never exceeds the sum: the same formulas, on the largest structure.
//   pose steps: separator <= {next pose} + all L landmarks (a pose's pending factor carries every
//     landmark seen before it, and owns its own measurements, odometry and the prior); rows <=
//     damping + the incoming pending factor + odometry + its measurements + the prior or anchor;
//     the stack holds them all, or (if more) the least a compressing stack needs: the front, the
//     tallest block and the damping rows.
//   landmark steps: the k-th eliminated has at most L-1-k landmarks left in its separator, and
//     its only rows are the incoming pending factor and the damping rows.
// One pending factor is alive between steps (the chain passes each to the very next variable).
std::uint64_t chainWorkspaceBound(const Config& c) {
  const std::uint64_t L = c.max_landmarks;
  const std::uint32_t Lu = c.max_landmarks;
  const std::uint64_t per_pose = c.max_measurements_per_pose != 0 && c.max_measurements_per_pose < c.max_measurements
                                     ? c.max_measurements_per_pose
                                     : c.max_measurements;
  const std::uint64_t first_rows = c.sliding_window ? maxU64(3, priorDim(c)) : 3;  // anchor or prior
  const std::uint32_t n_pose = static_cast<std::uint32_t>(6 + 2 * L);  // pose, next pose, landmarks
  const std::uint32_t pending_rows = n_pose - 3;
  const std::uint64_t pose_cond = linear::SparseQr::conditionalBytes(2 + Lu, 3, n_pose);
  const std::uint64_t pose_pending = linear::SparseQr::pendingBytes(1 + Lu, pending_rows, pending_rows);
  std::uint64_t peak = 0;
  const std::uint64_t scales = linear::SparseQr::columnScaleBytes(totalDim(c));
  for (int first = 1; first >= 0; --first) {  // pose 0 (no pending factor in, the prior) and the rest
    const std::uint64_t in_rows = first ? 0 : pending_rows;
    const std::uint64_t own = 3 + 2 * per_pose + (first ? first_rows : 0);
    const std::uint64_t rows = 3 + in_rows + own;
    const std::uint64_t tallest = maxU64(maxU64(in_rows, first ? first_rows : 3), 3);
    const std::uint64_t stack_rows = minU64(rows, n_pose + tallest + 3);
    const std::uint64_t poses_before = first ? 0 : std::uint64_t(c.max_poses) - 1;
    const std::uint64_t live = scales + poses_before * pose_cond + (first ? 0 : pose_pending) + pose_cond +
                               pose_pending + linear::SparseQr::stackBytes(static_cast<std::uint32_t>(stack_rows), n_pose);
    peak = maxU64(peak, live);
  }
  // Landmark steps: the last pose's pending factor (at most 2L rows over the L landmarks) feeds
  // the first; each passes at most as many rows as it has separator columns.
  std::uint64_t conds = std::uint64_t(c.max_poses) * pose_cond;
  std::uint64_t in_bytes = linear::SparseQr::pendingBytes(Lu, static_cast<std::uint32_t>(2 * L), static_cast<std::uint32_t>(2 * L));
  std::uint64_t in_rows = 2 * L;
  for (std::uint32_t k = 0; k < Lu; ++k) {
    const std::uint32_t n = 2 * (Lu - k);
    const std::uint64_t rows = 2 + in_rows;
    const std::uint32_t out_rows = static_cast<std::uint32_t>(minU64(rows, n) - 2);
    const std::uint64_t cond = linear::SparseQr::conditionalBytes(Lu - k, 2, n);
    const std::uint64_t out = out_rows > 0 ? linear::SparseQr::pendingBytes(Lu - k - 1, out_rows, n - 2) : 0;
    peak = maxU64(peak, scales + conds + in_bytes + cond + out + linear::SparseQr::stackBytes(static_cast<std::uint32_t>(rows), n));
    conds += cond;
    in_bytes = out;
    in_rows = out_rows;
  }
  return peak;
}

// Copies the rows of a conditional R_v x_v + S x_S = d into a dense upper-triangular matrix:
// `columnOf(key)` is the first column of a variable's block, `put(row, col, value)` and
// `putRhs(row, value)` write. Shared by condense (landmarks) and the marginalization (prior).
template <typename ColumnOf, typename Put, typename PutRhs>
void copyConditional(const linear::ConditionalView& cond, const linear::LinearSystem& system, ColumnOf columnOf,
                     Put put, PutRhs putRhs) {
  const std::uint32_t first = columnOf(cond.keys[0]);
  for (std::uint32_t r = 0; r < cond.rows; ++r) {
    const std::uint32_t row = first + r;
    putRhs(row, cond.rhs(r));
    for (std::uint32_t c = r; c < cond.rows; ++c) put(row, first + c, cond.at(r, c));
    for (std::uint32_t key = 1, col = cond.rows; key < cond.num_keys; ++key) {
      const std::uint32_t base = columnOf(cond.keys[key]);
      const std::uint32_t dim = system.dim(cond.keys[key]);
      for (std::uint32_t c = 0; c < dim; ++c) put(row, base + c, cond.at(r, col + c));
      col += dim;
    }
  }
}

}  // namespace

// Adapts LocalMap to the optimizer's Problem interface.
class LocalProblem {
 public:
  explicit LocalProblem(LocalMap& map) : map_(map) {}
  Status linearize(linear::LinearSystem& system) { return map_.linearize(system); }
  Scalar cost() const { return map_.costAt(map_.poses_, map_.landmarks_); }
  Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
    setCandidate(delta);
    *cost = map_.costAt(map_.candidate_poses_, map_.candidate_landmarks_);
    return Status::kOk;
  }
  // The candidate's cost from its linearization, which an accepted step needs next anyway.
  Status linearizeCandidate(const Scalar* delta, linear::LinearSystem& system, Scalar* cost) {
    setCandidate(delta);
    return map_.linearizeAt(system, map_.candidate_poses_, map_.candidate_landmarks_, cost);
  }
  // A copy, not a swap of the two arrays: the candidate lives in the scratch, the estimate must not.
  void acceptCandidate() {
    for (std::uint32_t i = 0; i < map_.num_poses_; ++i) map_.poses_[i] = map_.candidate_poses_[i];
    for (std::uint32_t k = 0; k < map_.num_landmarks_; ++k) map_.landmarks_[k] = map_.candidate_landmarks_[k];
  }

 private:
  void setCandidate(const Scalar* delta) {
    for (std::uint32_t i = 0; i < map_.num_poses_; ++i) {  // window positions
      const Scalar* d = delta + map_.system_.offset(map_.pose_variable_[i]);
      map_.candidate_poses_[i] = map_.poses_[i].retract(Vec3(d[0], d[1], d[2]));
    }
    for (std::uint32_t k = 0; k < map_.num_landmarks_; ++k) {
      const Scalar* d = delta + map_.system_.offset(map_.landmark_variable_[k]);
      map_.candidate_landmarks_[k] = Point2(map_.landmarks_[k].x + d[0], map_.landmarks_[k].y + d[1]);
    }
  }
  LocalMap& map_;
};

// Persistent state: the estimate, the measurements as measured, the variable bookkeeping and the
// window's prior. Everything a solve needs besides lives in the scratch (layOutScratch).
Status LocalMap::layOutPersistent(Arena& arena, const Config& config) {
  const std::uint32_t nv = config.max_poses + config.max_landmarks;
  poses_ = arena.allocate<Pose2>(config.max_poses);
  landmarks_ = arena.allocate<Point2>(config.max_landmarks);
  landmark_ids_ = arena.allocate<LandmarkId>(config.max_landmarks);
  odometry_ = arena.allocate<factors::BetweenPose2>(config.max_poses);
  measurements_ = arena.allocate<Measurement>(config.max_measurements);
  pose_measurements_ = arena.allocate<std::uint32_t>(config.max_poses);
  last_seen_ = arena.allocate<PoseIndex>(config.max_landmarks);
  pose_variable_ = arena.allocate<std::uint32_t>(config.max_poses);
  landmark_variable_ = arena.allocate<std::uint32_t>(config.max_landmarks);
  variable_dims_ = arena.allocate<std::uint8_t>(nv);
  variable_item_ = arena.allocate<std::uint32_t>(nv);
  DDF_TRY(index_.init(arena, config.max_landmarks));
  if (config.sliding_window) DDF_TRY(prior_.init(arena, priorLandmarks(config)));
  if (!arena.counting() && arena.failed()) return Status::kOutOfMemory;
  return Status::kOk;
}

// One phase's working memory (optimize, condense or marginalize; the three share one layout).
// The solver workspace takes the rest of the region, at least the guaranteed bound.
Status LocalMap::layOutScratch(Arena& arena, const Config& config) {
  const std::uint32_t nv = config.max_poses + config.max_landmarks;
  candidate_poses_ = arena.allocate<Pose2>(config.max_poses);
  candidate_landmarks_ = arena.allocate<Point2>(config.max_landmarks);
  landmark_flags_ = arena.allocate<std::uint8_t>(nv);
  slot_by_id_ = arena.allocate<std::uint32_t>(config.max_landmarks);
  landmark_rank_ = arena.allocate<std::uint32_t>(config.max_landmarks);
  order_scratch_ = arena.allocate<linear::VarIndex>(nv);
  std::uint64_t scalars = 0;
  const linear::LinearSystemCapacity sys_cap = systemCapacity(config, &scalars);
  if (scalars > static_cast<std::size_t>(-1) / sizeof(Scalar)) return Status::kInvalidArgument;
  DDF_TRY(system_.init(arena, sys_cap));
  DDF_TRY(ordering_.init(arena, nv));
  DDF_TRY(minimum_degree_.init(arena, sys_cap));
  DDF_TRY(lm_workspace_.init(arena, totalDim(config)));
  if (config.sliding_window) {
    const std::uint32_t pl = priorLandmarks(config);
    marg_slots_ = arena.allocate<std::uint32_t>(pl);
    marg_local_ = arena.allocate<std::uint32_t>(config.max_landmarks);
    marg_dims_ = arena.allocate<std::uint8_t>(2 + static_cast<std::size_t>(pl));
    prior_keys_ = arena.allocate<linear::VarIndex>(1 + static_cast<std::size_t>(pl));
  }
  const std::uint64_t bound = config.solver_workspace_bytes != 0 ? config.solver_workspace_bytes : chainWorkspaceBound(config);
  if (bound > static_cast<std::size_t>(-1)) return Status::kInvalidArgument;
  linear::SparseQrCapacity qr_cap;
  qr_cap.max_variables = nv;
  qr_cap.max_factors = sys_cap.max_factors;
  qr_cap.workspace_bytes = static_cast<std::size_t>(bound);
  if (!arena.counting()) {
    // Whatever the region has beyond this layout goes to the workspace too (a Robot's scratch is
    // sized for its largest phase: the local solves may use all of it).
    linear::SparseQrCapacity arrays_only = qr_cap;
    arrays_only.workspace_bytes = 0;
    const std::size_t arrays = linear::SparseQr::requiredBytes(arrays_only) + 16;  // + the workspace's alignment
    if (arena.remaining() > arrays + qr_cap.workspace_bytes) qr_cap.workspace_bytes = arena.remaining() - arrays;
  }
  DDF_TRY(solver_.init(arena, qr_cap));
  if (!arena.counting() && arena.failed()) return Status::kOutOfMemory;
  return Status::kOk;
}

std::size_t LocalMap::persistentBytes(const Config& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  LocalMap probe;
  (void)probe.layOutPersistent(counter, config);
  return counter.failed() ? 0 : counter.used();
}

std::size_t LocalMap::scratchBytes(const Config& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  LocalMap probe;
  if (probe.layOutScratch(counter, config) != Status::kOk || counter.failed()) return 0;
  return counter.used();
}

std::size_t LocalMap::solverWorkspaceBound(const Config& config) {
  if (!validConfig(config)) return 0;
  const std::uint64_t bound = chainWorkspaceBound(config);
  return bound > static_cast<std::size_t>(-1) ? 0 : static_cast<std::size_t>(bound);
}

std::size_t LocalMap::requiredBytes(const Config& config) {
  const std::size_t persistent = persistentBytes(config);
  const std::size_t scratch = scratchBytes(config);
  if (persistent == 0 || scratch == 0 || scratch > static_cast<std::size_t>(-1) - persistent) return 0;
  return persistent + scratch;
}

Status LocalMap::init(const Config& config, void* buffer, std::size_t bytes, const AnchorSigmas& anchor) {
  initialized_ = false;
  if (buffer == nullptr || !validConfig(config)) return Status::kInvalidArgument;
  const std::size_t persistent = persistentBytes(config);
  if (bytes < persistent) return Status::kOutOfMemory;
  own_scratch_ = Scratch(static_cast<unsigned char*>(buffer) + persistent, bytes - persistent);
  return initAt(config, buffer, persistent, nullptr, anchor);
}

Status LocalMap::init(const Config& config, void* persistent, std::size_t persistent_bytes, Scratch* scratch,
                      const AnchorSigmas& anchor) {
  initialized_ = false;
  if (persistent == nullptr || scratch == nullptr || !scratch->valid() || !validConfig(config))
    return Status::kInvalidArgument;
  return initAt(config, persistent, persistent_bytes, scratch, anchor);
}

Status LocalMap::initAt(const Config& config, void* persistent, std::size_t persistent_bytes, Scratch* scratch,
                        const AnchorSigmas& anchor) {
  Mat3 sqrt_info;
  DDF_TRY(factors::sqrtInformationFromSigmas(Vec3(anchor.x, anchor.y, anchor.theta), &sqrt_info));
  external_scratch_ = scratch;
  if (this->scratch().bytes() < scratchBytes(config)) return Status::kOutOfMemory;
  Arena arena(persistent, persistent_bytes);
  DDF_TRY(layOutPersistent(arena, config));
  config_ = config;
  bytes_used_ = arena.used() + this->scratch().bytes();
  anchor_.measured = Pose2();
  anchor_.sqrt_information = sqrt_info;
  num_landmarks_ = 0;
  num_measurements_ = 0;
  num_variables_ = 0;
  poses_[0] = Pose2();
  pose_measurements_[0] = 0;
  pose_variable_[0] = num_variables_;
  variable_item_[num_variables_] = 0;
  variable_dims_[num_variables_++] = 3;
  num_poses_ = 1;
  first_pose_ = 0;
  prior_.clear();
  marginalized_cost_ = 0;
  condense_sequence_ = 0;
  initialized_ = true;
  return Status::kOk;
}

// A phase lays the scratch out afresh (another module may have used it since) and, when it ends,
// records its live peak: the layout besides the solver workspace, plus the workspace's live peak.
Status LocalMap::beginPhase() {
  Arena arena = scratch().begin();
  DDF_TRY(layOutScratch(arena, config_));
  phases_.begun(arena, solver_.workspaceCapacity(), scratch().epoch());
  return Status::kOk;
}

void LocalMap::endPhase() {
  phases_.ended(scratch(), solver_.workspaceHighWater());
}

// Poses in window order, then the landmarks (by id when `by_id`, else by slot): the ordering whose
// workspace chainWorkspaceBound() covers for every mission within the capacities.
Status LocalMap::setChainOrdering(bool landmarks_by_id) {
  for (std::uint32_t w = 0; w < num_poses_; ++w) order_scratch_[w] = pose_variable_[w];
  for (std::uint32_t k = 0; k < num_landmarks_; ++k)
    order_scratch_[num_poses_ + k] = landmark_variable_[landmarks_by_id ? slot_by_id_[k] : k];
  return ordering_.set(Span<const linear::VarIndex>(order_scratch_, num_variables_));
}

// Keeps the minimum-degree ordering in ordering_ if its factorization fits the workspace (counted
// from the structure), else falls back to the chain ordering, which always fits.
Status LocalMap::fitOrdering(bool damped, bool landmarks_by_id) {
  if (config_.bounded_ordering) return setChainOrdering(landmarks_by_id);
  std::size_t need = 0;
  const Status counted = solver_.countWorkspace(system_, ordering_, damped, &need);
  if (counted == Status::kOk && need <= solver_.workspaceCapacity()) return Status::kOk;
  if (counted != Status::kOk && counted != Status::kOutOfMemory) return counted;
  ++chain_fallbacks_;
  return setChainOrdering(landmarks_by_id);
}

Result<PoseIndex> LocalMap::addPose(const Pose2& odometry, const Mat3& information) {
  if (!initialized_) return Status::kNotInitialized;
  if (!isFinite(odometry.x()) || !isFinite(odometry.y()) || !isFinite(odometry.theta())) return Status::kNonFinite;
  Mat3 sqrt_info;
  const Status st = factors::sqrtInformation3(information, &sqrt_info);
  if (st != Status::kOk) return st;
  if (first_pose_ + num_poses_ == 0xFFFFFFFFu) return Status::kCapacityExceeded;  // PoseIndex would wrap
  if (num_poses_ == config_.max_poses) {
    if (!config_.sliding_window) return Status::kCapacityExceeded;
    const Status marg = marginalizeOldest();  // all or nothing
    if (marg != Status::kOk) return marg;
  }
  const std::uint32_t w = num_poses_;  // window position of the added pose
  const PoseIndex index = first_pose_ + w;
  odometry_[w - 1].measured = odometry;
  odometry_[w - 1].sqrt_information = sqrt_info;
  poses_[w] = poses_[w - 1].compose(odometry);
  pose_measurements_[w] = 0;
  pose_variable_[w] = num_variables_;
  variable_item_[num_variables_] = index;
  variable_dims_[num_variables_++] = 3;
  ++num_poses_;
  return index;
}

Status LocalMap::addBearingRange(PoseIndex pose, LandmarkId id, Scalar bearing, Scalar range,
                                 Scalar sigma_bearing, Scalar sigma_range) {
  if (!initialized_) return Status::kNotInitialized;
  factors::BearingRange factor;
  DDF_TRY(factors::BearingRange::make(bearing, range, sigma_bearing, sigma_range, &factor));
  if (!(range > 0)) return Status::kDegenerate;  // a zero range has no bearing
  if (pose < first_pose_ || pose - first_pose_ >= num_poses_) return Status::kNotFound;
  if (num_measurements_ == config_.max_measurements) return Status::kCapacityExceeded;
  std::uint32_t& of_pose = pose_measurements_[pose - first_pose_];
  if (config_.max_measurements_per_pose != 0 && of_pose == config_.max_measurements_per_pose)
    return Status::kCapacityExceeded;
  std::uint32_t slot = index_.find(id);
  if (slot == LandmarkIndex::kAbsent) {
    if (num_landmarks_ == config_.max_landmarks) {
      if (!config_.sliding_window || !config_.retire_landmarks || num_landmarks_ == 0) return Status::kCapacityExceeded;
      DDF_TRY(retireLandmark());  // all or nothing; nothing below can fail
    }
    slot = num_landmarks_;
    DDF_TRY(index_.insert(id, slot));
    landmark_ids_[slot] = id;
    last_seen_[slot] = pose;
    landmarks_[slot] = factor.landmarkFrom(poses_[pose - first_pose_]);
    landmark_variable_[slot] = num_variables_;
    variable_item_[num_variables_] = slot;
    variable_dims_[num_variables_++] = 2;
    ++num_landmarks_;
  }
  measurements_[num_measurements_++] = Measurement{pose, slot, factor};
  if (pose > last_seen_[slot]) last_seen_[slot] = pose;
  ++of_pose;
  return Status::kOk;
}

// Marginalizes the oldest pose (window position 0) into the prior. The factors that touch it (the
// anchor while it is pose 0, the odometry to the next pose, its bearing-range measurements and the
// current prior) are linearized at the current estimate into a small system over
//   variable 0: the oldest pose, 1: the next pose, 2 + j: the new prior's j-th landmark,
// and eliminated in that order without damping. The conditionals of variables 1.. are a square
// root of the Gaussian marginal on the rest (the same partial elimination as condense), which
// becomes the new prior, its linearization point frozen at the current estimate. Everything that
// can fail happens before the first write, so a failure leaves the map unchanged.
Status LocalMap::marginalizeOldest() {
  const PoseIndex oldest = first_pose_;
  DDF_ASSERT(num_poses_ >= 2);
  DDF_TRY(beginPhase());
  PhaseEnd phase_end{this};
  // 1. The new prior's landmarks: the current prior's, in order, then the new ones the oldest pose sees.
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) marg_local_[k] = kNoBlock;
  std::uint32_t nl = 0;
  if (prior_.active()) {
    for (std::uint32_t j = 0; j < prior_.numLandmarks(); ++j) {
      marg_local_[prior_.landmarkSlot(j)] = nl;
      marg_slots_[nl++] = prior_.landmarkSlot(j);
    }
  }
  for (std::uint32_t m = 0; m < num_measurements_; ++m) {
    const Measurement& meas = measurements_[m];
    if (meas.pose != oldest || marg_local_[meas.landmark] != kNoBlock) continue;
    if (nl == prior_.maxLandmarks()) return Status::kCapacityExceeded;
    marg_local_[meas.landmark] = nl;
    marg_slots_[nl++] = meas.landmark;
  }

  // 2. The small system, eliminated in natural order.
  marg_dims_[0] = 3;
  marg_dims_[1] = 3;
  for (std::uint32_t j = 0; j < nl; ++j) marg_dims_[2 + j] = 2;
  DDF_TRY(system_.setVariables(Span<const std::uint8_t>(marg_dims_, 2 + nl)));
  if (oldest == 0) DDF_TRY(nonlinear::addPriorPose2(system_, 0, anchor_, poses_[0]));
  DDF_TRY(nonlinear::addBetweenPose2(system_, 0, 1, odometry_[0], poses_[0], poses_[1]));
  for (std::uint32_t m = 0; m < num_measurements_; ++m) {
    const Measurement& meas = measurements_[m];
    if (meas.pose != oldest) continue;
    DDF_TRY(nonlinear::addBearingRange(system_, 0, 2 + marg_local_[meas.landmark], meas.factor, robust_, poses_[0],
                                       landmarks_[meas.landmark]));
  }
  if (prior_.active()) {
    DDF_ASSERT(prior_.pose() == oldest);
    prior_keys_[0] = 0;
    for (std::uint32_t j = 0; j < prior_.numLandmarks(); ++j) prior_keys_[1 + j] = 2 + j;  // its landmarks come first
    linear::FactorView f;
    DDF_TRY(system_.addFactor(Span<const linear::VarIndex>(prior_keys_, 1 + prior_.numLandmarks()), prior_.dim(), &f));
    prior_.linearize(poses_[0], landmarks_, f);
  }
  DDF_TRY(ordering_.setNatural(2 + nl));
  DDF_TRY(solver_.factorize(system_, ordering_, nullptr));

  // 3. Commit (nothing below can fail). The old prior is in system_ already, so it can be
  //    overwritten. Prior column of small-system variable v >= 1: its offset minus the oldest pose's 3.
  prior_.reset(oldest + 1, poses_[1], nl);
  for (std::uint32_t j = 0; j < nl; ++j) prior_.setLandmark(j, marg_slots_[j], landmarks_[marg_slots_[j]]);
  setPriorFromConditionals(1, 2 + nl);

  // Remove the pose: its variable (later ones renumber down, order kept), its window slot and
  // odometry (shift by one: O(window)), its measurements (compacted, order kept).
  const std::uint32_t v0 = pose_variable_[0];
  for (std::uint32_t v = v0 + 1; v < num_variables_; ++v) {
    variable_dims_[v - 1] = variable_dims_[v];
    variable_item_[v - 1] = variable_item_[v];
  }
  --num_variables_;
  for (std::uint32_t w = 1; w < num_poses_; ++w) {
    poses_[w - 1] = poses_[w];
    pose_measurements_[w - 1] = pose_measurements_[w];
    pose_variable_[w - 1] = pose_variable_[w] - (pose_variable_[w] > v0 ? 1 : 0);
  }
  for (std::uint32_t w = 1; w + 1 < num_poses_; ++w) odometry_[w - 1] = odometry_[w];
  for (std::uint32_t k = 0; k < num_landmarks_; ++k)
    if (landmark_variable_[k] > v0) --landmark_variable_[k];
  std::uint32_t kept = 0;
  for (std::uint32_t m = 0; m < num_measurements_; ++m)
    if (measurements_[m].pose != oldest) measurements_[kept++] = measurements_[m];
  num_measurements_ = kept;
  ++first_pose_;
  --num_poses_;
  return Status::kOk;
}

// The new prior from the factorized small system of a marginalization or a retirement: the
// conditionals of variables first .. end - 1 (the eliminated ones come before `first`, and the
// prior's column of a kept variable is its offset minus theirs); the rows set aside are the
// marginalized factors' cost at their optimum.
void LocalMap::setPriorFromConditionals(linear::VarIndex first, linear::VarIndex end) {
  const std::uint32_t shift = system_.offset(first);
  for (linear::VarIndex v = first; v < end; ++v) {
    copyConditional(
        solver_.conditional(v), system_, [this, shift](linear::VarIndex u) { return system_.offset(u) - shift; },
        [this](std::uint32_t row, std::uint32_t col, Scalar value) { prior_.mutableR(row, col) = value; },
        [this](std::uint32_t row, Scalar value) { prior_.mutableD(row) = value; });
  }
  marginalized_cost_ += Scalar(0.5) * solver_.residualSquaredNorm();
}

// Retires the landmark observed longest ago among those no measurement in the window references
// (ties: the lowest slot). Such a landmark's only factor is the prior, which is linear in its
// block (a plain difference from x0), so marginalizing it out of the prior is exact: the prior's
// columns are reordered with it first and re-triangularized (a small system eliminated in
// natural order), and the rows of the other variables are the new prior, at the same frozen
// linearization point. Everything that can fail happens before the first write.
Status LocalMap::retireLandmark() {
  DDF_TRY(beginPhase());
  PhaseEnd phase_end{this};
  std::uint32_t* referenced = landmark_rank_;  // scratch: per slot, 1 if a measurement uses it
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) referenced[k] = 0;
  for (std::uint32_t m = 0; m < num_measurements_; ++m) referenced[measurements_[m].landmark] = 1;
  std::uint32_t victim = kNoBlock;
  for (std::uint32_t k = 0; k < num_landmarks_; ++k)
    if (referenced[k] == 0 && (victim == kNoBlock || last_seen_[k] < last_seen_[victim])) victim = k;
  if (victim == kNoBlock) return Status::kCapacityExceeded;

  std::uint32_t in_prior = kNoBlock;
  if (prior_.active())
    for (std::uint32_t j = 0; j < prior_.numLandmarks(); ++j)
      if (prior_.landmarkSlot(j) == victim) in_prior = j;
  if (in_prior != kNoBlock) {
    // Small system: 0 the victim, 1 the prior's pose, 2.. its other landmarks in list order.
    const std::uint32_t nl = prior_.numLandmarks();
    marg_dims_[0] = 2;
    marg_dims_[1] = 3;
    for (std::uint32_t j = 0; j + 1 < nl; ++j) marg_dims_[2 + j] = 2;
    DDF_TRY(system_.setVariables(Span<const std::uint8_t>(marg_dims_, 1 + nl)));
    prior_keys_[0] = 1;
    for (std::uint32_t j = 0; j < nl; ++j)
      prior_keys_[1 + j] = j == in_prior ? 0 : 2 + (j < in_prior ? j : j - 1);
    linear::FactorView f;
    DDF_TRY(system_.addFactor(Span<const linear::VarIndex>(prior_keys_, 1 + nl), prior_.dim(), &f));
    for (std::uint32_t r = 0; r < prior_.dim(); ++r) {  // at x0 the prior is R (x (-) x0) - d
      for (std::uint32_t c = 0; c < prior_.dim(); ++c) f.at(r, c) = prior_.R(r, c);
      f.rhs(r) = prior_.d(r);
    }
    DDF_TRY(ordering_.setNatural(1 + nl));
    DDF_TRY(solver_.factorize(system_, ordering_, nullptr));
    // Commit. The old prior's landmarks and points, before reset() overwrites them.
    for (std::uint32_t j = 0, i = 0; j < nl; ++j) {
      if (j == in_prior) continue;
      marg_slots_[i] = prior_.landmarkSlot(j);
      candidate_landmarks_[i++] = prior_.landmarkLinearizationPoint(j);
    }
    prior_.reset(prior_.pose(), prior_.poseLinearizationPoint(), nl - 1);
    for (std::uint32_t i = 0; i + 1 < nl; ++i) prior_.setLandmark(i, marg_slots_[i], candidate_landmarks_[i]);
    setPriorFromConditionals(1, 1 + nl);
  }
  removeLandmarkSlot(victim);
  ++retired_landmarks_;
  return Status::kOk;
}

// Removes a landmark no measurement references: its variable (later ones renumber down, order
// kept) and its slot (the last slot moves into it).
void LocalMap::removeLandmarkSlot(std::uint32_t slot) {
  const std::uint32_t v0 = landmark_variable_[slot];
  for (std::uint32_t v = v0 + 1; v < num_variables_; ++v) {
    variable_dims_[v - 1] = variable_dims_[v];
    variable_item_[v - 1] = variable_item_[v];
  }
  --num_variables_;
  for (std::uint32_t w = 0; w < num_poses_; ++w)
    if (pose_variable_[w] > v0) --pose_variable_[w];
  for (std::uint32_t k = 0; k < num_landmarks_; ++k)
    if (landmark_variable_[k] > v0) --landmark_variable_[k];
  (void)index_.remove(landmark_ids_[slot]);
  const std::uint32_t last = num_landmarks_ - 1;
  if (slot != last) {
    landmarks_[slot] = landmarks_[last];
    landmark_ids_[slot] = landmark_ids_[last];
    landmark_variable_[slot] = landmark_variable_[last];
    last_seen_[slot] = last_seen_[last];
    variable_item_[landmark_variable_[slot]] = slot;
    (void)index_.update(landmark_ids_[slot], slot);
    for (std::uint32_t m = 0; m < num_measurements_; ++m)
      if (measurements_[m].landmark == last) measurements_[m].landmark = slot;
    if (prior_.active())
      for (std::uint32_t j = 0; j < prior_.numLandmarks(); ++j)
        if (prior_.landmarkSlot(j) == last) prior_.setLandmark(j, slot, prior_.landmarkLinearizationPoint(j));
  }
  --num_landmarks_;
}

Status LocalMap::linearizeAt(linear::LinearSystem& system, const Pose2* poses, const Point2* landmarks,
                             Scalar* cost) const {
  system.clearFactors();
  // Summed in costAt's order (anchor, odometry, measurements, prior), so the two agree exactly.
  if (cost != nullptr) *cost = 0;
  // The anchor holds the gauge until pose 0 is marginalized; then the prior does.
  if (first_pose_ == 0) DDF_TRY(nonlinear::addPriorPose2(system, pose_variable_[0], anchor_, poses[0], cost));
  for (std::uint32_t w = 1; w < num_poses_; ++w)
    DDF_TRY(nonlinear::addBetweenPose2(system, pose_variable_[w - 1], pose_variable_[w], odometry_[w - 1],
                                       poses[w - 1], poses[w], cost));
  for (std::uint32_t m = 0; m < num_measurements_; ++m) {
    const Measurement& meas = measurements_[m];
    const std::uint32_t w = meas.pose - first_pose_;
    DDF_TRY(nonlinear::addBearingRange(system, pose_variable_[w], landmark_variable_[meas.landmark], meas.factor,
                                       robust_, poses[w], landmarks[meas.landmark], cost));
  }
  if (prior_.active()) {
    DDF_ASSERT(prior_.pose() == first_pose_);
    prior_keys_[0] = pose_variable_[0];
    for (std::uint32_t j = 0; j < prior_.numLandmarks(); ++j) prior_keys_[1 + j] = landmark_variable_[prior_.landmarkSlot(j)];
    linear::FactorView f;
    DDF_TRY(system.addFactor(Span<const linear::VarIndex>(prior_keys_, 1 + prior_.numLandmarks()), prior_.dim(), &f));
    prior_.linearize(poses[0], landmarks, f);
    if (cost != nullptr) *cost += prior_.cost(poses[0], landmarks);
  }
  return Status::kOk;
}

Scalar LocalMap::costAt(const Pose2* poses, const Point2* landmarks) const {
  Scalar total = first_pose_ == 0 ? Scalar(0.5) * anchor_.evaluate(poses[0]).squaredNorm() : Scalar(0);
  for (std::uint32_t w = 1; w < num_poses_; ++w)
    total += Scalar(0.5) * odometry_[w - 1].evaluate(poses[w - 1], poses[w]).squaredNorm();
  for (std::uint32_t m = 0; m < num_measurements_; ++m) {
    const Measurement& meas = measurements_[m];
    // NaN for a landmark on a pose: the optimizer rejects such a step.
    total += nonlinear::bearingRangeCost(meas.factor, robust_, poses[meas.pose - first_pose_], landmarks[meas.landmark]);
  }
  if (prior_.active()) total += prior_.cost(poses[0], landmarks);
  return total;
}

Scalar LocalMap::cost() const { return initialized_ ? costAt(poses_, landmarks_) : Scalar(0); }

nonlinear::LmSummary LocalMap::optimize(const nonlinear::LmParams& params) {
  nonlinear::LmSummary summary;
  if (!initialized_) {
    summary.status = Status::kNotInitialized;
    return summary;
  }
  summary.status = beginPhase();
  if (summary.status != Status::kOk) return summary;
  PhaseEnd phase_end{this};
  summary.status = system_.setVariables(Span<const std::uint8_t>(variable_dims_, num_variables_));
  // The sparsity is fixed for the whole solve: order once, from a first linearization.
  if (summary.status == Status::kOk) summary.status = linearize(system_);
  if (summary.status == Status::kOk) summary.status = minimum_degree_.compute(system_, {}, &ordering_);
  if (summary.status == Status::kOk) summary.status = fitOrdering(/*damped=*/true, /*landmarks_by_id=*/false);
  if (summary.status != Status::kOk) return summary;
  LocalProblem problem(*this);
  return nonlinear::optimizeLm(problem, params, system_, ordering_, solver_, lm_workspace_, /*system_is_linearized=*/true);
}

Status LocalMap::condense(std::uint16_t robot_id, std::uint64_t timestamp, condensed::CondensedGraph* out) {
  if (!initialized_) return Status::kNotInitialized;
  if (out == nullptr) return Status::kInvalidArgument;
  if (num_landmarks_ == 0) return Status::kNotFound;
  if (num_landmarks_ > out->capacity()) return Status::kCapacityExceeded;
  DDF_TRY(beginPhase());
  PhaseEnd phase_end{this};
  DDF_TRY(system_.setVariables(Span<const std::uint8_t>(variable_dims_, num_variables_)));
  DDF_TRY(linearize(system_));
  // Landmark slots in increasing id order (insertion sort: runs once per condense, n is small).
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) {
    std::uint32_t pos = k;
    for (; pos > 0 && landmark_ids_[slot_by_id_[pos - 1]] > landmark_ids_[k]; --pos) slot_by_id_[pos] = slot_by_id_[pos - 1];
    slot_by_id_[pos] = k;
  }
  // Poses in minimum-degree order, then the landmarks by id: the landmark block of R is dense
  // anyway (the trajectory couples every landmark), and in id order the landmark conditionals
  // are the rows of the condensed R as they stand.
  for (std::uint32_t v = 0; v < num_variables_; ++v) landmark_flags_[v] = variable_dims_[v] == 2 ? 1 : 0;
  DDF_TRY(minimum_degree_.compute(system_, Span<const std::uint8_t>(landmark_flags_, num_variables_), &ordering_));
  for (std::uint32_t step = 0; step < num_poses_; ++step) order_scratch_[step] = ordering_.at(step);
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) order_scratch_[num_poses_ + k] = landmark_variable_[slot_by_id_[k]];
  DDF_TRY(ordering_.set(Span<const linear::VarIndex>(order_scratch_, num_variables_)));
  DDF_TRY(fitOrdering(/*damped=*/false, /*landmarks_by_id=*/true));
  DDF_TRY(solver_.factorize(system_, ordering_, nullptr));

  // Read R and d off the landmark conditionals. A separator key is a later landmark; its rank in
  // id order is its column block.
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) landmark_rank_[slot_by_id_[k]] = k;
  DDF_TRY(out->resize(num_landmarks_));
  const std::size_t packed = condensed::CondensedGraph::packedSize(num_landmarks_);
  for (std::size_t i = 0; i < packed; ++i) out->packedR()[i] = 0;
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) {
    const std::uint32_t slot = slot_by_id_[k];
    out->ids()[k] = landmark_ids_[slot];
    out->linearizationPoint()[2 * k] = landmarks_[slot].x;
    out->linearizationPoint()[2 * k + 1] = landmarks_[slot].y;
    copyConditional(
        solver_.conditional(landmark_variable_[slot]), system_,
        [this](linear::VarIndex v) { return 2 * landmark_rank_[variable_item_[v]]; },
        [out](std::uint32_t row, std::uint32_t col, Scalar value) { out->R(row, col) = value; },
        [out](std::uint32_t row, Scalar value) { out->d()[row] = value; });
  }
  out->robot_id = robot_id;
  out->sequence = ++condense_sequence_;
  out->timestamp = timestamp;
  return Status::kOk;
}

Status LocalMap::setPoseEstimate(PoseIndex index, const Pose2& pose) {
  if (!initialized_) return Status::kNotInitialized;
  if (index < first_pose_ || index - first_pose_ >= num_poses_) return Status::kNotFound;
  if (!isFinite(pose.x()) || !isFinite(pose.y()) || !isFinite(pose.theta())) return Status::kNonFinite;
  poses_[index - first_pose_] = pose;
  return Status::kOk;
}

Status LocalMap::setLandmarkEstimate(LandmarkId id, const Point2& point) {
  if (!initialized_) return Status::kNotInitialized;
  const std::uint32_t slot = index_.find(id);
  if (slot == LandmarkIndex::kAbsent) return Status::kNotFound;
  if (!isFinite(point.x) || !isFinite(point.y)) return Status::kNonFinite;
  landmarks_[slot] = point;
  return Status::kOk;
}

Result<Pose2> LocalMap::pose(PoseIndex index) const {
  if (!initialized_) return Status::kNotInitialized;
  if (index < first_pose_ || index - first_pose_ >= num_poses_) return Status::kNotFound;
  return poses_[index - first_pose_];
}

Result<Point2> LocalMap::landmark(LandmarkId id) const {
  if (!initialized_) return Status::kNotInitialized;
  const std::uint32_t slot = index_.find(id);
  if (slot == LandmarkIndex::kAbsent) return Status::kNotFound;
  return landmarks_[slot];
}

}  // namespace ddfsam::local
