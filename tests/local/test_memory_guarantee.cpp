// The memory guarantee of the local map: missions that fill every capacity (every landmark seen
// from every pose, every measurement slot used, bursts of measurements on one pose, a window
// sliding for thousands of poses) run in a buffer of exactly requiredBytes(config) and never
// meet kOutOfMemory; when minimum degree would need more workspace than the bound, the chain
// ordering takes over and gives the same solution (checked against a map with a workspace large
// enough for minimum degree).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/local/local_map.hpp"

namespace {

using ddfsam::Config;
using ddfsam::LandmarkId;
using ddfsam::Mat3;
using ddfsam::Scalar;
using ddfsam::Status;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::local::LocalMap;

constexpr bool kFloat = sizeof(Scalar) == 4;

// A map on a heap buffer of exactly `bytes` (ASan sees any access past it).
struct ExactMap {
  std::vector<unsigned char> buffer;
  LocalMap map;
  ExactMap(const Config& config, std::size_t bytes) : buffer(bytes) {
    REQUIRE(bytes > 0);
    REQUIRE(map.init(config, buffer.data(), buffer.size()) == Status::kOk);
  }
};

// A robot driving a circle of radius 8 m among landmarks on a ring of radius 4 to 12 m, with
// exact odometry and slightly noisy bearing-range (so every solve has something to do).
struct Mission {
  std::vector<Pose2> truth;
  std::vector<Point2> landmarks;
  std::mt19937 rng{7};

