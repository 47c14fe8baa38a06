// The constrained solver of the neighbourhood map: Levenberg-Marquardt on
//   min 1/2 sum_i ||R_i (l^i - L0_i) - d_i||^2   s.t.   F_i^-1 (x) l_j - l^i_j = 0 for every copy,
// with each linear subproblem solved exactly by hybrid elimination (docs/neighborhood.md):
//   1. every copy is eliminated first, from its own constraint: dc/dcopy = -I, so the hard
//      conditional is  step_copy = c + J_F step_F + J_l step_l  (an exact null-space
//      elimination: no weight, no penalty, the linearized constraint holds exactly);
//   2. substituting it into the condensed graphs leaves a least-squares problem on frames and
//      landmarks only, eliminated by the sparse Householder QR (minimum-degree order), with the
//      trust region's damping rows on those variables.
// A step is accepted on the merit function cost + mu ||c||_1, with mu above the largest Lagrange
// multiplier (R^T r on the copies), the condition under which the l1 penalty is exact. The
// linearized constraints hold exactly after a step, the nonlinear ones only to second order, and
// with an l1 merit that second-order violation can refuse good steps and crawl (the Maratos
// effect: measured here at 100 iterations from a frame guess 0.06 rad off). So by default the
// candidate gets a second-order correction: each copy is put back on its constraint surface,
// l^i = F_i^-1 (x) l, which the frame and landmark determine uniquely.
#include <cmath>

#include "ddfsam/factors/frame_constraint.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"

namespace ddfsam::neighborhood {

namespace {

// Largest private block: a variable's dimension is at most 255 (linear/linear_system.hpp).
constexpr std::uint32_t kMaxBlockLandmarks = 127;

// R(i, j) of a packed upper-triangular R (zero below the diagonal).
inline Scalar rAt(const condensed::CondensedGraph& graph, std::uint32_t i, std::uint32_t j) {
  return j < i ? Scalar(0) : graph.R(i, j);
}

}  // namespace

Status NeighborhoodMap::buildVariables() {
  const std::uint32_t m = config_.max_graph_landmarks;
  const int self = findGraph(config_.self_robot_id);
  num_variables_ = 0;
  summary_.graphs_fused = 0;
  summary_.graphs_unanchored = 0;
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    frame_variable_[g] = -1;
    if (frames_[g].status != Status::kOk) {
      ++summary_.graphs_unanchored;
      continue;
    }
    ++summary_.graphs_fused;
    if (static_cast<int>(g) == self) continue;
    frame_variable_[g] = static_cast<std::int32_t>(num_variables_);
    variable_dims_[num_variables_++] = 3;
  }
  num_frame_variables_ = num_variables_;
  // Landmarks one fused graph alone holds are private to it: they go into block variables of up
  // to kMaxBlockLandmarks landmarks, eliminated in one frontal step each instead of one small
  // step per landmark that would restack the graph's whole dense factor every time. Shared
  // landmarks are variables of their own.
  for (std::uint32_t e = 0; e < table_size_; ++e) {
    landmark_variable_[e] = -1;
    fused_count_[e] = 0;
  }
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k) ++fused_count_[copy_landmark_[g * m + k]];
  }
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    std::int32_t block = -1;
    for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k) {
      const std::uint32_t e = copy_landmark_[g * m + k];
      if (fused_count_[e] != 1) continue;
      if (block < 0 || variable_dims_[block] == 2 * kMaxBlockLandmarks) {
        block = static_cast<std::int32_t>(num_variables_);
        variable_dims_[num_variables_++] = 0;
      }
      landmark_variable_[e] = block;
      landmark_slot_[e] = static_cast<std::uint8_t>(variable_dims_[block] / 2);
      variable_dims_[block] = static_cast<std::uint8_t>(variable_dims_[block] + 2);
    }
  }
  first_shared_variable_ = num_variables_;
  for (std::uint32_t e = 0; e < table_size_; ++e) {
    if (fused_count_[e] < 2) continue;  // private (placed above) or only in unanchored graphs
    landmark_variable_[e] = static_cast<std::int32_t>(num_variables_);
    landmark_slot_[e] = 0;
    variable_dims_[num_variables_++] = 2;
  }
  DDF_TRY(system_.setVariables(Span<const std::uint8_t>(variable_dims_, num_variables_)));
  for (std::uint32_t e = 0; e < table_size_; ++e)
    if (landmark_variable_[e] >= 0)
      landmark_offset_[e] = system_.offset(static_cast<linear::VarIndex>(landmark_variable_[e])) + 2u * landmark_slot_[e];
  for (std::uint32_t v = 0; v < num_variables_; ++v) key_mark_[v] = 0;
  key_epoch_ = 0;
  // Start feasible: every copy where its constraint puts it.
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k)
      copies_[g * m + k] = frames_[g].frame.transformTo(table_points_[copy_landmark_[g * m + k]]);
  }
  penalty_ = 0;
  DDF_TRY(linearize());
  DDF_TRY(minimum_degree_.compute(system_, {}, &ordering_));
  return fitOrdering();
}

