// The naive multi-robot baseline: its optimum is checked against a cost written here from the
// documented residuals (the numerical gradient must vanish there), noise-free data recovers the
// truth, noisy data stays within what the noise allows, and Huber undoes injected outliers.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <vector>

#include "ddfsam/factors/robust.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/scenario.hpp"

using namespace ddfsam::sim;

namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

TeamScenarioParams small(bool noise, std::uint64_t seed) {
  TeamScenarioParams p;
  p.robots = 3;
  p.poses = 25;
  p.landmarks = 60;
  p.field_half_size = 30;
  p.seed = seed;
  p.add_noise = noise;  // without noise the frames' start is still off; only the data is exact
  return p;
}

// The naive objective, written from the residual definitions (factors/*.hpp, geometry/pose2.hpp):
// anchor (x0, y0, theta0) / 1e-3 on robot 0's first pose, odometry U local(Z, x_i^-1 x_j),
// bearing-range (wrap(bearing_pred - bearing) / s_b, (range_pred - range) / s_r).
struct IndependentCost {
  const Scenario& sc;
  // Unknowns: every pose (x, y, theta) of every robot, then every landmark (x, y) by id.
  std::vector<std::size_t> first;
  std::map<int, std::size_t> landmark_offset;
  std::size_t size = 0;

  explicit IndependentCost(const Scenario& s) : sc(s) {
    for (const RobotData& r : sc.robots) {
      first.push_back(size);
      size += 3 * r.initial.size();
    }
  }
  void addLandmarks(const std::vector<LandmarkTruth>& landmarks) {
    for (const LandmarkTruth& l : landmarks) {
      landmark_offset[l.id] = size;
      size += 2;
    }
  }
  double operator()(const std::vector<double>& x) const {
    auto pose = [&](std::size_t k, int i) { return &x[first[k] + 3 * i]; };
    double total = 0;
    const double* p0 = pose(0, 0);
    total += (p0[0] * p0[0] + p0[1] * p0[1] + wrap(p0[2]) * wrap(p0[2])) / 1e-6;
    for (std::size_t k = 0; k < sc.robots.size(); ++k) {
      for (const Odometry& o : sc.robots[k].odometry) {
        const double* a = pose(k, o.from);
        const double* b = pose(k, o.to);
        // between(a, b), then between(Z, that)
        auto between = [](const double* p, const double* q, double* out) {
          const double c = std::cos(p[2]), s = std::sin(p[2]);
          out[0] = c * (q[0] - p[0]) + s * (q[1] - p[1]);
          out[1] = -s * (q[0] - p[0]) + c * (q[1] - p[1]);
          out[2] = wrap(q[2] - p[2]);
        };
        double ab[3], e[3];
        const double z[3] = {o.delta.x, o.delta.y, o.delta.theta};
        between(a, b, ab);
        between(z, ab, e);
        double quad = 0;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) quad += e[r] * o.info[r][c] * e[c];
        total += quad;
      }
      for (const BearingRangeMeasurement& m : sc.robots[k].measurements) {
        const double* p = pose(k, m.pose);
        const double* l = &x[landmark_offset.at(m.landmark)];
        const double c = std::cos(p[2]), s = std::sin(p[2]);
        const double qx = c * (l[0] - p[0]) + s * (l[1] - p[1]), qy = -s * (l[0] - p[0]) + c * (l[1] - p[1]);
        const double eb = wrap(std::atan2(qy, qx) - m.bearing) / m.sigma_bearing;
        const double er = (std::hypot(qx, qy) - m.range) / m.sigma_range;
        total += eb * eb + er * er;
      }
    }
    return 0.5 * total;
  }
};

}  // namespace

