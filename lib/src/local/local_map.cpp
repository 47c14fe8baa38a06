#include "ddfsam/local/local_map.hpp"

#include "ddfsam/factors/noise.hpp"
#include "ddfsam/nonlinear/factor_linearization.hpp"

namespace ddfsam::local {

using geometry::Point2;
using geometry::Pose2;

namespace {

linear::LinearSystemCapacity systemCapacity(const Config& c) {
  linear::LinearSystemCapacity cap;
  const std::uint32_t odometry = c.max_poses > 0 ? c.max_poses - 1 : 0;
  cap.max_variables = c.max_poses + c.max_landmarks;
  cap.max_factors = 1 + odometry + c.max_measurements;
  cap.max_keys = 1 + 2 * odometry + 2 * c.max_measurements;
  cap.max_scalars = 3 * 4 + static_cast<std::size_t>(odometry) * 3 * 7 + static_cast<std::size_t>(c.max_measurements) * 2 * 6;
  return cap;
}

std::uint32_t totalDim(const Config& c) { return 3 * c.max_poses + 2 * c.max_landmarks; }

}  // namespace

// Adapts LocalMap to the optimizer's Problem interface.
class LocalProblem {
 public:
  explicit LocalProblem(LocalMap& map) : map_(map) {}
  Status linearize(linear::LinearSystem& system) { return map_.linearize(system); }
  Scalar cost() const { return map_.costAt(map_.poses_, map_.landmarks_); }
  Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
    for (std::uint32_t i = 0; i < map_.num_poses_; ++i) {
      const Scalar* d = delta + map_.system_.offset(map_.pose_variable_[i]);
      map_.candidate_poses_[i] = map_.poses_[i].retract(Vec3(d[0], d[1], d[2]));
    }
    for (std::uint32_t k = 0; k < map_.num_landmarks_; ++k) {
      const Scalar* d = delta + map_.system_.offset(map_.landmark_variable_[k]);
      map_.candidate_landmarks_[k] = Point2(map_.landmarks_[k].x + d[0], map_.landmarks_[k].y + d[1]);
    }
    *cost = map_.costAt(map_.candidate_poses_, map_.candidate_landmarks_);
    return Status::kOk;
  }
  void acceptCandidate() {
    Pose2* p = map_.poses_;
    map_.poses_ = map_.candidate_poses_;
    map_.candidate_poses_ = p;
    Point2* l = map_.landmarks_;
    map_.landmarks_ = map_.candidate_landmarks_;
    map_.candidate_landmarks_ = l;
  }

 private:
  LocalMap& map_;
};

Status LocalMap::layOut(Arena& arena, const Config& config) {
  const std::uint32_t nv = config.max_poses + config.max_landmarks;
  poses_ = arena.allocate<Pose2>(config.max_poses);
  candidate_poses_ = arena.allocate<Pose2>(config.max_poses);
  landmarks_ = arena.allocate<Point2>(config.max_landmarks);
  candidate_landmarks_ = arena.allocate<Point2>(config.max_landmarks);
  landmark_ids_ = arena.allocate<LandmarkId>(config.max_landmarks);
  odometry_ = arena.allocate<factors::BetweenPose2>(config.max_poses);
  measurements_ = arena.allocate<Measurement>(config.max_measurements);
  pose_variable_ = arena.allocate<std::uint32_t>(config.max_poses);
  landmark_variable_ = arena.allocate<std::uint32_t>(config.max_landmarks);
  variable_dims_ = arena.allocate<std::uint8_t>(nv);
  landmark_flags_ = arena.allocate<std::uint8_t>(nv);
  variable_item_ = arena.allocate<std::uint32_t>(nv);
  slot_by_id_ = arena.allocate<std::uint32_t>(config.max_landmarks);
  landmark_rank_ = arena.allocate<std::uint32_t>(config.max_landmarks);
  order_scratch_ = arena.allocate<linear::VarIndex>(nv);
  const linear::LinearSystemCapacity sys_cap = systemCapacity(config);
  linear::SparseQrCapacity qr_cap;
  qr_cap.max_variables = nv;
  qr_cap.max_factors = sys_cap.max_factors;
  qr_cap.workspace_bytes = config.solver_workspace_bytes != 0
                               ? config.solver_workspace_bytes
                               : linear::SparseQr::denseWorkspaceBound(totalDim(config), 3);
  DDF_TRY(index_.init(arena, config.max_landmarks));
  DDF_TRY(system_.init(arena, sys_cap));
  DDF_TRY(ordering_.init(arena, nv));
  DDF_TRY(minimum_degree_.init(arena, nv));
  DDF_TRY(solver_.init(arena, qr_cap));
  DDF_TRY(lm_workspace_.init(arena, totalDim(config)));
  if (!arena.counting() && arena.failed()) return Status::kOutOfMemory;
  return Status::kOk;
}

