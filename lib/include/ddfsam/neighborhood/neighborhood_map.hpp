// NeighborhoodMap: one robot's fusion of the condensed graphs it holds into a map of its
// neighbourhood, in its own frame (module 4 of the method), as a constrained factor graph:
//   - one variable l_j per global landmark (neighbourhood frame),
//   - one SE(2) frame F_i per contributing robot; the own robot's frame is the identity (gauge),
//   - local copies l^i_j on which each condensed graph acts unchanged, in its robot's frame,
//   - a hard constraint per copy: F_i^-1 (x) l_j - l^i_j = 0 (factors/frame_constraint.hpp).
// solve() initializes the frames by rigid alignment on shared landmarks (robot by robot, in order
// of overlap; or from guesses the caller supplies), then runs constrained Levenberg-Marquardt
// (docs/neighborhood.md explains the elimination and the merit function). All memory
// comes from the caller's buffer (requiredBytes(config)); nothing is allocated afterwards.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/config.hpp"
#include "ddfsam/core/matrix.hpp"
#include "ddfsam/core/result.hpp"
#include "ddfsam/core/scratch.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/geometry/pose2.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/linear/ordering.hpp"
#include "ddfsam/linear/sparse_qr.hpp"
#include "ddfsam/nonlinear/levenberg_marquardt.hpp"

namespace ddfsam::neighborhood {

struct NeighborhoodConfig {
  /// The robot whose map this is: its graph fixes the gauge (its frame is the identity).
  std::uint16_t self_robot_id = 0;
  /// K: condensed graphs held at once (the own one included).
  std::uint32_t max_graphs = 8;
  /// Landmarks one condensed graph may carry (the senders' Config::max_landmarks).
  std::uint32_t max_graph_landmarks = 64;
  /// Distinct landmarks of the whole neighbourhood; 0 means max_graphs * max_graph_landmarks.
  std::uint32_t max_landmarks = 0;
  /// Sparse solver workspace; 0 selects the bound of docs/memory.md: enough for any K graphs within
  /// these capacities (a solve whose minimum-degree ordering would need more falls back to an
  /// ordering the bound covers by construction). A smaller figure gives up that guarantee.
  std::size_t solver_workspace_bytes = 0;
  /// Always eliminate in the fallback ordering (private blocks, frames, shared landmarks), whose
  /// memory the default bound covers, instead of minimum degree (tests of the bound; ports that
  /// want every solve's memory fixed).
  bool bounded_ordering = false;
};

struct NeighborhoodParams {
  /// Iteration limit, lambda schedule and cost tolerances of the trust region.
  nonlinear::LmParams lm;
  /// Converged only when every constraint holds to this (metres, largest component).
  Scalar constraint_tolerance = Scalar(1e-10);
  /// A frame is initialized (and the robot fused) only with at least this many landmarks shared
  /// with robots already in the neighbourhood frame; 2 is the least that fixes an SE(2) frame.
  std::uint32_t min_shared_landmarks = 2;
  /// Use the guesses of setFrameGuess() instead of the alignment where they exist.
  bool use_frame_guesses = true;
  /// Second-order correction of every step: after the linear subproblem (which keeps the
  /// linearized constraints exactly), each copy is moved onto its nonlinear constraint surface
  /// before the merit function judges the step. Without it the l1 merit can refuse or shorten good
  /// steps (the Maratos effect) and converge slowly from a poor start.
  bool second_order_correction = true;
};

/// How a robot's frame was determined in the last solve().
enum class FrameState : std::uint8_t {
  kGauge = 0,      ///< The own robot: identity by definition.
  kAligned,        ///< Initialized by rigid alignment on shared landmarks, then optimized.
  kGuessed,        ///< Initialized from setFrameGuess(), then optimized.
  kUnanchored,     ///< Too few landmarks shared with the rest: left out of the map.
};

struct FrameInfo {
  std::uint16_t robot_id = 0;
  FrameState state = FrameState::kUnanchored;
  /// kOk when fused; kDegenerate when unanchored (too few or coincident shared landmarks).
  Status status = Status::kOk;
  /// Pose of the robot's map origin in the neighbourhood frame (valid unless unanchored).
  geometry::Pose2 frame;
  /// Landmarks it shared with the neighbourhood when its frame was initialized (unanchored: when
  /// the initialization gave up on it).
  std::uint32_t shared_landmarks = 0;
};

struct NeighborhoodSummary {
  Status status = Status::kNotInitialized;
  nonlinear::LmTermination termination = nonlinear::LmTermination::kNone;
  std::uint32_t iterations = 0;      ///< Accepted steps.
  std::uint32_t linear_solves = 0;   ///< Factorizations, rejected steps included.
  std::uint32_t rejected_steps = 0;
  Scalar initial_cost = 0;           ///< 1/2 sum of the graphs' squared residuals, at the start.
  Scalar final_cost = 0;             ///< ... at the end.
  Scalar max_constraint_violation = 0;  ///< Largest |c| component at the end (metres).
  Scalar penalty = 0;                ///< mu of the merit function cost + mu ||c||_1 at the end.
  std::uint32_t graphs_fused = 0;    ///< Graphs in the map (the own one included).
  std::uint32_t graphs_unanchored = 0;
};

class NeighborhoodMap {
 public:
  /// persistentBytes() + scratchBytes(): one buffer for a map with its own scratch. 0 for a
  /// configuration init() would refuse.
  static std::size_t requiredBytes(const NeighborhoodConfig& config);
  /// What a solve leaves for later (graphs, frames, the map) and what it works in (linear system,
  /// ordering, solver workspace, LM vectors; also a covariance query's).
  static std::size_t persistentBytes(const NeighborhoodConfig& config);
  static std::size_t scratchBytes(const NeighborhoodConfig& config);
  /// The solver workspace within scratchBytes() when solver_workspace_bytes is 0.
  static std::uint64_t fallbackWorkspaceBound(const NeighborhoodConfig& config);
  Status init(const NeighborhoodConfig& config, void* buffer, std::size_t bytes);
  /// Persistent state in [persistent, + persistent_bytes), working memory in `scratch` (shared
  /// with modules whose work never overlaps a solve; it must hold scratchBytes(config)). A
  /// covariance query after another module used the scratch refactorizes at the solution.
  Status init(const NeighborhoodConfig& config, void* persistent, std::size_t persistent_bytes, Scratch* scratch);

