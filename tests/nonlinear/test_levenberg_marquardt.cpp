// optimizeLm on small problems written here against the Problem interface: a least-squares
// Rosenbrock (known minimum, zero cost) and an exponential curve fit (nonzero residual, checked
// against a Gauss-Newton written here). A recording wrapper checks that no accepted step ever
// raises the cost and that the summary's counters match what the problem saw.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/linear/ordering.hpp"
#include "ddfsam/linear/sparse_qr.hpp"
#include "ddfsam/nonlinear/levenberg_marquardt.hpp"

namespace {

using ddfsam::Arena;
using ddfsam::Scalar;
using ddfsam::Span;
using ddfsam::Status;
using ddfsam::linear::FactorView;
using ddfsam::linear::LinearSystem;
using ddfsam::linear::LinearSystemCapacity;
using ddfsam::linear::Ordering;
using ddfsam::linear::SparseQr;
using ddfsam::linear::SparseQrCapacity;
using ddfsam::linear::VarIndex;
using ddfsam::nonlinear::LmParams;
using ddfsam::nonlinear::LmSummary;
using ddfsam::nonlinear::LmTermination;
using ddfsam::nonlinear::LmWorkspace;
using ddfsam::nonlinear::optimizeLm;

// Everything optimizeLm needs, on one heap buffer, laid out twice (count, then for real).
struct Harness {
  std::vector<unsigned char> buffer;
  LinearSystem system;
  Ordering ordering;
  SparseQr solver;
  LmWorkspace ws;

  Harness(const std::vector<std::uint8_t>& dims, std::uint32_t max_factors, std::uint32_t max_keys,
          std::size_t max_scalars, std::uint32_t workspace_dim = 0) {
    std::uint32_t total = 0;
    for (std::uint8_t d : dims) total += d;
    LinearSystemCapacity cap{static_cast<std::uint32_t>(dims.size()), max_factors, max_keys, max_scalars};
    SparseQrCapacity qr{cap.max_variables, max_factors, std::size_t(64) * (total + 8) * (total + 8) * sizeof(Scalar)};
    const std::uint32_t ws_dim = workspace_dim != 0 ? workspace_dim : total;
    auto layOut = [&](Arena& arena) {
      REQUIRE(system.init(arena, cap) == Status::kOk);
      REQUIRE(ordering.init(arena, cap.max_variables) == Status::kOk);
      REQUIRE(solver.init(arena, qr) == Status::kOk);
      REQUIRE(ws.init(arena, ws_dim) == Status::kOk);
    };
    Arena counter;
    layOut(counter);
    buffer.assign(counter.used(), 0);
    Arena arena(buffer.data(), buffer.size());
    layOut(arena);
    REQUIRE(system.setVariables(Span<const std::uint8_t>(dims.data(), dims.size())) == Status::kOk);
    REQUIRE(ordering.setNatural(cap.max_variables) == Status::kOk);
  }

  template <typename Problem>
  LmSummary run(Problem& problem, const LmParams& params = {}) {
    return optimizeLm(problem, params, system, ordering, solver, ws);
  }
};

// r1 = 10 (y - x^2), r2 = 1 - x: minimum 0 at (1, 1). Variables x (0) and y (1), dim 1 each.
struct Rosenbrock {
  double x = -1.2, y = 1.0;
  double cx = 0, cy = 0;
  static double costAt(double x, double y) {
    const double r1 = 10 * (y - x * x), r2 = 1 - x;
    return 0.5 * (r1 * r1 + r2 * r2);
  }
  Status linearize(LinearSystem& s) { return linearizeAt(s, x, y); }
  static Status linearizeAt(LinearSystem& s, double px, double py) {
    s.clearFactors();
    FactorView f;
    const VarIndex xy[] = {0, 1};
    DDF_TRY(s.addFactor(Span<const VarIndex>(xy, 2), 1, &f));
    f.at(0, 0) = Scalar(-20 * px);
    f.at(0, 1) = Scalar(10);
    f.rhs(0) = Scalar(-10 * (py - px * px));
    const VarIndex xo[] = {0};
    DDF_TRY(s.addFactor(Span<const VarIndex>(xo, 1), 1, &f));
    f.at(0, 0) = Scalar(-1);
    f.rhs(0) = Scalar(-(1 - px));
    return Status::kOk;
  }
  Scalar cost() const { return Scalar(costAt(x, y)); }
  Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
    cx = x + delta[0];
    cy = y + delta[1];
    *cost = Scalar(costAt(cx, cy));
    return Status::kOk;
  }
  void acceptCandidate() {
    x = cx;
    y = cy;
  }
};

