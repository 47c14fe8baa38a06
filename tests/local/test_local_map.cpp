// LocalMap on generated circle scenarios: recovery of the truth from noise-free data, agreement
// with a dense Gauss-Newton written here (its own residuals, numerical Jacobians), monotone cost,
// input validation that leaves the map unchanged, and the memory contract of init().
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "ddfsam/local/local_map.hpp"
#include "ddfsam_sim/circle_scenario.hpp"
#include "ddfsam_sim/load_local_map.hpp"

namespace {

using ddfsam::Config;
using ddfsam::LandmarkId;
using ddfsam::Mat3;
using ddfsam::Scalar;
using ddfsam::Status;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::local::LocalMap;
using ddfsam::nonlinear::LmParams;
using ddfsam::nonlinear::LmSummary;
using ddfsam::sim::CircleScenario;
using ddfsam::sim::CircleScenarioParams;

// Float builds: the scenarios' coordinates reach ~40 m, where float's spacing is 3.8e-6 m (eps
// 1.2e-7 x 32), so estimates can agree with a double reference to a few of those at best.
constexpr bool kFloat = sizeof(Scalar) == 4;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// A LocalMap on its own heap buffer of exactly requiredBytes (so ASan sees any overrun).
struct Holder {
  std::vector<unsigned char> buffer;
  LocalMap map;
  explicit Holder(const Config& config) {
    buffer.assign(LocalMap::requiredBytes(config), 0);
    REQUIRE(map.init(config, buffer.data(), buffer.size()) == Status::kOk);
  }
};

std::unique_ptr<Holder> loaded(const CircleScenario& sc, const Config& config) {
  auto h = std::make_unique<Holder>(config);
  REQUIRE(ddfsam::sim::loadIntoLocalMap(sc, h->map) == Status::kOk);
  REQUIRE(h->map.numPoses() == sc.truth_poses.size());
  REQUIRE(h->map.numMeasurements() == sc.measurements.size());
  return h;
}

CircleScenario scenario(int poses, bool noise, std::uint64_t seed) {
  CircleScenarioParams p;
  p.poses = poses;
  p.add_noise = noise;
  p.seed = seed;
  return ddfsam::sim::generateCircleScenario(p);
}

const ddfsam::sim::LandmarkTruth& truthOf(const CircleScenario& sc, LandmarkId id) {
  for (const auto& l : sc.landmarks)
    if (l.id == id) return l;
  FAIL("landmark " << id << " not in the scenario");
  return sc.landmarks.front();
}

// Perturbs every estimate around `center` (the truth or the current estimate) by uniform offsets.
void perturb(LocalMap& map, std::mt19937& rng, double xy, double theta, double landmark) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::uint32_t i = 0; i < map.numPoses(); ++i) {
    const Pose2 p = map.pose(i).value();
    REQUIRE(map.setPoseEstimate(i, Pose2(Scalar(p.x() + xy * u(rng)), Scalar(p.y() + xy * u(rng)),
                                         Scalar(p.theta() + theta * u(rng)))) == Status::kOk);
  }
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    const LandmarkId id = map.landmarkIdAt(k);
    const Point2 l = map.landmark(id).value();
    REQUIRE(map.setLandmarkEstimate(id, Point2(Scalar(l.x + landmark * u(rng)), Scalar(l.y + landmark * u(rng)))) ==
            Status::kOk);
  }
}

// ---------------------------------------------------------------------------------------------
// The reference: the same least-squares problem written from the documented residuals.
//   anchor:   U_a (x0, y0, wrap(theta0)),                         U_a = diag(1 / 1e-3)
//   odometry: U (local(Z, between(x_i, x_j))),                     U^T U = information
//   bearing-range: (wrap(atan2(q_y, q_x) - bearing) / s_b, (|q| - range) / s_r),  q = R^T (l - t)
// Poses perturb on the right, t + R d_xy, theta + d_theta; landmarks additively.

struct Reference {
  const CircleScenario& sc;
  std::vector<Eigen::Vector3d> poses;
  std::vector<Eigen::Vector2d> landmarks;
  std::map<LandmarkId, int> slot;
  std::vector<Eigen::Matrix3d> odometry_sqrt_info;
  double anchor_sigma = 1e-3;