std::size_t LocalMap::requiredBytes(const Config& config) {
  Arena counter;
  LocalMap probe;
  (void)probe.layOut(counter, config);
  return counter.used();
}

Status LocalMap::init(const Config& config, void* buffer, std::size_t bytes, const AnchorSigmas& anchor) {
  initialized_ = false;
  if (buffer == nullptr || config.max_poses == 0 || config.max_landmarks > 0xFFFEu) return Status::kInvalidArgument;
  Mat3 sqrt_info;
  DDF_TRY(factors::sqrtInformationFromSigmas(Vec3(anchor.x, anchor.y, anchor.theta), &sqrt_info));
  Arena arena(buffer, bytes);
  DDF_TRY(layOut(arena, config));
  config_ = config;
  bytes_used_ = arena.used();
  anchor_.measured = Pose2();
  anchor_.sqrt_information = sqrt_info;
  num_landmarks_ = 0;
  num_measurements_ = 0;
  num_variables_ = 0;
  poses_[0] = Pose2();
  pose_variable_[0] = num_variables_;
  variable_item_[num_variables_] = 0;
  variable_dims_[num_variables_++] = 3;
  num_poses_ = 1;
  condense_sequence_ = 0;
  initialized_ = true;
  return Status::kOk;
}

Result<PoseIndex> LocalMap::addPose(const Pose2& odometry, const Mat3& information) {
  if (!initialized_) return Status::kNotInitialized;
  if (!isFinite(odometry.x()) || !isFinite(odometry.y()) || !isFinite(odometry.theta())) return Status::kNonFinite;
  Mat3 sqrt_info;
  const Status st = factors::sqrtInformation3(information, &sqrt_info);
  if (st != Status::kOk) return st;
  if (num_poses_ == config_.max_poses) return Status::kCapacityExceeded;
  const PoseIndex index = num_poses_;
  odometry_[index - 1].measured = odometry;
  odometry_[index - 1].sqrt_information = sqrt_info;
  poses_[index] = poses_[index - 1].compose(odometry);
  pose_variable_[index] = num_variables_;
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
  if (pose >= num_poses_) return Status::kNotFound;
  if (num_measurements_ == config_.max_measurements) return Status::kCapacityExceeded;
  std::uint32_t slot = index_.find(id);
  if (slot == LandmarkIndex::kAbsent) {
    if (num_landmarks_ == config_.max_landmarks) return Status::kCapacityExceeded;
    slot = num_landmarks_;
    DDF_TRY(index_.insert(id, slot));
    landmark_ids_[slot] = id;
    landmarks_[slot] = factor.landmarkFrom(poses_[pose]);
    landmark_variable_[slot] = num_variables_;
    variable_item_[num_variables_] = slot;
    variable_dims_[num_variables_++] = 2;
    ++num_landmarks_;
  }
  measurements_[num_measurements_++] = Measurement{pose, slot, factor};
  return Status::kOk;
}

Status LocalMap::linearize(linear::LinearSystem& system) const {
  system.clearFactors();
  DDF_TRY(nonlinear::addPriorPose2(system, pose_variable_[0], anchor_, poses_[0]));
  for (PoseIndex p = 1; p < num_poses_; ++p)
    DDF_TRY(nonlinear::addBetweenPose2(system, pose_variable_[p - 1], pose_variable_[p], odometry_[p - 1],
                                       poses_[p - 1], poses_[p]));
  for (std::uint32_t m = 0; m < num_measurements_; ++m) {
    const Measurement& meas = measurements_[m];
    DDF_TRY(nonlinear::addBearingRange(system, pose_variable_[meas.pose], landmark_variable_[meas.landmark],
                                       meas.factor, robust_, poses_[meas.pose], landmarks_[meas.landmark]));
  }
  return Status::kOk;
}