  /// Forgets every graph, guess and result (capacities stay).
  void clear();
  /// Copies `graph` in as robot graph.robot_id's contribution. kAlreadyExists if that robot has
  /// one already (replaceGraph() updates it), kCapacityExceeded beyond max_graphs graphs or
  /// max_graph_landmarks landmarks, kInvalidArgument for a graph without landmarks or with ids
  /// not strictly increasing, kNonFinite for NaN/Inf. Nothing changes on failure.
  Status addGraph(const condensed::CondensedGraph& graph);
  /// Replaces robot graph.robot_id's graph (adds it if absent); same statuses as addGraph().
  Status replaceGraph(const condensed::CondensedGraph& graph);
  /// An initial guess of robot `robot_id`'s frame (its graph must have been added), used by
  /// solve() instead of the alignment. kNotFound for an unknown robot, kInvalidArgument for the
  /// own robot (its frame is the gauge), kNonFinite for NaN/Inf.
  Status setFrameGuess(std::uint16_t robot_id, const geometry::Pose2& frame);

  /// Builds and solves the constrained problem from the graphs held. kNotFound if the own graph
  /// is missing; kNotConverged / kDiverged / kSingular / kOutOfMemory from the solver. Robots
  /// left unanchored do not fail the solve: see frame(i).
  Status solve(const NeighborhoodParams& params = {});
  const NeighborhoodSummary& summary() const { return summary_; }

  /// Graphs held, in the order they were added.
  std::uint32_t numGraphs() const { return num_graphs_; }
  const condensed::CondensedGraph& graph(std::uint32_t index) const { return graphs_[index]; }
  FrameInfo frame(std::uint32_t index) const;
  /// The frame of robot `robot_id` after solve(): kNotFound if unknown, kDegenerate if unanchored.
  Result<geometry::Pose2> frameOf(std::uint16_t robot_id) const;

  /// Landmarks of the map after solve() (those of fused graphs), in increasing id order.
  std::uint32_t numLandmarks() const { return num_landmarks_; }
  LandmarkId landmarkId(std::uint32_t k) const { return landmark_ids_[k]; }
  geometry::Point2 landmarkAt(std::uint32_t k) const { return landmarks_[k]; }
  /// kNotFound if the landmark is not in the map.
  Result<geometry::Point2> landmark(LandmarkId id) const;
  /// Marginal covariance of landmark `id` in the neighbourhood frame (2x2, m^2), from the
  /// factorization at the solution. kNotFound if absent, kNotInitialized before a successful
  /// solve(), kSingular if the information is not positive definite.
  Status landmarkCovariance(LandmarkId id, Mat2* covariance);

  /// Bytes of the caller buffer in use, and the solver workspace's high-water mark.
  std::size_t bytesUsed() const { return bytes_used_; }
  std::size_t solverWorkspaceHighWater() const { return phases_.workspaceHighWater(); }
  /// The largest live scratch use of any solve or covariance query so far.
  std::size_t scratchHighWater() const { return phases_.scratchHighWater(); }
  /// Solves whose minimum-degree ordering did not fit the workspace and ran on the fallback one.
  std::uint32_t orderingFallbacks() const { return fallbacks_; }