Status NeighborhoodMap::linearize() {
  const std::uint32_t m = config_.max_graph_landmarks;
  system_.clearFactors();
  Scalar largest_multiplier = 0;
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    const condensed::CondensedGraph& graph = graphs_[g];
    const std::uint32_t n = graph.numLandmarks();
    const std::uint32_t rows = 2 * n;
    const bool has_frame = frame_variable_[g] >= 0;
    // Keys: the frame, then each landmark variable once (a private block serves several copies);
    // copy_column_[k] is where copy k's two columns sit in the factor.
    std::uint32_t num_keys = 0, cols = 0;
    if (++key_epoch_ == 0) {  // a fresh mark per factor; on wrap-around, forget the old ones
      for (std::uint32_t v = 0; v < num_variables_; ++v) key_mark_[v] = 0;
      key_epoch_ = 1;
    }
    const std::uint32_t mark = key_epoch_;
    if (has_frame) {
      factor_keys_[num_keys++] = static_cast<linear::VarIndex>(frame_variable_[g]);
      cols = 3;
    }
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t e = copy_landmark_[g * m + k];
      const std::uint32_t v = static_cast<std::uint32_t>(landmark_variable_[e]);
      if (key_mark_[v] != mark) {
        key_mark_[v] = mark;
        key_column_[v] = cols;
        factor_keys_[num_keys++] = v;
        cols += system_.dim(v);
      }
      copy_column_[k] = key_column_[v] + 2u * landmark_slot_[e];
    }
    linear::FactorView view;
    DDF_TRY(system_.addFactor(Span<const linear::VarIndex>(factor_keys_, num_keys), rows, &view));

    // The constraints at the estimate, and t = F^-1 (x) l - L0: the copies' offset from the
    // linearization point once the hard conditional has restored feasibility.
    Scalar* t = row_scratch_;
    for (std::uint32_t k = 0; k < n; ++k) {
      CopyLinearization& lin = copy_lin_[g * m + k];
      const geometry::Point2& copy = copies_[g * m + k];
      lin.c = factors::frameConstraint(frames_[g].frame, table_points_[copy_landmark_[g * m + k]], copy,
                                       &lin.J_frame, &lin.J_landmark);
      t[2 * k] = copy.x + lin.c(0) - graph.linearizationPoint()[2 * k];
      t[2 * k + 1] = copy.y + lin.c(1) - graph.linearizationPoint()[2 * k + 1];
    }
    for (std::uint32_t i = 0; i < rows; ++i) {
      Scalar rhs = graph.d()[i];
      for (std::uint32_t j = i; j < rows; ++j) rhs -= graph.R(i, j) * t[j];
      view.rhs(i) = rhs;
      // Copy k's columns of R start at row 2k + 1 at the latest; earlier copies add nothing.
      for (std::uint32_t k = i / 2; k < n; ++k) {
        const CopyLinearization& lin = copy_lin_[g * m + k];
        const Scalar r0 = rAt(graph, i, 2 * k);
        const Scalar r1 = graph.R(i, 2 * k + 1);
        view.at(i, copy_column_[k]) = r0 * lin.J_landmark(0, 0) + r1 * lin.J_landmark(1, 0);
        view.at(i, copy_column_[k] + 1) = r0 * lin.J_landmark(0, 1) + r1 * lin.J_landmark(1, 1);
        if (has_frame)
          for (std::uint32_t c = 0; c < 3; ++c) view.at(i, c) += r0 * lin.J_frame(0, c) + r1 * lin.J_frame(1, c);
      }
    }
    // Lagrange multipliers of the copies' constraints: the cost's gradient on the copies, R^T r.
    Scalar* r = row_scratch_;
    for (std::uint32_t i = 0; i < rows; ++i) {
      Scalar s = -graph.d()[i];
      for (std::uint32_t j = i; j < rows; ++j) {
        const std::uint32_t k = j / 2;
        const Scalar offset = (j % 2 == 0 ? copies_[g * m + k].x : copies_[g * m + k].y) - graph.linearizationPoint()[j];
        s += graph.R(i, j) * offset;
      }
      r[i] = s;
    }
    for (std::uint32_t j = 0; j < rows; ++j) {
      Scalar s = 0;
      for (std::uint32_t i = 0; i <= j; ++i) s += graph.R(i, j) * r[i];
      if (std::fabs(s) > largest_multiplier) largest_multiplier = std::fabs(s);
    }
  }
  // Exactness of the l1 penalty needs mu > ||multipliers||_inf; twice that, never decreasing
  // within a solve (a shrinking mu could accept a step the previous merit refused, and cycle).
  const Scalar wanted = 2 * largest_multiplier + 1;
  if (wanted > penalty_) penalty_ = wanted;
  return Status::kOk;
}

