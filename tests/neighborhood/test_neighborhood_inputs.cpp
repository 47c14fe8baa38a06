// Frame initialization and every degenerate input of the neighbourhood map: each gives its status
// (or its documented per-frame state), never a crash, and a failed call changes nothing.
#include <catch2/catch.hpp>

#include <random>

#include "ddfsam/geometry/pose2.hpp"
#include "neighborhood/neighborhood_fixtures.hpp"

using namespace ddfsam;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::neighborhood::FrameState;
using ddfsam::test::DenseMatrix;
using ddfsam::test::DenseVector;

namespace {

// Float builds: estimates agree with the truth to float's rounding at the coordinates' scale, not
// to double's. Each float tolerance below is ~8 eps (eps = 1.2e-7) times the test's largest
// coordinate: 113 m (frames within +-50, landmarks within +-30, on both axes; 1.5e-5 seen) or
// 50 m (landmarks within +-30, frames within 7 m of the origin; 3.8e-6 seen).
constexpr bool kFloat = sizeof(Scalar) == 4;
constexpr Scalar kTol113m = kFloat ? Scalar(1e-4) : Scalar(1e-9);
constexpr Scalar kTol50m = kFloat ? Scalar(5e-5) : Scalar(1e-9);

// A noise-free graph: robot `robot` with frame `frame` sees landmarks `ids` of `field` exactly,
// d = 0 (its linearization point is its mean).
std::unique_ptr<test::OwnedGraph> exactGraph(std::uint16_t robot, const Pose2& frame, const std::vector<LandmarkId>& ids,
                                             const std::vector<Point2>& field, std::mt19937& rng, std::uint32_t capacity = 16) {
  const int n = static_cast<int>(ids.size());
  DenseVector point(2 * n);
  for (int k = 0; k < n; ++k) {
    const Point2 local = frame.transformTo(field[ids[k]]);
    point(2 * k) = local.x;
    point(2 * k + 1) = local.y;
  }
  auto graph = std::make_unique<test::OwnedGraph>(capacity);
  graph->set(robot, ids, point, test::randomSqrtInformation(2 * n, 2, 10, rng), DenseVector::Zero(2 * n));
  return graph;
}

std::vector<Point2> randomField(std::mt19937& rng, int count) {
  std::uniform_real_distribution<double> u(-30, 30);
  std::vector<Point2> field;
  for (int j = 0; j < count; ++j) field.emplace_back(u(rng), u(rng));
  return field;
}

neighborhood::NeighborhoodConfig smallConfig(std::uint16_t self, std::uint32_t graphs = 4, std::uint32_t per_graph = 16) {
  neighborhood::NeighborhoodConfig config;
  config.self_robot_id = self;
  config.max_graphs = graphs;
  config.max_graph_landmarks = per_graph;
  return config;
}

}  // namespace

