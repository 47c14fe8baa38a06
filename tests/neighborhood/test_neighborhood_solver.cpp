// The constrained neighbourhood solve against independent dense computations: the substituted
// (unconstrained) formulation, and the naive joint solve of a problem whose local parts are
// linear so that condensing is exact.
#include <catch2/catch.hpp>

#include <random>

#include "ddfsam/geometry/pose2.hpp"
#include "neighborhood/neighborhood_fixtures.hpp"

using namespace ddfsam;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::test::DenseMatrix;
using ddfsam::test::DenseVector;

namespace {

struct RandomTeam {
  std::vector<std::uint16_t> robots;                   // robots[0] is the own robot
  std::vector<Pose2> frames;                           // true frames (robots[0]: identity)
  std::vector<std::vector<LandmarkId>> ids;            // per robot, increasing
  std::vector<Point2> landmarks;                       // true, neighbourhood frame, by id
  std::vector<std::unique_ptr<test::OwnedGraph>> graphs;
};

// Robots see overlapping windows of a landmark field; each graph is a random Gaussian in its
// robot's frame, centred near the truth, with a random d so that the fused optimum has residual.
RandomTeam makeRandomTeam(std::mt19937& rng, int num_robots, int per_robot, int step) {
  RandomTeam team;
  const int num_landmarks = step * (num_robots - 1) + per_robot;
  std::uniform_real_distribution<double> field(-20, 20), angle(-3.1, 3.1), noise(-0.05, 0.05);
  std::normal_distribution<double> gauss(0, 1);
  for (int j = 0; j < num_landmarks; ++j) team.landmarks.emplace_back(field(rng), field(rng));
  const std::uint16_t robot_ids[] = {7, 3, 12, 1, 9, 5};
  for (int r = 0; r < num_robots; ++r) {
    team.robots.push_back(robot_ids[r]);
    team.frames.push_back(r == 0 ? Pose2() : Pose2(field(rng) / 2, field(rng) / 2, angle(rng)));
    std::vector<LandmarkId> ids;
    for (int j = r * step; j < r * step + per_robot; ++j) ids.push_back(static_cast<LandmarkId>(2 * j + 1));
    const int n = static_cast<int>(ids.size());
    DenseVector point(2 * n), d(2 * n);
    for (int k = 0; k < n; ++k) {
      const Point2 local = team.frames[r].transformTo(team.landmarks[(ids[k] - 1) / 2]);
      point(2 * k) = local.x + noise(rng);
      point(2 * k + 1) = local.y + noise(rng);
    }
    for (int i = 0; i < 2 * n; ++i) d(i) = gauss(rng);
    auto graph = std::make_unique<test::OwnedGraph>(per_robot);
    graph->set(team.robots[r], ids, point, test::randomSqrtInformation(2 * n, 5, 20, rng), d);
    team.ids.push_back(ids);
    team.graphs.push_back(std::move(graph));
  }
  return team;
}

// The substituted formulation: every copy replaced by F_i^-1 (x) l_j, unconstrained, solved by the
// dense Gauss-Newton. x = (frames of robots 1.., as x, y, theta) then landmarks by id order.
struct Substituted {
  std::vector<LandmarkId> ids;  // all landmark ids, increasing
  int frameOffset(int r) const { return 3 * (r - 1); }
  int landmarkOffset(int num_robots, LandmarkId id) const {
    const int k = static_cast<int>(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin());
    return 3 * (num_robots - 1) + 2 * k;
  }
};

DenseVector substitutedResidual(const RandomTeam& team, const Substituted& layout, const DenseVector& x) {
  const int num_robots = static_cast<int>(team.robots.size());
  std::vector<double> out;
  for (int r = 0; r < num_robots; ++r) {
    const condensed::CondensedGraph& g = team.graphs[r]->graph;
    // In double whatever Scalar is (test::transformToDouble): this is the independent reference.
    const double fx = r == 0 ? 0.0 : x(layout.frameOffset(r));
    const double fy = r == 0 ? 0.0 : x(layout.frameOffset(r) + 1);
    const double ftheta = r == 0 ? 0.0 : x(layout.frameOffset(r) + 2);
    DenseVector offset(g.dim());
    for (std::uint32_t k = 0; k < g.numLandmarks(); ++k) {
      const int o = layout.landmarkOffset(num_robots, g.ids()[k]);
      const Eigen::Vector2d copy = test::transformToDouble(fx, fy, ftheta, x(o), x(o + 1));
      offset(2 * k) = copy(0) - g.linearizationPoint()[2 * k];
      offset(2 * k + 1) = copy(1) - g.linearizationPoint()[2 * k + 1];
    }
    for (std::uint32_t i = 0; i < g.dim(); ++i) {
      double s = -g.d()[i];
      for (std::uint32_t j = i; j < g.dim(); ++j) s += g.R(i, j) * offset(j);
      out.push_back(s);
    }
  }
  return Eigen::Map<DenseVector>(out.data(), static_cast<Eigen::Index>(out.size()));
}

// Float builds: the map solves in float, the references here in double. Landmarks (+-20 m) and
// frames (+-10 m) of the random teams agree to ~8 eps x 28 m = 3e-5 (6.4e-6 seen); the map's cost
// sums float residuals whose offsets round at ulp(28 m) = 1.9e-6, times R (up to 20): 4e-5 on
// residuals of order 1, so the cost keeps ~1e-4 relative at worst (3e-6 seen).
constexpr bool kFloat = sizeof(Scalar) == 4;

neighborhood::NeighborhoodConfig configFor(const RandomTeam& team, std::uint32_t per_robot) {
  neighborhood::NeighborhoodConfig config;
  config.self_robot_id = team.robots[0];
  config.max_graphs = static_cast<std::uint32_t>(team.robots.size());
  config.max_graph_landmarks = per_robot;
  return config;
}

}  // namespace