 private:
  // Per copy (landmark k of graph g): its constraint linearization, kept for the hard conditional
  // copy step = c + J_frame step_frame + J_landmark step_landmark.
  struct CopyLinearization {
    Vec2 c;
    Mat23 J_frame;
    Mat2 J_landmark;
  };
  struct PhaseEnd {  // ends a phase on every return path
    NeighborhoodMap* map;
    ~PhaseEnd() { map->endPhase(); }
  };
  Status layOutPersistent(Arena& arena, const NeighborhoodConfig& config);
  Status layOutScratch(Arena& arena, const NeighborhoodConfig& config);
  Status initAt(const NeighborhoodConfig& config, void* persistent, std::size_t persistent_bytes, Scratch* scratch);
  Scratch& scratch() { return external_scratch_ != nullptr ? *external_scratch_ : own_scratch_; }
  Status beginPhase();
  void endPhase();
  Status fitOrdering();
  Status checkGraph(const condensed::CondensedGraph& graph) const;
  int findGraph(std::uint16_t robot_id) const;
  // frame_initialization.cpp
  Status buildLandmarkTable();
  Status initializeFrames(const NeighborhoodParams& params);
  // constrained_solver.cpp
  Status buildVariables();
  Status linearize();
  Scalar graphCost(std::uint32_t g, const geometry::Point2* copies) const;
  Scalar costAndViolation(bool candidate, Scalar* l1_violation, Scalar* max_violation) const;
  Scalar penaltyLowerBound() const;
  void computeCandidate(const Scalar* delta, bool second_order_correction);
  void acceptCandidate();
  Status optimize(const NeighborhoodParams& params);

  NeighborhoodConfig config_;
  Scratch own_scratch_;                  // the single-buffer init's
  Scratch* external_scratch_ = nullptr;  // a shared one (Robot)
  PhaseMeter phases_;
  std::uint32_t fallbacks_ = 0;
  std::uint32_t num_frame_variables_ = 0;   // variables [0, this) are frames,
  std::uint32_t first_shared_variable_ = 0;  // [frames, this) private blocks, the rest shared
  linear::VarIndex* order_scratch_ = nullptr;
  std::uint32_t max_landmarks_ = 0;
  condensed::CondensedGraph* graphs_ = nullptr;     // max_graphs
  std::uint32_t num_graphs_ = 0;
  FrameInfo* frames_ = nullptr;                     // per graph
  geometry::Pose2* candidate_frames_ = nullptr;
  geometry::Pose2* guesses_ = nullptr;
  std::uint8_t* has_guess_ = nullptr;
  std::int32_t* frame_variable_ = nullptr;          // per graph: its variable, or -1
  std::uint32_t* merge_cursor_ = nullptr;           // per graph: scratch of buildLandmarkTable()
  std::uint8_t* decided_ = nullptr;                 // per graph: scratch of initializeFrames()
  // Per copy, at [g * max_graph_landmarks + k].
  geometry::Point2* copies_ = nullptr;
  geometry::Point2* candidate_copies_ = nullptr;
  std::uint32_t* copy_landmark_ = nullptr;          // index into the landmark table
  CopyLinearization* copy_lin_ = nullptr;
  // The landmark table: every id of the graphs held, sorted; the map is its fused part.
  LandmarkId* table_ids_ = nullptr;
  std::uint32_t table_size_ = 0;
  geometry::Point2* table_points_ = nullptr;
  geometry::Point2* candidate_points_ = nullptr;
  std::uint8_t* table_state_ = nullptr;             // 0 unknown, 1 initialized
  std::int32_t* landmark_variable_ = nullptr;       // per table entry: its variable, or -1
  std::uint8_t* landmark_slot_ = nullptr;           // ... its place in that variable (private blocks)
  std::uint32_t* landmark_offset_ = nullptr;        // ... its first unknown in the step vector
  std::uint16_t* fused_count_ = nullptr;            // ... how many fused graphs hold it
  // Results (the fused landmarks, in id order).
  LandmarkId* landmark_ids_ = nullptr;
  geometry::Point2* landmarks_ = nullptr;
  std::uint32_t num_landmarks_ = 0;
  // Alignment scratch.
  geometry::Point2* align_a_ = nullptr;
  geometry::Point2* align_b_ = nullptr;
  Scalar* row_scratch_ = nullptr;                   // 2 * max_graph_landmarks
  // Solver.
  std::uint8_t* variable_dims_ = nullptr;
  linear::VarIndex* factor_keys_ = nullptr;
  std::uint32_t* copy_column_ = nullptr;            // per copy of the graph being linearized
  std::uint32_t* key_mark_ = nullptr;               // per variable: last factor that took it as a key
  std::uint32_t* key_column_ = nullptr;             // ... and its first column there
  std::uint32_t key_epoch_ = 0;
  std::uint32_t num_variables_ = 0;
  linear::LinearSystem system_;
  linear::Ordering ordering_;
  linear::MinimumDegree minimum_degree_;
  linear::SparseQr solver_;
  nonlinear::LmWorkspace lm_workspace_;
  Scalar* covariance_scratch_ = nullptr;
  Scalar penalty_ = 0;
  bool covariance_ready_ = false;
  NeighborhoodSummary summary_;
  std::size_t bytes_used_ = 0;
  bool initialized_ = false;
};

}  // namespace ddfsam::neighborhood
