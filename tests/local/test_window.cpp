// LocalMap with a sliding window (Config::sliding_window): a robot that optimizes every few poses
// as data arrives, on missions several times longer than its window, against the batch map of the
// whole mission; memory and status contracts; the marginal prior's Jacobian against finite
// differences. Tolerances are documented in docs/design.md ("Bounded local window").
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam/local/marginal_prior.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/load_local_map.hpp"
#include "test_support/numerical_derivative.hpp"

namespace {

using ddfsam::Config;
using ddfsam::LandmarkId;
using ddfsam::Mat3;
using ddfsam::Scalar;
using ddfsam::Status;
using ddfsam::Vec3;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::local::LocalMap;
using ddfsam::local::PoseIndex;
using ddfsam::sim::CircleScenario;

constexpr bool kFloat = sizeof(Scalar) == 4;

struct Holder {
  std::vector<unsigned char> buffer;
  LocalMap map;
  explicit Holder(const Config& config) {
    buffer.assign(LocalMap::requiredBytes(config), 0);
    REQUIRE(map.init(config, buffer.data(), buffer.size()) == Status::kOk);
  }
};

CircleScenario scenario(int poses, bool noise, std::uint64_t seed) {
  ddfsam::sim::CircleScenarioParams p;
  p.poses = poses;
  p.add_noise = noise;
  p.seed = seed;
  return ddfsam::sim::generateCircleScenario(p);
}

// Most measurements any `window` consecutive poses make: what a robot's map must hold.
std::uint32_t measurementsPerWindow(const CircleScenario& sc, int window) {
  std::vector<std::uint32_t> per_pose(sc.truth_poses.size(), 0);
  for (const auto& m : sc.measurements) ++per_pose[static_cast<std::size_t>(m.pose)];
  std::uint32_t best = 0;
  for (std::size_t start = 0; start < per_pose.size(); ++start) {
    std::uint32_t sum = 0;
    for (std::size_t k = start; k < per_pose.size() && k < start + static_cast<std::size_t>(window); ++k) sum += per_pose[k];
    best = std::max(best, sum);
  }
  return best;
}

Config windowConfig(int window, std::uint32_t landmarks, std::uint32_t measurements) {
  Config c;
  c.max_poses = static_cast<std::uint32_t>(window);
  c.max_landmarks = landmarks;
  c.max_measurements = measurements;
  c.sliding_window = true;
  return c;
}

// Feeds the scenario pose by pose, like a robot: odometry, then that pose's measurements, and an
// optimize() every `every` poses and at the end. `after_pose` sees the map after each pose.
template <typename AfterPose>
void drive(const CircleScenario& sc, LocalMap& map, int every, AfterPose after_pose) {
  std::size_t next = 0;
  const int n = static_cast<int>(sc.truth_poses.size());
  for (int k = 0; k < n; ++k) {
    if (k > 0) {
      const auto& o = sc.odometry[static_cast<std::size_t>(k - 1)];
      Mat3 info;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) info(r, c) = Scalar(o.info[r][c]);
      const auto added = map.addPose(Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info);
      REQUIRE(added.ok());
      REQUIRE(added.value() == static_cast<PoseIndex>(k));
    }
    for (; next < sc.measurements.size() && sc.measurements[next].pose == k; ++next) {
      const auto& m = sc.measurements[next];
      REQUIRE(map.addBearingRange(static_cast<PoseIndex>(k), m.landmark, Scalar(m.bearing), Scalar(m.range),
                                  Scalar(m.sigma_bearing), Scalar(m.sigma_range)) == Status::kOk);
    }
    if ((k + 1) % every == 0 || k + 1 == n) {
      const auto summary = map.optimize();
      REQUIRE(summary.status == Status::kOk);
      // The optimizer's cost (from the candidates' linearizations, marginal prior included) is
      // the map's own to the last bits (bitwise where multiply-adds are not contracted).
      REQUIRE(std::abs(summary.final_cost - map.cost()) <= 4 * ddfsam::kEpsilon * map.cost());
    }
    after_pose(k);
  }
}

void drive(const CircleScenario& sc, LocalMap& map, int every) {
  drive(sc, map, every, [](int) {});
}