  Reference(const CircleScenario& scenario, const LocalMap& map) : sc(scenario) {
    for (std::uint32_t i = 0; i < map.numPoses(); ++i) {
      const Pose2 p = map.pose(i).value();
      poses.emplace_back(p.x(), p.y(), p.theta());
    }
    for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
      const LandmarkId id = map.landmarkIdAt(k);
      const Point2 l = map.landmark(id).value();
      slot[id] = static_cast<int>(landmarks.size());
      landmarks.emplace_back(l.x, l.y);
    }
    for (const auto& o : sc.odometry) {
      Eigen::Matrix3d info;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) info(r, c) = o.info[r][c];
      odometry_sqrt_info.push_back(info.llt().matrixU());
    }
  }

  static Eigen::Vector3d between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const double c = std::cos(a(2)), s = std::sin(a(2));
    const double dx = b(0) - a(0), dy = b(1) - a(1);
    return Eigen::Vector3d(c * dx + s * dy, -s * dx + c * dy, wrap(b(2) - a(2)));
  }
  static Eigen::Vector3d retract(const Eigen::Vector3d& p, const Eigen::Vector3d& d) {
    const double c = std::cos(p(2)), s = std::sin(p(2));
    return Eigen::Vector3d(p(0) + c * d(0) - s * d(1), p(1) + s * d(0) + c * d(1), wrap(p(2) + d(2)));
  }

  Eigen::Vector3d anchorResidual(const Eigen::Vector3d& p0) const {
    return Eigen::Vector3d(p0(0), p0(1), wrap(p0(2))) / anchor_sigma;
  }
  Eigen::Vector3d odometryResidual(std::size_t k, const Eigen::Vector3d& pi, const Eigen::Vector3d& pj) const {
    const auto& d = sc.odometry[k].delta;
    const Eigen::Vector3d z(d.x, d.y, d.theta);
    return odometry_sqrt_info[k] * between(z, between(pi, pj));
  }
  Eigen::Vector2d measurementResidual(std::size_t m, const Eigen::Vector3d& p, const Eigen::Vector2d& l) const {
    const auto& meas = sc.measurements[m];
    const double c = std::cos(p(2)), s = std::sin(p(2));
    const double qx = c * (l(0) - p(0)) + s * (l(1) - p(1));
    const double qy = -s * (l(0) - p(0)) + c * (l(1) - p(1));
    return Eigen::Vector2d(wrap(std::atan2(qy, qx) - meas.bearing) / meas.sigma_bearing,
                           (std::sqrt(qx * qx + qy * qy) - meas.range) / meas.sigma_range);
  }

  double cost() const {
    double total = anchorResidual(poses[0]).squaredNorm();
    for (std::size_t k = 0; k < sc.odometry.size(); ++k)
      total += odometryResidual(k, poses[sc.odometry[k].from], poses[sc.odometry[k].to]).squaredNorm();
    for (std::size_t m = 0; m < sc.measurements.size(); ++m)
      total += measurementResidual(m, poses[sc.measurements[m].pose], landmarks[slot.at(sc.measurements[m].landmark)])
                   .squaredNorm();
    return 0.5 * total;
  }

  int dim() const { return static_cast<int>(3 * poses.size() + 2 * landmarks.size()); }
  int poseOffset(int i) const { return 3 * i; }
  int landmarkOffset(int k) const { return static_cast<int>(3 * poses.size()) + 2 * k; }

  // One Gauss-Newton step with numerical Jacobians (central differences in the chart above),
  // normal equations accumulated densely and solved by a plain Cholesky. Returns |step|.
  double gaussNewtonStep() {
    const int n = dim();
    std::vector<double> H(static_cast<std::size_t>(n) * n, 0.0), g(n, 0.0);
    const double h = 1e-5;
    // Adds a factor on variables (offset, dim, perturb(sign, coordinate) -> residual).
    auto accumulate = [&](const Eigen::VectorXd& r, const std::vector<std::pair<int, Eigen::MatrixXd>>& blocks) {
      for (const auto& [oa, Ja] : blocks) {
        const Eigen::VectorXd ga = Ja.transpose() * r;
        for (int i = 0; i < Ja.cols(); ++i) g[oa + i] += ga(i);
        for (const auto& [ob, Jb] : blocks) {
          const Eigen::MatrixXd Hab = Ja.transpose() * Jb;
          for (int i = 0; i < Ja.cols(); ++i)
            for (int j = 0; j < Jb.cols(); ++j) H[static_cast<std::size_t>(oa + i) * n + ob + j] += Hab(i, j);
        }
      }
    };
    auto poseJacobian = [&](auto&& f, const Eigen::Vector3d& p) {
      const Eigen::VectorXd r0 = f(p);
      Eigen::MatrixXd J(r0.size(), 3);
      for (int c = 0; c < 3; ++c) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d(c) = h;
        const Eigen::VectorXd plus = f(retract(p, d));
        d(c) = -h;
        const Eigen::VectorXd minus = f(retract(p, d));
        J.col(c) = (plus - minus) / (2 * h);
      }
      return J;
    };
    auto pointJacobian = [&](auto&& f, const Eigen::Vector2d& l) {
      const Eigen::VectorXd r0 = f(l);
      Eigen::MatrixXd J(r0.size(), 2);
      for (int c = 0; c < 2; ++c) {
        Eigen::Vector2d d = Eigen::Vector2d::Zero();
        d(c) = h;
        const Eigen::VectorXd plus = f(Eigen::Vector2d(l + d));
        const Eigen::VectorXd minus = f(Eigen::Vector2d(l - d));
        J.col(c) = (plus - minus) / (2 * h);
      }
      return J;
    };
    {
      auto f = [&](const Eigen::Vector3d& p) { return Eigen::VectorXd(anchorResidual(p)); };
      accumulate(f(poses[0]), {{poseOffset(0), poseJacobian(f, poses[0])}});
    }
    for (std::size_t k = 0; k < sc.odometry.size(); ++k) {
      const int i = sc.odometry[k].from, j = sc.odometry[k].to;
      auto fi = [&](const Eigen::Vector3d& p) { return Eigen::VectorXd(odometryResidual(k, p, poses[j])); };
      auto fj = [&](const Eigen::Vector3d& p) { return Eigen::VectorXd(odometryResidual(k, poses[i], p)); };
      accumulate(fi(poses[i]), {{poseOffset(i), poseJacobian(fi, poses[i])}, {poseOffset(j), poseJacobian(fj, poses[j])}});
    }
    for (std::size_t m = 0; m < sc.measurements.size(); ++m) {
      const int i = sc.measurements[m].pose, k = slot.at(sc.measurements[m].landmark);
      auto fp = [&](const Eigen::Vector3d& p) { return Eigen::VectorXd(measurementResidual(m, p, landmarks[k])); };
      auto fl = [&](const Eigen::Vector2d& l) { return Eigen::VectorXd(measurementResidual(m, poses[i], l)); };
      accumulate(fp(poses[i]),
                 {{poseOffset(i), poseJacobian(fp, poses[i])}, {landmarkOffset(k), pointJacobian(fl, landmarks[k])}});
    }
    // H = L L^T in place (lower), then L L^T d = -g.
    double* a = H.data();
    for (int j = 0; j < n; ++j) {
      double s = a[static_cast<std::size_t>(j) * n + j];
      for (int k = 0; k < j; ++k) s -= a[static_cast<std::size_t>(j) * n + k] * a[static_cast<std::size_t>(j) * n + k];
      REQUIRE(s > 0);
      const double ljj = std::sqrt(s);
      a[static_cast<std::size_t>(j) * n + j] = ljj;
      for (int i = j + 1; i < n; ++i) {
        double t = a[static_cast<std::size_t>(i) * n + j];
        const double* ri = a + static_cast<std::size_t>(i) * n;
        const double* rj = a + static_cast<std::size_t>(j) * n;
        for (int k = 0; k < j; ++k) t -= ri[k] * rj[k];
        a[static_cast<std::size_t>(i) * n + j] = t / ljj;
      }
    }
    std::vector<double> d(n);
    for (int i = 0; i < n; ++i) {
      double t = -g[i];
      for (int k = 0; k < i; ++k) t -= a[static_cast<std::size_t>(i) * n + k] * d[k];
      d[i] = t / a[static_cast<std::size_t>(i) * n + i];
    }
    for (int i = n; i-- > 0;) {
      double t = d[i];
      for (int k = i + 1; k < n; ++k) t -= a[static_cast<std::size_t>(k) * n + i] * d[k];
      d[i] = t / a[static_cast<std::size_t>(i) * n + i];
    }
    double norm2 = 0;
    for (std::size_t i = 0; i < poses.size(); ++i) poses[i] = retract(poses[i], Eigen::Vector3d(d[3 * i], d[3 * i + 1], d[3 * i + 2]));
    for (std::size_t k = 0; k < landmarks.size(); ++k) landmarks[k] += Eigen::Vector2d(d[landmarkOffset(static_cast<int>(k))], d[landmarkOffset(static_cast<int>(k)) + 1]);
    for (double v : d) norm2 += v * v;
    return std::sqrt(norm2);
  }
};

