// LocalMap: one robot's SAM in its own frame (module 1 of the method). Pose 0 sits at the origin,
// held there by a prior; odometry adds poses; bearing-range measurements add landmarks by global
// id, each initialized from its first observation; optimize() runs Levenberg-Marquardt with the
// sparse Householder solver. All memory comes from the caller: one buffer (requiredBytes(config)),
// or a persistent region (persistentBytes) plus a Scratch shared with other modules whose work
// never overlaps (at least scratchBytes): optimize(), condense() and the window's
// marginalization lay their working memory out there afresh each time (docs/memory.md).
// A call that fails returns its Status and leaves the map exactly as it was.
//
// Window modes (Config::sliding_window): in batch mode (default) the map holds every pose of the
// mission and a full map refuses new poses (kCapacityExceeded). With a sliding window a full map
// marginalizes its oldest pose into a dense prior (MarginalPrior) on the next pose and the
// landmarks, then accepts the new pose. Pose indices stay global (the k-th pose ever added is
// pose k); the map holds poses firstPose() .. firstPose() + numPoses() - 1, and a marginalized
// pose is kNotFound everywhere.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/config.hpp"
#include "ddfsam/core/matrix.hpp"
#include "ddfsam/core/result.hpp"
#include "ddfsam/core/scratch.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/factors/bearing_range.hpp"
#include "ddfsam/factors/pose_factors.hpp"
#include "ddfsam/factors/robust.hpp"
#include "ddfsam/geometry/pose2.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/linear/ordering.hpp"
#include "ddfsam/linear/sparse_qr.hpp"
#include "ddfsam/local/landmark_index.hpp"
#include "ddfsam/local/marginal_prior.hpp"
#include "ddfsam/nonlinear/levenberg_marquardt.hpp"

namespace ddfsam::local {

using PoseIndex = std::uint32_t;

/// Standard deviations of the prior that anchors pose 0 at the origin (the gauge).
struct AnchorSigmas {
  Scalar x = Scalar(1e-3);
  Scalar y = Scalar(1e-3);
  Scalar theta = Scalar(1e-3);
};

class LocalMap {
 public:
  /// Bytes init() needs for `config`: persistentBytes() + scratchBytes() (exact: the same layout
  /// code runs in counting mode). Enough for every mission within the capacities (no solve can
  /// run out of memory); 0 for a configuration init() would refuse.
  static std::size_t requiredBytes(const Config& config);
  /// The state kept between calls: estimate, measurements as measured, the window's prior.
  static std::size_t persistentBytes(const Config& config);
  /// The working memory of one solve (linear system, ordering, solver workspace, LM vectors).
  static std::size_t scratchBytes(const Config& config);
  /// The solver workspace within scratchBytes() when Config::solver_workspace_bytes is 0: what the
  /// fallback ordering needs at most for any mission within the capacities (docs/memory.md).
  static std::size_t solverWorkspaceBound(const Config& config);

  /// Lays the map out in [buffer, buffer + bytes) (persistent state first, its own scratch after)
  /// and creates pose 0 at the origin. kOutOfMemory if bytes < requiredBytes(config).
  Status init(const Config& config, void* buffer, std::size_t bytes, const AnchorSigmas& anchor = {});
  /// The same with the persistent state in [persistent, persistent + persistent_bytes) and the
  /// working memory in `scratch` (which must outlive the map and hold scratchBytes(config)).
  Status init(const Config& config, void* persistent, std::size_t persistent_bytes, Scratch* scratch,
              const AnchorSigmas& anchor = {});

  /// Adds the next pose, `odometry` (previous^-1 * new, measured) after the last one, with a full
  /// 3x3 information matrix. The new pose is initialized by dead reckoning from the current
  /// estimate of the last pose. Returns the new pose's index. On a full map: kCapacityExceeded in
  /// batch mode; with a sliding window the oldest pose is marginalized first (which can fail with
  /// kCapacityExceeded if the prior would cover more than max_prior_landmarks landmarks, or
  /// kSingular / kDegenerate from the elimination; the map is then unchanged).
  Result<PoseIndex> addPose(const geometry::Pose2& odometry, const Mat3& information);

  /// Adds a bearing (radians, in the pose's frame) and range (metres, > 0) from pose `pose` to
  /// landmark `id`. A landmark seen for the first time is initialized from this observation; on a
  /// full map a sliding window first retires an unobserved landmark (Config::retire_landmarks;
  /// the last landmark slot then moves into the retired one's), else kCapacityExceeded.
  /// kNotFound for a pose the map does not hold (never added, or marginalized).
  Status addBearingRange(PoseIndex pose, LandmarkId id, Scalar bearing, Scalar range,
                         Scalar sigma_bearing, Scalar sigma_range);