  Mission(std::uint32_t poses, std::uint32_t num_landmarks) {
    const double step = 2 * M_PI / 60;
    for (std::uint32_t i = 0; i < poses; ++i) {
      const double a = step * i;
      truth.emplace_back(Scalar(8 * std::sin(a)), Scalar(8 - 8 * std::cos(a)), Scalar(a));
    }
    std::uniform_real_distribution<double> angle(0, 2 * M_PI), radius(4, 12);
    for (std::uint32_t j = 0; j < num_landmarks; ++j) {
      const double a = angle(rng), r = radius(rng);
      landmarks.emplace_back(Scalar(r * std::cos(a)), Scalar(8 + r * std::sin(a)));
    }
  }
  Pose2 odometry(std::uint32_t i) const { return truth[i - 1].between(truth[i]); }
  // The noise is a function of (pose, landmark, repetition), so two maps fed the same mission see
  // the same measurements.
  Status observe(LocalMap& map, std::uint32_t pose, std::uint32_t landmark, std::uint32_t repetition = 0) {
    std::mt19937 draw(static_cast<std::uint32_t>((pose * 7919u + landmark) * 31u + repetition));
    std::normal_distribution<double> noise(0, 0.01);
    auto noise_of = [&]() { return noise(draw); };
    const Pose2& p = truth[pose];
    const double dx = landmarks[landmark].x - p.x(), dy = landmarks[landmark].y - p.y();
    const double bearing = std::atan2(dy, dx) - p.theta() + noise_of();
    const double range = std::sqrt(dx * dx + dy * dy) + noise_of();
    return map.addBearingRange(pose, static_cast<LandmarkId>(100 + landmark), Scalar(bearing), Scalar(range),
                               Scalar(0.02), Scalar(0.05));
  }
};

Mat3 odometryInfo() {
  Mat3 info = Mat3::Zero();
  info(0, 0) = 400;
  info(1, 1) = 400;
  info(2, 2) = 2500;
  return info;
}

ddfsam::nonlinear::LmParams fewIterations() {
  ddfsam::nonlinear::LmParams lm;
  lm.max_iterations = 8;
  return lm;
}

// A batch mission in which pose i sees landmarks `seen(i)`; every solve in exactly requiredBytes.
template <typename Seen>
void runBatch(const Config& config, Seen seen, bool expect_fallback) {
  Mission mission(config.max_poses, config.max_landmarks);
  const std::size_t required = LocalMap::requiredBytes(config);
  auto exact = std::make_unique<ExactMap>(config, required);
  Config roomy_config = config;  // minimum degree always fits: the reference solution
  roomy_config.solver_workspace_bytes = std::size_t(64) << 20;
  roomy_config.bounded_ordering = false;
  auto roomy = std::make_unique<ExactMap>(roomy_config, LocalMap::requiredBytes(roomy_config));
  for (LocalMap* map : {&exact->map, &roomy->map}) {
    for (std::uint32_t i = 0; i < config.max_poses; ++i) {
      if (i > 0) REQUIRE(map->addPose(mission.odometry(i), odometryInfo()).ok());
      std::uint32_t repetition = 0;
      for (std::uint32_t j : seen(i)) REQUIRE(mission.observe(*map, i, j, repetition++) == Status::kOk);
    }
    REQUIRE(map->numMeasurements() == config.max_measurements);  // every slot used
  }
  // Tight stopping rules: both runs must reach the same minimum, not just stop near it.
  ddfsam::nonlinear::LmParams tight;
  tight.relative_cost_tolerance = kFloat ? Scalar(1e-6) : Scalar(1e-13);
  const auto s = exact->map.optimize(tight);
  const auto r = roomy->map.optimize(tight);
  INFO("iterations " << s.iterations << " / " << r.iterations << ", costs " << s.final_cost << " / " << r.final_cost << ", termination " << int(s.termination) << " / " << int(r.termination) << ", solves " << s.linear_solves << " / " << r.linear_solves << " rejected " << s.rejected_steps << " / " << r.rejected_steps << " lambda " << s.final_lambda);
  INFO("requiredBytes " << required << ", scratch high water " << exact->map.scratchHighWater()
                        << ", solver high water " << exact->map.solverWorkspaceHighWater());
  CHECK(s.status != Status::kOutOfMemory);
  REQUIRE(r.status != Status::kOutOfMemory);
  CHECK(s.status == Status::kOk);
  CHECK(r.status == Status::kOk);
  CHECK(exact->map.scratchHighWater() <= LocalMap::scratchBytes(config));
  CHECK(roomy->map.chainFallbacks() == 0);
  if (expect_fallback && !config.bounded_ordering) CHECK(exact->map.chainFallbacks() > 0);
  // Another ordering, the same minimum: the same estimate to the solver's rounding.
  const Scalar tol = kFloat ? Scalar(2e-3) : Scalar(1e-6);
  for (std::uint32_t i = 0; i < config.max_poses; ++i) {
    const Pose2 a = exact->map.pose(i).value(), b = roomy->map.pose(i).value();
    CHECK(std::abs(a.x() - b.x()) <= tol);
    CHECK(std::abs(a.y() - b.y()) <= tol);
  }
  ddfsam::condensed::CondensedGraph graph;
  std::vector<unsigned char> graph_buffer(ddfsam::condensed::CondensedGraph::requiredBytes(config.max_landmarks));
  ddfsam::Arena arena(graph_buffer.data(), graph_buffer.size());
  REQUIRE(graph.init(arena, config.max_landmarks) == Status::kOk);
  CHECK(exact->map.condense(1, 1, &graph) == Status::kOk);
  CHECK(exact->map.scratchHighWater() <= LocalMap::scratchBytes(config));
}

// Minimum degree with its fallback, then the fallback ordering for every solve (the bound's own
// ordering, at its worst).
template <typename Seen>
void runBatchBothWays(const Config& config, Seen seen, bool expect_fallback) {
  runBatch(config, seen, expect_fallback);
  Config bounded = config;
  bounded.bounded_ordering = true;
  runBatch(bounded, seen, expect_fallback);
}

std::vector<std::uint32_t> all(std::uint32_t n) {
  std::vector<std::uint32_t> v(n);
  for (std::uint32_t j = 0; j < n; ++j) v[j] = j;
  return v;
}

}  // namespace

TEST_CASE("memory: every landmark from every pose, in exactly requiredBytes", "[local][memory]") {
  SECTION("many landmarks, few poses: minimum degree would need more than the bound, the chain runs") {
    Config config;
    config.max_poses = 16;
    config.max_landmarks = 30;
    config.max_measurements = 16 * 30;
    runBatchBothWays(config, [&](std::uint32_t) { return all(30); }, /*expect_fallback=*/true);
  }
  SECTION("few landmarks, many poses") {
    Config config;
    config.max_poses = 60;
    config.max_landmarks = 8;
    config.max_measurements = 60 * 8;
    runBatchBothWays(config, [&](std::uint32_t) { return all(8); }, /*expect_fallback=*/false);
  }
}