Scalar NeighborhoodMap::graphCost(std::uint32_t g, const geometry::Point2* copies) const {
  const condensed::CondensedGraph& graph = graphs_[g];
  const std::uint32_t rows = graph.dim();
  Scalar cost = 0;
  for (std::uint32_t i = 0; i < rows; ++i) {
    Scalar s = -graph.d()[i];
    for (std::uint32_t j = i; j < rows; ++j) {
      const geometry::Point2& copy = copies[j / 2];
      s += graph.R(i, j) * ((j % 2 == 0 ? copy.x : copy.y) - graph.linearizationPoint()[j]);
    }
    cost += s * s;
  }
  return Scalar(0.5) * cost;
}

Scalar NeighborhoodMap::costAndViolation(bool candidate, Scalar* l1_violation, Scalar* max_violation) const {
  const std::uint32_t m = config_.max_graph_landmarks;
  const geometry::Pose2* frames = candidate ? candidate_frames_ : nullptr;
  const geometry::Point2* points = candidate ? candidate_points_ : table_points_;
  const geometry::Point2* copies = candidate ? candidate_copies_ : copies_;
  Scalar cost = 0, l1 = 0, largest = 0;
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    cost += graphCost(g, copies + g * m);
    const geometry::Pose2& frame = frames != nullptr ? frames[g] : frames_[g].frame;
    for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k) {
      const Vec2 c = factors::frameConstraint(frame, points[copy_landmark_[g * m + k]], copies[g * m + k]);
      for (int a = 0; a < 2; ++a) {
        const Scalar v = std::fabs(c(a));
        l1 += v;
        if (!(v <= largest)) largest = v;  // NaN propagates
      }
    }
  }
  *l1_violation = l1;
  *max_violation = largest;
  return cost;
}