struct Graph {
  std::vector<unsigned char> buffer;
  ddfsam::condensed::CondensedGraph graph;
  explicit Graph(std::uint32_t capacity) {
    buffer.resize(ddfsam::condensed::CondensedGraph::requiredBytes(capacity));
    ddfsam::Arena arena(buffer.data(), buffer.size());
    REQUIRE(graph.init(arena, capacity) == Status::kOk);
  }
  // Sigma = (R^T R)^-1, landmarks in increasing id order.
  Eigen::MatrixXd covariance() const {
    const int n = static_cast<int>(graph.dim());
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) R(i, j) = graph.R(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
    const Eigen::MatrixXd Rinv = R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(n, n));
    return Rinv * Rinv.transpose();
  }
};

}  // namespace

TEST_CASE("window: sliding vs batch on a mission 4x the window agree in landmark means and marginals",
          "[local][window]") {
  const int window = 50, mission = 200;
  const CircleScenario sc = scenario(mission, true, 1);
  const Config batch_config = ddfsam::sim::configFor(sc);
  Holder batch(batch_config);
  REQUIRE(ddfsam::sim::loadIntoLocalMap(sc, batch.map) == Status::kOk);
  REQUIRE(batch.map.optimize().status == Status::kOk);

  Holder sliding(windowConfig(window, batch_config.max_landmarks, measurementsPerWindow(sc, window)));
  drive(sc, sliding.map, 25);
  REQUIRE(sliding.map.numPoses() == static_cast<std::uint32_t>(window));
  REQUIRE(sliding.map.firstPose() == static_cast<PoseIndex>(mission - window));
  REQUIRE(sliding.map.numLandmarks() == batch.map.numLandmarks());

  Graph gb(64), gs(64);
  REQUIRE(batch.map.condense(0, 0, &gb.graph) == Status::kOk);
  REQUIRE(sliding.map.condense(0, 0, &gs.graph) == Status::kOk);
  REQUIRE(gb.graph.numLandmarks() == gs.graph.numLandmarks());
  const Eigen::MatrixXd Sb = gb.covariance(), Ss = gs.covariance();

  double worst_mean = 0, worst_mahalanobis = 0, worst_cov = 0;
  for (std::uint32_t k = 0; k < gb.graph.numLandmarks(); ++k) {
    const LandmarkId id = gb.graph.ids()[k];
    REQUIRE(gs.graph.ids()[k] == id);
    const Point2 lb = batch.map.landmark(id).value(), ls = sliding.map.landmark(id).value();
    const Eigen::Vector2d diff(ls.x - lb.x, ls.y - lb.y);
    const Eigen::Matrix2d Cb = Sb.block<2, 2>(2 * k, 2 * k), Cs = Ss.block<2, 2>(2 * k, 2 * k);
    worst_mean = std::max(worst_mean, diff.norm());
    worst_mahalanobis = std::max(worst_mahalanobis, std::sqrt(diff.dot(Cb.inverse() * diff)));
    worst_cov = std::max(worst_cov, (Cs - Cb).norm() / Cb.norm());
  }
  std::printf("window vs batch (%d of %d poses): landmark means max %.3g m (%.3g sigma), marginal 2x2 blocks "
              "max rel %.3g; batch cost %.9g, sliding cost %.9g + marginalized %.9g\n",
              window, mission, worst_mean, worst_mahalanobis, worst_cov, static_cast<double>(batch.map.cost()),
              static_cast<double>(sliding.map.cost()), static_cast<double>(sliding.map.marginalizedCost()));
  // Measured (double): seed 1 7.4 mm / 0.033 sigma / 1.4 %; seeds 1-6 at most 14 mm / 0.052 sigma
  // / 1.7 % (docs/design.md, "Bounded local window"). The tolerances are a few times that.
  CHECK(worst_mean < 0.03);
  CHECK(worst_mahalanobis < 0.15);
  CHECK(worst_cov < 0.05);
  // The approximate whole-mission cost is close to the batch optimum's (measured 7.5e-6 relative).
  const double mission_cost = static_cast<double>(sliding.map.cost() + sliding.map.marginalizedCost());
  CHECK(mission_cost == Approx(static_cast<double>(batch.map.cost())).epsilon(1e-3));
}

