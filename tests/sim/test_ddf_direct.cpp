// DDF-SAM over direct delivery, end to end through the library's public API: every robot's
// neighbourhood map is the same fused solution in its own gauge (the maps are rigid transforms of
// one another), matches the naive joint solve on the same data, and survives lossy blobs.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>

#include "ddfsam/geometry/rigid_alignment.hpp"
#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/scenario.hpp"

using namespace ddfsam;
using namespace ddfsam::sim;

namespace {

constexpr bool kFloat = sizeof(Scalar) == 4;

TeamScenarioParams team(std::uint64_t seed) {
  TeamScenarioParams p;
  p.robots = 3;
  p.poses = 80;
  p.landmarks = 60;
  p.field_half_size = 30;
  p.seed = seed;
  return p;
}

// Largest distance between map b and map a carried into b's frame by their best rigid alignment.
double rigidMismatch(const std::vector<LandmarkTruth>& a, const std::vector<LandmarkTruth>& b) {
  std::map<int, LandmarkTruth> by_id;
  for (const LandmarkTruth& l : b) by_id[l.id] = l;
  std::vector<geometry::Point2> pa, pb;
  for (const LandmarkTruth& l : a) {
    auto it = by_id.find(l.id);
    if (it == by_id.end()) continue;
    pa.emplace_back(Scalar(l.x), Scalar(l.y));
    pb.emplace_back(Scalar(it->second.x), Scalar(it->second.y));
  }
  REQUIRE(pa.size() == a.size());
  geometry::Pose2 t;
  REQUIRE(geometry::alignRigid2(pa.data(), pb.data(), nullptr, pa.size(), &t) == Status::kOk);
  double worst = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    const geometry::Point2 q = t.transformFrom(pa[i]);
    worst = std::max(worst, std::hypot(double(q.x - pb[i].x), double(q.y - pb[i].y)));
  }
  return worst;
}

}  // namespace

TEST_CASE("DDF over direct delivery: every robot holds the same map in its own frame, as good as naive", "[sim][ddf]") {
  for (std::uint64_t seed : {1u, 2u}) {
    const Scenario scenario = generateTeamScenario(team(seed));
    const DdfResult ddf = runDdfDirect(scenario);
    REQUIRE(ddf.status == Status::kOk);
    REQUIRE(ddf.robots.size() == 3);
    const NaiveResult naive = solveNaive(scenario);
    REQUIRE(naive.status == Status::kOk);
    const MapError naive_error = landmarkErrorAligned(naive.landmarks, scenario.truth.landmarks);
    REQUIRE(naive_error.ok);
    for (const DdfRobotOutcome& robot : ddf.robots) {
      INFO("seed " << seed << ", robot " << robot.id);
      CHECK(robot.graphs_fused == 3);
      CHECK(robot.max_constraint_violation <= 1e-9);
      CHECK(robot.blob_bytes > 0);
      CHECK(robot.landmarks.size() == naive.landmarks.size());
      // One fused solution, three gauges: the maps differ by a rigid motion only. Float adds to
      // the solves' stopping slack (1e-5) the rounding of coordinates up to ~60 m in three
      // gauges and in the alignment here: 8 eps x 60 m = 6e-5 (1.2e-5 in all seen).
      CHECK(rigidMismatch(robot.landmarks, ddf.robots[0].landmarks) < (kFloat ? 7e-5 : 1e-5));
      const MapError error = landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks);
      REQUIRE(error.ok);
      CHECK(error.mean <= 1.02 * naive_error.mean);
      // The other robots' frames in this robot's map are near the truth's relative frames.
      for (const FramePose& frame : robot.frames) {
        const FramePose* a = nullptr;
        const FramePose* b = nullptr;
        for (const FramePose& f : scenario.truth.frames) {
          if (f.robot == robot.id) a = &f;
          if (f.robot == frame.robot) b = &f;
        }
        REQUIRE((a != nullptr && b != nullptr));
        const geometry::Pose2 expected = geometry::Pose2(Scalar(a->pose.x), Scalar(a->pose.y), Scalar(a->pose.theta))
                                             .between(geometry::Pose2(Scalar(b->pose.x), Scalar(b->pose.y), Scalar(b->pose.theta)));
        CHECK(std::hypot(frame.pose.x - double(expected.x()), frame.pose.y - double(expected.y())) < 0.2);
        CHECK(std::fabs(std::remainder(frame.pose.theta - double(expected.theta()), 2 * M_PI)) < 0.02);
      }
    }
  }
}

TEST_CASE("DDF with frames from frames_init reaches the same optimum as with alignment", "[sim][ddf]") {
  const Scenario scenario = generateTeamScenario(team(4));
  DdfOptions aligned, guessed;
  // Tight enough that the stopping point does not hide a difference in the optimum.
  aligned.neighborhood.lm.relative_cost_tolerance = guessed.neighborhood.lm.relative_cost_tolerance = 1e-12;
  guessed.use_frames_init = true;
  const DdfResult a = runDdfDirect(scenario, aligned);
  const DdfResult b = runDdfDirect(scenario, guessed);
  REQUIRE(a.status == Status::kOk);
  REQUIRE(b.status == Status::kOk);
  // Float: a tolerance of 1e-12 is below float's eps, and the float merit (~25 here, a sum of
  // a few hundred rounded terms) is only resolved to its rounding noise: the runs stop anywhere in
  // a band ~100 ulp (~3e-4) wide in cost. Along the flattest landmark direction (curvature ~1e2
  // per m^2: sigma ~0.1 m) that band spans sqrt(2 * 3e-4 / 1e2) = 2.4e-3 m. Seen: 5.1e-5 m, and
  // 5.4e-4 m once the local maps stopped one rejected step earlier (the same local costs to 9
  // digits). Float allows 2.5e-3 m, still 20 times below the maps' own error against the truth
  // (0.057 m mean), which another optimum would show.
  const double tolerance = kFloat ? 2.5e-3 : 1e-7;
  for (std::size_t r = 0; r < a.robots.size(); ++r) {
    REQUIRE(a.robots[r].landmarks.size() == b.robots[r].landmarks.size());
    for (std::size_t k = 0; k < a.robots[r].landmarks.size(); ++k) {
      CHECK(std::fabs(a.robots[r].landmarks[k].x - b.robots[r].landmarks[k].x) < tolerance);
      CHECK(std::fabs(a.robots[r].landmarks[k].y - b.robots[r].landmarks[k].y) < tolerance);
    }
  }
}

TEST_CASE("Lossy blob precisions change the DDF map error by well under 1 percent", "[sim][ddf]") {
  const Scenario scenario = generateTeamScenario(team(5));
  DdfOptions exact;
  exact.precision = wire::Precision::kFloat32;
  const DdfResult reference = runDdfDirect(scenario, exact);
  REQUIRE(reference.status == Status::kOk);
  const double reference_error = landmarkErrorAligned(reference.robots[0].landmarks, scenario.truth.landmarks).mean;
  for (wire::Precision precision : {wire::Precision::kFloat16, wire::Precision::kQuant16}) {
    DdfOptions lossy;
    lossy.precision = precision;
    const DdfResult result = runDdfDirect(scenario, lossy);
    REQUIRE(result.status == Status::kOk);
    INFO(wire::precisionName(precision));
    CHECK(result.robots[0].blob_bytes < reference.robots[0].blob_bytes);
    const double error = landmarkErrorAligned(result.robots[0].landmarks, scenario.truth.landmarks).mean;
    CHECK(std::fabs(error - reference_error) <= 0.01 * reference_error);
  }
}