TEST_CASE("Frame initialization recovers random SE(2) frames exactly from noise-free landmarks", "[neighborhood]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(-50, 50), angle(-3.14159, 3.14159);
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<Point2> field = randomField(rng, 20);
    // Robot 2 overlaps only robot 1 (a chain 0 - 1 - 2): it can be placed only after robot 1.
    const Pose2 f1(offset(rng), offset(rng), angle(rng)), f2(offset(rng), offset(rng), angle(rng));
    auto g0 = exactGraph(0, Pose2(), {0, 1, 2, 3, 4, 5, 6}, field, rng);
    auto g1 = exactGraph(1, f1, {4, 5, 6, 7, 8, 9, 10, 11}, field, rng);
    auto g2 = exactGraph(2, f2, {10, 11, 12, 13, 14}, field, rng);
    test::OwnedNeighborhood owned(smallConfig(0));
    REQUIRE(owned.map.addGraph(g2->graph) == Status::kOk);
    REQUIRE(owned.map.addGraph(g0->graph) == Status::kOk);
    REQUIRE(owned.map.addGraph(g1->graph) == Status::kOk);
    // Consistent, noise-free data: the aligned start is already the optimum, no step is taken.
    // In float "the optimum" is only known to rounding: the aligned copies are off by a few float
    // spacings at 113 m (7.6e-6), whitened by R (entries up to 10) into residuals of ~1e-4 over
    // ~40 rows, a cost of up to ~1e-6 (6e-9 seen), which the default absolute tolerance (1e-14)
    // would take for something to optimize. So a float build declares that floor the tolerance,
    // and the check is the same: the start is below it and no step is taken.
    neighborhood::NeighborhoodParams params;
    if (kFloat) params.lm.absolute_cost_tolerance = Scalar(1e-6);
    REQUIRE(owned.map.solve(params) == Status::kOk);
    CHECK(owned.map.summary().iterations == 0);
    CHECK(owned.map.summary().initial_cost < (kFloat ? 1e-6 : 1e-16));
    CHECK(owned.map.frameOf(1).value().equals(f1, kTol113m));
    CHECK(owned.map.frameOf(2).value().equals(f2, kTol113m));
    CHECK(owned.map.frameOf(0).value().equals(Pose2(), 0));
    CHECK(owned.map.frame(0).state == FrameState::kAligned);  // graph 0 is robot 2
    CHECK(owned.map.frame(0).shared_landmarks == 2);
    CHECK(owned.map.frame(1).state == FrameState::kGauge);
    CHECK(owned.map.frame(2).shared_landmarks == 3);
    REQUIRE(owned.map.numLandmarks() == 15);
    for (std::uint32_t k = 0; k < 15; ++k) {
      CHECK(std::fabs(owned.map.landmarkAt(k).x - field[owned.map.landmarkId(k)].x) < kTol113m);
      CHECK(std::fabs(owned.map.landmarkAt(k).y - field[owned.map.landmarkId(k)].y) < kTol113m);
    }
  }
}

TEST_CASE("A frame guess replaces the alignment and the solve still reaches the optimum", "[neighborhood]") {
  std::mt19937 rng(8);
  const std::vector<Point2> field = randomField(rng, 12);
  const Pose2 f1(4, -7, 2.5);
  auto g0 = exactGraph(0, Pose2(), {0, 1, 2, 3, 4, 5}, field, rng);
  auto g1 = exactGraph(1, f1, {2, 3, 4, 5, 6, 7, 8}, field, rng);
  test::OwnedNeighborhood owned(smallConfig(0));
  REQUIRE(owned.map.addGraph(g0->graph) == Status::kOk);
  REQUIRE(owned.map.addGraph(g1->graph) == Status::kOk);
  REQUIRE(owned.map.setFrameGuess(1, Pose2(4.3, -6.8, 2.45)) == Status::kOk);
  REQUIRE(owned.map.solve() == Status::kOk);
  CHECK(owned.map.frame(1).state == FrameState::kGuessed);
  CHECK(owned.map.summary().iterations > 0);
  CHECK(owned.map.frameOf(1).value().equals(f1, kFloat ? kTol50m : Scalar(1e-7)));
  CHECK(owned.map.summary().max_constraint_violation <= 1e-9);

  CHECK(owned.map.setFrameGuess(0, Pose2()) == Status::kInvalidArgument);  // the gauge
  CHECK(owned.map.setFrameGuess(5, Pose2()) == Status::kNotFound);
  CHECK(owned.map.setFrameGuess(1, Pose2(NAN, 0, 0)) == Status::kNonFinite);
}