void NeighborhoodMap::computeCandidate(const Scalar* delta, bool second_order_correction) {
  const std::uint32_t m = config_.max_graph_landmarks;
  for (std::uint32_t e = 0; e < table_size_; ++e) {
    if (landmark_variable_[e] < 0) continue;
    const Scalar* step = delta + landmark_offset_[e];
    candidate_points_[e] = geometry::Point2(table_points_[e].x + step[0], table_points_[e].y + step[1]);
  }
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    Vec3 frame_step = Vec3::Zero();
    if (frame_variable_[g] >= 0) {
      const Scalar* step = delta + system_.offset(static_cast<linear::VarIndex>(frame_variable_[g]));
      frame_step = Vec3(step[0], step[1], step[2]);
    }
    candidate_frames_[g] = frames_[g].frame.retract(frame_step);
    // The hard conditional of each copy, back-substituted; or, with the second-order correction,
    // the copy exactly where the constraint puts it at the new frame and landmark.
    for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k) {
      if (second_order_correction) {
        candidate_copies_[g * m + k] = candidate_frames_[g].transformTo(candidate_points_[copy_landmark_[g * m + k]]);
        continue;
      }
      const CopyLinearization& lin = copy_lin_[g * m + k];
      const Scalar* step = delta + landmark_offset_[copy_landmark_[g * m + k]];
      const Vec2 copy_step = lin.c + lin.J_frame * frame_step + lin.J_landmark * Vec2(step[0], step[1]);
      const geometry::Point2& copy = copies_[g * m + k];
      candidate_copies_[g * m + k] = geometry::Point2(copy.x + copy_step(0), copy.y + copy_step(1));
    }
  }
}

void NeighborhoodMap::acceptCandidate() {
  const std::uint32_t m = config_.max_graph_landmarks;
  for (std::uint32_t e = 0; e < table_size_; ++e)
    if (landmark_variable_[e] >= 0) table_points_[e] = candidate_points_[e];
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    if (frames_[g].status != Status::kOk) continue;
    frames_[g].frame = candidate_frames_[g];
    for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k) copies_[g * m + k] = candidate_copies_[g * m + k];
  }
}

Status NeighborhoodMap::optimize(const NeighborhoodParams& params) {
  const nonlinear::LmParams& lm = params.lm;
  nonlinear::LmWorkspace& ws = lm_workspace_;
  NeighborhoodSummary& summary = summary_;
  Scalar l1 = 0, violation = 0;
  Scalar cost = costAndViolation(false, &l1, &violation);
  summary.initial_cost = cost;
  if (!isFinite(cost)) return Status::kNonFinite;
  Scalar lambda = lm.initial_lambda;
  Scalar nu = 2;
  bool relinearize = false;  // buildVariables() linearized at the start
  bool linearized_once = false;
  Status status = Status::kOk;
  std::uint32_t linearizations = 0;
  while (true) {
    if (relinearize || !linearized_once) {
      if (linearizations == lm.max_iterations) {
        summary.termination = nonlinear::LmTermination::kMaxIterations;
        status = Status::kNotConverged;
        break;
      }
      if (relinearize) DDF_TRY(linearize());
      linearized_once = true;
      relinearize = false;
      ++linearizations;
      system_.columnSquaredNorms(ws.diagonal);
    }
    const Scalar merit = cost + penalty_ * l1;
    if (cost <= lm.absolute_cost_tolerance && violation <= params.constraint_tolerance) {
      summary.termination = nonlinear::LmTermination::kCostTolerance;
      break;
    }
    const std::uint32_t n = system_.totalDim();
    nonlinear::dampingDiagonal(lm, ws.diagonal, n, lambda, ws.damping);
    Status st = solver_.factorize(system_, ordering_, ws.damping, ws.diagonal);
    ++summary.linear_solves;
    if (st == Status::kOk) st = solver_.solve(ws.delta);
    if (st != Status::kOk) {
      summary.termination = nonlinear::LmTermination::kLinearSolveFailed;
      status = st;
      break;
    }
    // The model keeps the linearized constraints exactly (the copies follow their hard
    // conditionals), so its merit is its cost alone: 1/2 ||A delta - b||^2.
    const Scalar predicted = merit - Scalar(0.5) * system_.residualSquaredNorm(ws.delta);
    computeCandidate(ws.delta, params.second_order_correction);
    Scalar candidate_l1 = 0, candidate_violation = 0;
    const Scalar candidate_cost = costAndViolation(true, &candidate_l1, &candidate_violation);
    const Scalar candidate_merit = candidate_cost + penalty_ * candidate_l1;
    const bool valid = isFinite(candidate_merit);
    const Scalar rho = (valid && predicted > 0) ? (merit - candidate_merit) / predicted : Scalar(-1);
    Scalar step_norm2 = 0;
    for (std::uint32_t i = 0; i < n; ++i) step_norm2 += ws.delta[i] * ws.delta[i];
    const bool tiny_step = std::sqrt(step_norm2) <= lm.step_tolerance;

    if (rho > lm.min_gain_ratio) {
      acceptCandidate();
      ++summary.iterations;
      const Scalar previous_merit = merit;
      cost = candidate_cost;
      l1 = candidate_l1;
      violation = candidate_violation;
      nonlinear::lambdaAfterAccept(rho, &lambda, &nu);
      relinearize = true;
      const bool feasible = violation <= params.constraint_tolerance;
      if (feasible && previous_merit - candidate_merit <= lm.relative_cost_tolerance * previous_merit) {
        summary.termination = nonlinear::LmTermination::kCostTolerance;
        break;
      }
      if (feasible && tiny_step) {
        summary.termination = nonlinear::LmTermination::kStepTolerance;
        break;
      }
    } else {
      ++summary.rejected_steps;
      if (tiny_step && violation <= params.constraint_tolerance) {
        summary.termination = nonlinear::LmTermination::kStepTolerance;
        break;
      }
      nonlinear::lambdaAfterReject(&lambda, &nu);
      if (lambda > lm.max_lambda) {
        summary.termination = nonlinear::LmTermination::kLambdaLimit;
        status = Status::kDiverged;
        break;
      }
    }
  }
  summary.final_cost = cost;
  summary.max_constraint_violation = violation;
  summary.penalty = penalty_;
  // The map: the fused landmarks in id order.
  num_landmarks_ = 0;
  for (std::uint32_t e = 0; e < table_size_; ++e) {
    if (landmark_variable_[e] < 0) continue;
    landmark_ids_[num_landmarks_] = table_ids_[e];
    landmarks_[num_landmarks_++] = table_points_[e];
  }
  return status;
}

