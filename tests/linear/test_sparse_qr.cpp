// LinearSystem, Ordering/MinimumDegree and SparseQr on random sparse least-squares problems,
// checked against dense least squares computed here with Eigen (the tests may use the heap).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include <Eigen/Dense>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/linear/ordering.hpp"
#include "ddfsam/linear/sparse_qr.hpp"

namespace {

using ddfsam::Arena;
using ddfsam::Scalar;
using ddfsam::Span;
using ddfsam::Status;
using namespace ddfsam::linear;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Written for double; a float build gets float-sized tolerances.
constexpr double kTol = sizeof(Scalar) == 8 ? 1e-9 : 2e-3;

// ---------------------------------------------------------------------------------------------
// A problem described independently of the library: the test assembles its dense A and b from this.

struct FactorSpec {
  std::vector<VarIndex> keys;
  std::uint32_t rows = 0;
  std::vector<double> data;  // rows x (cols + 1), row-major, last column b
};

struct ProblemSpec {
  std::vector<std::uint8_t> dims;
  std::vector<FactorSpec> factors;

  std::uint32_t cols(const FactorSpec& f) const {
    std::uint32_t c = 0;
    for (VarIndex k : f.keys) c += dims[k];
    return c;
  }
  std::vector<std::uint32_t> offsets() const {
    std::vector<std::uint32_t> off(dims.size() + 1, 0);
    for (std::size_t v = 0; v < dims.size(); ++v) off[v + 1] = off[v] + dims[v];
    return off;
  }
  std::uint32_t totalDim() const { return offsets().back(); }
  std::uint32_t maxRows() const {
    std::uint32_t r = 0;
    for (const FactorSpec& f : factors) r = std::max(r, f.rows);
    return r;
  }
  void addFactor(std::vector<VarIndex> keys, std::uint32_t rows, std::mt19937& rng) {
    std::normal_distribution<double> normal(0.0, 1.0);
    FactorSpec f;
    f.keys = std::move(keys);
    f.rows = rows;
    f.data.resize(static_cast<std::size_t>(rows) * (cols(f) + 1));
    for (double& v : f.data) v = normal(rng);
    factors.push_back(std::move(f));
  }
};

// Random variables of dims 1..3, a unary factor with dim rows on each (so the problem has full
// column rank), and `extra` random factors on 1..4 distinct variables with 1..4 rows.
ProblemSpec randomProblem(std::mt19937& rng, std::uint32_t num_vars, std::uint32_t extra, bool unary = true) {
  ProblemSpec p;
  std::uniform_int_distribution<int> dim(1, 3);
  for (std::uint32_t v = 0; v < num_vars; ++v) p.dims.push_back(static_cast<std::uint8_t>(dim(rng)));
  std::vector<std::uint32_t> order(num_vars);
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), rng);  // unary factors in random order
  if (unary)
    for (std::uint32_t v : order) p.addFactor({v}, p.dims[v], rng);
  std::uniform_int_distribution<std::uint32_t> var(0, num_vars - 1);
  std::uniform_int_distribution<std::uint32_t> nkeys(1, std::min<std::uint32_t>(4, num_vars));
  std::uniform_int_distribution<std::uint32_t> nrows(1, 4);
  for (std::uint32_t f = 0; f < extra; ++f) {
    const std::uint32_t k = nkeys(rng);
    std::vector<VarIndex> keys;
    while (keys.size() < k) {
      const VarIndex v = var(rng);
      if (std::find(keys.begin(), keys.end(), v) == keys.end()) keys.push_back(v);
    }
    p.addFactor(keys, nrows(rng), rng);
  }
  return p;
}

// A SLAM-shaped problem: `poses` variables of dim 3 in a chain (prior on the first, "odometry"
// between consecutive ones), then `landmarks` of dim 2, each seen by 2..3 random poses.
ProblemSpec slamProblem(std::mt19937& rng, std::uint32_t poses, std::uint32_t landmarks) {
  ProblemSpec p;
  for (std::uint32_t i = 0; i < poses; ++i) p.dims.push_back(3);
  for (std::uint32_t j = 0; j < landmarks; ++j) p.dims.push_back(2);
  p.addFactor({0}, 3, rng);
  for (std::uint32_t i = 1; i < poses; ++i) p.addFactor({i - 1, i}, 3, rng);
  std::uniform_int_distribution<std::uint32_t> pose(0, poses - 1);
  std::uniform_int_distribution<int> views(2, 3);
  for (std::uint32_t j = 0; j < landmarks; ++j) {
    const int n = std::min(views(rng), static_cast<int>(poses));
    std::vector<std::uint32_t> seen;
    while (static_cast<int>(seen.size()) < n) {
      const std::uint32_t i = pose(rng);
      if (std::find(seen.begin(), seen.end(), i) == seen.end()) seen.push_back(i);
    }
    for (std::uint32_t i : seen) {
      // Key order deliberately varies: landmark first or pose first.
      if (i % 2 == 0) p.addFactor({i, poses + j}, 2, rng);
      else p.addFactor({poses + j, i}, 2, rng);
    }
  }
  return p;
}

struct Dense {
  MatrixXd A;
  VectorXd b;
};

Dense assembleDense(const ProblemSpec& p) {
  const std::vector<std::uint32_t> off = p.offsets();
  std::uint32_t rows = 0;
  for (const FactorSpec& f : p.factors) rows += f.rows;
  Dense d{MatrixXd::Zero(rows, off.back()), VectorXd::Zero(rows)};
  std::uint32_t row = 0;
  for (const FactorSpec& f : p.factors) {
    const std::uint32_t stride = p.cols(f) + 1;
    for (std::uint32_t r = 0; r < f.rows; ++r) {
      std::uint32_t c = 0;
      for (VarIndex k : f.keys)
        for (std::uint32_t j = 0; j < p.dims[k]; ++j, ++c) d.A(row + r, off[k] + j) = f.data[r * stride + c];
      d.b(row + r) = f.data[r * stride + c];
    }
    row += f.rows;
  }
  return d;
}

VectorXd denseSolve(const MatrixXd& A, const VectorXd& b) { return A.colPivHouseholderQr().solve(b); }

double relErr(const VectorXd& x, const VectorXd& ref) {
  return (x - ref).norm() / std::max(ref.norm(), 1e-300);
}

// ---------------------------------------------------------------------------------------------
// Library objects on heap-backed arenas.

// A capacity that holds `p` exactly.
LinearSystemCapacity capacityOf(const ProblemSpec& p) {
  LinearSystemCapacity cap;
  cap.max_variables = static_cast<std::uint32_t>(p.dims.size());
  cap.max_factors = static_cast<std::uint32_t>(p.factors.size());
  for (const FactorSpec& f : p.factors) {
    cap.max_keys += static_cast<std::uint32_t>(f.keys.size());
    cap.max_scalars += static_cast<std::size_t>(f.rows) * (p.cols(f) + 1);
  }
  return cap;
}

struct System {
  std::vector<unsigned char> buffer;
  LinearSystem system;
  LinearSystemCapacity cap;

  Status build(const ProblemSpec& p) {
    cap = capacityOf(p);
    buffer.assign(LinearSystem::requiredBytes(cap), 0);
    Arena arena(buffer.data(), buffer.size());
    DDF_TRY(system.init(arena, cap));
    DDF_TRY(system.setVariables(Span<const std::uint8_t>(p.dims.data(), p.dims.size())));
    for (const FactorSpec& f : p.factors) {
      FactorView view;
      DDF_TRY(system.addFactor(Span<const VarIndex>(f.keys.data(), f.keys.size()), f.rows, &view));
      for (std::size_t i = 0; i < f.data.size(); ++i) view.data[i] = static_cast<Scalar>(f.data[i]);
    }
    return Status::kOk;
  }
};

// A workspace that holds dense fill of `n` unknowns whatever the ordering (rows of at most
// max_rows per factor): every conditional and pending factor dense, plus the widest stack. Tests
// only: the library sizes its workspaces from countWorkspace() or from bounds on its structure.
std::size_t denseFillBytes(std::uint32_t n, std::uint32_t max_rows) {
  return SparseQr::columnScaleBytes(n) + 2 * n * SparseQr::conditionalBytes(n, n, n) +
         2 * SparseQr::stackBytes(2 * n + max_rows + n, n);
}

struct Solver {
  std::vector<unsigned char> buffer;
  SparseQr qr;

  Status init(std::uint32_t max_variables, std::uint32_t max_factors, std::size_t workspace_bytes) {
    SparseQrCapacity cap;
    cap.max_variables = max_variables;
    cap.max_factors = max_factors;
    cap.workspace_bytes = workspace_bytes;
    buffer.assign(SparseQr::requiredBytes(cap), 0);
    Arena arena(buffer.data(), buffer.size());
    return qr.init(arena, cap);
  }
  Status init(const ProblemSpec& p, std::size_t workspace_bytes) {
    return init(static_cast<std::uint32_t>(p.dims.size()), static_cast<std::uint32_t>(p.factors.size()), workspace_bytes);
  }
  Status initDenseBound(const ProblemSpec& p) { return init(p, denseFillBytes(p.totalDim(), p.maxRows())); }
};

// An Ordering and a MinimumDegree for systems within `cap`, the MinimumDegree in a buffer of
// exactly its requiredBytes, filled with garbage (it must never rely on zeros).
struct Orderer {
  std::vector<unsigned char> ordering_buffer;
  std::vector<unsigned char> md_buffer;
  Ordering ordering;
  MinimumDegree md;

  explicit Orderer(const LinearSystemCapacity& cap) {
    ordering_buffer.assign(2 * sizeof(VarIndex) * cap.max_variables + 64, 0);
    Arena ordering_arena(ordering_buffer.data(), ordering_buffer.size());
    REQUIRE(ordering.init(ordering_arena, cap.max_variables) == Status::kOk);
    const std::size_t bytes = MinimumDegree::requiredBytes(cap);
    REQUIRE(bytes > 0);
    md_buffer.assign(bytes, 0xA5);
    Arena md_arena(md_buffer.data(), md_buffer.size());
    REQUIRE(md.init(md_arena, cap) == Status::kOk);
  }
  /// Sized for the system exactly.
  explicit Orderer(const System& sys) : Orderer(sys.cap) {}
  /// For the Ordering alone: a MinimumDegree for `max_variables` variables and no factors.
  explicit Orderer(std::uint32_t max_variables) : Orderer(variablesOnly(max_variables)) {}
  static LinearSystemCapacity variablesOnly(std::uint32_t max_variables) {
    LinearSystemCapacity cap;
    cap.max_variables = max_variables;
    return cap;
  }
  Status set(const std::vector<VarIndex>& order) {
    return ordering.set(Span<const VarIndex>(order.data(), order.size()));
  }
};