// y_i ~ a exp(b t_i): one variable (a, b) of dim 2, one 1-row factor per sample.
struct CurveFit {
  std::vector<double> t, y;
  double a = 1.0, b = 0.0;
  double ca = 0, cb = 0;
  CurveFit() {
    std::mt19937 rng(314);
    std::normal_distribution<double> noise(0.0, 0.05);
    for (int i = 0; i < 25; ++i) {
      t.push_back(0.1 * i);
      y.push_back(2.0 * std::exp(-1.3 * t.back()) + noise(rng));
    }
  }
  double costAt(double pa, double pb) const {
    double c = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double r = pa * std::exp(pb * t[i]) - y[i];
      c += r * r;
    }
    return 0.5 * c;
  }
  Status linearize(LinearSystem& s) {
    s.clearFactors();
    const VarIndex k[] = {0};
    for (std::size_t i = 0; i < t.size(); ++i) {
      FactorView f;
      DDF_TRY(s.addFactor(Span<const VarIndex>(k, 1), 1, &f));
      const double e = std::exp(b * t[i]);
      f.at(0, 0) = Scalar(e);
      f.at(0, 1) = Scalar(a * t[i] * e);
      f.rhs(0) = Scalar(-(a * e - y[i]));
    }
    return Status::kOk;
  }
  Scalar cost() const { return Scalar(costAt(a, b)); }
  Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
    ca = a + delta[0];
    cb = b + delta[1];
    *cost = Scalar(costAt(ca, cb));
    return Status::kOk;
  }
  void acceptCandidate() {
    a = ca;
    b = cb;
  }
  // Independent reference: plain Gauss-Newton on the 2x2 normal equations, from (pa, pb).
  Eigen::Vector2d gaussNewton(double pa, double pb) const {
    for (int it = 0; it < 100; ++it) {
      Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
      Eigen::Vector2d g = Eigen::Vector2d::Zero();
      for (std::size_t i = 0; i < t.size(); ++i) {
        const double e = std::exp(pb * t[i]);
        const Eigen::Vector2d J(e, pa * t[i] * e);
        H += J * J.transpose();
        g += J * (pa * e - y[i]);
      }
      const Eigen::Vector2d d = -H.ldlt().solve(g);
      pa += d(0);
      pb += d(1);
      if (d.norm() < 1e-15) break;
    }
    return Eigen::Vector2d(pa, pb);
  }
  Eigen::Vector2d gradient(double pa, double pb) const {
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double e = std::exp(pb * t[i]);
      g += Eigen::Vector2d(e, pa * t[i] * e) * (pa * e - y[i]);
    }
    return g;
  }
};

// Wraps a problem and records what the optimizer does with it.
template <typename P>
struct Recorder {
  P& inner;
  std::vector<double> accepted;  // cost after each accepted step, recomputed by the problem
  int linearizations = 0;
  int evaluations = 0;
  int failing_evaluations = 0;  // the first this many evaluations report an error
  double last_candidate = 0;
  explicit Recorder(P& p) : inner(p) {}
  Status linearize(LinearSystem& s) {
    ++linearizations;
    return inner.linearize(s);
  }
  Scalar cost() const { return inner.cost(); }
  Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
    ++evaluations;
    const Status st = inner.evaluateCandidate(delta, cost);
    last_candidate = static_cast<double>(*cost);
    if (evaluations <= failing_evaluations) return Status::kDegenerate;
    return st;
  }
  void acceptCandidate() {
    REQUIRE(evaluations > failing_evaluations);  // a failed evaluation is never accepted
    inner.acceptCandidate();
    accepted.push_back(static_cast<double>(inner.cost()));
    CHECK(accepted.back() == last_candidate);  // the accepted estimate is the one evaluated last
  }
};