// Everything observable about a map, for "unchanged" checks.
struct Snapshot {
  std::uint32_t poses = 0, landmarks = 0, measurements = 0;
  std::vector<double> values;  // pose x, y, theta..., then landmark id, x, y...
  double cost = 0;
};

Snapshot snapshot(const LocalMap& map) {
  Snapshot s;
  s.poses = map.numPoses();
  s.landmarks = map.numLandmarks();
  s.measurements = map.numMeasurements();
  for (std::uint32_t i = 0; i < s.poses; ++i) {
    const Pose2 p = map.pose(i).value();
    s.values.insert(s.values.end(), {double(p.x()), double(p.y()), double(p.theta())});
  }
  for (std::uint32_t k = 0; k < s.landmarks; ++k) {
    const LandmarkId id = map.landmarkIdAt(k);
    const Point2 l = map.landmark(id).value();
    s.values.insert(s.values.end(), {double(id), double(l.x), double(l.y)});
  }
  s.cost = map.cost();
  return s;
}

// The same counts and estimates to `tol` (for runs that may round differently).
void checkClose(const Snapshot& a, const Snapshot& b, double tol) {
  REQUIRE(a.poses == b.poses);
  REQUIRE(a.landmarks == b.landmarks);
  CHECK(a.measurements == b.measurements);
  REQUIRE(a.values.size() == b.values.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.values.size(); ++i) worst = std::max(worst, std::abs(a.values[i] - b.values[i]));
  CHECK(worst <= tol);
  CHECK(a.cost == Approx(b.cost).epsilon(tol));
}

void checkSame(const Snapshot& a, const Snapshot& b) {
  CHECK(a.poses == b.poses);
  CHECK(a.landmarks == b.landmarks);
  CHECK(a.measurements == b.measurements);
  CHECK(a.values == b.values);
  CHECK(((a.cost == b.cost) || (std::isnan(a.cost) && std::isnan(b.cost))));
}

Mat3 diagInfo(double a, double b, double c) {
  Mat3 m = Mat3::Zero();
  m(0, 0) = Scalar(a);
  m(1, 1) = Scalar(b);
  m(2, 2) = Scalar(c);
  return m;
}