VectorXd toEigen(const std::vector<Scalar>& x) {
  VectorXd v(static_cast<Eigen::Index>(x.size()));
  for (std::size_t i = 0; i < x.size(); ++i) v(static_cast<Eigen::Index>(i)) = static_cast<double>(x[i]);
  return v;
}

// Solves with the factorization in `solver` and returns x as an Eigen vector.
VectorXd solveX(const SparseQr& qr, std::uint32_t total_dim) {
  std::vector<Scalar> x(total_dim, Scalar(-777));
  REQUIRE(qr.solve(x.data()) == Status::kOk);
  return toEigen(x);
}

bool isPermutation(const Ordering& o, std::uint32_t n) {
  if (o.size() != n) return false;
  std::vector<int> seen(n, 0);
  for (std::uint32_t s = 0; s < n; ++s) {
    const VarIndex v = o.at(s);
    if (v >= n || seen[v]++ != 0 || o.position(v) != s) return false;
  }
  return true;
}

// The structure every conditional must have, and the whole triangular factor R (rows stacked by
// variable, columns at the variables' offsets) must satisfy R^T R == A^T A, R^T d == A^T b and
// ||d||^2 + residual == ||b||^2 (Q is orthogonal). Independent of how the solver got there.
void checkFactorization(const ProblemSpec& p, const Dense& dense, const SparseQr& qr, const Ordering& o,
                        const VectorXd* damping = nullptr) {
  const std::vector<std::uint32_t> off = p.offsets();
  const std::uint32_t n = off.back();
  MatrixXd R = MatrixXd::Zero(n, n);
  VectorXd d = VectorXd::Zero(n);
  for (VarIndex v = 0; v < p.dims.size(); ++v) {
    const ConditionalView c = qr.conditional(v);
    INFO("conditional of variable " << v);
    REQUIRE(c.num_keys >= 1);
    REQUIRE(c.keys[0] == v);
    REQUIRE(c.rows == p.dims[v]);
    std::uint32_t cols = 0;
    for (std::uint32_t k = 0; k < c.num_keys; ++k) {
      REQUIRE(c.keys[k] < p.dims.size());
      cols += p.dims[c.keys[k]];
      if (k > 0) REQUIRE(o.position(c.keys[k]) > o.position(c.keys[k - 1]));  // separator in elimination order
    }
    REQUIRE(c.cols == cols);
    for (std::uint32_t i = 0; i < c.rows; ++i)
      for (std::uint32_t j = 0; j < i; ++j) CHECK(c.at(i, j) == 0);  // R_v upper triangular
    std::uint32_t col = 0;
    for (std::uint32_t k = 0; k < c.num_keys; ++k) {
      const VarIndex u = c.keys[k];
      for (std::uint32_t j = 0; j < p.dims[u]; ++j, ++col)
        for (std::uint32_t i = 0; i < c.rows; ++i) R(off[v] + i, off[u] + j) = c.at(i, col);
    }
    for (std::uint32_t i = 0; i < c.rows; ++i) d(off[v] + i) = c.rhs(i);
  }
  MatrixXd A = dense.A;
  VectorXd b = dense.b;
  if (damping != nullptr) {
    A.conservativeResize(A.rows() + n, n);
    A.bottomRows(n) = damping->asDiagonal();
    b.conservativeResize(b.rows() + n);
    b.tail(n).setZero();
  }
  const MatrixXd H = A.transpose() * A;
  CHECK((R.transpose() * R - H).norm() <= kTol * H.norm());
  const VectorXd g = A.transpose() * b;
  CHECK((R.transpose() * d - g).norm() <= kTol * std::max(g.norm(), 1e-300) + kTol * H.norm());
  CHECK(std::abs(d.squaredNorm() + qr.residualSquaredNorm() - b.squaredNorm()) <= kTol * b.squaredNorm());
}

enum class OrderKind { kNatural, kReversed, kRandom, kMinimumDegree, kMinimumDegreeLastGroup };

const char* name(OrderKind k) {
  switch (k) {
    case OrderKind::kNatural: return "natural";
    case OrderKind::kReversed: return "reversed";
    case OrderKind::kRandom: return "random permutation";
    case OrderKind::kMinimumDegree: return "minimum degree";
    case OrderKind::kMinimumDegreeLastGroup: return "minimum degree, last group";
  }
  return "?";
}

// Builds the ordering of kind `kind` into `orderer.ordering`; returns the flags used (if any).
std::vector<std::uint8_t> makeOrdering(OrderKind kind, const ProblemSpec& p, const LinearSystem& system,
                                       Orderer& orderer, std::mt19937& rng) {
  const std::uint32_t n = static_cast<std::uint32_t>(p.dims.size());
  std::vector<VarIndex> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::vector<std::uint8_t> flags;
  switch (kind) {
    case OrderKind::kNatural:
      REQUIRE(orderer.ordering.setNatural(n) == Status::kOk);
      break;
    case OrderKind::kReversed:
      std::reverse(order.begin(), order.end());
      REQUIRE(orderer.set(order) == Status::kOk);
      break;
    case OrderKind::kRandom:
      std::shuffle(order.begin(), order.end(), rng);
      REQUIRE(orderer.set(order) == Status::kOk);
      break;
    case OrderKind::kMinimumDegree:
      REQUIRE(orderer.md.compute(system, {}, &orderer.ordering) == Status::kOk);
      break;
    case OrderKind::kMinimumDegreeLastGroup: {
      std::bernoulli_distribution coin(0.35);
      flags.resize(n);
      for (auto& f : flags) f = coin(rng) ? std::uint8_t(1 + rng() % 3) : std::uint8_t(0);  // any nonzero flags
      REQUIRE(orderer.md.compute(system, Span<const std::uint8_t>(flags.data(), flags.size()), &orderer.ordering) == Status::kOk);
      break;
    }
  }
  REQUIRE(isPermutation(orderer.ordering, n));
  for (std::uint32_t s = 0; s < n; ++s) REQUIRE(orderer.ordering.position(orderer.ordering.at(s)) == s);
  return flags;
}

void checkLastGroup(const Ordering& o, const std::vector<std::uint8_t>& flags) {
  // Every flagged variable is eliminated after every unflagged one.
  std::uint32_t last_unflagged = 0;
  std::uint32_t first_flagged = static_cast<std::uint32_t>(flags.size());
  bool any_unflagged = false;
  for (VarIndex v = 0; v < flags.size(); ++v) {
    if (flags[v] != 0) {
      first_flagged = std::min(first_flagged, o.position(v));
    } else {
      last_unflagged = std::max(last_unflagged, o.position(v));
      any_unflagged = true;
    }
  }
  if (any_unflagged && first_flagged < flags.size()) CHECK(last_unflagged < first_flagged);
}

const OrderKind kAllOrders[] = {OrderKind::kNatural, OrderKind::kReversed, OrderKind::kRandom, OrderKind::kMinimumDegree,
                                OrderKind::kMinimumDegreeLastGroup};

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("SparseQr solves random sparse least squares like dense QR for every ordering", "[linear][sparse_qr]") {
  std::mt19937 rng(424242);
  const std::uint32_t sizes[][2] = {{1, 0}, {1, 2}, {2, 3}, {5, 6}, {9, 14}, {16, 30}, {30, 45}, {45, 40}};
  for (const auto& size : sizes) {
    const ProblemSpec p = randomProblem(rng, size[0], size[1]);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    const VectorXd x_ref = denseSolve(dense.A, dense.b);
    const double min_cost = (dense.A * x_ref - dense.b).squaredNorm();
    for (OrderKind kind : kAllOrders) {
      INFO(size[0] << " variables, " << p.factors.size() << " factors, ordering: " << name(kind));
      Orderer orderer(sys);
      const std::vector<std::uint8_t> flags = makeOrdering(kind, p, sys.system, orderer, rng);
      if (!flags.empty()) checkLastGroup(orderer.ordering, flags);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
      const VectorXd x = solveX(solver.qr, p.totalDim());
      CHECK(relErr(x, x_ref) <= kTol);
      // The minimum, from the rows the elimination set aside, and re-evaluated by the system.
      CHECK(std::abs(solver.qr.residualSquaredNorm() - min_cost) <= kTol * std::max(min_cost, dense.b.squaredNorm() * 1e-6));
      std::vector<Scalar> xs(x.data(), x.data() + x.size());
      CHECK(std::abs(sys.system.residualSquaredNorm(xs.data()) - min_cost) <= kTol * std::max(min_cost, 1e-300) + 1e-12);
      checkFactorization(p, dense, solver.qr, orderer.ordering);
    }
  }
}

TEST_CASE("SparseQr: a square system is solved exactly with zero residual", "[linear][sparse_qr]") {
  std::mt19937 rng(8);
  const ProblemSpec p = randomProblem(rng, 12, 0);  // unary factors only: square, block diagonal
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  const Dense dense = assembleDense(p);
  Orderer orderer(sys);
  REQUIRE(orderer.md.compute(sys.system, {}, &orderer.ordering) == Status::kOk);
  Solver solver;
  REQUIRE(solver.initDenseBound(p) == Status::kOk);
  REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
  const VectorXd x = solveX(solver.qr, p.totalDim());
  CHECK((dense.A * x - dense.b).norm() <= kTol * dense.b.norm());
  CHECK(solver.qr.residualSquaredNorm() <= 1e-20 * dense.b.squaredNorm());
}

