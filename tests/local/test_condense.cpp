// LocalMap::condense: R^T R must equal the Schur complement of the local information matrix onto
// the landmarks, and R^T d the Schur-complemented gradient. The reference is dense: the whole
// Jacobian assembled here from the factors (their Jacobians are checked against finite differences
// in tests/factors), then (a) Eigen's dense Householder QR with the landmarks as last columns and
// (b) the explicit Schur complement of the normal equations.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <map>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/factors/bearing_range.hpp"
#include "ddfsam/factors/noise.hpp"
#include "ddfsam/factors/pose_factors.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/load_local_map.hpp"

using namespace ddfsam;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

struct Fixture {
  sim::CircleScenario scenario;
  Config config;
  std::vector<unsigned char> buffer;
  local::LocalMap map;
  std::vector<unsigned char> graph_buffer;
  condensed::CondensedGraph graph;

  explicit Fixture(int poses, std::uint64_t seed, std::uint32_t graph_capacity = 64) {
    sim::CircleScenarioParams p;
    p.poses = poses;
    p.seed = seed;
    scenario = sim::generateCircleScenario(p);
    config = sim::configFor(scenario);
    buffer.resize(local::LocalMap::requiredBytes(config));
    REQUIRE(map.init(config, buffer.data(), buffer.size()) == Status::kOk);
    REQUIRE(sim::loadIntoLocalMap(scenario, map) == Status::kOk);
    graph_buffer.resize(condensed::CondensedGraph::requiredBytes(graph_capacity));
    Arena arena(graph_buffer.data(), graph_buffer.size());
    REQUIRE(graph.init(arena, graph_capacity) == Status::kOk);
  }
};

// The dense whitened Jacobian A and b = -residual at the map's estimate; columns: poses (3 each,
// in index order), then landmarks (2 each, in increasing id order).
void denseSystem(const Fixture& f, MatrixXd* A, VectorXd* b, std::vector<LandmarkId>* ids) {
  const local::LocalMap& map = f.map;
  ids->clear();
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) ids->push_back(map.landmarkIdAt(k));
  std::sort(ids->begin(), ids->end());
  std::map<LandmarkId, int> column;
  const int np = static_cast<int>(map.numPoses());
  for (std::size_t k = 0; k < ids->size(); ++k) column[(*ids)[k]] = 3 * np + 2 * static_cast<int>(k);
  const int n = 3 * np + 2 * static_cast<int>(ids->size());
  std::vector<Eigen::RowVectorXd> rows;
  std::vector<double> rhs;
  auto addRows = [&](const MatrixXd& block_rows, const VectorXd& r) {
    for (int i = 0; i < block_rows.rows(); ++i) {
      rows.push_back(block_rows.row(i));
      rhs.push_back(-r(i));
    }
  };
  auto pose = [&](int i) { return map.pose(static_cast<local::PoseIndex>(i)).value(); };
  {
    factors::PriorPose2 anchor;  // AnchorSigmas' defaults: 1e-3 on x, y and theta
    REQUIRE(factors::sqrtInformationFromSigmas(Vec3(1e-3, 1e-3, 1e-3), &anchor.sqrt_information) == Status::kOk);
    Mat3 J;
    const Vec3 r = anchor.evaluate(pose(0), &J);
    MatrixXd block = MatrixXd::Zero(3, n);
    block.block(0, 0, 3, 3) = J.cast<double>();
    addRows(block, r.cast<double>());
  }
  for (const sim::Odometry& o : f.scenario.odometry) {
    factors::BetweenPose2 between;
    between.measured = geometry::Pose2(o.delta.x, o.delta.y, o.delta.theta);
    Mat3 info;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) info(r, c) = o.info[r][c];
    REQUIRE(factors::sqrtInformation3(info, &between.sqrt_information) == Status::kOk);
    Mat3 Ji, Jj;
    const Vec3 r = between.evaluate(pose(o.from), pose(o.to), &Ji, &Jj);
    MatrixXd block = MatrixXd::Zero(3, n);
    block.block(0, 3 * o.from, 3, 3) = Ji.cast<double>();
    block.block(0, 3 * o.to, 3, 3) = Jj.cast<double>();
    addRows(block, r.cast<double>());
  }
  for (const sim::BearingRangeMeasurement& m : f.scenario.measurements) {
    factors::BearingRange br;
    REQUIRE(factors::BearingRange::make(m.bearing, m.range, m.sigma_bearing, m.sigma_range, &br) == Status::kOk);
    Vec2 r;
    Mat23 Jp;
    Mat2 Jl;
    REQUIRE(br.evaluate(pose(m.pose), map.landmark(m.landmark).value(), &r, &Jp, &Jl) == Status::kOk);
    MatrixXd block = MatrixXd::Zero(2, n);
    block.block(0, 3 * m.pose, 2, 3) = Jp.cast<double>();
    block.block(0, column[m.landmark], 2, 2) = Jl.cast<double>();
    addRows(block, r.cast<double>());
  }
  A->resize(static_cast<int>(rows.size()), n);
  b->resize(static_cast<int>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    A->row(static_cast<int>(i)) = rows[i];
    (*b)(static_cast<int>(i)) = rhs[i];
  }
}

MatrixXd denseR(const condensed::CondensedGraph& g) {
  const int n = static_cast<int>(g.dim());
  MatrixXd R = MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) R(i, j) = g.R(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
  return R;
}

}  // namespace

