// Levenberg-Marquardt trust region over any nonlinear least-squares problem that can linearize
// itself into a LinearSystem. Damping enters as extra rows of the QR (never as normal equations),
// steps are accepted by the gain ratio (actual / predicted decrease), lambda follows Nielsen's
// update. Cost is 1/2 the sum of squared whitened residuals, or of robust kernel costs.
//
// A Problem provides:
//   Status linearize(linear::LinearSystem& system);  // whitened A, b = -residual, at the estimate
//   Scalar cost() const;                              // at the estimate
//   Status evaluateCandidate(const Scalar* delta, Scalar* cost);  // cost at estimate (+) delta
//   void acceptCandidate();                           // estimate = estimate (+) delta (last one)
// and optionally
//   Status linearizeCandidate(const Scalar* delta, linear::LinearSystem& system, Scalar* cost);
// which linearizes at estimate (+) delta into `system` and gives the cost there (exactly what
// evaluateCandidate would). With it, an accepted step's candidate evaluation is the next
// linearization: the residuals are evaluated once per step instead of twice. A rejected step then
// costs a linearization at the estimate again (the system is restored exactly).
// The variables, their dims and the sparsity must not change between linearize() calls of one
// optimize() (the ordering is computed once).
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/linear/ordering.hpp"
#include "ddfsam/linear/sparse_qr.hpp"