Scalar LocalMap::costAt(const Pose2* poses, const Point2* landmarks) const {
  Scalar total = Scalar(0.5) * anchor_.evaluate(poses[0]).squaredNorm();
  for (PoseIndex p = 1; p < num_poses_; ++p)
    total += Scalar(0.5) * odometry_[p - 1].evaluate(poses[p - 1], poses[p]).squaredNorm();
  for (std::uint32_t m = 0; m < num_measurements_; ++m) {
    const Measurement& meas = measurements_[m];
    // NaN for a landmark on a pose: the optimizer rejects such a step.
    total += nonlinear::bearingRangeCost(meas.factor, robust_, poses[meas.pose], landmarks[meas.landmark]);
  }
  return total;
}

Scalar LocalMap::cost() const { return initialized_ ? costAt(poses_, landmarks_) : Scalar(0); }

nonlinear::LmSummary LocalMap::optimize(const nonlinear::LmParams& params) {
  nonlinear::LmSummary summary;
  if (!initialized_) {
    summary.status = Status::kNotInitialized;
    return summary;
  }
  summary.status = system_.setVariables(Span<const std::uint8_t>(variable_dims_, num_variables_));
  // The sparsity is fixed for the whole solve: order once, from a first linearization.
  if (summary.status == Status::kOk) summary.status = linearize(system_);
  if (summary.status == Status::kOk) summary.status = minimum_degree_.compute(system_, {}, &ordering_);
  if (summary.status != Status::kOk) return summary;
  LocalProblem problem(*this);
  return nonlinear::optimizeLm(problem, params, system_, ordering_, solver_, lm_workspace_, /*system_is_linearized=*/true);
}

Status LocalMap::condense(std::uint16_t robot_id, std::uint64_t timestamp, condensed::CondensedGraph* out) {
  if (!initialized_) return Status::kNotInitialized;
  if (out == nullptr) return Status::kInvalidArgument;
  if (num_landmarks_ == 0) return Status::kNotFound;
  if (num_landmarks_ > out->capacity()) return Status::kCapacityExceeded;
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
    const linear::ConditionalView cond = solver_.conditional(landmark_variable_[slot]);
    for (std::uint32_t r = 0; r < 2; ++r) {
      const std::uint32_t row = 2 * k + r;
      out->d()[row] = cond.rhs(r);
      for (std::uint32_t c = r; c < 2; ++c) out->R(row, 2 * k + c) = cond.at(r, c);
      for (std::uint32_t key = 1, col = 2; key < cond.num_keys; ++key, col += 2) {
        const std::uint32_t rank = landmark_rank_[variable_item_[cond.keys[key]]];
        out->R(row, 2 * rank) = cond.at(r, col);
        out->R(row, 2 * rank + 1) = cond.at(r, col + 1);
      }
    }
  }
  out->robot_id = robot_id;
  out->sequence = ++condense_sequence_;
  out->timestamp = timestamp;
  return Status::kOk;
}

Status LocalMap::setPoseEstimate(PoseIndex index, const Pose2& pose) {
  if (!initialized_) return Status::kNotInitialized;
  if (index >= num_poses_) return Status::kNotFound;
  if (!isFinite(pose.x()) || !isFinite(pose.y()) || !isFinite(pose.theta())) return Status::kNonFinite;
  poses_[index] = pose;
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
  if (index >= num_poses_) return Status::kNotFound;
  return poses_[index];
}

Result<Point2> LocalMap::landmark(LandmarkId id) const {
  if (!initialized_) return Status::kNotInitialized;
  const std::uint32_t slot = index_.find(id);
  if (slot == LandmarkIndex::kAbsent) return Status::kNotFound;
  return landmarks_[slot];
}

}  // namespace ddfsam::local