// A small hand-made map: 4 poses along a gentle arc, 3 landmarks seen from several poses.
void buildSmall(LocalMap& map) {
  const Mat3 info = diagInfo(400, 400, 2500);
  for (int i = 0; i < 3; ++i) REQUIRE(map.addPose(Pose2(1.0, 0.02 * i, 0.1), info).ok());
  const struct {
    std::uint32_t pose;
    LandmarkId id;
    double bearing, range;
  } meas[] = {{0, 7, 0.5, 3.0}, {1, 7, 0.2, 2.4}, {2, 9, -0.4, 2.0}, {3, 9, -0.9, 1.6},
              {1, 11, 1.2, 4.0}, {3, 11, 1.9, 3.5}, {2, 7, -0.3, 2.2}};
  for (const auto& m : meas) REQUIRE(map.addBearingRange(m.pose, m.id, Scalar(m.bearing), Scalar(m.range), Scalar(0.02), Scalar(0.1)) == Status::kOk);
}

}  // namespace

TEST_CASE("LocalMap: noise-free data from a perturbed start recovers the truth", "[local][local_map]") {
  const CircleScenario sc = scenario(60, /*noise=*/false, 3);
  auto h = loaded(sc, ddfsam::sim::configFor(sc));
  LocalMap& map = h->map;
  REQUIRE(map.numLandmarks() > 10);
  // Move every estimate away from the truth (pose 0 included: the anchor brings it back).
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::uint32_t i = 0; i < map.numPoses(); ++i) {
    const auto& t = sc.truth_poses[i];
    REQUIRE(map.setPoseEstimate(i, Pose2(Scalar(t.x + 0.3 * u(rng)), Scalar(t.y + 0.3 * u(rng)), Scalar(t.theta + 0.05 * u(rng)))) ==
            Status::kOk);
  }
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    const auto& t = truthOf(sc, map.landmarkIdAt(k));
    REQUIRE(map.setLandmarkEstimate(t.id, Point2(Scalar(t.x + 0.5 * u(rng)), Scalar(t.y + 0.5 * u(rng)))) == Status::kOk);
  }
  const double start_cost = map.cost();
  REQUIRE(start_cost > 1e3);
  const LmSummary s = map.optimize();
  REQUIRE(s.status == Status::kOk);
  CHECK(s.initial_cost == Approx(start_cost));
  // Float: the residuals themselves round at ~ulp(28 m) / sigma_odometry = 4e-5 (whitened), and
  // there are ~1,000 of them, so the noise-free cost bottoms out near 1e-6 (3.2e-8 seen).
  CHECK(s.final_cost < (kFloat ? 1e-6 : 1e-10));
  double worst_pose = 0, worst_landmark = 0;
  for (std::uint32_t i = 0; i < map.numPoses(); ++i) {
    const Pose2 p = map.pose(i).value();
    const auto& t = sc.truth_poses[i];
    worst_pose = std::max({worst_pose, std::abs(p.x() - t.x), std::abs(p.y() - t.y), std::abs(wrap(p.theta() - t.theta))});
  }
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    const Point2 l = map.landmark(map.landmarkIdAt(k)).value();
    const auto& t = truthOf(sc, map.landmarkIdAt(k));
    worst_landmark = std::max({worst_landmark, std::abs(l.x - t.x), std::abs(l.y - t.y)});
  }
  // Float: 2e-5 is ~5 float spacings at 40 m (1.9e-6 seen).
  CHECK(worst_pose < (kFloat ? 2e-5 : 1e-6));
  CHECK(worst_landmark < (kFloat ? 2e-5 : 1e-6));
  // Pose 0 is the origin, the truth's pose 0.
  const Pose2 p0 = map.pose(0).value();
  CHECK((std::abs(p0.x()) < 1e-6 && std::abs(p0.y()) < 1e-6 && std::abs(p0.theta()) < 1e-6));
}