namespace ddfsam::nonlinear {

struct LmParams {
  std::uint32_t max_iterations = 100;  ///< Linearizations at most.
  Scalar initial_lambda = Scalar(1e-5);
  Scalar max_lambda = Scalar(1e12);    ///< Past this the trust region has collapsed: kDiverged.
  Scalar relative_cost_tolerance = Scalar(1e-6);   ///< Stop when an accepted step gains less (relative).
  Scalar absolute_cost_tolerance = Scalar(1e-14);  ///< Stop when the cost is below this.
  Scalar step_tolerance = Scalar(1e-10);           ///< Stop when the accepted step's norm is below this.
  Scalar min_gain_ratio = Scalar(1e-3);            ///< Accept a step when actual/predicted exceeds this.
  /// Damping diag(lambda * clamp(diag(A^T A))) (Marquardt scaling) instead of lambda * I.
  bool scale_by_diagonal = true;
};

enum class LmTermination : std::uint8_t {
  kNone = 0,
  kCostTolerance,       ///< Relative or absolute cost change below tolerance (achieved, or
                        ///< predicted by a fresh linearization's first step, then rejected).
  kStepTolerance,       ///< Step norm below tolerance.
  kMaxIterations,       ///< Iteration limit reached (status kNotConverged).
  kLambdaLimit,         ///< No step reduces the cost (status kDiverged, or ok at a minimum).
  kLinearSolveFailed,   ///< The factorization failed (status carries why).
};

struct LmSummary {
  Status status = Status::kOk;
  LmTermination termination = LmTermination::kNone;
  std::uint32_t iterations = 0;      ///< Accepted steps.
  std::uint32_t linear_solves = 0;   ///< Factorizations, rejected steps included.
  std::uint32_t rejected_steps = 0;
  Scalar initial_cost = 0;
  Scalar final_cost = 0;
  Scalar final_lambda = 0;
};

/// The scratch an optimizer needs for problems of up to `max_total_dim` unknowns.
class LmWorkspace {
 public:
  static std::size_t requiredBytes(std::uint32_t max_total_dim) {
    Arena counter;
    LmWorkspace probe;
    (void)probe.init(counter, max_total_dim);
    return counter.used();
  }
  Status init(Arena& arena, std::uint32_t max_total_dim) {
    delta = arena.allocate<Scalar>(max_total_dim);
    damping = arena.allocate<Scalar>(max_total_dim);
    diagonal = arena.allocate<Scalar>(max_total_dim);
    if (arena.counting()) return Status::kOk;
    if (arena.failed()) return Status::kOutOfMemory;
    capacity = max_total_dim;
    return Status::kOk;
  }
  Scalar* delta = nullptr;
  Scalar* damping = nullptr;
  Scalar* diagonal = nullptr;
  std::uint32_t capacity = 0;
};

/// ||b||^2 over all factors: twice the linear model's cost at a zero step.
Scalar rhsSquaredNorm(const linear::LinearSystem& system);

/// The damping rows' diagonal for `lambda`: sqrt(lambda * d_i), with d_i the column squares
/// `diagonal` clamped to [1e-6, 1e32] under Marquardt scaling, or 1 without it.
void dampingDiagonal(const LmParams& params, const Scalar* diagonal, std::uint32_t n, Scalar lambda, Scalar* damping);

/// Nielsen's update after an accepted step of gain ratio rho: lambda shrinks by
/// max(1/3, 1 - (2 rho - 1)^3) and nu resets to 2.
void lambdaAfterAccept(Scalar rho, Scalar* lambda, Scalar* nu);
/// ... after a rejected step: lambda grows by nu, and nu doubles.
inline void lambdaAfterReject(Scalar* lambda, Scalar* nu) {
  *lambda *= *nu;
  *nu *= 2;
}

/// Whether Problem has linearizeCandidate (see the top of this file).
template <typename Problem, typename = void>
struct LinearizesCandidates : std::false_type {};
template <typename Problem>
struct LinearizesCandidates<Problem, std::void_t<decltype(std::declval<Problem&>().linearizeCandidate(
                                         std::declval<const Scalar*>(), std::declval<linear::LinearSystem&>(),
                                         std::declval<Scalar*>()))>> : std::true_type {};

/// `system_is_linearized`: the caller has just linearized `problem` into `system` at its current
/// estimate (e.g. to compute the ordering), so the first iteration reuses it.
template <typename Problem>
LmSummary optimizeLm(Problem& problem, const LmParams& params, linear::LinearSystem& system,
                     const linear::Ordering& ordering, linear::SparseQr& solver, LmWorkspace& ws,
                     bool system_is_linearized = false) {
  LmSummary summary;
  Scalar cost = problem.cost();
  summary.initial_cost = summary.final_cost = cost;
  if (!(cost == cost)) {
    summary.status = Status::kNonFinite;
    return summary;
  }
  Scalar lambda = params.initial_lambda;
  Scalar nu = 2;
  // The model's cost at a zero step. It equals `cost` for plain least squares; with robust
  // kernels the linear system is reweighted and the two differ, and the gain ratio must compare
  // the model with itself.
  Scalar model_cost_at_zero = cost;
  bool relinearize = true;
  bool first_step_here = true;  // the next solve is the first at this linearization point
  const std::uint32_t max_linearizations = params.max_iterations;
  std::uint32_t linearizations = 0;
  while (true) {
    if (cost <= params.absolute_cost_tolerance) {
      summary.termination = LmTermination::kCostTolerance;
      break;
    }
    if (relinearize) {
      if (linearizations == max_linearizations) {
        summary.termination = LmTermination::kMaxIterations;
        summary.status = Status::kNotConverged;
        break;
      }
      const Status st = system_is_linearized ? Status::kOk : problem.linearize(system);
      system_is_linearized = false;
      if (st != Status::kOk) {
        summary.status = st;
        summary.termination = LmTermination::kLinearSolveFailed;
        break;
      }
      ++linearizations;
      if (system.totalDim() > ws.capacity) {
        summary.status = Status::kCapacityExceeded;
        break;
      }
      system.columnSquaredNorms(ws.diagonal);
      model_cost_at_zero = Scalar(0.5) * rhsSquaredNorm(system);
      relinearize = false;
      first_step_here = true;
    }
    const std::uint32_t n = system.totalDim();
    dampingDiagonal(params, ws.diagonal, n, lambda, ws.damping);
    Status st = solver.factorize(system, ordering, ws.damping, ws.diagonal);
    ++summary.linear_solves;
    if (st == Status::kOk) st = solver.solve(ws.delta);
    if (st != Status::kOk) {
      summary.status = st;
      summary.termination = LmTermination::kLinearSolveFailed;
      break;
    }
    // Predicted decrease of the undamped model: 1/2 (||b||^2 - ||A delta - b||^2).
    const Scalar model_cost = Scalar(0.5) * system.residualSquaredNorm(ws.delta);
    const Scalar predicted = model_cost_at_zero - model_cost;
    Scalar candidate_cost = 0;
    bool system_holds_candidate = false;
    if constexpr (LinearizesCandidates<Problem>::value) {
      st = problem.linearizeCandidate(ws.delta, system, &candidate_cost);
      system_holds_candidate = true;  // even a failed linearization may have overwritten it
    } else {
      st = problem.evaluateCandidate(ws.delta, &candidate_cost);
    }
    const bool valid = st == Status::kOk && candidate_cost == candidate_cost;
    const bool first_step = first_step_here;
    first_step_here = false;
    const Scalar actual = cost - candidate_cost;
    const Scalar rho = (valid && predicted > 0) ? actual / predicted : Scalar(-1);
    Scalar step_norm2 = 0;
    for (std::uint32_t i = 0; i < n; ++i) step_norm2 += ws.delta[i] * ws.delta[i];

    if (rho > params.min_gain_ratio) {
      problem.acceptCandidate();
      ++summary.iterations;
      const Scalar previous = cost;
      cost = candidate_cost;
      lambdaAfterAccept(rho, &lambda, &nu);
      relinearize = true;
      system_is_linearized = system_holds_candidate;
      if (previous - cost <= params.relative_cost_tolerance * previous) {
        summary.termination = LmTermination::kCostTolerance;
        break;
      }
      if (std::sqrt(step_norm2) <= params.step_tolerance) {
        summary.termination = LmTermination::kStepTolerance;
        break;
      }
    } else {
      ++summary.rejected_steps;
      // A step too small to change anything means we sit at the minimum already.
      if (std::sqrt(step_norm2) <= params.step_tolerance) {
        summary.termination = LmTermination::kStepTolerance;
        break;
      }
      // The first step from a new linearization, with lambda just lowered, predicts a gain that
      // would have ended the run had it been accepted: the rejection is the cost's rounding, not a
      // bad model (float builds meet this: the cost of ~1,000 terms is only good to ~1e-5 relative
      // there, and each further try would be another factorization for nothing). A model that is
      // wrong predicts large gains it does not deliver, and goes on to the lambda limit.
      if (first_step && valid && predicted <= params.relative_cost_tolerance * cost) {
        summary.termination = LmTermination::kCostTolerance;
        break;
      }
      lambdaAfterReject(&lambda, &nu);
      if (lambda > params.max_lambda) {
        summary.termination = LmTermination::kLambdaLimit;
        summary.status = Status::kDiverged;
        break;
      }
      if (system_holds_candidate) {
        // Back to the estimate's linearization: the same point, so the column squares and the
        // model's cost at zero computed from it still hold.
        st = problem.linearize(system);
        if (st != Status::kOk) {
          summary.status = st;
          summary.termination = LmTermination::kLinearSolveFailed;
          break;
        }
      }
    }
  }
  summary.final_cost = cost;
  summary.final_lambda = lambda;
  return summary;
}

}  // namespace ddfsam::nonlinear