TEST_CASE("Robots sharing 0 or 1 landmarks, or only coincident ones, are left out unanchored", "[neighborhood]") {
  std::mt19937 rng(11);
  std::vector<Point2> field = randomField(rng, 20);
  field[15] = field[1];  // robot 3 shares two landmarks that coincide in space: rotation undetermined
  auto g1 = exactGraph(1, Pose2(1, 2, 0.5), {3, 7, 8, 9}, field, rng);          // shares one
  auto g2 = exactGraph(2, Pose2(-3, 1, -1), {10, 11, 12}, field, rng);           // shares none
  auto g3 = exactGraph(3, Pose2(2, 2, 2), {1, 15, 16}, field, rng);              // shares 1 and its twin
  auto g0b = exactGraph(0, Pose2(), {0, 1, 2, 3, 15}, field, rng);
  test::OwnedNeighborhood owned(smallConfig(0));
  REQUIRE(owned.map.addGraph(g0b->graph) == Status::kOk);
  REQUIRE(owned.map.addGraph(g1->graph) == Status::kOk);
  REQUIRE(owned.map.addGraph(g2->graph) == Status::kOk);
  REQUIRE(owned.map.addGraph(g3->graph) == Status::kOk);
  REQUIRE(owned.map.solve() == Status::kOk);
  CHECK(owned.map.summary().graphs_fused == 1);
  CHECK(owned.map.summary().graphs_unanchored == 3);
  for (std::uint32_t g = 1; g < 4; ++g) {
    CHECK(owned.map.frame(g).state == FrameState::kUnanchored);
    CHECK(owned.map.frame(g).status == Status::kDegenerate);
  }
  CHECK(owned.map.frame(1).shared_landmarks == 1);
  CHECK(owned.map.frame(2).shared_landmarks == 0);
  CHECK(owned.map.frame(3).shared_landmarks == 2);  // enough, but the alignment failed on them
  CHECK(owned.map.frameOf(1).status() == Status::kDegenerate);
  CHECK(owned.map.frameOf(42).status() == Status::kNotFound);
  // Only the own landmarks are in the map; the others' are left out.
  CHECK(owned.map.numLandmarks() == 5);
  CHECK(owned.map.landmark(7).status() == Status::kNotFound);
  CHECK(owned.map.landmark(3).ok());
}

TEST_CASE("Bad graphs and a missing own graph give their status and change nothing", "[neighborhood]") {
  std::mt19937 rng(13);
  const std::vector<Point2> field = randomField(rng, 40);
  test::OwnedNeighborhood owned(smallConfig(0, 2, 6));
  auto other = exactGraph(1, Pose2(1, 1, 1), {0, 1, 2, 3}, field, rng);
  REQUIRE(owned.map.addGraph(other->graph) == Status::kOk);
  CHECK(owned.map.solve() == Status::kNotFound);  // no own graph: no gauge
  CHECK(owned.map.summary().status == Status::kNotFound);

  // Duplicate robot id.
  CHECK(owned.map.addGraph(other->graph) == Status::kAlreadyExists);
  // A graph from a robot with a larger landmark capacity than this map's.
  auto big = exactGraph(0, Pose2(), {0, 1, 2, 3, 4, 5, 6, 7}, field, rng, 8);
  CHECK(owned.map.addGraph(big->graph) == Status::kCapacityExceeded);
  // An empty slot.
  test::OwnedGraph empty(6);
  empty.graph.robot_id = 0;
  CHECK(owned.map.addGraph(empty.graph) == Status::kInvalidArgument);
  // Ids out of order, NaN.
  auto unsorted = exactGraph(0, Pose2(), {0, 1, 2}, field, rng, 6);
  unsorted->graph.ids()[2] = 1;
  CHECK(owned.map.addGraph(unsorted->graph) == Status::kInvalidArgument);
  auto nan = exactGraph(0, Pose2(), {0, 1, 2}, field, rng, 6);
  nan->graph.R(1, 3) = NAN;
  CHECK(owned.map.addGraph(nan->graph) == Status::kNonFinite);
  CHECK(owned.map.numGraphs() == 1);

  // The own graph makes it solvable; a third robot exceeds K = 2.
  auto own = exactGraph(0, Pose2(), {0, 1, 2, 3, 4}, field, rng, 6);
  REQUIRE(owned.map.addGraph(own->graph) == Status::kOk);
  auto third = exactGraph(2, Pose2(), {0, 1, 2}, field, rng, 6);
  CHECK(owned.map.addGraph(third->graph) == Status::kCapacityExceeded);
  REQUIRE(owned.map.solve() == Status::kOk);
  CHECK(owned.map.frameOf(1).value().equals(Pose2(1, 1, 1), kTol50m));

  // replaceGraph updates a robot in place.
  auto moved = exactGraph(1, Pose2(-2, 0, -1), {1, 2, 3}, field, rng, 6);
  REQUIRE(owned.map.replaceGraph(moved->graph) == Status::kOk);
  CHECK(owned.map.numGraphs() == 2);
  REQUIRE(owned.map.solve() == Status::kOk);
  CHECK(owned.map.frameOf(1).value().equals(Pose2(-2, 0, -1), kTol50m));

  neighborhood::NeighborhoodParams params;
  params.min_shared_landmarks = 1;
  CHECK(owned.map.solve(params) == Status::kInvalidArgument);
  owned.map.clear();
  CHECK(owned.map.numGraphs() == 0);
  CHECK(owned.map.numLandmarks() == 0);
}