TEST_CASE("condense: R^T R and R^T d are the Schur complement onto the landmarks", "[local][condense]") {
  for (std::uint64_t seed : {1u, 2u}) {
    Fixture f(seed == 1 ? 60 : 40, seed);
    REQUIRE(f.map.optimize().status == Status::kOk);
    // Condense away from the optimum too: the marginal is exact at any linearization point.
    if (seed == 2) REQUIRE(f.map.setLandmarkEstimate(f.map.landmarkIdAt(0), geometry::Point2(1.0, 2.0)) == Status::kOk);
    REQUIRE(f.map.condense(7, 12345, &f.graph) == Status::kOk);

    MatrixXd A;
    VectorXd b;
    std::vector<LandmarkId> ids;
    denseSystem(f, &A, &b, &ids);
    const int nl = 2 * static_cast<int>(ids.size());
    const int np = static_cast<int>(A.cols()) - nl;
    REQUIRE(f.graph.numLandmarks() == ids.size());
    for (std::size_t k = 0; k < ids.size(); ++k) {
      CHECK(f.graph.ids()[k] == ids[k]);
      const geometry::Point2 l = f.map.landmark(ids[k]).value();
      CHECK(f.graph.linearizationPoint()[2 * k] == l.x);
      CHECK(f.graph.linearizationPoint()[2 * k + 1] == l.y);
    }
    const MatrixXd R = denseR(f.graph);
    VectorXd d(nl);
    for (int i = 0; i < nl; ++i) d(i) = f.graph.d()[i];

    // (a) Dense QR with the landmarks last: its trailing block is a square root of the marginal.
    Eigen::HouseholderQR<MatrixXd> qr(A);
    const MatrixXd Rfull = qr.matrixQR().topRows(A.cols()).triangularView<Eigen::Upper>();
    const MatrixXd RL = Rfull.bottomRightCorner(nl, nl);
    const VectorXd qtb = (qr.householderQ().transpose() * b).head(A.cols());
    const VectorXd dL = qtb.tail(nl);
    const MatrixXd S_qr = RL.transpose() * RL;
    const MatrixXd S = R.transpose() * R;
    const double rel = (S - S_qr).norm() / S_qr.norm();
    INFO("seed " << seed << ": ||R^T R - S|| / ||S|| = " << rel);
    // Float: the map's QR is backward stable, so R^T R is off by a few eps ||S|| (1.7 eps seen);
    // 2e-6 = 16 eps.
    CHECK(rel < (sizeof(Scalar) == 8 ? 1e-9 : 2e-6));
    const VectorXd g = R.transpose() * d, g_qr = RL.transpose() * dL;
    // The gradient's rounding error is ~eps ||R_L|| ||b|| (Q^T b rounded, then times R_L^T), which
    // at the optimum (seed 1) is far above ||g|| itself: ||g|| = 3.5e-3 against ||R_L|| ||b|| = 8e3.
    // Float therefore measures g against that scale, with 1e-6 = 8 eps (0.15 eps seen); double
    // keeps its relative check.
    const double g_scale = sizeof(Scalar) == 8 ? g_qr.norm() : RL.norm() * b.norm();
    const double g_tolerance = sizeof(Scalar) == 8 ? 1e-9 : 1e-6;
    INFO("||g|| = " << g_qr.norm() << ", ||R_L|| ||b|| = " << RL.norm() * b.norm());
    CHECK((g - g_qr).norm() / g_scale < g_tolerance);

    // (b) The explicit Schur complement of the normal equations (looser: it squares the
    //     condition number).
    const MatrixXd H = A.transpose() * A;
    const VectorXd gv = A.transpose() * b;
    const MatrixXd Hpp = H.topLeftCorner(np, np), Hpl = H.topRightCorner(np, nl), Hll = H.bottomRightCorner(nl, nl);
    const Eigen::LDLT<MatrixXd> ldlt(Hpp);
    const MatrixXd S_ne = Hll - Hpl.transpose() * ldlt.solve(Hpl);
    const VectorXd g_ne = gv.tail(nl) - Hpl.transpose() * ldlt.solve(VectorXd(gv.head(np)));
    CHECK((S - S_ne).norm() / S_ne.norm() < 1e-6);
    CHECK((g - g_ne).norm() / (sizeof(Scalar) == 8 ? g_ne.norm() : g_scale) < (sizeof(Scalar) == 8 ? 1e-6 : g_tolerance));

    CHECK(f.graph.robot_id == 7);
    CHECK(f.graph.timestamp == 12345u);
    CHECK(f.graph.sequence == 1u);
  }
}

TEST_CASE("condense: sequence numbers increase; bad calls return their status", "[local][condense]") {
  Fixture f(30, 3);
  REQUIRE(f.map.optimize().status == Status::kOk);
  REQUIRE(f.map.condense(1, 10, &f.graph) == Status::kOk);
  REQUIRE(f.map.condense(1, 20, &f.graph) == Status::kOk);
  CHECK(f.graph.sequence == 2u);
  CHECK(f.map.condense(1, 30, nullptr) == Status::kInvalidArgument);

  Fixture small(30, 3, /*graph_capacity=*/2);
  REQUIRE(small.map.numLandmarks() > 2);
  CHECK(small.map.condense(1, 10, &small.graph) == Status::kCapacityExceeded);
  // The map is still usable afterwards.
  CHECK(small.map.optimize().status == Status::kOk);

  Config config;
  config.max_poses = 4;
  config.max_landmarks = 4;
  config.max_measurements = 4;
  std::vector<unsigned char> buffer(local::LocalMap::requiredBytes(config));
  local::LocalMap empty;
  REQUIRE(empty.init(config, buffer.data(), buffer.size()) == Status::kOk);
  CHECK(empty.condense(1, 0, &f.graph) == Status::kNotFound);
}