TEST_CASE("window: noise-free data, sliding reproduces the truth", "[local][window]") {
  const int window = 30, mission = 120;
  const CircleScenario sc = scenario(mission, false, 4);
  Holder h(windowConfig(window, static_cast<std::uint32_t>(sc.landmarks.size()), measurementsPerWindow(sc, window)));
  drive(sc, h.map, 10);
  REQUIRE(h.map.firstPose() == static_cast<PoseIndex>(mission - window));
  double worst_pose = 0, worst_landmark = 0;
  for (PoseIndex i = h.map.firstPose(); i < h.map.nextPoseIndex(); ++i) {
    const Pose2 p = h.map.pose(i).value();
    const auto& t = sc.truth_poses[i];
    worst_pose = std::max({worst_pose, std::abs(p.x() - t.x), std::abs(p.y() - t.y),
                           std::abs(std::atan2(std::sin(p.theta() - t.theta), std::cos(p.theta() - t.theta)))});
  }
  for (const auto& l : sc.landmarks) {
    if (!h.map.hasLandmark(l.id)) continue;
    const Point2 e = h.map.landmark(l.id).value();
    worst_landmark = std::max({worst_landmark, std::abs(e.x - l.x), std::abs(e.y - l.y)});
  }
  INFO("worst pose error " << worst_pose << ", worst landmark error " << worst_landmark);
  // Float: coordinates reach ~40 m, where float's spacing is 3.8e-6 m, so 2e-5 is ~5 spacings (2e-6
  // seen); the prior's whitened residuals round at ~ulp(28 m) / sigma_odometry = 4e-5 each, so
  // its noise-free cost bottoms out near 1e-6 rather than 1e-10 (2.7e-8 seen).
  CHECK(worst_pose < (kFloat ? 2e-5 : 1e-6));
  CHECK(worst_landmark < (kFloat ? 2e-5 : 1e-6));
  CHECK(h.map.marginalizedCost() < (kFloat ? 1e-6 : 1e-10));
}

TEST_CASE("window: memory and work stay flat however long the mission", "[local][window]") {
  const int window = 15;
  const CircleScenario long_sc = scenario(8 * window, true, 2);
  // One config for both missions, sized for the longer one's worst window.
  const Config config = windowConfig(window, static_cast<std::uint32_t>(long_sc.landmarks.size()),
                                     measurementsPerWindow(long_sc, window));
  std::size_t bytes[2] = {0, 0};
  std::size_t high_water_6x = 0, high_water_end = 0;
  int m = 0;
  for (int factor : {2, 8}) {
    const CircleScenario sc = scenario(factor * window, true, 2);
    Holder h(config);
    drive(sc, h.map, 20, [&](int k) {
      REQUIRE(h.map.numPoses() <= config.max_poses);
      REQUIRE(h.map.numMeasurements() <= config.max_measurements);
      REQUIRE(h.map.nextPoseIndex() == static_cast<PoseIndex>(k + 1));
      if (k + 1 == 6 * window) high_water_6x = h.map.solverWorkspaceHighWater();
    });
    CHECK(h.map.numPoses() == config.max_poses);
    CHECK(h.map.firstPose() == static_cast<PoseIndex>((factor - 1) * window));
    bytes[m++] = h.map.bytesUsed();
    high_water_end = h.map.solverWorkspaceHighWater();
  }
  CHECK(bytes[0] == bytes[1]);
  CHECK(bytes[0] <= LocalMap::requiredBytes(config));
  // The solver's work is bounded by the window and the prior, not by the mission: its high-water
  // mark grows with the landmarks the prior covers until they are all in it (here by pose ~70,
  // 41 landmarks), then moves by ~1% (orderings differ).
  INFO("solver high water after 6x: " << high_water_6x << ", after 8x: " << high_water_end);
  CHECK(high_water_end <= high_water_6x + high_water_6x / 10);
}