TEST_CASE("LocalMap: the optimum of noisy data equals an independent dense Gauss-Newton", "[local][local_map]") {
  const CircleScenario sc = scenario(70, /*noise=*/true, 11);
  auto h = loaded(sc, ddfsam::sim::configFor(sc));
  LocalMap& map = h->map;
  // The cost the map reports is the reference's cost at the same estimate (dead reckoning here).
  {
    const Reference at_start(sc, map);
    // Float: each whitened residual rounds by ~ulp(28 m) / sigma_odometry = 4e-5 on residuals of
    // order 1 and more; summed over ~1,000 terms the cost keeps ~1e-6 relative (3.7e-7 seen).
    CHECK(map.cost() == Approx(at_start.cost()).epsilon(kFloat ? 1e-5 : 1e-9));
  }
  LmParams params;
  params.relative_cost_tolerance = Scalar(1e-12);  // converge fully: this compares optima
  const LmSummary s = map.optimize(params);
  REQUIRE(s.status == Status::kOk);
  CHECK(s.final_cost <= s.initial_cost);
  CHECK(s.final_cost > 0);

  Reference ref(sc, map);
  CHECK(map.cost() == Approx(ref.cost()).epsilon(kFloat ? 1e-5 : 1e-9));
  // LM's optimum is a fixed point of the reference's Gauss-Newton, down to the noise floor of
  // its numerical Jacobians (~1e-8 over the whole step); a few more steps settle the reference.
  // Float: the float optimum is the double one to within the rounding floor of the float gradient
  // amplified by the problem's conditioning: a few float spacings at 40 m per coordinate (7.6e-6
  // worst seen), 3.5e-5 over the whole step (~300 entries). Float allows 2e-4 for the step and 4e-5
  // (~10 spacings at 40 m) per coordinate.
  const double first_step = ref.gaussNewtonStep();
  CHECK(first_step < (kFloat ? 2e-4 : 1e-6));
  for (int it = 0; it < 2; ++it) ref.gaussNewtonStep();
  double worst_pose = 0, worst_landmark = 0;
  for (std::uint32_t i = 0; i < map.numPoses(); ++i) {
    const Pose2 p = map.pose(i).value();
    const Eigen::Vector3d& r = ref.poses[i];
    worst_pose = std::max({worst_pose, std::abs(p.x() - r(0)), std::abs(p.y() - r(1)), std::abs(wrap(p.theta() - r(2)))});
  }
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    const Point2 l = map.landmark(map.landmarkIdAt(k)).value();
    const Eigen::Vector2d& r = ref.landmarks[ref.slot.at(map.landmarkIdAt(k))];
    worst_landmark = std::max({worst_landmark, std::abs(l.x - r(0)), std::abs(l.y - r(1))});
  }
  INFO("worst pose difference " << worst_pose << ", worst landmark difference " << worst_landmark);
  CHECK(worst_pose < (kFloat ? 4e-5 : 1e-6));
  CHECK(worst_landmark < (kFloat ? 4e-5 : 1e-6));
  CHECK(static_cast<double>(s.final_cost) == Approx(ref.cost()).epsilon(1e-6));
  // Sanity: the noisy optimum is near the truth, but not on it.
  double max_err = 0;
  for (std::uint32_t i = 0; i < map.numPoses(); ++i)
    max_err = std::max(max_err, std::hypot(ref.poses[i](0) - sc.truth_poses[i].x, ref.poses[i](1) - sc.truth_poses[i].y));
  CHECK(max_err < 1.0);
  CHECK(max_err > 1e-4);
}

TEST_CASE("LocalMap: with a robust kernel the optimizer's cost is the map's cost and it decreases", "[local][local_map]") {
  const CircleScenario sc = scenario(40, /*noise=*/true, 6);
  const Config config = ddfsam::sim::configFor(sc);
  for (const auto type : {ddfsam::factors::RobustType::kHuber, ddfsam::factors::RobustType::kCauchy}) {
    auto h = loaded(sc, config);
    ddfsam::factors::RobustKernel kernel;
    REQUIRE(ddfsam::factors::RobustKernel::make(type, Scalar(1.5), &kernel) == Status::kOk);
    h->map.setRobustKernel(kernel);
    std::mt19937 rng(3);
    perturb(h->map, rng, 0.3, 0.05, 0.5);
    const double start = h->map.cost();
    const LmSummary s = h->map.optimize();
    REQUIRE(s.status == Status::kOk);
    CHECK(s.initial_cost == start);
    CHECK(s.final_cost < 0.5 * start);
    // The same terms in the same order (bitwise on x86-64; where the compiler contracts
    // multiply-adds, as on armhf, the two code paths may differ in the last bits).
    CHECK(std::abs(s.final_cost - h->map.cost()) <= 4 * ddfsam::kEpsilon * h->map.cost());
  }
}

TEST_CASE("LocalMap: accepted steps never increase the cost", "[local][local_map]") {
  const CircleScenario sc = scenario(40, /*noise=*/true, 5);
  const Config config = ddfsam::sim::configFor(sc);
  SECTION("repeated single-iteration optimizations") {
    auto h = loaded(sc, config);
    std::mt19937 rng(8);
    perturb(h->map, rng, 0.3, 0.05, 0.5);
    double previous = h->map.cost();
    LmParams one;
    one.max_iterations = 1;
    int improved = 0;
    for (int call = 0; call < 12; ++call) {
      const LmSummary s = h->map.optimize(one);
      INFO("call " << call << " status " << ddfsam::statusName(s.status));
      CHECK((s.status == Status::kOk || s.status == Status::kNotConverged));
      CHECK(s.initial_cost == Approx(previous).epsilon(1e-12));
      CHECK(s.final_cost <= s.initial_cost);
      // The optimizer takes a candidate's cost from its linearization, which sums the same terms
      // in the same order as cost(): equal to the last bits (bitwise on x86-64; multiply-add
      // contraction, as on armhf, may round the two code paths apart).
      CHECK(std::abs(s.final_cost - h->map.cost()) <= 4 * ddfsam::kEpsilon * h->map.cost());
      CHECK(h->map.cost() <= previous);
      if (h->map.cost() < previous) ++improved;
      previous = h->map.cost();
    }
    CHECK(improved >= 3);
    // It ends where one full optimization from the same start ends.
    auto twin = loaded(sc, config);
    std::mt19937 rng2(8);
    perturb(twin->map, rng2, 0.3, 0.05, 0.5);
    const LmSummary full = twin->map.optimize();
    REQUIRE(full.status == Status::kOk);
    // Both stop within relative_cost_tolerance (1e-6) of the optimum; in float the cost itself is
    // only good to ~10 eps = 1e-6 relative (1.2e-6 apart seen), so float allows 1e-5.
    CHECK(previous == Approx(full.final_cost).epsilon(kFloat ? 1e-5 : 1e-6));
  }
  SECTION("max_iterations = k: more iterations never end higher") {
    double previous = 0;
    for (std::uint32_t k = 1; k <= 4; ++k) {
      auto h = loaded(sc, config);
      std::mt19937 rng(8);
      perturb(h->map, rng, 0.3, 0.05, 0.5);
      if (k == 1) previous = h->map.cost();
      LmParams params;
      params.max_iterations = k;
      const LmSummary s = h->map.optimize(params);
      INFO("k = " << k);
      CHECK(s.iterations <= k);
      CHECK(h->map.cost() <= previous);
      previous = h->map.cost();
    }
  }
}