TEST_CASE("Neighbourhood requiredBytes is exact and bad configurations are refused", "[neighborhood]") {
  neighborhood::NeighborhoodConfig config = smallConfig(0, 3, 10);
  const std::size_t bytes = neighborhood::NeighborhoodMap::requiredBytes(config);
  REQUIRE(bytes > 0);
  // requiredBytes counts the worst-case alignment padding: any address works with exactly that
  // many bytes (the buffer ends there, so ASan sees any write past it); half of it is refused.
  neighborhood::NeighborhoodMap map;
  for (const std::size_t misalign : {0, 1, 7, 13}) {
    std::vector<unsigned char> storage(bytes + misalign);
    unsigned char* buffer = storage.data() + misalign;
    REQUIRE(map.init(config, buffer, bytes) == Status::kOk);
    CHECK(map.bytesUsed() <= bytes);
    CHECK(map.init(config, buffer, bytes / 2) == Status::kOutOfMemory);
  }
  std::vector<unsigned char> storage(bytes);
  unsigned char* aligned = storage.data();
  neighborhood::NeighborhoodConfig bad = config;
  bad.max_graphs = 0;
  CHECK(neighborhood::NeighborhoodMap::requiredBytes(bad) == 0);
  CHECK(map.init(bad, aligned, bytes) == Status::kInvalidArgument);
  CHECK(map.init(config, nullptr, bytes) == Status::kInvalidArgument);
  neighborhood::NeighborhoodMap uninitialized;
  CHECK(uninitialized.solve() == Status::kNotInitialized);
}

TEST_CASE("Graphs with more private landmarks than one block holds still reach the exact optimum", "[neighborhood]") {
  // 140 landmarks private to each robot (the solver groups them in blocks of at most 127) and 10
  // shared; noise-free graphs, so the optimum is the truth. The frame starts from a guess off by
  // 0.36 m and 0.05 rad, so the solve must iterate.
  std::mt19937 rng(21);
  const std::vector<Point2> field = randomField(rng, 290);
  const Pose2 f1(6, -4, 1.2);
  std::vector<LandmarkId> ids0, ids1;
  for (LandmarkId j = 0; j < 140; ++j) ids0.push_back(j);
  for (LandmarkId j = 140; j < 290; ++j) ids1.push_back(j);
  for (LandmarkId j = 280; j < 290; ++j) ids0.push_back(j);
  auto g0 = exactGraph(0, Pose2(), ids0, field, rng, 150);
  auto g1 = exactGraph(1, f1, ids1, field, rng, 150);
  test::OwnedNeighborhood owned(smallConfig(0, 2, 150));
  REQUIRE(owned.map.addGraph(g0->graph) == Status::kOk);
  REQUIRE(owned.map.addGraph(g1->graph) == Status::kOk);
  REQUIRE(owned.map.setFrameGuess(1, Pose2(6.3, -4.2, 1.25)) == Status::kOk);
  neighborhood::NeighborhoodParams params;
  params.lm.relative_cost_tolerance = 1e-14;
  REQUIRE(owned.map.solve(params) == Status::kOk);
  CHECK(owned.map.summary().iterations > 0);
  CHECK(owned.map.summary().max_constraint_violation <= 1e-9);
  INFO("frame error " << (owned.map.frameOf(1).value().vector() - f1.vector()).transpose());
  const Scalar tolerance = kFloat ? kTol50m : Scalar(1e-8);
  CHECK(owned.map.frameOf(1).value().equals(f1, tolerance));
  REQUIRE(owned.map.numLandmarks() == 290);
  for (std::uint32_t k = 0; k < owned.map.numLandmarks(); ++k) {
    CHECK(std::fabs(owned.map.landmarkAt(k).x - field[owned.map.landmarkId(k)].x) < tolerance);
    CHECK(std::fabs(owned.map.landmarkAt(k).y - field[owned.map.landmarkId(k)].y) < tolerance);
  }
  Mat2 cov;
  CHECK(owned.map.landmarkCovariance(3, &cov) == Status::kOk);
  CHECK(owned.map.landmarkCovariance(285, &cov) == Status::kOk);
}