template <typename P>
void checkConsistent(const Recorder<P>& rec, const LmSummary& s, double initial_cost, const LmParams& params) {
  INFO("iterations " << s.iterations << ", linear solves " << s.linear_solves << ", rejected " << s.rejected_steps);
  // Accepted steps never increase the cost (they strictly decrease it: the gain ratio is > 0).
  double previous = initial_cost;
  for (double c : rec.accepted) {
    CHECK(c < previous);
    previous = c;
  }
  // In float the summary holds the double cost rounded to Scalar: off by at most eps / 2 relative.
  CHECK(s.initial_cost == Approx(initial_cost).epsilon(sizeof(Scalar) == 8 ? 1e-15 : double(ddfsam::kEpsilon)));
  CHECK(s.final_cost <= s.initial_cost);
  CHECK(static_cast<double>(s.final_cost) == Approx(static_cast<double>(rec.inner.cost())).epsilon(1e-15));
  CHECK(s.iterations == rec.accepted.size());
  CHECK(s.iterations <= s.linear_solves);
  CHECK(static_cast<int>(s.linear_solves) == rec.evaluations);
  CHECK(s.iterations + s.rejected_steps == s.linear_solves);
  CHECK(rec.linearizations <= static_cast<int>(params.max_iterations));
  CHECK(rec.linearizations <= static_cast<int>(s.iterations) + 1);
  CHECK(s.final_lambda > 0);
}

}  // namespace

TEST_CASE("LM: Rosenbrock converges to its known minimum", "[nonlinear][lm]") {
  for (const bool scaled : {true, false}) {
    INFO((scaled ? "Marquardt scaling" : "lambda * I"));
    Harness h({1, 1}, 2, 3, 8);
    Rosenbrock rb;
    Recorder<Rosenbrock> rec(rb);
    LmParams params;
    params.scale_by_diagonal = scaled;
    const double c0 = Rosenbrock::costAt(-1.2, 1.0);
    const LmSummary s = h.run(rec, params);
    CHECK(s.status == Status::kOk);
    CHECK(s.termination != LmTermination::kMaxIterations);
    CHECK(std::abs(rb.x - 1.0) < 1e-6);
    CHECK(std::abs(rb.y - 1.0) < 1e-6);
    CHECK(s.final_cost < 1e-12);
    CHECK(s.iterations >= 2);  // from (-1.2, 1) the first Gauss-Newton step overshoots
    CHECK(s.rejected_steps >= 1);
    checkConsistent(rec, s, c0, params);
  }
}

// Rosenbrock that also linearizes its candidates (the optional Problem method), counting calls;
// the first `failing` candidate linearizations fail (after overwriting the system with garbage).
struct LinearizingRosenbrock : Rosenbrock {
  int linearizations = 0;
  int candidate_linearizations = 0;
  int failing = 0;
  Status linearize(LinearSystem& s) {
    ++linearizations;
    return Rosenbrock::linearize(s);
  }
  Status linearizeCandidate(const Scalar* delta, LinearSystem& s, Scalar* cost) {
    ++candidate_linearizations;
    DDF_TRY(evaluateCandidate(delta, cost));
    if (candidate_linearizations <= failing) {
      DDF_TRY(linearizeAt(s, 1e3, -1e3));
      return Status::kDegenerate;
    }
    return linearizeAt(s, cx, cy);
  }
};
static_assert(ddfsam::nonlinear::LinearizesCandidates<LinearizingRosenbrock>::value, "detected");
static_assert(!ddfsam::nonlinear::LinearizesCandidates<Rosenbrock>::value, "not detected");