TEST_CASE("Constrained neighbourhood solve equals the substituted formulation on random instances", "[neighborhood]") {
  for (std::uint32_t seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    const int num_robots = 2 + static_cast<int>(seed % 3);
    const int per_robot = 8 + static_cast<int>(seed % 4);
    RandomTeam team = makeRandomTeam(rng, num_robots, per_robot, 4);
    test::OwnedNeighborhood owned(configFor(team, per_robot));
    // Added in a scrambled order: the result must not depend on it.
    for (int r = num_robots - 1; r >= 0; --r) REQUIRE(owned.map.addGraph(team.graphs[r]->graph) == Status::kOk);
    neighborhood::NeighborhoodParams params;
    params.lm.relative_cost_tolerance = 1e-14;
    // Both step kinds (with and without the second-order correction) must reach the same optimum.
    params.second_order_correction = seed % 2 == 0;
    INFO("seed " << seed << ", second-order correction " << params.second_order_correction);
    REQUIRE(owned.map.solve(params) == Status::kOk);
    const neighborhood::NeighborhoodSummary& summary = owned.map.summary();
    CHECK(summary.max_constraint_violation <= 1e-9);
    CHECK(summary.graphs_fused == static_cast<std::uint32_t>(num_robots));

    Substituted layout;
    for (const auto& ids : team.ids) layout.ids.insert(layout.ids.end(), ids.begin(), ids.end());
    std::sort(layout.ids.begin(), layout.ids.end());
    layout.ids.erase(std::unique(layout.ids.begin(), layout.ids.end()), layout.ids.end());
    // The dense solve starts from the truth, independently of the map's own initialization.
    DenseVector x(3 * (num_robots - 1) + 2 * static_cast<int>(layout.ids.size()));
    for (int r = 1; r < num_robots; ++r) x.segment<3>(layout.frameOffset(r)) = team.frames[r].vector().cast<double>();
    for (LandmarkId id : layout.ids) {
      const int o = layout.landmarkOffset(num_robots, id);
      x(o) = team.landmarks[(id - 1) / 2].x;
      x(o + 1) = team.landmarks[(id - 1) / 2].y;
    }
    x = test::denseGaussNewton([&](const DenseVector& v) { return substitutedResidual(team, layout, v); }, x);

    REQUIRE(owned.map.numLandmarks() == layout.ids.size());
    for (std::uint32_t k = 0; k < owned.map.numLandmarks(); ++k) {
      const LandmarkId id = owned.map.landmarkId(k);
      REQUIRE(id == layout.ids[k]);
      const int o = layout.landmarkOffset(num_robots, id);
      CHECK(std::fabs(owned.map.landmarkAt(k).x - x(o)) < (kFloat ? 3e-5 : 1e-8));
      CHECK(std::fabs(owned.map.landmarkAt(k).y - x(o + 1)) < (kFloat ? 3e-5 : 1e-8));
    }
    for (int r = 1; r < num_robots; ++r) {
      const Result<Pose2> frame = owned.map.frameOf(team.robots[r]);
      REQUIRE(frame.ok());
      const Pose2 dense(x(layout.frameOffset(r)), x(layout.frameOffset(r) + 1), x(layout.frameOffset(r) + 2));
      CHECK(frame.value().equals(dense, kFloat ? Scalar(3e-5) : Scalar(1e-8)));
    }
    const double dense_cost = 0.5 * substitutedResidual(team, layout, x).squaredNorm();
    CHECK(std::fabs(summary.final_cost - dense_cost) <= (kFloat ? 1e-4 : 1e-9) * std::max(1.0, dense_cost));
  }
}