TEST_CASE("window: batch mode still refuses a full map and changes nothing", "[local][window]") {
  const CircleScenario sc = scenario(40, true, 3);
  Config config = ddfsam::sim::configFor(sc);
  REQUIRE_FALSE(config.sliding_window);  // the default
  Holder h(config);
  REQUIRE(ddfsam::sim::loadIntoLocalMap(sc, h.map) == Status::kOk);
  REQUIRE(h.map.optimize().status == Status::kOk);
  const Scalar cost = h.map.cost();
  const Pose2 last = h.map.pose(39).value();
  const auto r = h.map.addPose(Pose2(1, 0, 0), Mat3::Identity());
  CHECK(r.status() == Status::kCapacityExceeded);
  CHECK(h.map.numPoses() == 40u);
  CHECK(h.map.firstPose() == 0u);
  CHECK(h.map.nextPoseIndex() == 40u);
  CHECK(h.map.cost() == cost);
  CHECK(h.map.pose(39).value().equals(last, 0));
  CHECK_FALSE(h.map.marginalPrior().active());

  // A sliding window whose prior cannot hold the landmarks refuses the same way, unchanged.
  Config tight = ddfsam::sim::configFor(sc);
  tight.max_poses = 10;
  tight.sliding_window = true;
  tight.max_prior_landmarks = 1;
  Holder t(tight);
  for (int k = 1; k < 10; ++k) {
    const auto& o = sc.odometry[static_cast<std::size_t>(k - 1)];
    Mat3 info;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) info(a, b) = Scalar(o.info[a][b]);
    REQUIRE(t.map.addPose(Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info).ok());
  }
  for (const auto& meas : sc.measurements)
    if (meas.pose < 10)
      REQUIRE(t.map.addBearingRange(static_cast<PoseIndex>(meas.pose), meas.landmark, Scalar(meas.bearing),
                                    Scalar(meas.range), Scalar(meas.sigma_bearing), Scalar(meas.sigma_range)) == Status::kOk);
  REQUIRE(t.map.optimize().status == Status::kOk);
  const Scalar tcost = t.map.cost();
  const std::uint32_t tmeas = t.map.numMeasurements();
  CHECK(t.map.addPose(Pose2(1, 0, 0), Mat3::Identity()).status() == Status::kCapacityExceeded);
  CHECK(t.map.numPoses() == 10u);
  CHECK(t.map.firstPose() == 0u);
  CHECK(t.map.numMeasurements() == tmeas);
  CHECK(t.map.cost() == tcost);
  CHECK_FALSE(t.map.marginalPrior().active());
  CHECK(t.map.optimize().status == Status::kOk);
}

TEST_CASE("window: the prior's Jacobian matches central finite differences away from x0", "[local][window]") {
  const int window = 15;
  const CircleScenario sc = scenario(40, true, 5);
  Holder h(windowConfig(window, static_cast<std::uint32_t>(sc.landmarks.size()), measurementsPerWindow(sc, window)));
  drive(sc, h.map, 5);
  const ddfsam::local::MarginalPrior& prior = h.map.marginalPrior();
  REQUIRE(prior.active());
  REQUIRE(prior.pose() == h.map.firstPose());
  REQUIRE(prior.numLandmarks() > 0);
  const std::uint32_t n = prior.dim();

  // A point well away from the linearization point.
  std::vector<Point2> landmarks(h.map.numLandmarks());
  for (std::uint32_t k = 0; k < h.map.numLandmarks(); ++k) landmarks[k] = h.map.landmark(h.map.landmarkIdAt(k)).value();
  for (std::uint32_t j = 0; j < prior.numLandmarks(); ++j) {
    const Point2 x0 = prior.landmarkLinearizationPoint(j);
    landmarks[prior.landmarkSlot(j)] = Point2(x0.x + Scalar(0.4) - Scalar(0.1) * j, x0.y - Scalar(0.3));
  }
  const Pose2 pose = prior.poseLinearizationPoint().retract(Vec3(0.5, -0.3, 0.7));

  // Its linearization, through a LinearSystem as the map uses it.
  ddfsam::linear::LinearSystemCapacity cap;
  cap.max_variables = 1 + prior.numLandmarks();
  cap.max_factors = 1;
  cap.max_keys = cap.max_variables;
  cap.max_scalars = static_cast<std::size_t>(n) * (n + 1);
  std::vector<unsigned char> buf(ddfsam::linear::LinearSystem::requiredBytes(cap));
  ddfsam::Arena arena(buf.data(), buf.size());
  ddfsam::linear::LinearSystem system;
  REQUIRE(system.init(arena, cap) == Status::kOk);
  std::vector<std::uint8_t> dims(cap.max_variables, 2);
  dims[0] = 3;
  std::vector<ddfsam::linear::VarIndex> keys(cap.max_variables);
  for (std::uint32_t v = 0; v < cap.max_variables; ++v) keys[v] = v;
  REQUIRE(system.setVariables(ddfsam::Span<const std::uint8_t>(dims.data(), dims.size())) == Status::kOk);
  ddfsam::linear::FactorView f;
  REQUIRE(system.addFactor(ddfsam::Span<const ddfsam::linear::VarIndex>(keys.data(), keys.size()), n, &f) == Status::kOk);
  prior.linearize(pose, landmarks.data(), f);

  std::vector<Scalar> r(n), rp(n), rm(n);
  prior.residual(pose, landmarks.data(), r.data());
  double cost = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    CHECK(static_cast<double>(f.rhs(i)) == Approx(-static_cast<double>(r[i])).margin(1e-12));
    cost += 0.5 * static_cast<double>(r[i]) * static_cast<double>(r[i]);
  }
  // cost() sums the same n float residuals' squares in Scalar: float's recursive summation is off
  // by at most n eps relative from the double sum here.
  CHECK(static_cast<double>(prior.cost(pose, landmarks.data())) ==
        Approx(cost).epsilon(kFloat ? n * static_cast<double>(ddfsam::kEpsilon) : 1e-12));

  // Float: a 1e-6 step vanishes in coordinates of ~20 m (spacing 1.9e-6), so it takes the shared
  // float finite-difference step and tolerance (test_support/numerical_derivative.hpp).
  const double step = kFloat ? static_cast<double>(ddfsam::test::kFdStep) : 1e-6;
  double worst = 0, scale = 0;
  for (std::uint32_t c = 0; c < n; ++c) {
    std::vector<Point2> lp = landmarks, lm = landmarks;
    Pose2 pp = pose, pm = pose;
    if (c < 3) {
      Vec3 d = Vec3::Zero();
      d(c) = Scalar(step);
      pp = pose.retract(d);
      pm = pose.retract(-d);
    } else {
      const std::uint32_t slot = prior.landmarkSlot((c - 3) / 2);
      Scalar& up = (c - 3) % 2 == 0 ? lp[slot].x : lp[slot].y;
      Scalar& um = (c - 3) % 2 == 0 ? lm[slot].x : lm[slot].y;
      up += Scalar(step);
      um -= Scalar(step);
    }
    prior.residual(pp, lp.data(), rp.data());
    prior.residual(pm, lm.data(), rm.data());
    for (std::uint32_t i = 0; i < n; ++i) {
      const double numeric = (static_cast<double>(rp[i]) - static_cast<double>(rm[i])) / (2 * step);
      worst = std::max(worst, std::abs(numeric - static_cast<double>(f.at(i, c))));
      scale = std::max(scale, std::abs(numeric));
    }
  }
  INFO("worst |J - J_fd| " << worst << " (largest entry " << scale << ")");
  CHECK(worst < (kFloat ? static_cast<double>(ddfsam::test::kFdTol) : 1e-6) * scale);
}