TEST_CASE("LocalMap: bad input returns its status and leaves the map unchanged and usable", "[local][local_map]") {
  Config config;
  config.max_poses = 10;
  config.max_landmarks = 5;
  config.max_measurements = 30;
  Holder a(config), twin(config);
  buildSmall(a.map);
  buildSmall(twin.map);
  LocalMap& map = a.map;
  const Scalar nan = std::nan("");
  const Scalar inf = Scalar(INFINITY);
  const Mat3 good_info = diagInfo(100, 100, 100);
  Mat3 indefinite = diagInfo(1, -1, 1);
  Mat3 singular = diagInfo(1, 1, 1);
  singular(0, 1) = singular(1, 0) = 1;
  Mat3 nan_info = good_info;
  nan_info(1, 2) = nan;

  const Snapshot before = snapshot(map);
  auto expect = [&](Status got, Status want, const char* what) {
    INFO(what << ": got " << ddfsam::statusName(got) << ", want " << ddfsam::statusName(want));
    CHECK(got == want);
    checkSame(snapshot(map), before);
  };
  expect(map.addPose(Pose2(nan, 0, 0), good_info).status(), Status::kNonFinite, "NaN odometry x");
  expect(map.addPose(Pose2(1, 0, inf), good_info).status(), Status::kNonFinite, "infinite odometry theta");
  expect(map.addPose(Pose2(1, 0, 0), indefinite).status(), Status::kNonPositiveSigma, "indefinite information");
  expect(map.addPose(Pose2(1, 0, 0), singular).status(), Status::kNonPositiveSigma, "singular information");
  expect(map.addPose(Pose2(1, 0, 0), Mat3::Zero()).status(), Status::kNonPositiveSigma, "zero information");
  expect(map.addPose(Pose2(1, 0, 0), nan_info).status(), Status::kNonFinite, "NaN information");
  expect(map.addBearingRange(1, 7, 0.1, 2, 0, 0.1), Status::kNonPositiveSigma, "zero bearing sigma");
  expect(map.addBearingRange(1, 7, 0.1, 2, 0.02, -0.1), Status::kNonPositiveSigma, "negative range sigma");
  expect(map.addBearingRange(1, 42, 0.1, 2, -0.02, 0.1), Status::kNonPositiveSigma, "negative bearing sigma, new id");
  expect(map.addBearingRange(1, 7, nan, 2, 0.02, 0.1), Status::kNonFinite, "NaN bearing");
  expect(map.addBearingRange(1, 42, 0.1, inf, 0.02, 0.1), Status::kNonFinite, "infinite range, new id");
  expect(map.addBearingRange(1, 7, 0.1, 2, nan, 0.1), Status::kNonFinite, "NaN sigma");
  expect(map.addBearingRange(1, 42, 0.1, 0, 0.02, 0.1), Status::kDegenerate, "zero range, new id");
  expect(map.addBearingRange(1, 7, 0.1, 0, 0.02, 0.1), Status::kDegenerate, "zero range, known id");
  {
    const Status st = map.addBearingRange(1, 42, 0.1, -2, 0.02, 0.1);
    INFO("negative range: " << ddfsam::statusName(st));
    CHECK(st != Status::kOk);
    checkSame(snapshot(map), before);
  }
  expect(map.addBearingRange(4, 7, 0.1, 2, 0.02, 0.1), Status::kNotFound, "unknown pose (one past the last)");
  expect(map.addBearingRange(1000, 42, 0.1, 2, 0.02, 0.1), Status::kNotFound, "unknown pose, new id");
  CHECK_FALSE(map.hasLandmark(42));
  expect(map.setPoseEstimate(4, Pose2(0, 0, 0)), Status::kNotFound, "setPoseEstimate of an unknown pose");
  expect(map.setPoseEstimate(2, Pose2(nan, 0, 0)), Status::kNonFinite, "setPoseEstimate NaN");
  expect(map.setLandmarkEstimate(42, Point2(0, 0)), Status::kNotFound, "setLandmarkEstimate of an unknown id");
  expect(map.setLandmarkEstimate(7, Point2(0, inf)), Status::kNonFinite, "setLandmarkEstimate infinite");
  CHECK(map.pose(4).status() == Status::kNotFound);
  CHECK(map.landmark(42).status() == Status::kNotFound);

  SECTION("a landmark estimate on a pose: optimize fails and changes nothing") {
    const Point2 original = map.landmark(7).value();
    const Pose2 p1 = map.pose(1).value();
    REQUIRE(map.setLandmarkEstimate(7, p1.translation()) == Status::kOk);
    const Snapshot on_pose = snapshot(map);
    const LmSummary s = map.optimize();
    INFO("optimize: " << ddfsam::statusName(s.status));
    CHECK((s.status == Status::kDegenerate || s.status == Status::kNonFinite));
    checkSame(snapshot(map), on_pose);
    REQUIRE(map.setLandmarkEstimate(7, original) == Status::kOk);
    checkSame(snapshot(map), before);
  }
  // Still usable: it optimizes exactly like a map that never saw the bad input.
  const LmSummary s = map.optimize();
  const LmSummary t = twin.map.optimize();
  CHECK(s.status == Status::kOk);
  CHECK(t.status == Status::kOk);
  CHECK(s.final_cost < s.initial_cost);
  checkSame(snapshot(map), snapshot(twin.map));
  // And it still takes good input.
  REQUIRE(map.addPose(Pose2(1, 0, 0.1), good_info).ok());
  CHECK(map.addBearingRange(4, 42, 0.3, 2.5, 0.02, 0.1) == Status::kOk);
  CHECK(map.hasLandmark(42));
}