TEST_CASE("Landmark marginal covariance equals the dense inverse of the substituted information", "[neighborhood]") {
  std::mt19937 rng(41);
  const int num_robots = 3, per_robot = 9;
  RandomTeam team = makeRandomTeam(rng, num_robots, per_robot, 5);
  test::OwnedNeighborhood owned(configFor(team, per_robot));
  for (int r = 0; r < num_robots; ++r) REQUIRE(owned.map.addGraph(team.graphs[r]->graph) == Status::kOk);
  neighborhood::NeighborhoodParams params;
  params.lm.relative_cost_tolerance = 1e-14;
  REQUIRE(owned.map.solve(params) == Status::kOk);

  Substituted layout;
  for (std::uint32_t k = 0; k < owned.map.numLandmarks(); ++k) layout.ids.push_back(owned.map.landmarkId(k));
  DenseVector x(3 * (num_robots - 1) + 2 * static_cast<int>(layout.ids.size()));
  for (int r = 1; r < num_robots; ++r) x.segment<3>(layout.frameOffset(r)) = owned.map.frameOf(team.robots[r]).value().vector().cast<double>();
  for (std::uint32_t k = 0; k < owned.map.numLandmarks(); ++k) {
    x(layout.landmarkOffset(num_robots, layout.ids[k])) = owned.map.landmarkAt(k).x;
    x(layout.landmarkOffset(num_robots, layout.ids[k]) + 1) = owned.map.landmarkAt(k).y;
  }
  // Central differences in (x, y, theta) coordinates. The map's frame chart is the right
  // perturbation, but a landmark's covariance does not depend on how frames are parametrized.
  const DenseVector r0 = substitutedResidual(team, layout, x);
  DenseMatrix J(r0.size(), x.size());
  for (int c = 0; c < x.size(); ++c) {
    DenseVector plus = x, minus = x;
    plus(c) += 1e-6;
    minus(c) -= 1e-6;
    J.col(c) = (substitutedResidual(team, layout, plus) - substitutedResidual(team, layout, minus)) / 2e-6;
  }
  const DenseMatrix covariance = (J.transpose() * J).inverse();
  for (LandmarkId id : {layout.ids.front(), layout.ids[layout.ids.size() / 2], layout.ids.back()}) {
    Mat2 cov;
    REQUIRE(owned.map.landmarkCovariance(id, &cov) == Status::kOk);
    const int o = layout.landmarkOffset(num_robots, id);
    const DenseMatrix expected = covariance.block<2, 2>(o, o);
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) CHECK(std::fabs(cov(a, b) - expected(a, b)) <= 1e-6 * expected.norm());
  }
  Mat2 cov;
  CHECK(owned.map.landmarkCovariance(60000, &cov) == Status::kNotFound);
}