TEST_CASE("SparseQr with damping equals the dense solve of the stacked system A over diag(damping)", "[linear][sparse_qr]") {
  std::mt19937 rng(1717);
  const std::uint32_t sizes[][2] = {{1, 1}, {4, 5}, {12, 20}, {25, 35}};
  std::uniform_real_distribution<double> lambda(0.05, 3.0);
  for (const auto& size : sizes) {
    const ProblemSpec p = randomProblem(rng, size[0], size[1]);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    const std::uint32_t n = p.totalDim();
    VectorXd damping(n);
    for (std::uint32_t i = 0; i < n; ++i) damping(i) = lambda(rng);
    MatrixXd Ad(dense.A.rows() + n, n);
    Ad << dense.A, MatrixXd(damping.asDiagonal());
    VectorXd bd(dense.b.size() + n);
    bd << dense.b, VectorXd::Zero(n);
    const VectorXd x_ref = denseSolve(Ad, bd);
    const double min_cost = (Ad * x_ref - bd).squaredNorm();
    // The undamped solution must differ, or this test could not tell damping from no damping.
    // (Both are dense double solves: the margin is against the comparison tolerance, capped so
    // that a float build's looser tolerance does not ask for more than damping can change.)
    REQUIRE(relErr(denseSolve(dense.A, dense.b), x_ref) > std::min(1e3 * kTol, 0.05));
    std::vector<Scalar> dmp(n);
    for (std::uint32_t i = 0; i < n; ++i) dmp[i] = static_cast<Scalar>(damping(i));
    for (OrderKind kind : kAllOrders) {
      INFO(size[0] << " variables, ordering: " << name(kind));
      Orderer orderer(sys);
      makeOrdering(kind, p, sys.system, orderer, rng);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      REQUIRE(solver.qr.factorize(sys.system, orderer.ordering, dmp.data()) == Status::kOk);
      CHECK(relErr(solveX(solver.qr, n), x_ref) <= kTol);
      CHECK(std::abs(solver.qr.residualSquaredNorm() - min_cost) <= kTol * min_cost);
      checkFactorization(p, dense, solver.qr, orderer.ordering, &damping);
      // Handing factorize the column squares it would compute itself changes nothing.
      std::vector<Scalar> squares(n);
      sys.system.columnSquaredNorms(squares.data());
      std::vector<Scalar> x_given(n), x_own(n);
      REQUIRE(solver.qr.solve(x_own.data()) == Status::kOk);
      REQUIRE(solver.qr.factorize(sys.system, orderer.ordering, dmp.data(), squares.data()) == Status::kOk);
      REQUIRE(solver.qr.solve(x_given.data()) == Status::kOk);
      CHECK(x_given == x_own);
      // The same solver, factorized again without damping, gives the undamped answer.
      REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
      CHECK(relErr(solveX(solver.qr, n), denseSolve(dense.A, dense.b)) <= kTol);
    }
  }
}

TEST_CASE("SparseQr: damping determines variables the factors leave free", "[linear][sparse_qr]") {
  std::mt19937 rng(31);
  ProblemSpec p;
  p.dims = {2, 3, 1, 2};
  p.addFactor({0, 1}, 2, rng);  // 2 rows for 5 unknowns
  p.addFactor({3}, 1, rng);     // variable 2 has no rows at all
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  const Dense dense = assembleDense(p);
  const std::uint32_t n = p.totalDim();
  VectorXd damping = VectorXd::Constant(n, 0.5);
  MatrixXd Ad(dense.A.rows() + n, n);
  Ad << dense.A, MatrixXd(damping.asDiagonal());
  VectorXd bd(dense.b.size() + n);
  bd << dense.b, VectorXd::Zero(n);
  const VectorXd x_ref = denseSolve(Ad, bd);
  std::vector<Scalar> dmp(n, Scalar(0.5));
  for (OrderKind kind : {OrderKind::kNatural, OrderKind::kReversed, OrderKind::kMinimumDegree}) {
    INFO("ordering: " << name(kind));
    Orderer orderer(sys);
    makeOrdering(kind, p, sys.system, orderer, rng);
    Solver solver;
    REQUIRE(solver.initDenseBound(p) == Status::kOk);
    CHECK(solver.qr.factorize(sys.system, orderer.ordering) == Status::kSingular);
    REQUIRE(solver.qr.factorize(sys.system, orderer.ordering, dmp.data()) == Status::kOk);
    CHECK(relErr(solveX(solver.qr, n), x_ref) <= kTol);
  }
}

TEST_CASE("SparseQr: the last group's conditionals give the Schur complement of A^T A", "[linear][sparse_qr]") {
  // With the last group L eliminated last, its conditionals form the square-root information of
  // the marginal on L: R_L^T R_L == H_LL - H_LP H_PP^-1 H_PL and R_L^T d_L == g_L - H_LP H_PP^-1 g_P.
  std::mt19937 rng(2025);
  struct Case {
    ProblemSpec p;
    std::vector<std::uint8_t> flags;
  };
  std::vector<Case> cases;
  for (std::uint32_t poses : {2u, 6u, 15u}) {
    // "poses first, landmarks last" on a SLAM-shaped problem ...
    Case c{slamProblem(rng, poses, poses + 3), {}};
    for (std::size_t v = 0; v < c.p.dims.size(); ++v) c.flags.push_back(v >= poses ? 1 : 0);
    cases.push_back(std::move(c));
  }
  for (std::uint32_t nv : {5u, 20u}) {
    // ... and a random group on a random problem.
    Case c{randomProblem(rng, nv, nv + 10), {}};
    for (std::size_t v = 0; v < nv; ++v) c.flags.push_back(rng() % 3 == 0 ? 1 : 0);
    c.flags[0] = 1;
    c.flags[1] = 0;
    cases.push_back(std::move(c));
  }
  for (const Case& c : cases) {
    const ProblemSpec& p = c.p;
    const std::uint32_t nv = static_cast<std::uint32_t>(p.dims.size());
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    const std::vector<std::uint32_t> off = p.offsets();
    // Index sets (original coordinates) and the L group's own coordinates.
    std::vector<int> idx_p, idx_l;
    std::vector<std::uint32_t> local_off(nv, 0);
    for (VarIndex v = 0; v < nv; ++v) {
      if (c.flags[v] != 0) local_off[v] = static_cast<std::uint32_t>(idx_l.size());
      for (std::uint32_t j = 0; j < p.dims[v]; ++j) (c.flags[v] != 0 ? idx_l : idx_p).push_back(static_cast<int>(off[v] + j));
    }
    const MatrixXd H = dense.A.transpose() * dense.A;
    const VectorXd g = dense.A.transpose() * dense.b;
    const MatrixXd Hpp = H(idx_p, idx_p), Hpl = H(idx_p, idx_l), Hll = H(idx_l, idx_l);
    const auto ldlt = Hpp.ldlt();
    const MatrixXd S = Hll - Hpl.transpose() * ldlt.solve(Hpl);
    const VectorXd gs = g(idx_l) - Hpl.transpose() * ldlt.solve(VectorXd(g(idx_p)));

    for (int variant = 0; variant < 2; ++variant) {
      INFO(nv << " variables, " << idx_l.size() << " last-group unknowns, "
              << (variant == 0 ? "minimum degree with last group" : "explicit: unflagged in order, then flagged reversed"));
      Orderer orderer(sys);
      if (variant == 0) {
        REQUIRE(orderer.md.compute(sys.system, Span<const std::uint8_t>(c.flags.data(), c.flags.size()), &orderer.ordering) == Status::kOk);
        REQUIRE(isPermutation(orderer.ordering, nv));
      } else {
        std::vector<VarIndex> order;
        for (VarIndex v = 0; v < nv; ++v)
          if (c.flags[v] == 0) order.push_back(v);
        for (VarIndex v = nv; v-- > 0;)
          if (c.flags[v] != 0) order.push_back(v);
        REQUIRE(orderer.set(order) == Status::kOk);
      }
      checkLastGroup(orderer.ordering, c.flags);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
      const Eigen::Index nl = static_cast<Eigen::Index>(idx_l.size());
      MatrixXd RL = MatrixXd::Zero(nl, nl);
      VectorXd dL = VectorXd::Zero(nl);
      for (VarIndex v = 0; v < nv; ++v) {
        if (c.flags[v] == 0) continue;
        const ConditionalView cond = solver.qr.conditional(v);
        REQUIRE(cond.keys[0] == v);
        std::uint32_t col = 0;
        for (std::uint32_t k = 0; k < cond.num_keys; ++k) {
          const VarIndex u = cond.keys[k];
          REQUIRE(c.flags[u] != 0);  // a last-group conditional only involves the last group
          if (k > 0) REQUIRE(orderer.ordering.position(u) > orderer.ordering.position(v));
          for (std::uint32_t j = 0; j < p.dims[u]; ++j, ++col)
            for (std::uint32_t i = 0; i < cond.rows; ++i) RL(local_off[v] + i, local_off[u] + j) = cond.at(i, col);
        }
        for (std::uint32_t i = 0; i < cond.rows; ++i) dL(local_off[v] + i) = cond.rhs(i);
      }
      CHECK((RL.transpose() * RL - S).norm() <= kTol * S.norm());
      CHECK((RL.transpose() * dL - gs).norm() <= kTol * (gs.norm() + S.norm()));
    }
  }
}

TEST_CASE("SparseQr: undetermined variables give kSingular and never crash", "[linear][sparse_qr]") {
  std::mt19937 rng(77);
  auto expectSingular = [&](const ProblemSpec& p, const char* what) {
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    for (OrderKind kind : {OrderKind::kNatural, OrderKind::kReversed, OrderKind::kRandom, OrderKind::kMinimumDegree}) {
      INFO(what << ", ordering: " << name(kind));
      Orderer orderer(sys);
      makeOrdering(kind, p, sys.system, orderer, rng);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      CHECK(solver.qr.factorize(sys.system, orderer.ordering) == Status::kSingular);
      // No factorization to solve with.
      std::vector<Scalar> x(p.totalDim(), 0);
      CHECK(solver.qr.solve(x.data()) != Status::kOk);
    }
  };
  SECTION("a variable that no factor touches") {
    ProblemSpec p = randomProblem(rng, 6, 8);
    p.dims.push_back(2);  // variable 6: declared, never used
    expectSingular(p, "variable without rows");
  }
  SECTION("a variable with fewer rows than its dimension") {
    ProblemSpec p = randomProblem(rng, 5, 4);
    p.dims.push_back(3);
    p.addFactor({5}, 2, rng);  // 2 rows for 3 unknowns
    expectSingular(p, "2 rows for a 3-dim variable");
  }
  SECTION("a variable whose own rows are rank deficient") {
    ProblemSpec p;
    p.dims = {2, 1};
    p.addFactor({1}, 1, rng);
    p.addFactor({0}, 4, rng);
    FactorSpec& f = p.factors.back();  // column 1 = -3 * column 0
    for (std::uint32_t r = 0; r < 4; ++r) f.data[r * 3 + 1] = -3 * f.data[r * 3 + 0];
    expectSingular(p, "rank-1 rows on a 2-dim variable");
  }
  SECTION("a variable with all-zero rows") {
    ProblemSpec p = randomProblem(rng, 4, 4);
    p.dims.push_back(2);
    p.addFactor({4}, 3, rng);
    for (std::uint32_t r = 0; r < 3; ++r) p.factors.back().data[r * 3] = p.factors.back().data[r * 3 + 1] = 0;
    expectSingular(p, "zero rows");
  }
}