  /// Overrides the current estimate of a pose or landmark (an initial guess from elsewhere, or a
  /// test's perturbation). kNotFound for an unknown index or id, kNonFinite for NaN/Inf.
  Status setPoseEstimate(PoseIndex index, const geometry::Pose2& pose);
  Status setLandmarkEstimate(LandmarkId id, const geometry::Point2& point);

  /// The robust kernel applied to every bearing-range measurement (default: none). Odometry and
  /// the anchor stay Gaussian.
  void setRobustKernel(const factors::RobustKernel& kernel) { robust_ = kernel; }
  const factors::RobustKernel& robustKernel() const { return robust_; }

  /// Optimizes all poses and landmarks from the current estimate.
  nonlinear::LmSummary optimize(const nonlinear::LmParams& params = {});

  /// Condenses the map into `out` (module 2 of the method): re-linearizes at the current estimate
  /// and eliminates every pose, landmarks last, leaving the exact Gaussian marginal on the
  /// landmarks in square-root form, in increasing id order, at the current landmark estimates.
  /// The sequence number increases with every successful call. kCapacityExceeded if `out` holds
  /// fewer landmarks than the map, kSingular if some landmark is not determined by the data
  /// (e.g. seen from a single pose with too little information), kNotFound with no landmarks.
  /// With a sliding window the marginal prior is part of the system, so the result carries the
  /// information of the whole mission (marginalized poses at their frozen linearization).
  Status condense(std::uint16_t robot_id, std::uint64_t timestamp, condensed::CondensedGraph* out);

  /// Poses the map holds (<= max_poses); the oldest is firstPose() (0 until one is marginalized).
  std::uint32_t numPoses() const { return num_poses_; }
  PoseIndex firstPose() const { return first_pose_; }
  /// Index the next addPose() returns: poses ever added, pose 0 included.
  PoseIndex nextPoseIndex() const { return first_pose_ + num_poses_; }
  std::uint32_t numLandmarks() const { return num_landmarks_; }
  std::uint32_t numMeasurements() const { return num_measurements_; }
  Result<geometry::Pose2> pose(PoseIndex index) const;
  Result<geometry::Point2> landmark(LandmarkId id) const;
  bool hasLandmark(LandmarkId id) const { return index_.find(id) != LandmarkIndex::kAbsent; }
  /// Global id of the k-th landmark (in order of first observation), k < numLandmarks().
  LandmarkId landmarkIdAt(std::uint32_t k) const { return landmark_ids_[k]; }

  /// 1/2 sum of squared whitened residuals at the current estimate (kDegenerate geometry gives NaN),
  /// the marginal prior's 1/2 ||R (x (-) x0) - d||^2 included.
  Scalar cost() const;
  /// Sliding window: the constant the marginalizations set aside (the marginalized factors' cost
  /// at their optimum given the rest, at the frozen linearization points); cost() +
  /// marginalizedCost() approximates the whole mission's cost. 0 in batch mode.
  Scalar marginalizedCost() const { return marginalized_cost_; }
  /// The dense prior left by the marginalized poses (inactive until the first marginalization).
  const MarginalPrior& marginalPrior() const { return prior_; }

  /// Bytes of the caller memory in use (persistent and scratch), and the solver workspace's live
  /// high-water mark over every solve so far.
  std::size_t bytesUsed() const { return bytes_used_; }
  std::size_t solverWorkspaceHighWater() const { return phases_.workspaceHighWater(); }
  /// The largest live scratch use of any solve so far (layout plus the workspace's live peak).
  std::size_t scratchHighWater() const { return phases_.scratchHighWater(); }
  /// Solves whose minimum-degree ordering did not fit the workspace and ran on the chain ordering.
  std::uint32_t chainFallbacks() const { return chain_fallbacks_; }
  /// Landmarks retired so far (Config::retire_landmarks) to make room for new ones.
  std::uint32_t retiredLandmarks() const { return retired_landmarks_; }