TEST_CASE("With exact condensed graphs of a linear problem the neighbourhood solution equals the naive one", "[neighborhood]") {
  // Each robot's local problem is linear in its own frame: point poses p_1..p_P (p_0 = 0 is its
  // gauge), odometry z = p_k+1 - p_k, landmark offsets z = l - p_k. Condensing is then exact (a
  // Schur complement, computed densely here), so fusing the condensed graphs must give the naive
  // optimum: all poses, landmarks and frames solved together.
  std::mt19937 rng(5);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> field(-15, 15), angle(-3, 3);
  const int num_robots = 3, num_poses = 5, per_robot = 7;
  const double sigma_odometry = 0.1, sigma_obs = 0.2;
  const std::uint16_t robot_ids[] = {4, 2, 8};
  std::vector<Point2> truth;
  for (int j = 0; j < per_robot + 2 * (num_robots - 1) * 2; ++j) truth.emplace_back(field(rng), field(rng));
  struct Obs {
    int pose, landmark;  // landmark: index into truth
    Point2 z;
  };
  struct RobotData {
    Pose2 frame;
    std::vector<Point2> odometry;  // z_k: p_k+1 - p_k
    std::vector<Obs> observations;
    std::vector<int> landmarks;  // truth indices, increasing
  };
  std::vector<RobotData> robots(num_robots);
  for (int r = 0; r < num_robots; ++r) {
    RobotData& robot = robots[r];
    robot.frame = r == 0 ? Pose2() : Pose2(field(rng) / 3, field(rng) / 3, angle(rng));
    std::vector<Point2> poses{Point2()};
    for (int k = 1; k < num_poses; ++k) poses.emplace_back(poses.back().x + 1 + 0.3 * gauss(rng), poses.back().y + 0.3 * gauss(rng));
    for (int k = 0; k + 1 < num_poses; ++k)
      robot.odometry.emplace_back(poses[k + 1].x - poses[k].x + sigma_odometry * gauss(rng),
                                  poses[k + 1].y - poses[k].y + sigma_odometry * gauss(rng));
    for (int j = 4 * r; j < 4 * r + per_robot; ++j) robot.landmarks.push_back(j);
    for (int k = 0; k < num_poses; ++k)
      for (int j : robot.landmarks) {
        const Point2 local = robot.frame.transformTo(truth[j]);
        robot.observations.push_back({k, j, Point2(local.x - poses[k].x + sigma_obs * gauss(rng), local.y - poses[k].y + sigma_obs * gauss(rng))});
      }
  }

  // Condense each robot densely: x = (p_1..p_P-1, landmarks), whitened linear rows.
  std::vector<std::unique_ptr<test::OwnedGraph>> graphs;
  for (int r = 0; r < num_robots; ++r) {
    const RobotData& robot = robots[r];
    const int np = 2 * (num_poses - 1), nl = 2 * static_cast<int>(robot.landmarks.size());
    auto pose_col = [&](int k) { return 2 * (k - 1); };
    auto landmark_col = [&](int j) {
      return np + 2 * static_cast<int>(std::find(robot.landmarks.begin(), robot.landmarks.end(), j) - robot.landmarks.begin());
    };
    std::vector<Eigen::RowVectorXd> rows;
    std::vector<double> rhs;
    auto addRow = [&](int plus_col, int minus_col, int axis, double z, double sigma) {
      Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(np + nl);
      if (plus_col >= 0) row(plus_col + axis) = 1 / sigma;
      if (minus_col >= 0) row(minus_col + axis) = -1 / sigma;
      rows.push_back(row);
      rhs.push_back(z / sigma);
    };
    for (int k = 0; k + 1 < num_poses; ++k)
      for (int a = 0; a < 2; ++a)
        addRow(pose_col(k + 1), k == 0 ? -1 : pose_col(k), a, a == 0 ? robot.odometry[k].x : robot.odometry[k].y, sigma_odometry);
    for (const Obs& o : robot.observations)
      for (int a = 0; a < 2; ++a)
        addRow(landmark_col(o.landmark), o.pose == 0 ? -1 : pose_col(o.pose), a, a == 0 ? o.z.x : o.z.y, sigma_obs);
    DenseMatrix A(rows.size(), np + nl);
    DenseVector b(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      A.row(static_cast<Eigen::Index>(i)) = rows[i];
      b(static_cast<Eigen::Index>(i)) = rhs[i];
    }
    const DenseMatrix H = A.transpose() * A;
    const DenseVector eta = A.transpose() * b;
    const DenseMatrix Hpp = H.topLeftCorner(np, np), Hpl = H.topRightCorner(np, nl), Hll = H.bottomRightCorner(nl, nl);
    const DenseMatrix S = Hll - Hpl.transpose() * Hpp.ldlt().solve(Hpl);
    const DenseVector s = eta.tail(nl) - Hpl.transpose() * Hpp.ldlt().solve(eta.head(np));
    // R^T R = S; at linearization point L0 (the local solution, nudged), R^T d = s - S L0.
    const DenseMatrix R = S.llt().matrixU();
    DenseVector L0 = S.ldlt().solve(s);
    for (int i = 0; i < nl; ++i) L0(i) += 0.01 * gauss(rng);
    const DenseVector d = R.transpose().triangularView<Eigen::Lower>().solve(s - S * L0);
    std::vector<LandmarkId> ids;
    for (int j : robot.landmarks) ids.push_back(static_cast<LandmarkId>(j));
    auto graph = std::make_unique<test::OwnedGraph>(per_robot);
    graph->set(robot_ids[r], ids, L0, R, d);
    graphs.push_back(std::move(graph));
  }

  neighborhood::NeighborhoodConfig config;
  config.self_robot_id = robot_ids[0];
  config.max_graphs = num_robots;
  config.max_graph_landmarks = per_robot;
  test::OwnedNeighborhood owned(config);
  for (auto& g : graphs) REQUIRE(owned.map.addGraph(g->graph) == Status::kOk);
  neighborhood::NeighborhoodParams params;
  params.lm.relative_cost_tolerance = 1e-14;
  REQUIRE(owned.map.solve(params) == Status::kOk);
  CHECK(owned.map.summary().max_constraint_violation <= 1e-9);

  // Naive: every robot's poses (its frame), every frame but the own, every landmark (own frame).
  std::vector<int> all_landmarks;
  for (const RobotData& robot : robots) all_landmarks.insert(all_landmarks.end(), robot.landmarks.begin(), robot.landmarks.end());
  std::sort(all_landmarks.begin(), all_landmarks.end());
  all_landmarks.erase(std::unique(all_landmarks.begin(), all_landmarks.end()), all_landmarks.end());
  const int poses_per_robot = 2 * (num_poses - 1);
  const int frames_at = num_robots * poses_per_robot;
  const int landmarks_at = frames_at + 3 * (num_robots - 1);
  auto landmark_at = [&](int j) {
    return landmarks_at + 2 * static_cast<int>(std::lower_bound(all_landmarks.begin(), all_landmarks.end(), j) - all_landmarks.begin());
  };
  auto naive = [&](const DenseVector& x) {
    std::vector<double> out;
    for (int r = 0; r < num_robots; ++r) {
      const RobotData& robot = robots[r];
      // In double whatever Scalar is (test::transformToDouble): this is the independent reference.
      auto pose = [&](int k) {
        return k == 0 ? Eigen::Vector2d(0, 0)
                      : Eigen::Vector2d(x(r * poses_per_robot + 2 * (k - 1)), x(r * poses_per_robot + 2 * (k - 1) + 1));
      };
      const double fx = r == 0 ? 0.0 : x(frames_at + 3 * (r - 1));
      const double fy = r == 0 ? 0.0 : x(frames_at + 3 * (r - 1) + 1);
      const double ftheta = r == 0 ? 0.0 : x(frames_at + 3 * (r - 1) + 2);
      for (int k = 0; k + 1 < num_poses; ++k) {
        out.push_back((pose(k + 1)(0) - pose(k)(0) - robot.odometry[k].x) / sigma_odometry);
        out.push_back((pose(k + 1)(1) - pose(k)(1) - robot.odometry[k].y) / sigma_odometry);
      }
      for (const Obs& o : robot.observations) {
        const Eigen::Vector2d local =
            test::transformToDouble(fx, fy, ftheta, x(landmark_at(o.landmark)), x(landmark_at(o.landmark) + 1));
        out.push_back((local(0) - pose(o.pose)(0) - o.z.x) / sigma_obs);
        out.push_back((local(1) - pose(o.pose)(1) - o.z.y) / sigma_obs);
      }
    }
    return DenseVector(Eigen::Map<DenseVector>(out.data(), static_cast<Eigen::Index>(out.size())));
  };
  DenseVector x = DenseVector::Zero(landmarks_at + 2 * static_cast<int>(all_landmarks.size()));
  for (int r = 1; r < num_robots; ++r) x.segment<3>(frames_at + 3 * (r - 1)) = robots[r].frame.vector().cast<double>();
  for (int j : all_landmarks) {
    x(landmark_at(j)) = truth[j].x;
    x(landmark_at(j) + 1) = truth[j].y;
  }
  x = test::denseGaussNewton(naive, x);

  // Float: coordinates within ~21 m (landmarks +-15, frames +-5), but here the float rounding is
  // amplified more than in the random teams (the dense Schur-complement R of each robot, weights
  // up to 1/sigma_odometry = 10): 4.3e-5 seen on landmarks and 3.1e-5 on frames, so float allows
  // 2e-4 (~80 eps x 21 m).
  const double tolerance = kFloat ? 2e-4 : 1e-8;
  REQUIRE(owned.map.numLandmarks() == all_landmarks.size());
  for (std::uint32_t k = 0; k < owned.map.numLandmarks(); ++k) {
    const int j = owned.map.landmarkId(k);
    CHECK(std::fabs(owned.map.landmarkAt(k).x - x(landmark_at(j))) < tolerance);
    CHECK(std::fabs(owned.map.landmarkAt(k).y - x(landmark_at(j) + 1)) < tolerance);
  }
  for (int r = 1; r < num_robots; ++r) {
    const Pose2 dense(x(frames_at + 3 * (r - 1)), x(frames_at + 3 * (r - 1) + 1), x(frames_at + 3 * (r - 1) + 2));
    CHECK(owned.map.frameOf(robot_ids[r]).value().equals(dense, Scalar(tolerance)));
  }
}