TEST_CASE("LocalMap: capacity overflow returns kCapacityExceeded and changes nothing", "[local][local_map]") {
  Config config;
  config.max_poses = 3;
  config.max_landmarks = 2;
  config.max_measurements = 5;
  Holder a(config), twin(config);
  auto fill = [](LocalMap& map) {
    const Mat3 info = diagInfo(400, 400, 2500);
    REQUIRE(map.addPose(Pose2(1, 0, 0.2), info).ok());
    REQUIRE(map.addPose(Pose2(1, 0.1, 0.2), info).ok());
    REQUIRE(map.addBearingRange(0, 7, 0.6, 3.0, 0.02, 0.1) == Status::kOk);
    REQUIRE(map.addBearingRange(1, 9, -0.5, 2.0, 0.02, 0.1) == Status::kOk);
    REQUIRE(map.addBearingRange(2, 7, 0.1, 2.3, 0.02, 0.1) == Status::kOk);
    REQUIRE(map.addBearingRange(2, 9, -1.2, 1.7, 0.02, 0.1) == Status::kOk);
  };
  fill(a.map);
  fill(twin.map);
  LocalMap& map = a.map;
  Snapshot before = snapshot(map);
  REQUIRE(before.poses == 3);
  REQUIRE(before.landmarks == 2);
  CHECK(map.addPose(Pose2(1, 0, 0), diagInfo(1, 1, 1)).status() == Status::kCapacityExceeded);
  checkSame(snapshot(map), before);
  CHECK(map.addBearingRange(1, 11, 0.3, 2.0, 0.02, 0.1) == Status::kCapacityExceeded);  // a third landmark
  checkSame(snapshot(map), before);
  CHECK_FALSE(map.hasLandmark(11));
  REQUIRE(map.addBearingRange(0, 9, -0.2, 3.5, 0.02, 0.1) == Status::kOk);  // 5th measurement: fits
  REQUIRE(twin.map.addBearingRange(0, 9, -0.2, 3.5, 0.02, 0.1) == Status::kOk);
  before = snapshot(map);
  CHECK(map.addBearingRange(1, 7, 0.3, 2.0, 0.02, 0.1) == Status::kCapacityExceeded);  // a 6th measurement
  checkSame(snapshot(map), before);
  CHECK(map.addBearingRange(1, 11, 0.3, 2.0, 0.02, 0.1) == Status::kCapacityExceeded);
  checkSame(snapshot(map), before);
  CHECK_FALSE(map.hasLandmark(11));
  const LmSummary s = map.optimize();
  const LmSummary t = twin.map.optimize();
  CHECK(s.status == Status::kOk);
  CHECK(t.status == Status::kOk);
  checkSame(snapshot(map), snapshot(twin.map));
}

TEST_CASE("LocalMap: the solver workspace is a capacity too", "[local][local_map]") {
  const CircleScenario sc = scenario(30, /*noise=*/true, 2);
  Config config = ddfsam::sim::configFor(sc);
  auto reference = loaded(sc, config);
  const LmSummary r = reference->map.optimize();
  REQUIRE(r.status == Status::kOk);
  const std::size_t high_water = reference->map.solverWorkspaceHighWater();
  REQUIRE(high_water > 0);
  SECTION("a workspace of the measured high-water mark gives the same result") {
    Config measured = config;
    measured.solver_workspace_bytes = high_water;
    auto h = loaded(sc, measured);
    CHECK(h->map.bytesUsed() < reference->map.bytesUsed());
    const LmSummary s = h->map.optimize();
    CHECK(s.status == Status::kOk);
    checkClose(snapshot(h->map), snapshot(reference->map), 1e-9);
  }
  SECTION("a tiny workspace is kOutOfMemory and changes nothing") {
    Config tiny = config;
    tiny.solver_workspace_bytes = 256;
    auto h = loaded(sc, tiny);
    const Snapshot before = snapshot(h->map);
    const LmSummary s = h->map.optimize();
    CHECK(s.status == Status::kOutOfMemory);
    checkSame(snapshot(h->map), before);
  }
}