TEST_CASE("LM: linearizing candidates gives the very same iterates, rejected steps included", "[nonlinear][lm]") {
  for (const int failing : {0, 2}) {
    INFO(failing << " failing candidate linearizations");
    Harness plain_h({1, 1}, 2, 3, 8);
    Harness merged_h({1, 1}, 2, 3, 8);
    struct FailingFirst : Rosenbrock {
      int evaluations = 0;
      int failing = 0;
      Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
        DDF_TRY(Rosenbrock::evaluateCandidate(delta, cost));
        return ++evaluations <= failing ? Status::kDegenerate : Status::kOk;
      }
    } plain;
    plain.failing = failing;
    LinearizingRosenbrock merged;
    merged.failing = failing;
    const LmSummary a = plain_h.run(plain);
    const LmSummary b = merged_h.run(merged);
    REQUIRE(a.status == Status::kOk);
    CHECK(a.rejected_steps >= 1 + static_cast<std::uint32_t>(failing));  // the restore path runs
    CHECK(b.status == a.status);
    CHECK(b.iterations == a.iterations);
    CHECK(b.linear_solves == a.linear_solves);
    CHECK(b.rejected_steps == a.rejected_steps);
    CHECK(b.final_cost == a.final_cost);
    CHECK(b.final_lambda == a.final_lambda);
    CHECK((merged.x == plain.x && merged.y == plain.y));
    // One linearization to start and one per rejected step (back to the estimate); every accepted
    // step's linearization came with its candidate.
    CHECK(merged.linearizations == 1 + static_cast<int>(b.rejected_steps));
    CHECK(merged.candidate_linearizations == static_cast<int>(b.linear_solves));
  }
}

TEST_CASE("LM: a cost that cannot resolve the last gains ends the run at the first rejected step", "[nonlinear][lm]") {
  // The curve fit with every cost rounded to a quantum of 1e-5 of the optimum's cost: what a
  // float build's sum of ~1,000 terms looks like near the minimum. Gains below the quantum read as
  // zero, so the last Gauss-Newton step (gain < relative_cost_tolerance, 1e-6) is rejected. That
  // first step at a fresh linearization ends the run (kCostTolerance); without the rule LM goes on
  // through rejection after rejection (14 solves instead of 5 here) until the step size runs out.
  struct Rounded : CurveFit {
    double quantum = 0;
    double rounded(double c) const { return std::round(c / quantum) * quantum; }
    Scalar cost() const { return Scalar(rounded(costAt(a, b))); }
    Status evaluateCandidate(const Scalar* delta, Scalar* cost) {
      ca = a + delta[0];
      cb = b + delta[1];
      *cost = Scalar(rounded(costAt(ca, cb)));
      return Status::kOk;
    }
  };
  Rounded fit;
  const Eigen::Vector2d ref = fit.gaussNewton(1.0, 0.0);
  const double optimum = fit.costAt(ref(0), ref(1));
  fit.quantum = 1e-5 * optimum;
  Harness h({2}, 25, 25, 25 * 3);
  const LmSummary s = h.run(fit);
  INFO("iterations " << s.iterations << ", linear solves " << s.linear_solves);
  REQUIRE(s.status == Status::kOk);
  CHECK(s.termination == LmTermination::kCostTolerance);
  CHECK(s.linear_solves <= s.iterations + 1);  // at most the one rejected step that ended it
  CHECK(fit.costAt(fit.a, fit.b) <= optimum * (1 + 2e-6));
}