TEST_CASE("Naive: the solution is a stationary point of an independently written cost", "[sim][naive]") {
  const Scenario sc = generateTeamScenario(small(true, 3));
  const NaiveResult result = solveNaive(sc);
  REQUIRE(result.status == ddfsam::Status::kOk);
  IndependentCost f(sc);
  f.addLandmarks(result.landmarks);
  std::vector<double> x(f.size);
  for (std::size_t k = 0; k < sc.robots.size(); ++k)
    for (std::size_t i = 0; i < result.poses[k].size(); ++i) {
      x[f.first[k] + 3 * i] = result.poses[k][i].x;
      x[f.first[k] + 3 * i + 1] = result.poses[k][i].y;
      x[f.first[k] + 3 * i + 2] = result.poses[k][i].theta;
    }
  for (const LandmarkTruth& l : result.landmarks) {
    x[f.landmark_offset[l.id]] = l.x;
    x[f.landmark_offset[l.id] + 1] = l.y;
  }
  const double cost = f(x);
  // Float: each whitened residual rounds at ~ulp(coordinates) / sigma, ~4e-5 on residuals of
  // order 1, and the float sum keeps ~1e-6 relative (2.8e-7 seen); float allows 1e-5.
  CHECK(cost == Approx(double(result.summary.final_cost)).epsilon(sizeof(ddfsam::Scalar) == 8 ? 1e-9 : 1e-5));
  // Gradient by central differences, in plain coordinates: at the optimum it vanishes. Compare
  // with the gradient at the naive solver's own starting point scale: a unit step of cost.
  double max_gradient = 0;
  const double h = 1e-6;
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    max_gradient = std::max(max_gradient, std::abs((f(xp) - f(xm)) / (2 * h)));
  }
  INFO("max |gradient| = " << max_gradient << ", cost " << cost);
  // Typical curvatures here are ~1e4..1e6 (sigmas of cm and mrad), so a stationary point to a
  // relative cost change of 1e-6 leaves gradients well under 1 (a 1 mm landmark error would show
  // as ~1e2 with sigma_range = 0.1 m).
  CHECK(max_gradient < 1.0);
  // ... and the test can fail: nudge one landmark by 1 cm.
  std::vector<double> off = x;
  off[f.landmark_offset.begin()->second] += 0.01;
  double g = 0;
  {
    const std::size_t i = f.landmark_offset.begin()->second;
    std::vector<double> xp = off, xm = off;
    xp[i] += h;
    xm[i] -= h;
    g = std::abs((f(xp) - f(xm)) / (2 * h));
  }
  CHECK(g > 1.0);
}

TEST_CASE("Naive: exact data from perturbed frames recovers the truth", "[sim][naive]") {
  const Scenario sc = generateTeamScenario(small(false, 5));
  const NaiveResult result = solveNaive(sc);
  REQUIRE(result.status == ddfsam::Status::kOk);
  const MapError e = landmarkError(result.landmarks, sc.truth.landmarks);  // same frame: no alignment
  REQUIRE(e.ok);
  CHECK(e.max < 1e-5);
  for (std::size_t k = 0; k < sc.robots.size(); ++k)
    for (std::size_t i = 0; i < result.poses[k].size(); ++i) {
      CHECK(std::abs(result.poses[k][i].x - sc.truth.poses[k][i].x) < 1e-5);
      CHECK(std::abs(wrap(result.poses[k][i].theta - sc.truth.poses[k][i].theta)) < 1e-6);
    }
}

TEST_CASE("Naive: noisy data stays within what the noise allows", "[sim][naive]") {
  const Scenario sc = generateTeamScenario(small(true, 7));
  const NaiveResult result = solveNaive(sc);
  REQUIRE(result.status == ddfsam::Status::kOk);
  const MapError e = landmarkErrorAligned(result.landmarks, sc.truth.landmarks);
  REQUIRE(e.ok);
  // Range sigma 0.1 m and bearing 0.02 rad at ~6 m, averaged over several sightings per landmark:
  // a few centimetres; dead reckoning alone is off by metres.
  CHECK(e.mean < 0.08);
  CHECK(e.mean > 0.001);  // and it is not exact: the noise is really there
}

TEST_CASE("Naive: robots with no overlap and no frame guess are reported, not crashed on", "[sim][naive]") {
  TeamScenarioParams p = small(true, 9);
  Scenario sc = generateTeamScenario(p);
  sc.frames_init.clear();
  sc.robots[2].measurements.clear();  // robot 2 sees nothing: it cannot be placed
  const NaiveResult result = solveNaive(sc);
  CHECK(result.status == ddfsam::Status::kDegenerate);
  CHECK(result.message.find("robot 2") != std::string::npos);
}

TEST_CASE("Naive: Huber recovers the clean-data error on an outlier-laden scenario", "[sim][naive][robust]") {
  TeamScenarioParams p = small(true, 11);
  const Scenario clean = generateTeamScenario(p);
  p.outlier_rate = 0.05;
  const Scenario dirty = generateTeamScenario(p);
  NaiveOptions huber;
  REQUIRE(ddfsam::factors::RobustKernel::make(ddfsam::factors::RobustType::kHuber, 1.345, &huber.robust) == ddfsam::Status::kOk);
  const MapError e_clean = landmarkErrorAligned(solveNaive(clean).landmarks, clean.truth.landmarks);
  const MapError e_plain = landmarkErrorAligned(solveNaive(dirty).landmarks, dirty.truth.landmarks);
  const MapError e_huber = landmarkErrorAligned(solveNaive(dirty, huber).landmarks, dirty.truth.landmarks);
  INFO("clean " << e_clean.mean << ", outliers plain " << e_plain.mean << ", outliers Huber " << e_huber.mean);
  REQUIRE(e_clean.ok);
  CHECK(e_plain.mean > 2 * e_clean.mean);          // the outliers do hurt least squares
  CHECK(e_huber.mean < 1.5 * e_clean.mean + 0.005);  // and Huber undoes most of it
}