TEST_CASE("window: marginalized poses are kNotFound; indices stay global", "[local][window]") {
  const int window = 10;
  const CircleScenario sc = scenario(35, true, 6);
  Holder h(windowConfig(window, static_cast<std::uint32_t>(sc.landmarks.size()), measurementsPerWindow(sc, window)));
  drive(sc, h.map, 5);
  REQUIRE(h.map.firstPose() == 25u);
  const LandmarkId id = h.map.landmarkIdAt(0);
  CHECK(h.map.pose(0).status() == Status::kNotFound);
  CHECK(h.map.pose(24).status() == Status::kNotFound);
  CHECK(h.map.pose(25).ok());
  CHECK(h.map.pose(34).ok());
  CHECK(h.map.pose(35).status() == Status::kNotFound);
  const std::uint32_t meas = h.map.numMeasurements();
  CHECK(h.map.addBearingRange(0, id, 0.1, 5.0, 0.02, 0.1) == Status::kNotFound);
  CHECK(h.map.addBearingRange(24, id, 0.1, 5.0, 0.02, 0.1) == Status::kNotFound);
  CHECK(h.map.addBearingRange(35, id, 0.1, 5.0, 0.02, 0.1) == Status::kNotFound);
  CHECK(h.map.setPoseEstimate(24, Pose2()) == Status::kNotFound);
  CHECK(h.map.numMeasurements() == meas);
  // The map is usable and the next pose continues the global numbering.
  const auto next = h.map.addPose(Pose2(0.5, 0, 0.05), Mat3::Identity() * 100);
  REQUIRE(next.ok());
  CHECK(next.value() == 35u);
  CHECK(h.map.firstPose() == 26u);
  CHECK(h.map.pose(25).status() == Status::kNotFound);
  CHECK(h.map.addBearingRange(35, id, 0.1, 5.0, 0.02, 0.1) == Status::kOk);
  CHECK(h.map.optimize().status == Status::kOk);

  // A sliding window needs somewhere to slide to.
  Config one = windowConfig(1, 4, 4);
  std::vector<unsigned char> buffer(LocalMap::requiredBytes(one));
  LocalMap bad;
  CHECK(bad.init(one, buffer.data(), buffer.size()) == Status::kInvalidArgument);
}