Status NeighborhoodMap::landmarkCovariance(LandmarkId id, Mat2* covariance) {
  if (!initialized_) return Status::kNotInitialized;
  if (covariance == nullptr) return Status::kInvalidArgument;
  if (summary_.status != Status::kOk) return Status::kNotInitialized;
  std::uint32_t entry = table_size_;
  for (std::uint32_t e = 0; e < table_size_; ++e)
    if (table_ids_[e] == id && landmark_variable_[e] >= 0) entry = e;
  if (entry == table_size_) return Status::kNotFound;
  if (!covariance_ready_ || scratch().epoch() != phases_.epoch()) {
    // The information at the solution: the reduced system is exactly the constrained problem's
    // Jacobian on its free variables, so its inverse is the covariance on the constraint surface.
    // A phase of its own: the scratch is laid out afresh (whatever used it since the solve), the
    // variables and the ordering rebuilt from the persistent state, the factorization kept there
    // for the next queries until another phase takes the scratch.
    covariance_ready_ = false;
    DDF_TRY(beginPhase());
    PhaseEnd phase_end{this};
    DDF_TRY(system_.setVariables(Span<const std::uint8_t>(variable_dims_, num_variables_)));
    for (std::uint32_t v = 0; v < num_variables_; ++v) key_mark_[v] = 0;
    key_epoch_ = 0;
    DDF_TRY(linearize());
    DDF_TRY(minimum_degree_.compute(system_, {}, &ordering_));
    DDF_TRY(fitOrdering());
    DDF_TRY(solver_.factorize(system_, ordering_, nullptr));
    covariance_ready_ = true;
  }
  const std::uint32_t offset = landmark_offset_[entry];
  for (int c = 0; c < 2; ++c) {
    for (std::uint32_t i = 0; i < system_.totalDim(); ++i) covariance_scratch_[i] = 0;
    covariance_scratch_[offset + c] = 1;
    DDF_TRY(solver_.solveNormal(covariance_scratch_, covariance_scratch_));
    (*covariance)(0, c) = covariance_scratch_[offset];
    (*covariance)(1, c) = covariance_scratch_[offset + 1];
  }
  if (!allFinite(*covariance) || !((*covariance)(0, 0) > 0) || !((*covariance)(1, 1) > 0)) return Status::kSingular;
  return Status::kOk;
}

}  // namespace ddfsam::neighborhood