TEST_CASE("SparseQr: rank deficiency that only shows after elimination is kSingular", "[linear][sparse_qr]") {
  // x0 (dim 2) and x1 (dim 1) share one 3-row factor whose x1 column lies in the span of the x0
  // columns, and nothing else constrains x1: the direction (x0 = -c, x1 = 1) is free. Eliminating
  // x0 first leaves x1 a contribution row that is pure rounding noise; it must not be taken for
  // information (the solution would be ~1e15).
  std::mt19937 rng(77);
  for (int trial = 0; trial < 3; ++trial) {
    ProblemSpec p;
    p.dims = {2, 1};
    p.addFactor({0, 1}, 3, rng);
    FactorSpec& f = p.factors.back();
    for (std::uint32_t r = 0; r < 3; ++r) f.data[r * 4 + 2] = 0.7 * f.data[r * 4 + 0] - 1.3 * f.data[r * 4 + 1];
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    for (OrderKind kind : {OrderKind::kNatural, OrderKind::kReversed}) {
      INFO("trial " << trial << ", ordering: " << name(kind));
      Orderer orderer(sys);
      makeOrdering(kind, p, sys.system, orderer, rng);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      const Status st = solver.qr.factorize(sys.system, orderer.ordering);
      CHECK(st == Status::kSingular);
      if (st == Status::kOk) {
        const VectorXd x = solveX(solver.qr, 3);
        UNSCOPED_INFO("factorize returned ok; solution " << x.transpose());
        CHECK(x.norm() < 1e6);
      }
    }
  }
}

TEST_CASE("SparseQr: a failed factorization leaves the solver reusable", "[linear][sparse_qr]") {
  std::mt19937 rng(5);
  ProblemSpec bad = randomProblem(rng, 5, 5);
  bad.dims.push_back(1);
  const ProblemSpec good = randomProblem(rng, 6, 9);
  System sys_bad, sys_good;
  REQUIRE(sys_bad.build(bad) == Status::kOk);
  REQUIRE(sys_good.build(good) == Status::kOk);
  Orderer orderer(6);
  REQUIRE(orderer.ordering.setNatural(6) == Status::kOk);
  Solver solver;
  REQUIRE(solver.init(6, 20, denseFillBytes(std::max(good.totalDim(), bad.totalDim()), 4)) == Status::kOk);
  REQUIRE(solver.qr.factorize(sys_bad.system, orderer.ordering) == Status::kSingular);
  REQUIRE(solver.qr.factorize(sys_good.system, orderer.ordering) == Status::kOk);
  const Dense dense = assembleDense(good);
  CHECK(relErr(solveX(solver.qr, good.totalDim()), denseSolve(dense.A, dense.b)) <= kTol);
}