TEST_CASE("LM: curve fit reaches the least-squares optimum of an independent Gauss-Newton", "[nonlinear][lm]") {
  for (const double start_b : {0.0, 2.0}) {
    INFO("start (1, " << start_b << ")");
    Harness h({2}, 25, 25, 25 * 3);
    CurveFit fit;
    fit.b = start_b;
    Recorder<CurveFit> rec(fit);
    LmParams params;
    params.relative_cost_tolerance = Scalar(1e-14);
    const double c0 = fit.costAt(1.0, start_b);
    const LmSummary s = h.run(rec, params);
    REQUIRE(s.status == Status::kOk);
    const Eigen::Vector2d ref = fit.gaussNewton(fit.a, fit.b);
    // Float: LM accepts a step on the float cost, which cannot tell apart estimates whose costs
    // differ by less than its ulp (1.9e-9 at the optimum's 0.0185), i.e. within the ellipse
    // 1/2 d^T H d <= ulp, d_i up to sqrt(2 ulp (H^-1)_ii) = 3.9e-5 here (1.9e-5 and 2.9e-5 seen).
    // So float allows the 4-ulp ellipse, ~1e-4 relative to a = 2, b = -1.3; the gradient H d up to
    // lambda_max(H) = 7.3 times that: 5e-4; and the cost 4 ulp: 5e-7 relative.
    constexpr bool kFloat = sizeof(Scalar) == 4;
    CHECK(std::abs(fit.a - ref(0)) <= (kFloat ? 1e-4 : 1e-7) * std::abs(ref(0)));
    CHECK(std::abs(fit.b - ref(1)) <= (kFloat ? 1e-4 : 1e-7) * std::abs(ref(1)));
    CHECK(std::abs(ref(0) - 2.0) < 0.1);  // sanity: the data came from a = 2, b = -1.3
    CHECK(std::abs(ref(1) + 1.3) < 0.1);
    CHECK(fit.gradient(fit.a, fit.b).norm() <= (kFloat ? 5e-4 : 1e-6));
    CHECK(static_cast<double>(s.final_cost) == Approx(fit.costAt(ref(0), ref(1))).epsilon(kFloat ? 5e-7 : 1e-10));
    CHECK(s.final_cost > 0);
    checkConsistent(rec, s, c0, params);
  }
}

TEST_CASE("LM: max_iterations bounds the linearizations", "[nonlinear][lm]") {
  SECTION("one linearization is not enough for Rosenbrock") {
    Harness h({1, 1}, 2, 3, 8);
    Rosenbrock rb;
    Recorder<Rosenbrock> rec(rb);
    LmParams params;
    params.max_iterations = 1;
    const LmSummary s = h.run(rec, params);
    CHECK(s.status == Status::kNotConverged);
    CHECK(s.termination == LmTermination::kMaxIterations);
    CHECK(rec.linearizations == 1);
    CHECK(s.iterations == 1);
    CHECK(s.final_cost < s.initial_cost);
    CHECK(Rosenbrock::costAt(rb.x, rb.y) > 1e-12);  // not at the minimum yet
    checkConsistent(rec, s, Rosenbrock::costAt(-1.2, 1.0), params);
  }
  SECTION("zero iterations change nothing") {
    Harness h({1, 1}, 2, 3, 8);
    Rosenbrock rb;
    Recorder<Rosenbrock> rec(rb);
    LmParams params;
    params.max_iterations = 0;
    const LmSummary s = h.run(rec, params);
    CHECK(s.status == Status::kNotConverged);
    CHECK((rec.linearizations == 0 && rec.evaluations == 0));
    CHECK((rb.x == -1.2 && rb.y == 1.0));
    CHECK(s.final_cost == s.initial_cost);
  }
  SECTION("runs of k and k+1 iterations: a prefix, so the cost never goes up with k") {
    double previous = Rosenbrock::costAt(-1.2, 1.0);
    bool converged = false;
    for (std::uint32_t k = 1; k <= 100 && !converged; ++k) {
      Harness h({1, 1}, 2, 3, 8);
      Rosenbrock rb;
      Recorder<Rosenbrock> rec(rb);
      LmParams params;
      params.max_iterations = k;
      const LmSummary s = h.run(rec, params);
      INFO("max_iterations " << k);
      CHECK(Rosenbrock::costAt(rb.x, rb.y) <= previous);
      previous = Rosenbrock::costAt(rb.x, rb.y);
      checkConsistent(rec, s, Rosenbrock::costAt(-1.2, 1.0), params);
      CHECK((s.status == Status::kOk || s.status == Status::kNotConverged));
      converged = s.status == Status::kOk;
    }
    CHECK(converged);
    CHECK(previous < 1e-12);
  }
}