TEST_CASE("NeighborhoodMap: teams that fill every capacity solve in exactly requiredBytes, as with a roomy workspace",
          "[neighborhood][memory]") {
  std::mt19937 rng(31);
  const int robots = 5;
  const int per_robot = 24;
  // Overlap patterns: everyone sees the same landmarks; consecutive robots share half; each pair
  // of consecutive robots shares only 3 (nearly all private).
  for (int step : {0, per_robot / 2, per_robot - 3}) {
    RandomTeam team = makeRandomTeam(rng, robots, per_robot, step);
    const int distinct = step * (robots - 1) + per_robot;
    for (int variant = 0; variant < 4; ++variant) {
      const std::uint32_t hood_landmarks = variant % 2 == 0 ? 0u : static_cast<std::uint32_t>(distinct);
      const bool bounded = variant >= 2;  // the fallback ordering, in its own bound
      INFO("step " << step << ", neighbourhood landmarks " << hood_landmarks << (bounded ? ", bounded ordering" : ""));
      neighborhood::NeighborhoodConfig config = configFor(team, per_robot);
      config.max_landmarks = hood_landmarks;
      config.bounded_ordering = bounded;
      neighborhood::NeighborhoodConfig roomy_config = config;
      roomy_config.solver_workspace_bytes = std::size_t(32) << 20;
      roomy_config.bounded_ordering = false;
      test::OwnedNeighborhood exact(config);
      test::OwnedNeighborhood roomy(roomy_config);
      CHECK(exact.buffer.size() == neighborhood::NeighborhoodMap::requiredBytes(config));
      for (auto& g : team.graphs) {
        REQUIRE(exact.map.addGraph(g->graph) == Status::kOk);
        REQUIRE(roomy.map.addGraph(g->graph) == Status::kOk);
      }
      REQUIRE(exact.map.solve() == Status::kOk);
      REQUIRE(roomy.map.solve() == Status::kOk);
      CHECK(roomy.map.orderingFallbacks() == 0);
      CHECK(exact.map.scratchHighWater() <= neighborhood::NeighborhoodMap::scratchBytes(config));
      REQUIRE(exact.map.numLandmarks() == roomy.map.numLandmarks());
      const Scalar tol = sizeof(Scalar) == 4 ? Scalar(1e-3) : Scalar(1e-8);
      for (std::uint32_t k = 0; k < exact.map.numLandmarks(); ++k) {
        CHECK(std::abs(exact.map.landmarkAt(k).x - roomy.map.landmarkAt(k).x) <= tol);
        CHECK(std::abs(exact.map.landmarkAt(k).y - roomy.map.landmarkAt(k).y) <= tol);
      }
      Mat2 a, b;
      REQUIRE(exact.map.landmarkCovariance(exact.map.landmarkId(0), &a) == Status::kOk);
      REQUIRE(roomy.map.landmarkCovariance(roomy.map.landmarkId(0), &b) == Status::kOk);
      CHECK(std::abs(a(0, 0) - b(0, 0)) <= tol * std::abs(b(0, 0)) * 100);
    }
  }
}