TEST_CASE("memory: a burst of measurements on one pose, with and without a per-pose capacity", "[local][memory]") {
  for (std::uint32_t per_pose : {0u, 75u}) {
    INFO("max_measurements_per_pose " << per_pose);
    Config config;
    config.max_poses = 30;
    config.max_landmarks = 25;
    config.max_measurements = 29 + 75;  // one each, and pose 7 sees every landmark three times
    config.max_measurements_per_pose = per_pose;
    runBatchBothWays(
        config,
        [&](std::uint32_t i) {
          if (i != 7) return std::vector<std::uint32_t>{i % 25};
          std::vector<std::uint32_t> v;
          for (int rep = 0; rep < 3; ++rep)
            for (std::uint32_t j = 0; j < 25; ++j) v.push_back(j);
          return v;
        },
        /*expect_fallback=*/false);
  }
  SECTION("the per-pose capacity is enforced and changes nothing on refusal") {
    Config config;
    config.max_poses = 4;
    config.max_landmarks = 4;
    config.max_measurements = 16;
    config.max_measurements_per_pose = 2;
    ExactMap m(config, LocalMap::requiredBytes(config));
    Mission mission(4, 4);
    REQUIRE(mission.observe(m.map, 0, 0) == Status::kOk);
    REQUIRE(mission.observe(m.map, 0, 1) == Status::kOk);
    CHECK(mission.observe(m.map, 0, 2) == Status::kCapacityExceeded);
    CHECK(m.map.numMeasurements() == 2);
    CHECK_FALSE(m.map.hasLandmark(102));
    REQUIRE(m.map.addPose(mission.odometry(1), odometryInfo()).ok());
    CHECK(mission.observe(m.map, 1, 2) == Status::kOk);
  }
}

TEST_CASE("memory: a full window sliding for thousands of poses, in exactly requiredBytes", "[local][memory][window]") {
  const bool bounded = GENERATE(false, true);
  INFO((bounded ? "bounded ordering" : "minimum degree"));
  Config config;
  config.bounded_ordering = bounded;
  config.sliding_window = true;
  config.max_poses = 12;
  config.max_landmarks = 10;
  config.max_measurements = 12 * 10;  // every pose of the window sees every landmark
  const std::uint32_t poses = 2000;
  Mission mission(poses, config.max_landmarks);
  const std::size_t required = LocalMap::requiredBytes(config);
  ExactMap m(config, required);
  ddfsam::condensed::CondensedGraph graph;
  std::vector<unsigned char> graph_buffer(ddfsam::condensed::CondensedGraph::requiredBytes(config.max_landmarks));
  ddfsam::Arena arena(graph_buffer.data(), graph_buffer.size());
  REQUIRE(graph.init(arena, config.max_landmarks) == Status::kOk);
  std::uint32_t solves = 0;
  for (std::uint32_t i = 0; i < poses; ++i) {
    if (i > 0) {
      const auto added = m.map.addPose(mission.odometry(i), odometryInfo());  // marginalizes when full
      REQUIRE(added.status() == Status::kOk);
    }
    for (std::uint32_t j = 0; j < config.max_landmarks; ++j) REQUIRE(mission.observe(m.map, i, j) == Status::kOk);
    if (i % 250 == 249) {
      const auto s = m.map.optimize(fewIterations());
      CHECK(s.status != Status::kOutOfMemory);
      CHECK(m.map.condense(1, i, &graph) == Status::kOk);
      ++solves;
    }
  }
  CHECK(solves == 8);
  CHECK(m.map.numMeasurements() == config.max_measurements);
  CHECK(m.map.firstPose() == poses - config.max_poses);
  INFO("scratch high water " << m.map.scratchHighWater() << " of " << LocalMap::scratchBytes(config));
  CHECK(m.map.scratchHighWater() <= LocalMap::scratchBytes(config));
  CHECK(m.map.bytesUsed() <= required);
}

TEST_CASE("memory: requiredBytes refuses configurations whose sizes would not fit a size_t", "[local][memory]") {
  Config huge;
  huge.max_poses = 0x7FFFFFF0u;
  huge.max_landmarks = 0xFFFEu;
  huge.max_measurements = 0x7FFFFFF0u;
  if (sizeof(std::size_t) == 4) CHECK(LocalMap::requiredBytes(huge) == 0);
  Config wrapping = huge;
  wrapping.max_measurements = 0xFFFFFFFFu;  // 2 * measurements keys would wrap 32 bits
  CHECK(LocalMap::requiredBytes(wrapping) == 0);
  Config fine;
  CHECK(LocalMap::requiredBytes(fine) > 0);
}