 private:
  friend class LocalProblem;
  struct Measurement {
    PoseIndex pose;  // global index
    std::uint32_t landmark;  // local slot
    factors::BearingRange factor;
  };
  struct PhaseEnd {  // ends a phase on every return path
    LocalMap* map;
    ~PhaseEnd() { map->endPhase(); }
  };
  Status layOutPersistent(Arena& arena, const Config& config);
  Status layOutScratch(Arena& arena, const Config& config);
  Status initAt(const Config& config, void* persistent, std::size_t persistent_bytes, Scratch* scratch,
                const AnchorSigmas& anchor);
  Scratch& scratch() { return external_scratch_ != nullptr ? *external_scratch_ : own_scratch_; }
  const Scratch& scratch() const { return external_scratch_ != nullptr ? *external_scratch_ : own_scratch_; }
  Status beginPhase();
  void endPhase();
  Status setChainOrdering(bool landmarks_by_id);
  Status fitOrdering(bool damped, bool landmarks_by_id);
  Status linearize(linear::LinearSystem& system) const { return linearizeAt(system, poses_, landmarks_, nullptr); }
  /// Linearizes at the given estimate; with `cost`, also its cost, summed as costAt() sums it.
  Status linearizeAt(linear::LinearSystem& system, const geometry::Pose2* poses, const geometry::Point2* landmarks,
                     Scalar* cost) const;
  Status marginalizeOldest();
  Status retireLandmark();
  void setPriorFromConditionals(linear::VarIndex first, linear::VarIndex end);
  void removeLandmarkSlot(std::uint32_t slot);
  Scalar costAt(const geometry::Pose2* poses, const geometry::Point2* landmarks) const;

  Config config_;
  Scratch own_scratch_;                  // the single-buffer init's
  Scratch* external_scratch_ = nullptr;  // a shared one (Robot)
  PhaseMeter phases_;
  std::uint32_t chain_fallbacks_ = 0;
  std::uint32_t retired_landmarks_ = 0;
  // --- Persistent (layOutPersistent).
  geometry::Pose2* poses_ = nullptr;            // poses_[w]: pose firstPose() + w
  std::uint32_t* pose_measurements_ = nullptr;  // per window position: its measurements
  geometry::Point2* landmarks_ = nullptr;
  LandmarkId* landmark_ids_ = nullptr;
  PoseIndex* last_seen_ = nullptr;              // per landmark slot: the last pose that observed it
  factors::PriorPose2 anchor_;
  factors::RobustKernel robust_;
  factors::BetweenPose2* odometry_ = nullptr;  // odometry_[w] links poses_[w] to poses_[w + 1]
  Measurement* measurements_ = nullptr;        // as measured; linearized into the scratch
  // Variable v of the linear system: poses and landmarks in order of creation (a marginalized
  // pose's or a retired landmark's variable is removed and the later ones renumbered down).
  std::uint32_t* pose_variable_ = nullptr;
  std::uint32_t* landmark_variable_ = nullptr;
  std::uint8_t* variable_dims_ = nullptr;
  std::uint32_t* variable_item_ = nullptr;  // per variable: its pose index or landmark slot
  std::uint32_t condense_sequence_ = 0;
  MarginalPrior prior_;                      // sliding window only
  Scalar marginalized_cost_ = 0;
  PoseIndex first_pose_ = 0;
  std::uint32_t num_variables_ = 0;
  LandmarkIndex index_;
  std::uint32_t num_poses_ = 0;
  std::uint32_t num_landmarks_ = 0;
  std::uint32_t num_measurements_ = 0;
  // --- Scratch (layOutScratch: valid during a phase only).
  geometry::Pose2* candidate_poses_ = nullptr;
  geometry::Point2* candidate_landmarks_ = nullptr;
  std::uint8_t* landmark_flags_ = nullptr;     // per variable: 1 for landmarks (condense)
  std::uint32_t* slot_by_id_ = nullptr;        // landmark slots in increasing id order
  std::uint32_t* landmark_rank_ = nullptr;     // landmark slot -> its rank in id order
  linear::VarIndex* order_scratch_ = nullptr;  // condense's ordering, the chain ordering
  std::uint32_t* marg_slots_ = nullptr;        // the next prior's landmark slots (max_prior_landmarks)
  std::uint32_t* marg_local_ = nullptr;        // landmark slot -> its block in the next prior
  std::uint8_t* marg_dims_ = nullptr;          // variable dims of the marginalization system
  linear::VarIndex* prior_keys_ = nullptr;     // keys of the prior factor
  linear::LinearSystem system_;
  linear::Ordering ordering_;
  linear::MinimumDegree minimum_degree_;
  linear::SparseQr solver_;
  nonlinear::LmWorkspace lm_workspace_;
  std::size_t bytes_used_ = 0;
  bool initialized_ = false;
};

}  // namespace ddfsam::local