TEST_CASE("LM: a start at the minimum does no work", "[nonlinear][lm]") {
  Harness h({1, 1}, 2, 3, 8);
  Rosenbrock rb;
  rb.x = rb.y = 1.0;
  Recorder<Rosenbrock> rec(rb);
  const LmSummary s = h.run(rec);
  CHECK(s.status == Status::kOk);
  CHECK(s.termination == LmTermination::kCostTolerance);
  CHECK((s.iterations == 0 && s.linear_solves == 0 && rec.linearizations == 0));
  CHECK((rb.x == 1.0 && rb.y == 1.0));
}

TEST_CASE("LM: failures of the problem are reported and not hidden", "[nonlinear][lm]") {
  SECTION("a NaN initial cost is kNonFinite") {
    Harness h({1, 1}, 2, 3, 8);
    Rosenbrock rb;
    rb.x = std::nan("");
    const LmSummary s = h.run(rb);
    CHECK(s.status == Status::kNonFinite);
    CHECK(s.linear_solves == 0);
  }
  SECTION("a failing linearization passes its status up") {
    struct Failing : Rosenbrock {
      Status linearize(LinearSystem&) { return Status::kDegenerate; }
    };
    Harness h({1, 1}, 2, 3, 8);
    Failing f;
    const LmSummary s = h.run(f);
    CHECK(s.status == Status::kDegenerate);
    CHECK(s.termination == LmTermination::kLinearSolveFailed);
    CHECK((f.x == -1.2 && f.y == 1.0));
  }
  SECTION("failed candidate evaluations are rejections, and it still converges") {
    Harness h({1, 1}, 2, 3, 8);
    Rosenbrock rb;
    Recorder<Rosenbrock> rec(rb);
    rec.failing_evaluations = 3;
    LmParams params;
    const LmSummary s = h.run(rec, params);
    CHECK(s.status == Status::kOk);
    CHECK(s.rejected_steps >= 3);
    CHECK(std::abs(rb.x - 1.0) < 1e-6);
    checkConsistent(rec, s, Rosenbrock::costAt(-1.2, 1.0), params);
  }
  SECTION("a workspace smaller than the problem is kCapacityExceeded") {
    Harness h({1, 1}, 2, 3, 8, /*workspace_dim=*/1);
    Rosenbrock rb;
    const LmSummary s = h.run(rb);
    CHECK(s.status == Status::kCapacityExceeded);
    CHECK((rb.x == -1.2 && rb.y == 1.0));
  }
  SECTION("a model that always predicts a decrease that never comes: no step is accepted") {
    // The linearization has the wrong sign, so every step goes uphill.
    struct Uphill {
      double x = 1.0, cx = 0;
      Status linearize(LinearSystem& s) {
        s.clearFactors();
        FactorView f;
        const VarIndex k[] = {0};
        DDF_TRY(s.addFactor(Span<const VarIndex>(k, 1), 1, &f));
        f.at(0, 0) = 1;
        f.rhs(0) = Scalar(x);  // should be -x for r = x
        return Status::kOk;
      }
      Scalar cost() const { return Scalar(0.5 * x * x); }
      Status evaluateCandidate(const Scalar* d, Scalar* c) {
        cx = x + d[0];
        *c = Scalar(0.5 * cx * cx);
        return Status::kOk;
      }
      void acceptCandidate() { x = cx; }
    };
    Harness h({1}, 1, 1, 2);
    Uphill u;
    Recorder<Uphill> rec(u);
    LmParams params;
    params.step_tolerance = 0;  // so that only the lambda limit can stop it
    const LmSummary s = h.run(rec, params);
    CHECK(s.status == Status::kDiverged);
    CHECK(s.termination == LmTermination::kLambdaLimit);
    CHECK(s.iterations == 0);
    CHECK(rec.accepted.empty());
    CHECK(u.x == 1.0);
    CHECK(s.final_lambda > params.max_lambda);
  }
}