TEST_CASE("SparseQr: workspace exhaustion is kOutOfMemory and the high-water mark is enough and compaction is correct",
          "[linear][sparse_qr]") {
  std::mt19937 rng(9001);
  const ProblemSpec p = randomProblem(rng, 30, 50);
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  const Dense dense = assembleDense(p);
  const VectorXd x_ref = denseSolve(dense.A, dense.b);
  const std::uint32_t n = p.totalDim();
  for (OrderKind kind : {OrderKind::kNatural, OrderKind::kMinimumDegree}) {
    INFO("ordering: " << name(kind));
    Orderer orderer(sys);
    makeOrdering(kind, p, sys.system, orderer, rng);

    {  // a tiny workspace
      for (std::size_t bytes : {std::size_t(0), std::size_t(16), std::size_t(64), std::size_t(200)}) {
        Solver solver;
        REQUIRE(solver.init(p, bytes) == Status::kOk);
        CHECK(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOutOfMemory);
        std::vector<Scalar> x(n, 0);
        CHECK(solver.qr.solve(x.data()) != Status::kOk);
      }
    }
    {  // the high-water mark, and below it
      Solver big;
      REQUIRE(big.initDenseBound(p) == Status::kOk);
      REQUIRE(big.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
      const std::size_t high_water = big.qr.workspaceHighWater();
      REQUIRE(high_water > 0);
      REQUIRE(high_water <= big.qr.workspaceCapacity());
      CHECK(relErr(solveX(big.qr, n), x_ref) <= kTol);

      // A workspace of the measured high-water mark holds the same problem again.
      for (std::size_t bytes : {high_water, high_water + 16, high_water + 100}) {
        INFO("workspace " << bytes << " bytes, high water " << high_water);
        Solver solver;
        REQUIRE(solver.init(p, bytes) == Status::kOk);
        REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
        CHECK(relErr(solveX(solver.qr, n), x_ref) <= kTol);
        CHECK(solver.qr.workspaceHighWater() <= bytes);
      }

      // The counting mode predicted exactly that peak, from the structure alone.
      std::size_t counted = 0;
      REQUIRE(big.qr.countWorkspace(sys.system, orderer.ordering, /*damped=*/false, &counted) == Status::kOk);
      CHECK(counted == high_water);

      // Shrink until it fails: every success below the high-water mark (compaction and the
      // compressing stack at work) must still be the right answer.
      bool failed = false;
      int tries = 0;
      for (std::size_t bytes = high_water - 16; bytes > 64; bytes = bytes * 95 / 100, ++tries) {
        Solver solver;
        REQUIRE(solver.init(p, bytes) == Status::kOk);
        const Status st = solver.qr.factorize(sys.system, orderer.ordering);
        INFO("workspace " << bytes << " bytes (high water without pressure " << high_water << ")");
        if (st == Status::kOutOfMemory) {
          failed = true;
          std::vector<Scalar> x(n, 0);
          CHECK(solver.qr.solve(x.data()) != Status::kOk);
          break;
        }
        REQUIRE(st == Status::kOk);
        CHECK(solver.qr.workspaceHighWater() <= bytes);
        CHECK(relErr(solveX(solver.qr, n), x_ref) <= kTol);
        CHECK(std::abs(solver.qr.residualSquaredNorm() - (dense.A * x_ref - dense.b).squaredNorm()) <=
              kTol * dense.b.squaredNorm());
        if (tries % 3 == 0) checkFactorization(p, dense, solver.qr, orderer.ordering);
      }
      CHECK(failed);
    }
  }
}

TEST_CASE("SparseQr: a tall front compresses below the counted peak and stays exact", "[linear][sparse_qr]") {
  // One variable with many rows (a pose seen a hundred times): the staircase stack holds them all,
  // the compressing one only front + tallest block + damping rows.
  std::mt19937 rng(77);
  ProblemSpec p;
  p.dims = {3, 2, 2, 2};
  for (int i = 0; i < 120; ++i) p.addFactor({0, static_cast<VarIndex>(1 + i % 3)}, 2, rng);
  p.addFactor({1}, 2, rng);
  p.addFactor({2}, 2, rng);
  p.addFactor({3}, 2, rng);
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  const Dense dense = assembleDense(p);
  const VectorXd x_ref = denseSolve(dense.A, dense.b);
  Orderer orderer(4);
  REQUIRE(orderer.ordering.setNatural(4) == Status::kOk);
  Solver big;
  REQUIRE(big.initDenseBound(p) == Status::kOk);
  std::size_t counted = 0;
  REQUIRE(big.qr.countWorkspace(sys.system, orderer.ordering, false, &counted) == Status::kOk);
  Solver solver;
  REQUIRE(solver.init(p, counted / 2) == Status::kOk);
  REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
  CHECK(solver.qr.workspaceHighWater() <= counted / 2);
  CHECK(relErr(solveX(solver.qr, p.totalDim()), x_ref) <= kTol);
}

TEST_CASE("SparseQr: a dense-fill workspace holds any ordering damped or not", "[linear][sparse_qr]") {
  std::mt19937 rng(123);
  for (int trial = 0; trial < 3; ++trial) {
    ProblemSpec p = randomProblem(rng, 14, 25);
    // One wide factor on many variables, to force dense fill.
    std::vector<VarIndex> keys;
    for (VarIndex v = 0; v < 14; v += 2) keys.push_back(v);
    p.addFactor(keys, 6, rng);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    std::vector<Scalar> dmp(p.totalDim(), Scalar(0.3));
    for (OrderKind kind : kAllOrders) {
      for (int damped = 0; damped < 2; ++damped) {
        INFO("trial " << trial << ", ordering " << name(kind) << (damped ? ", damped" : ""));
        Orderer orderer(sys);
        makeOrdering(kind, p, sys.system, orderer, rng);
        Solver solver;
        REQUIRE(solver.initDenseBound(p) == Status::kOk);
        REQUIRE(solver.qr.factorize(sys.system, orderer.ordering, damped ? dmp.data() : nullptr) == Status::kOk);
        if (!damped) CHECK(relErr(solveX(solver.qr, p.totalDim()), denseSolve(dense.A, dense.b)) <= kTol);
      }
    }
  }
}

TEST_CASE("SparseQr: more variables or factors than its capacity is kCapacityExceeded", "[linear][sparse_qr]") {
  std::mt19937 rng(4);
  const ProblemSpec p = randomProblem(rng, 6, 5);  // 6 variables, 11 factors
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  Orderer orderer(6);
  REQUIRE(orderer.ordering.setNatural(6) == Status::kOk);
  const std::size_t ws = denseFillBytes(p.totalDim(), p.maxRows());
  {
    Solver solver;
    REQUIRE(solver.init(5, 11, ws) == Status::kOk);
    CHECK(solver.qr.factorize(sys.system, orderer.ordering) == Status::kCapacityExceeded);
  }
  {
    Solver solver;
    REQUIRE(solver.init(6, 10, ws) == Status::kOk);
    CHECK(solver.qr.factorize(sys.system, orderer.ordering) == Status::kCapacityExceeded);
  }
  {
    Solver solver;  // exactly enough
    REQUIRE(solver.init(6, 11, ws) == Status::kOk);
    CHECK(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
  }
  {
    // An ordering that does not cover the system.
    Solver solver;
    REQUIRE(solver.init(6, 11, ws) == Status::kOk);
    Orderer short_order(6);
    REQUIRE(short_order.ordering.setNatural(5) == Status::kOk);
    CHECK(solver.qr.factorize(sys.system, short_order.ordering) == Status::kInvalidArgument);
  }
  SECTION("MinimumDegree and Ordering capacities") {
    Orderer small(5);
    CHECK(small.md.compute(sys.system, {}, &small.ordering) == Status::kCapacityExceeded);
    CHECK(small.ordering.setNatural(6) == Status::kCapacityExceeded);
    const std::vector<VarIndex> six = {0, 1, 2, 3, 4, 5};
    CHECK(small.set(six) == Status::kCapacityExceeded);
    Orderer ok(sys);
    const std::vector<std::uint8_t> wrong_size_flags = {1, 0, 1};
    CHECK(ok.md.compute(sys.system, Span<const std::uint8_t>(wrong_size_flags.data(), 3), &ok.ordering) ==
          Status::kInvalidArgument);
    CHECK(ok.md.compute(sys.system, {}, nullptr) == Status::kInvalidArgument);
  }
  SECTION("not initialized") {
    SparseQr qr;
    CHECK(qr.factorize(sys.system, orderer.ordering) == Status::kNotInitialized);
  }
  SECTION("init on a buffer that is too small") {
    SparseQrCapacity cap;
    cap.max_variables = 6;
    cap.max_factors = 11;
    cap.workspace_bytes = ws;
    std::vector<unsigned char> buffer(SparseQr::requiredBytes(cap) / 2);
    Arena arena(buffer.data(), buffer.size());
    SparseQr qr;
    CHECK(qr.init(arena, cap) == Status::kOutOfMemory);
  }
}

TEST_CASE("Ordering::set accepts exactly the permutations", "[linear][ordering]") {
  Orderer o(6);
  const std::vector<std::vector<VarIndex>> bad = {
      {0, 0, 1}, {1, 2, 3}, {0, 1, 2, 2}, {5}, {0, 2, 2, 1, 4, 5}, {3, 1, 0, 6, 2, 4},
  };
  for (const auto& order : bad) {
    INFO("order of size " << order.size() << " starting " << order[0]);
    CHECK(o.set(order) == Status::kInvalidArgument);
  }
  const std::vector<VarIndex> good = {3, 0, 5, 1, 4, 2};
  REQUIRE(o.set(good) == Status::kOk);
  REQUIRE(o.ordering.size() == 6);
  for (std::uint32_t s = 0; s < 6; ++s) {
    CHECK(o.ordering.at(s) == good[s]);
    CHECK(o.ordering.position(good[s]) == s);
  }
  CHECK(o.set({}) == Status::kOk);
  CHECK(o.ordering.size() == 0);
  const std::vector<VarIndex> single = {0};
  CHECK(o.set(single) == Status::kOk);
  REQUIRE(o.ordering.setNatural(4) == Status::kOk);
  for (std::uint32_t s = 0; s < 4; ++s) CHECK((o.ordering.at(s) == s && o.ordering.position(s) == s));
}

TEST_CASE("MinimumDegree: a permutation with the flagged group last for random flags", "[linear][ordering]") {
  std::mt19937 rng(606);
  for (int trial = 0; trial < 10; ++trial) {
    const std::uint32_t nv = 1 + static_cast<std::uint32_t>(rng() % 90);  // crosses the 64-bit word boundary
    const ProblemSpec p = randomProblem(rng, nv, nv + 3);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    std::vector<std::uint8_t> flags(nv);
    for (auto& f : flags) f = static_cast<std::uint8_t>(rng() % 2 ? 0 : 1 + rng() % 255);
    Orderer o(sys);
    REQUIRE(o.md.compute(sys.system, Span<const std::uint8_t>(flags.data(), flags.size()), &o.ordering) == Status::kOk);
    CHECK(isPermutation(o.ordering, nv));
    checkLastGroup(o.ordering, flags);
    REQUIRE(o.md.compute(sys.system, {}, &o.ordering) == Status::kOk);
    CHECK(isPermutation(o.ordering, nv));
  }
  SECTION("a chain is ordered without fill: from an end, never from the middle") {
    // A path graph 0-1-...-9 with a unary factor on each: minimum degree starts at an end.
    std::mt19937 r(1);
    ProblemSpec p;
    p.dims.assign(10, 2);
    for (VarIndex v = 0; v < 10; ++v) p.addFactor({v}, 2, r);
    for (VarIndex v = 1; v < 10; ++v) p.addFactor({v - 1, v}, 2, r);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    Orderer o(sys);
    REQUIRE(o.md.compute(sys.system, {}, &o.ordering) == Status::kOk);
    CHECK((o.ordering.at(0) == 0 || o.ordering.at(0) == 9));
    // With no fill every conditional has at most 2 neighbours' worth of separator.
    Solver solver;
    REQUIRE(solver.initDenseBound(p) == Status::kOk);
    REQUIRE(solver.qr.factorize(sys.system, o.ordering) == Status::kOk);
    for (VarIndex v = 0; v < 10; ++v) CHECK(solver.qr.conditional(v).num_keys <= 3);
  }
}

namespace {

// Minimum degree written the plainest way: explicit neighbour sets, every degree recounted after
// every elimination, the least (first group first, then dimension-weighted degree, then index).
std::vector<VarIndex> referenceMinimumDegree(const ProblemSpec& p, const std::vector<std::uint8_t>& last) {
  const std::size_t n = p.dims.size();
  std::vector<std::set<VarIndex>> adj(n);
  for (const FactorSpec& f : p.factors)
    for (VarIndex a : f.keys)
      for (VarIndex b : f.keys)
        if (a != b) adj[a].insert(b);
  std::vector<bool> done(n, false);
  std::vector<VarIndex> order;
  for (std::size_t step = 0; step < n; ++step) {
    std::size_t best = n;
    std::tuple<bool, std::uint32_t> best_key{};
    for (std::size_t v = 0; v < n; ++v) {
      if (done[v]) continue;
      std::uint32_t degree = 0;
      for (VarIndex u : adj[v]) degree += p.dims[u];
      const std::tuple<bool, std::uint32_t> key{!last.empty() && last[v] != 0, degree};
      if (best == n || key < best_key) {
        best = v;
        best_key = key;
      }
    }
    done[best] = true;
    order.push_back(static_cast<VarIndex>(best));
    for (VarIndex u : adj[best]) {
      for (VarIndex w : adj[best])
        if (w != u) adj[u].insert(w);
      adj[u].erase(static_cast<VarIndex>(best));
    }
    adj[best].clear();
  }
  return order;
}

}  // namespace

TEST_CASE("MinimumDegree equals a plain recount-everything minimum degree", "[linear][ordering]") {
  std::mt19937 rng(606);
  for (int trial = 0; trial < 40; ++trial) {
    const std::uint32_t nv = 1 + static_cast<std::uint32_t>(rng() % 150);
    const ProblemSpec p = trial % 2 ? randomProblem(rng, nv, nv) : slamProblem(rng, 1 + nv / 3, 1 + nv / 4);
    const std::uint32_t vars = static_cast<std::uint32_t>(p.dims.size());
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    std::vector<std::uint8_t> flags;
    if (trial % 3 == 0)
      for (std::uint32_t v = 0; v < vars; ++v) flags.push_back(static_cast<std::uint8_t>(rng() % 4 == 0));
    Orderer o(sys);
    REQUIRE(o.md.compute(sys.system, Span<const std::uint8_t>(flags.data(), flags.size()), &o.ordering) == Status::kOk);
    const std::vector<VarIndex> ref = referenceMinimumDegree(p, flags);
    std::vector<VarIndex> got;
    for (std::uint32_t i = 0; i < vars; ++i) got.push_back(o.ordering.at(i));
    INFO("trial " << trial << ", " << vars << " variables");
    CHECK(got == ref);
  }
}

namespace {

std::vector<VarIndex> orderOf(const Ordering& o) {
  std::vector<VarIndex> order;
  for (std::uint32_t i = 0; i < o.size(); ++i) order.push_back(o.at(i));
  return order;
}

// Orders `p` with a MinimumDegree sized exactly for it (a buffer of exactly requiredBytes) and
// checks the order against the reference. Returns how often the element pool was compacted.
std::uint32_t checkAgainstReference(const ProblemSpec& p, const std::vector<std::uint8_t>& flags) {
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  Orderer o(sys);
  REQUIRE(o.md.compute(sys.system, Span<const std::uint8_t>(flags.data(), flags.size()), &o.ordering) == Status::kOk);
  REQUIRE(isPermutation(o.ordering, static_cast<std::uint32_t>(p.dims.size())));
  CHECK(orderOf(o.ordering) == referenceMinimumDegree(p, flags));
  return o.md.collections();
}

// A SLAM window: a pose chain with landmarks (slamProblem) and a dense prior on the first pose and
// the first `prior_landmarks` landmarks, as the sliding window's marginalization leaves it.
ProblemSpec slamWithPrior(std::mt19937& rng, std::uint32_t poses, std::uint32_t landmarks, std::uint32_t prior_landmarks) {
  ProblemSpec p = slamProblem(rng, poses, landmarks);
  std::vector<VarIndex> keys = {0};
  for (std::uint32_t j = 0; j < prior_landmarks && j < landmarks; ++j) keys.push_back(poses + j);
  std::shuffle(keys.begin(), keys.end(), rng);
  p.addFactor(keys, 1, rng);
  return p;
}

// MinimumDegree's arrays for `c`, as ordering.hpp states them: 41 bytes per variable, 8 per factor
// and 8 per key. requiredBytes() adds at most kMaxPadding of alignment.
std::uint64_t arrayBytes(const LinearSystemCapacity& c) {
  return 41 * std::uint64_t(c.max_variables) + 8 * std::uint64_t(c.max_factors) + 8 * std::uint64_t(c.max_keys);
}
constexpr std::uint64_t kMaxPadding = 32;

std::vector<std::uint8_t> randomFlags(std::mt19937& rng, std::size_t n, int one_in) {
  std::vector<std::uint8_t> flags(n);
  for (auto& f : flags) f = rng() % one_in == 0 ? static_cast<std::uint8_t>(1 + rng() % 255) : 0;
  return flags;
}

}  // namespace

TEST_CASE("MinimumDegree equals the recount on SLAM shapes, dense priors, duplicates, isolated variables and groups",
          "[linear][ordering]") {
  std::mt19937 rng(2024);
  SECTION("pose chains with landmarks and a dense prior, free and landmarks last") {
    for (int trial = 0; trial < 12; ++trial) {
      const std::uint32_t poses = 2 + static_cast<std::uint32_t>(rng() % 60);
      const std::uint32_t landmarks = 1 + static_cast<std::uint32_t>(rng() % 40);
      const ProblemSpec p = slamWithPrior(rng, poses, landmarks, 1 + static_cast<std::uint32_t>(rng() % landmarks));
      INFO("trial " << trial << ": " << poses << " poses, " << landmarks << " landmarks");
      checkAgainstReference(p, {});
      std::vector<std::uint8_t> landmarks_last(p.dims.size(), 0);
      for (std::uint32_t j = 0; j < landmarks; ++j) landmarks_last[poses + j] = 1;
      checkAgainstReference(p, landmarks_last);
      checkAgainstReference(p, randomFlags(rng, p.dims.size(), 3));
    }
  }
  SECTION("a prior over every variable") {
    for (std::uint32_t n : {1u, 2u, 3u, 40u, 130u}) {
      ProblemSpec p = slamProblem(rng, n, 0);
      std::vector<VarIndex> all(n);
      std::iota(all.begin(), all.end(), 0u);
      std::shuffle(all.begin(), all.end(), rng);
      p.addFactor(all, 1, rng);
      INFO(n << " variables");
      checkAgainstReference(p, {});
      checkAgainstReference(p, randomFlags(rng, n, 2));
    }
  }
  SECTION("the same key sets in several factors, in any key order") {
    for (int trial = 0; trial < 10; ++trial) {
      ProblemSpec p = randomProblem(rng, 2 + static_cast<std::uint32_t>(rng() % 80), 40, trial % 2 == 0);
      const std::size_t originals = p.factors.size();
      for (std::size_t f = 0; f < originals; ++f) {
        if (rng() % 2 != 0) continue;
        std::vector<VarIndex> keys = p.factors[f].keys;
        std::shuffle(keys.begin(), keys.end(), rng);
        p.addFactor(keys, 1, rng);
      }
      INFO("trial " << trial << ", " << p.dims.size() << " variables");
      checkAgainstReference(p, {});
      checkAgainstReference(p, randomFlags(rng, p.dims.size(), 4));
    }
  }
  SECTION("variables in no factor, a system with no factor, a single variable") {
    for (int trial = 0; trial < 10; ++trial) {
      ProblemSpec p = randomProblem(rng, 1 + static_cast<std::uint32_t>(rng() % 60), static_cast<std::uint32_t>(rng() % 30),
                                    /*unary=*/false);
      for (int extra = 0; extra < 3; ++extra) p.dims.push_back(static_cast<std::uint8_t>(1 + rng() % 3));
      INFO("trial " << trial << ", " << p.dims.size() << " variables, " << p.factors.size() << " factors");
      checkAgainstReference(p, {});
      checkAgainstReference(p, randomFlags(rng, p.dims.size(), 3));
    }
    ProblemSpec none;
    none.dims = {3, 1, 2, 2};
    checkAgainstReference(none, {});
    checkAgainstReference(none, {0, 1, 0, 1});
    ProblemSpec single;
    single.dims = {3};
    checkAgainstReference(single, {});
    checkAgainstReference(single, {1});
    single.addFactor({0}, 3, rng);
    checkAgainstReference(single, {});
    checkAgainstReference(single, {1});
    ProblemSpec empty;
    checkAgainstReference(empty, {});
  }
  SECTION("large cliques and ties: equal dimensions, a ring, everything flagged or nothing") {
    for (int trial = 0; trial < 10; ++trial) {
      const std::uint32_t n = 2 + static_cast<std::uint32_t>(rng() % 100);
      ProblemSpec p;
      p.dims.assign(n, static_cast<std::uint8_t>(1 + trial % 3));
      for (VarIndex v = 0; v < n; ++v) p.addFactor({v, (v + 1) % n == v ? v : (v + 1) % n}, 1, rng);
      for (int c = 0; c < 3; ++c) {
        std::vector<VarIndex> keys;
        const std::uint32_t k = 1 + static_cast<std::uint32_t>(rng() % std::min<std::uint32_t>(n, 16));
        while (keys.size() < k) {
          const VarIndex v = static_cast<VarIndex>(rng() % n);
          if (std::find(keys.begin(), keys.end(), v) == keys.end()) keys.push_back(v);
        }
        p.addFactor(keys, 1, rng);
      }
      INFO("trial " << trial << ", " << n << " variables");
      checkAgainstReference(p, {});
      checkAgainstReference(p, std::vector<std::uint8_t>(n, 1));
      checkAgainstReference(p, std::vector<std::uint8_t>(n, 0));
    }
  }
  SECTION("random problems, many") {
    for (int trial = 0; trial < 60; ++trial) {
      const std::uint32_t nv = 1 + static_cast<std::uint32_t>(rng() % 200);
      const ProblemSpec p = randomProblem(rng, nv, static_cast<std::uint32_t>(rng() % (2 * nv + 1)), trial % 3 != 0);
      INFO("trial " << trial << ", " << nv << " variables");
      checkAgainstReference(p, trial % 2 ? std::vector<std::uint8_t>() : randomFlags(rng, nv, 5));
    }
  }
}

TEST_CASE("MinimumDegree: the element pool is compacted, never exhausted, at the exact capacity", "[linear][ordering]") {
  // A star (every leaf joined to the centre) with the leaves flagged: the centre goes first and
  // its elimination writes a clique of all the leaves while the star's own factors are still in the
  // pool, the most the pool ever has to hold (max_keys + max_variables - 1). Then each leaf's
  // elimination writes the clique again less one leaf: the pool is compacted every few leaves.
  std::mt19937 rng(77);
  for (std::uint32_t leaves : {1u, 2u, 5u, 40u, 200u}) {
    ProblemSpec p;
    p.dims.assign(leaves + 1, 2);
    for (VarIndex v = 1; v <= leaves; ++v) p.addFactor({0, v}, 1, rng);
    std::vector<std::uint8_t> flags(leaves + 1, 1);
    flags[0] = 0;
    INFO(leaves << " leaves");
    const std::uint32_t collections = checkAgainstReference(p, flags);
    CHECK(collections >= leaves / 5);
    checkAgainstReference(p, {});
  }
  // The same with the clique already there: a prior on all the leaves.
  for (std::uint32_t leaves : {3u, 50u}) {
    ProblemSpec p;
    p.dims.assign(leaves + 1, 3);
    std::vector<VarIndex> all;
    for (VarIndex v = 1; v <= leaves; ++v) {
      p.addFactor({v, 0}, 1, rng);
      all.push_back(v);
    }
    p.addFactor(all, 1, rng);
    std::vector<std::uint8_t> flags(leaves + 1, 1);
    flags[0] = 0;
    CHECK(checkAgainstReference(p, flags) > 0);
  }
  // SLAM windows with their dense prior, landmarks last, many sizes: all at the exact capacity.
  for (int trial = 0; trial < 20; ++trial) {
    const std::uint32_t poses = 2 + static_cast<std::uint32_t>(rng() % 80);
    const std::uint32_t landmarks = 1 + static_cast<std::uint32_t>(rng() % 30);
    const ProblemSpec p = slamWithPrior(rng, poses, landmarks, landmarks);
    std::vector<std::uint8_t> flags(p.dims.size(), 0);
    for (std::uint32_t j = 0; j < landmarks; ++j) flags[poses + j] = 1;
    checkAgainstReference(p, flags);
  }
}

TEST_CASE("MinimumDegree: sized larger than the system, reused across systems, same orders", "[linear][ordering]") {
  std::mt19937 rng(31);
  LinearSystemCapacity big;
  big.max_variables = 400;
  big.max_factors = 2000;
  big.max_keys = 6000;
  Orderer o(big);
  for (int trial = 0; trial < 30; ++trial) {
    const ProblemSpec p = trial % 2 ? randomProblem(rng, 1 + static_cast<std::uint32_t>(rng() % 150), 100)
                                    : slamWithPrior(rng, 2 + static_cast<std::uint32_t>(rng() % 100), 1 + static_cast<std::uint32_t>(rng() % 60), 20);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const std::vector<std::uint8_t> flags = trial % 3 ? std::vector<std::uint8_t>() : randomFlags(rng, p.dims.size(), 3);
    REQUIRE(o.md.compute(sys.system, Span<const std::uint8_t>(flags.data(), flags.size()), &o.ordering) == Status::kOk);
    INFO("trial " << trial);
    CHECK(orderOf(o.ordering) == referenceMinimumDegree(p, flags));
  }
}

TEST_CASE("MinimumDegree: capacity, sizing and overflow", "[linear][ordering]") {
  std::mt19937 rng(5);
  const ProblemSpec p = slamWithPrior(rng, 10, 6, 6);
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  SECTION("a system beyond the capacity is kCapacityExceeded, in each of the three counts") {
    for (int which = 0; which < 3; ++which) {
      LinearSystemCapacity cap = sys.cap;
      (which == 0 ? cap.max_variables : which == 1 ? cap.max_factors : cap.max_keys) -= 1;
      Orderer o(cap);
      LinearSystemCapacity ordering_cap = sys.cap;  // the Ordering itself is large enough
      Orderer wide(ordering_cap);
      INFO("which " << which);
      CHECK(o.md.compute(sys.system, {}, &wide.ordering) == Status::kCapacityExceeded);
      CHECK(wide.ordering.size() == 0);  // untouched
    }
    Orderer exact(sys);
    CHECK(exact.md.compute(sys.system, {}, &exact.ordering) == Status::kOk);
    MinimumDegree never_initialized;
    CHECK(never_initialized.compute(sys.system, {}, &exact.ordering) == Status::kCapacityExceeded);
  }
  SECTION("exactly requiredBytes works at any alignment; less than the arrays is kOutOfMemory") {
    const std::size_t bytes = MinimumDegree::requiredBytes(sys.cap);
    REQUIRE(bytes > 0);
    std::vector<unsigned char> buffer(bytes + 8);
    for (std::size_t shift = 0; shift < 8; ++shift) {
      Arena arena(buffer.data() + shift, bytes);
      MinimumDegree md;
      REQUIRE(md.init(arena, sys.cap) == Status::kOk);
      Orderer o(sys);
      REQUIRE(md.compute(sys.system, {}, &o.ordering) == Status::kOk);
      CHECK(orderOf(o.ordering) == referenceMinimumDegree(p, {}));
    }
    // requiredBytes adds the worst alignment padding; at an aligned address the arrays are all.
    REQUIRE(bytes >= arrayBytes(sys.cap));
    CHECK(bytes <= arrayBytes(sys.cap) + kMaxPadding);
    Arena aligned(buffer.data(), arrayBytes(sys.cap));
    MinimumDegree md;
    CHECK(md.init(aligned, sys.cap) == Status::kOk);
    Arena short_arena(buffer.data(), arrayBytes(sys.cap) - 1);
    CHECK(md.init(short_arena, sys.cap) == Status::kOutOfMemory);
    Orderer o(sys);
    CHECK(md.compute(sys.system, {}, &o.ordering) == Status::kCapacityExceeded);  // left unusable
  }
  SECTION("sizes that do not fit: requiredBytes is 0 and init kInvalidArgument") {
    std::vector<LinearSystemCapacity> bad(4);
    bad[0].max_variables = MinimumDegree::kMaxVariables + 1;  // degrees could reach the group bit
    bad[1].max_variables = 2;
    bad[1].max_factors = 0xFFFFFFFFu;  // element ids past 32 bits
    bad[2].max_variables = 2;
    bad[2].max_keys = 0xFFFFFFFEu;  // pool positions past 32 bits
    bad[3].max_variables = 0xFFFFFFFFu;
    for (const LinearSystemCapacity& cap : bad) {
      INFO(cap.max_variables << " variables, " << cap.max_factors << " factors, " << cap.max_keys << " keys");
      CHECK(MinimumDegree::requiredBytes(cap) == 0);
      Arena counter;
      MinimumDegree md;
      CHECK(md.init(counter, cap) == Status::kInvalidArgument);
      unsigned char small[64];
      Arena arena(small, sizeof(small));
      CHECK(md.init(arena, cap) == Status::kInvalidArgument);
    }
    // Within 32-bit indices but past a 32-bit size_t: 8 bytes per key.
    LinearSystemCapacity large;
    large.max_variables = MinimumDegree::kMaxVariables;
    large.max_factors = 0x7FFFFFFFu;
    large.max_keys = 0xF0000000u;
    if (sizeof(std::size_t) == 4) {
      CHECK(MinimumDegree::requiredBytes(large) == 0);
    } else {
      CHECK(MinimumDegree::requiredBytes(large) >= arrayBytes(large));
      CHECK(MinimumDegree::requiredBytes(large) <= arrayBytes(large) + kMaxPadding);
    }
    LinearSystemCapacity largest_ok;
    largest_ok.max_variables = MinimumDegree::kMaxVariables;
    CHECK(MinimumDegree::requiredBytes(largest_ok) > 0);
  }
}

TEST_CASE("MinimumDegree: memory is linear in the keys and variables", "[linear][ordering]") {
  // A 10,000-pose chain (a prior on the first pose, odometry between consecutive ones): the old
  // adjacency bitset needed n^2/8 = 12.5 MB. Now: 41 bytes per variable, 8 per factor and 8 per key
  // and a few of alignment, as ordering.hpp says: 650,014 bytes, 22 per variable and key.
  const std::uint32_t n = 10000;
  std::mt19937 rng(3);
  ProblemSpec p;
  p.dims.assign(n, 3);
  p.addFactor({0}, 3, rng);
  for (VarIndex v = 1; v < n; ++v) p.addFactor({v - 1, v}, 3, rng);
  System sys;
  REQUIRE(sys.build(p) == Status::kOk);
  const LinearSystemCapacity& cap = sys.cap;
  REQUIRE(cap.max_keys == 2 * n - 1);
  const std::size_t bytes = MinimumDegree::requiredBytes(cap);
  CHECK(bytes >= arrayBytes(cap));
  CHECK(bytes <= arrayBytes(cap) + kMaxPadding);
  CHECK(arrayBytes(cap) == 649992);
  CHECK(bytes < 64 * (std::size_t(n) + cap.max_keys));
  CHECK(bytes * 16 < std::size_t(n) * n / 8);  // a nineteenth of the bitset
  // It orders the chain at that size: from the end with the prior, tied degrees to the lowest index.
  Orderer o(sys);
  REQUIRE(o.md.compute(sys.system, {}, &o.ordering) == Status::kOk);
  bool natural = true;
  for (std::uint32_t i = 0; i < n; ++i) natural = natural && o.ordering.at(i) == i;
  CHECK(natural);
  // Grows by the same amounts per item.
  LinearSystemCapacity twice = cap;
  twice.max_variables *= 2;
  twice.max_factors *= 2;
  twice.max_keys *= 2;
  CHECK(MinimumDegree::requiredBytes(twice) - bytes == 41 * std::size_t(cap.max_variables) +
                                                          8 * std::size_t(cap.max_factors) + 8 * std::size_t(cap.max_keys));
}

TEST_CASE("LinearSystem: validation and capacity and views and residual", "[linear][linear_system]") {
  LinearSystemCapacity cap;
  cap.max_variables = 4;
  cap.max_factors = 3;
  cap.max_keys = 5;
  cap.max_scalars = 40;
  std::vector<unsigned char> buffer(LinearSystem::requiredBytes(cap));
  Arena arena(buffer.data(), buffer.size());
  LinearSystem sys;
  FactorView view;
  const VarIndex k01[] = {0, 1};
  CHECK(sys.addFactor(Span<const VarIndex>(k01, 2), 1, &view) == Status::kNotInitialized);
  REQUIRE(sys.init(arena, cap) == Status::kOk);
  const std::uint8_t five[] = {1, 1, 1, 1, 1};
  CHECK(sys.setVariables(Span<const std::uint8_t>(five, 5)) == Status::kCapacityExceeded);
  const std::uint8_t zero_dim[] = {1, 0};
  CHECK(sys.setVariables(Span<const std::uint8_t>(zero_dim, 2)) == Status::kInvalidArgument);
  const std::uint8_t dims[] = {2, 1, 3};
  REQUIRE(sys.setVariables(Span<const std::uint8_t>(dims, 3)) == Status::kOk);
  CHECK(sys.numVariables() == 3);
  CHECK(sys.totalDim() == 6);
  CHECK((sys.offset(0) == 0 && sys.offset(1) == 2 && sys.offset(2) == 3));

  const VarIndex dup[] = {1, 1};
  const VarIndex unknown[] = {0, 3};
  CHECK(sys.addFactor(Span<const VarIndex>(dup, 2), 1, &view) == Status::kInvalidArgument);
  CHECK(sys.addFactor(Span<const VarIndex>(unknown, 2), 1, &view) == Status::kNotFound);
  CHECK(sys.addFactor(Span<const VarIndex>(k01, 2), 0, &view) == Status::kInvalidArgument);
  CHECK(sys.addFactor({}, 1, &view) == Status::kInvalidArgument);
  CHECK(sys.addFactor(Span<const VarIndex>(k01, 2), 1, nullptr) == Status::kInvalidArgument);
  CHECK(sys.numFactors() == 0);

  // Factor 0 on {2, 0}: 2 rows x (5 + 1); factor 1 on {1}: 3 rows x 2. 18 scalars, 3 keys.
  const VarIndex k20[] = {2, 0};
  REQUIRE(sys.addFactor(Span<const VarIndex>(k20, 2), 2, &view) == Status::kOk);
  CHECK((view.rows == 2 && view.cols == 5 && view.num_keys == 2 && view.stride() == 6));
  for (std::uint32_t i = 0; i < 12; ++i) CHECK(view.data[i] == 0);  // zero-filled
  for (std::uint32_t r = 0; r < 2; ++r) {
    for (std::uint32_t c = 0; c < 5; ++c) view.at(r, c) = Scalar(1 + r * 5 + c);
    view.rhs(r) = Scalar(r + 1);
  }
  const VarIndex k1[] = {1};
  REQUIRE(sys.addFactor(Span<const VarIndex>(k1, 1), 3, &view) == Status::kOk);
  for (std::uint32_t r = 0; r < 3; ++r) {
    view.at(r, 0) = Scalar(r + 2);
    view.rhs(r) = Scalar(-1);
  }
  // Capacity: keys (3 used of 5) and scalars (18 used of 40) — a factor needing 3 more keys fails,
  // one needing 30 scalars fails, and nothing changes.
  const VarIndex k012[] = {0, 1, 2};
  CHECK(sys.addFactor(Span<const VarIndex>(k012, 3), 1, &view) == Status::kCapacityExceeded);
  CHECK(sys.addFactor(Span<const VarIndex>(k20, 2), 5, &view) == Status::kCapacityExceeded);
  CHECK(sys.numFactors() == 2);
  REQUIRE(sys.addFactor(Span<const VarIndex>(k01, 2), 1, &view) == Status::kOk);  // 3rd factor: 4 scalars
  view.at(0, 0) = 1;
  view.at(0, 1) = -1;
  view.at(0, 2) = 1;
  view.rhs(0) = 2;
  const VarIndex k2[] = {2};
  CHECK(sys.addFactor(Span<const VarIndex>(k2, 1), 1, &view) == Status::kCapacityExceeded);  // max_factors
  CHECK(sys.numFactors() == 3);

  // The views read back what was written, and residualSquaredNorm is ||A x - b||^2 by hand.
  const FactorView f0 = sys.factor(0);
  CHECK((f0.keys[0] == 2 && f0.keys[1] == 0));
  CHECK(f0.at(1, 4) == 10);
  const Scalar x[6] = {1, -2, 0.5, 0, 2, -1};  // x0 = (1, -2), x1 = 0.5, x2 = (0, 2, -1)
  double expected = 0;
  for (int r = 0; r < 2; ++r) {
    // columns: x2 (3), then x0 (2)
    const double a = (1 + r * 5) * 0.0 + (2 + r * 5) * 2.0 + (3 + r * 5) * -1.0 + (4 + r * 5) * 1.0 + (5 + r * 5) * -2.0;
    expected += (a - (r + 1)) * (a - (r + 1));
  }
  for (int r = 0; r < 3; ++r) expected += ((r + 2) * 0.5 + 1) * ((r + 2) * 0.5 + 1);
  expected += (1 * 1.0 + -1 * -2.0 + 1 * 0.5 - 2) * (1 * 1.0 + -1 * -2.0 + 1 * 0.5 - 2);
  CHECK(sys.residualSquaredNorm(x) == Approx(expected).epsilon(1e-12));

  sys.clearFactors();
  CHECK(sys.numFactors() == 0);
  CHECK(sys.numVariables() == 3);
  CHECK(sys.residualSquaredNorm(x) == 0);
}

TEST_CASE("LinearSystem: columnSquaredNorms is the diagonal of the dense A^T A", "[linear][linear_system]") {
  std::mt19937 rng(31);
  for (std::uint32_t vars : {1u, 7u, 30u}) {
    const ProblemSpec p = randomProblem(rng, vars, 2 * vars);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    std::vector<Scalar> squares(p.totalDim(), Scalar(-1));
    sys.system.columnSquaredNorms(squares.data());
    const VectorXd diagonal = (dense.A.transpose() * dense.A).diagonal();
    for (std::uint32_t i = 0; i < p.totalDim(); ++i)
      CHECK(std::abs(static_cast<double>(squares[i]) - diagonal(i)) <= kTol * std::max(diagonal(i), 1.0));
  }
}

TEST_CASE("SparseQr: scaling the whole system changes neither the solution nor the verdict", "[linear][sparse_qr]") {
  // Least squares is scale invariant: (s A, s b) has the solution of (A, b). Variables wider than
  // 8 are included on purpose (the singularity test must be relative for them too).
  std::mt19937 rng(55);
  ProblemSpec base = randomProblem(rng, 6, 8);
  base.dims.push_back(9);
  base.dims.push_back(12);
  base.addFactor({6}, 9, rng);
  base.addFactor({7}, 12, rng);
  base.addFactor({6, 7, 0}, 4, rng);
  const Dense dense = assembleDense(base);
  const VectorXd x_ref = denseSolve(dense.A, dense.b);
  for (const double s : {1e-14, 1e-9, 1.0, 1e9, 1e14}) {
    ProblemSpec p = base;
    for (FactorSpec& f : p.factors)
      for (double& v : f.data) v *= s;
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    for (OrderKind kind : {OrderKind::kNatural, OrderKind::kMinimumDegree}) {
      INFO("scale " << s << ", ordering: " << name(kind));
      Orderer orderer(sys);
      makeOrdering(kind, p, sys.system, orderer, rng);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      const Status st = solver.qr.factorize(sys.system, orderer.ordering);
      CHECK(st == Status::kOk);
      if (st == Status::kOk) CHECK(relErr(solveX(solver.qr, p.totalDim()), x_ref) <= kTol);
    }
  }
}

TEST_CASE("SparseQr solveNormal applies the dense inverse of A^T A for every ordering", "[linear][sparse_qr]") {
  std::mt19937 rng(909);
  for (const std::uint32_t size : {1u, 4u, 12u, 30u}) {
    const ProblemSpec p = randomProblem(rng, size, size + 3);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    const MatrixXd inverse = (dense.A.transpose() * dense.A).inverse();
    for (OrderKind kind : kAllOrders) {
      INFO(size << " variables, ordering: " << name(kind));
      Orderer orderer(sys);
      (void)makeOrdering(kind, p, sys.system, orderer, rng);
      Solver solver;
      REQUIRE(solver.initDenseBound(p) == Status::kOk);
      REQUIRE(solver.qr.factorize(sys.system, orderer.ordering) == Status::kOk);
      std::vector<Scalar> rhs(p.totalDim());
      for (Scalar& v : rhs) v = std::uniform_real_distribution<Scalar>(-1, 1)(rng);
      std::vector<Scalar> x(p.totalDim());
      REQUIRE(solver.qr.solveNormal(rhs.data(), x.data()) == Status::kOk);
      const VectorXd expected = inverse * toEigen(rhs);
      CHECK(relErr(toEigen(x), expected) <= 1e3 * kTol);
      // In place (rhs and x the same array) gives the same answer.
      REQUIRE(solver.qr.solveNormal(rhs.data(), rhs.data()) == Status::kOk);
      CHECK(relErr(toEigen(rhs), toEigen(x)) <= kTol);
    }
  }
  SparseQr unfactorized;
  Scalar v = 0;
  CHECK(unfactorized.solveNormal(&v, &v) == Status::kNotInitialized);
}

TEST_CASE("SparseQr: the counting mode equals the live peak of the factorization, which then fits exactly",
          "[linear][sparse_qr][memory]") {
  std::mt19937 rng(2026);
  std::vector<ProblemSpec> problems;
  for (int i = 0; i < 6; ++i) problems.push_back(randomProblem(rng, 8 + 4 * i, 10 + 8 * i));
  for (int i = 0; i < 4; ++i) problems.push_back(slamProblem(rng, 10 + 15 * i, 4 + 5 * i));
  {
    // Rank the numbers do not have: a factor repeated with the same values (and a variable whose
    // only rows are those copies) leaves pending factors with fewer pivot rows than the structure
    // allows; they are padded with zero rows, so the memory is still the structure's.
    ProblemSpec p = slamProblem(rng, 12, 6);
    FactorSpec copy = p.factors[5];
    p.factors.push_back(copy);
    p.factors.push_back(copy);
    problems.push_back(p);
  }
  for (std::size_t t = 0; t < problems.size(); ++t) {
    const ProblemSpec& p = problems[t];
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    const Dense dense = assembleDense(p);
    std::vector<Scalar> damping(p.totalDim(), Scalar(0.25));
    for (OrderKind kind : kAllOrders) {
      Orderer orderer(sys);
      makeOrdering(kind, p, sys.system, orderer, rng);
      for (int damped = 0; damped < 2; ++damped) {
        INFO("problem " << t << ", ordering " << name(kind) << (damped ? ", damped" : ""));
        const Scalar* d = damped ? damping.data() : nullptr;
        // The count needs room for keys only: a small workspace does.
        Solver counter;
        REQUIRE(counter.init(p, 64 * 1024) == Status::kOk);
        std::size_t counted = 0;
        REQUIRE(counter.qr.countWorkspace(sys.system, orderer.ordering, damped != 0, &counted) == Status::kOk);
        CHECK(counter.qr.workspaceHighWater() == 0);  // a count is not a use
        // With twice the room (no pressure at all) the live peak is the count.
        Solver big;
        REQUIRE(big.init(p, 2 * counted) == Status::kOk);
        REQUIRE(big.qr.factorize(sys.system, orderer.ordering, d) == Status::kOk);
        CHECK(big.qr.workspaceHighWater() == counted);
        // A workspace of exactly the count: the same solution, the same peak, no compression.
        Solver exact;
        REQUIRE(exact.init(p, counted) == Status::kOk);
        REQUIRE(exact.qr.factorize(sys.system, orderer.ordering, d) == Status::kOk);
        CHECK(exact.qr.workspaceHighWater() == counted);
        if (!damped) CHECK(relErr(solveX(exact.qr, p.totalDim()), denseSolve(dense.A, dense.b)) <= kTol);
        // The count runs in the workspace it predicts (it stores keys only).
        std::size_t recounted = 0;
        REQUIRE(exact.qr.countWorkspace(sys.system, orderer.ordering, damped != 0, &recounted) == Status::kOk);
        CHECK(recounted == counted);
      }
    }
  }
}

TEST_CASE("SparseQr: compressing stacks give the same damped solution as the staircase", "[linear][sparse_qr][memory]") {
  std::mt19937 rng(78);
  for (int trial = 0; trial < 4; ++trial) {
    const ProblemSpec p = trial < 2 ? slamProblem(rng, 12, 20) : randomProblem(rng, 16, 60);
    System sys;
    REQUIRE(sys.build(p) == Status::kOk);
    std::vector<Scalar> damping(p.totalDim(), Scalar(0.1));
    for (OrderKind kind : {OrderKind::kNatural, OrderKind::kMinimumDegree}) {
      Orderer orderer(sys);
      makeOrdering(kind, p, sys.system, orderer, rng);
      Solver counter;
      REQUIRE(counter.init(p, 1 << 16) == Status::kOk);
      std::size_t counted = 0;
      REQUIRE(counter.qr.countWorkspace(sys.system, orderer.ordering, true, &counted) == Status::kOk);
      Solver roomy;
      REQUIRE(roomy.init(p, counted) == Status::kOk);
      REQUIRE(roomy.qr.factorize(sys.system, orderer.ordering, damping.data()) == Status::kOk);
      const VectorXd ref = solveX(roomy.qr, p.totalDim());
      for (std::size_t bytes = counted - 16; bytes > counted / 4; bytes = bytes * 97 / 100) {
        INFO("trial " << trial << ", " << name(kind) << ", workspace " << bytes << " of " << counted);
        Solver tight;
        REQUIRE(tight.init(p, bytes) == Status::kOk);
        const Status st = tight.qr.factorize(sys.system, orderer.ordering, damping.data());
        if (st == Status::kOutOfMemory) break;
        REQUIRE(st == Status::kOk);
        CHECK(relErr(solveX(tight.qr, p.totalDim()), ref) <= kTol);
        CHECK(std::abs(tight.qr.residualSquaredNorm() - roomy.qr.residualSquaredNorm()) <=
              kTol * (1 + roomy.qr.residualSquaredNorm()));
      }
    }
  }
}