TEST_CASE("LocalMap: init and requiredBytes", "[local][local_map]") {
  std::vector<Config> configs(5);
  configs[0].max_poses = 1;
  configs[0].max_landmarks = 0;
  configs[0].max_measurements = 0;
  configs[1].max_poses = 3;
  configs[1].max_landmarks = 2;
  configs[1].max_measurements = 5;
  configs[2].max_poses = 10;
  configs[2].max_landmarks = 5;
  configs[2].max_measurements = 30;
  configs[3] = configs[2];
  configs[3].solver_workspace_bytes = 20000;
  configs[4].max_poses = 40;
  configs[4].max_landmarks = 17;
  configs[4].max_measurements = 300;
  for (std::size_t c = 0; c < configs.size(); ++c) {
    const Config& config = configs[c];
    const std::size_t required = LocalMap::requiredBytes(config);
    REQUIRE(required > 0);
    for (const std::size_t misalign : {0, 1, 7, 13}) {
      INFO("config " << c << ", buffer misaligned by " << misalign << ", requiredBytes " << required);
      // The buffer ends exactly where the allocation ends, so ASan sees any write past it.
      std::vector<unsigned char> storage(required + misalign);
      unsigned char* buffer = storage.data() + misalign;
      {
        LocalMap map;
        REQUIRE(map.init(config, buffer, required) == Status::kOk);
        CHECK(map.bytesUsed() <= required);
        CHECK(map.numPoses() == 1);
        const Pose2 p0 = map.pose(0).value();
        CHECK((p0.x() == 0 && p0.y() == 0 && p0.theta() == 0));
        // Fill every capacity to the brim and optimize: all of it must live in the buffer.
        const Mat3 info = diagInfo(100, 100, 400);
        for (std::uint32_t i = 1; i < config.max_poses; ++i) REQUIRE(map.addPose(Pose2(0.5, 0.0, 0.15), info).ok());
        std::uint32_t added = 0;
        for (std::uint32_t m = 0; m < config.max_measurements; ++m) {
          const std::uint32_t pose = m % config.max_poses;
          const LandmarkId id = static_cast<LandmarkId>(100 + (m / 2) % config.max_landmarks);
          const Status st = map.addBearingRange(pose, id, Scalar(0.3 + 0.01 * (m % 7)), Scalar(2.0 + 0.1 * (m % 5)), 0.05, 0.2);
          REQUIRE(st == Status::kOk);
          ++added;
        }
        CHECK(map.numMeasurements() == added);
        LmParams few;
        few.max_iterations = 3;
        const LmSummary s = map.optimize(few);
        CHECK(s.status != Status::kOutOfMemory);
        CHECK(std::isfinite(map.cost()));
        // One byte less than what this layout used, at the same address, cannot hold it.
        const std::size_t used = map.bytesUsed();
        LocalMap smaller;
        CHECK(smaller.init(config, buffer, used - 1) == Status::kOutOfMemory);
        CHECK(smaller.addPose(Pose2(1, 0, 0), info).status() == Status::kNotInitialized);
      }
    }
    LocalMap map;
    std::vector<unsigned char> half(required / 2);
    CHECK(map.init(config, half.data(), half.size()) == Status::kOutOfMemory);
    CHECK(map.init(config, half.data(), 0) == Status::kOutOfMemory);
    CHECK(map.optimize().status == Status::kNotInitialized);
  }
  SECTION("invalid arguments") {
    std::vector<unsigned char> buffer(LocalMap::requiredBytes(configs[2]));
    LocalMap map;
    CHECK(map.init(configs[2], nullptr, buffer.size()) == Status::kInvalidArgument);
    Config no_poses = configs[2];
    no_poses.max_poses = 0;
    CHECK(map.init(no_poses, buffer.data(), buffer.size()) == Status::kInvalidArgument);
    ddfsam::local::AnchorSigmas bad_anchor;
    bad_anchor.theta = 0;
    CHECK(map.init(configs[2], buffer.data(), buffer.size(), bad_anchor) == Status::kNonPositiveSigma);
    CHECK(map.addBearingRange(0, 1, 0.1, 1.0, 0.1, 0.1) == Status::kNotInitialized);
    CHECK(map.setPoseEstimate(0, Pose2()) == Status::kNotInitialized);
    CHECK(map.pose(0).status() == Status::kNotInitialized);
  }
  SECTION("more requested capacity never needs fewer bytes") {
    Config small = configs[2], more_poses = configs[2], more_landmarks = configs[2], more_meas = configs[2];
    more_poses.max_poses += 5;
    more_landmarks.max_landmarks += 5;
    more_meas.max_measurements += 5;
    const std::size_t base = LocalMap::requiredBytes(small);
    CHECK(LocalMap::requiredBytes(more_poses) > base);
    CHECK(LocalMap::requiredBytes(more_landmarks) > base);
    CHECK(LocalMap::requiredBytes(more_meas) > base);
  }
}
