// Sliding-window maps that explore past max_landmarks: unobserved landmarks are retired by
// marginalizing them out of the prior, exactly (the Schur complement of the prior's information),
// so the remaining estimates are those of a map that kept them; the landmark index's removal.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/local/landmark_index.hpp"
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
using MatrixXd = Eigen::MatrixXd;
using VectorXd = Eigen::VectorXd;

constexpr bool kFloat = sizeof(Scalar) == 4;

struct OwnedMap {
  std::vector<unsigned char> buffer;
  LocalMap map;
  explicit OwnedMap(const Config& config) : buffer(LocalMap::requiredBytes(config)) {
    REQUIRE(!buffer.empty());
    REQUIRE(map.init(config, buffer.data(), buffer.size()) == Status::kOk);
  }
};

// A robot driving a straight corridor, 0.5 m per pose, past landmarks every metre on both sides;
// each landmark is seen from the poses within 2.4 m of it (about 10 consecutive poses).
struct Corridor {
  std::vector<Pose2> truth;
  std::vector<Point2> landmarks;
  explicit Corridor(std::uint32_t poses) {
    for (std::uint32_t i = 0; i < poses; ++i) truth.emplace_back(Scalar(0.5 * i), Scalar(0.02 * std::sin(0.3 * i)), Scalar(0));
    for (std::uint32_t j = 0; j < poses / 2 + 4; ++j) landmarks.emplace_back(Scalar(j), Scalar(j % 2 == 0 ? 1.5 : -1.5));
  }
  template <typename Visit>
  void observations(std::uint32_t pose, Visit visit) const {
    for (std::uint32_t j = 0; j < landmarks.size(); ++j) {
      const double dx = landmarks[j].x - truth[pose].x(), dy = landmarks[j].y - truth[pose].y();
      if (std::abs(dx) > 2.4) continue;
      std::mt19937 draw(pose * 1009u + j);
      std::normal_distribution<double> noise(0, 0.01);
      visit(static_cast<LandmarkId>(j), Scalar(std::atan2(dy, dx) - truth[pose].theta() + noise(draw)),
            Scalar(std::sqrt(dx * dx + dy * dy) + noise(draw)));
    }
  }
};

Mat3 odometryInfo() {
  Mat3 info = Mat3::Zero();
  info(0, 0) = 2500;
  info(1, 1) = 2500;
  info(2, 2) = 10000;
  return info;
}

// The prior's information and information vector, indexed by landmark id (pose block first).
struct DensePrior {
  MatrixXd info;
  VectorXd eta;
  std::vector<LandmarkId> ids;
};
DensePrior densePrior(const LocalMap& map) {
  const auto& prior = map.marginalPrior();
  const int n = static_cast<int>(prior.dim());
  MatrixXd R = MatrixXd::Zero(n, n);
  VectorXd d(n);
  for (int i = 0; i < n; ++i) {
    d(i) = prior.d(i);
    for (int j = i; j < n; ++j) R(i, j) = prior.R(i, j);
  }
  DensePrior out{R.transpose() * R, R.transpose() * d, {}};
  for (std::uint32_t j = 0; j < prior.numLandmarks(); ++j) out.ids.push_back(map.landmarkIdAt(prior.landmarkSlot(j)));
  return out;
}

}  // namespace

TEST_CASE("LandmarkIndex: removal keeps every other id findable", "[local][retirement]") {
  std::vector<unsigned char> buffer(4096);
  ddfsam::Arena arena(buffer.data(), buffer.size());
  ddfsam::local::LandmarkIndex index;
  REQUIRE(index.init(arena, 40) == Status::kOk);
  std::map<LandmarkId, std::uint32_t> reference;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> id(0, 200), coin(0, 2);
  for (int step = 0; step < 5000; ++step) {
    const LandmarkId key = static_cast<LandmarkId>(id(rng));
    const bool present = reference.count(key) != 0;
    if (coin(rng) == 0 || reference.size() == 40) {
      CHECK(index.remove(key) == (present ? Status::kOk : Status::kNotFound));
      reference.erase(key);
    } else if (!present) {
      const std::uint32_t slot = static_cast<std::uint32_t>(step % 1000);
      REQUIRE(index.insert(key, slot) == Status::kOk);
      reference[key] = slot;
    } else {
      REQUIRE(index.update(key, 7) == Status::kOk);
      reference[key] = 7;
    }
    REQUIRE(index.size() == reference.size());
    for (LandmarkId k = 0; k <= 200; k += 13) {
      const auto it = reference.find(k);
      CHECK(index.find(k) == (it == reference.end() ? ddfsam::local::LandmarkIndex::kAbsent : it->second));
    }
  }
  for (const auto& [key, slot] : reference) CHECK(index.find(key) == slot);
}

TEST_CASE("retirement: a window exploring past max_landmarks keeps the estimates of a map that kept everything",
          "[local][retirement][window]") {
  const std::uint32_t poses = 160;
  const Corridor corridor(poses);
  Config small;
  small.sliding_window = true;
  small.max_poses = 12;
  small.max_landmarks = 16;  // the window sees about 8-10 at a time; the mission has 84
  small.max_measurements = 12 * 12;
  Config big = small;
  big.max_landmarks = 100;
  Config refusing = small;
  refusing.retire_landmarks = false;
  OwnedMap retiring(small), keeping(big), stuck(refusing);
  ddfsam::nonlinear::LmParams lm;
  lm.relative_cost_tolerance = kFloat ? Scalar(1e-6) : Scalar(1e-12);
  bool refused = false;
  for (std::uint32_t i = 0; i < poses; ++i) {
    for (OwnedMap* m : {&retiring, &keeping, &stuck}) {
      if (m == &stuck && refused) continue;
      if (i > 0) REQUIRE(m->map.addPose(corridor.truth[i - 1].between(corridor.truth[i]), odometryInfo()).ok());
      corridor.observations(i, [&](LandmarkId id, Scalar bearing, Scalar range) {
        const Status st = m->map.addBearingRange(i, id, bearing, range, Scalar(0.02), Scalar(0.05));
        if (m == &stuck && st == Status::kCapacityExceeded) refused = true;
        else REQUIRE(st == Status::kOk);
      });
    }
    if (i % 10 == 9) {
      REQUIRE(retiring.map.optimize(lm).status == Status::kOk);
      REQUIRE(keeping.map.optimize(lm).status == Status::kOk);
      // Retired landmarks only ever had the prior, linear in them: minimizing over them is
      // marginalizing them, so every estimate the small map holds is the big map's, to the
      // optimizers' convergence (~1e-8 m: the two damp different variables, so their iterates
      // differ), which each marginalization then freezes into its prior: 1e-6 m over 160 poses.
      // Float stops anywhere in its cost's rounding band (relative 1e-6 at coordinates up to
      // 80 m), and the frozen differences add up the same way: 4e-3 m seen.
      const Scalar tol = kFloat ? Scalar(1e-2) : Scalar(1e-6);
      for (std::uint32_t w = 0; w < retiring.map.numPoses(); ++w) {
        const Pose2 a = retiring.map.pose(retiring.map.firstPose() + w).value();
        const Pose2 b = keeping.map.pose(retiring.map.firstPose() + w).value();
        CHECK(std::abs(a.x() - b.x()) <= tol);
        CHECK(std::abs(a.y() - b.y()) <= tol);
        CHECK(std::abs(a.theta() - b.theta()) <= tol);
      }
      for (std::uint32_t k = 0; k < retiring.map.numLandmarks(); ++k) {
        const LandmarkId id = retiring.map.landmarkIdAt(k);
        const Point2 a = retiring.map.landmark(id).value(), b = keeping.map.landmark(id).value();
        CHECK(std::abs(a.x - b.x) <= tol);
        CHECK(std::abs(a.y - b.y) <= tol);
      }
    }
  }
  CHECK(refused);  // without retirement the robot would have stopped
  // Every landmark the big map holds is in the small one or was retired from it.
  CHECK(retiring.map.retiredLandmarks() > 0);
  CHECK(retiring.map.retiredLandmarks() + retiring.map.numLandmarks() == keeping.map.numLandmarks());
  CHECK(retiring.map.numLandmarks() <= small.max_landmarks);
  // The costs agree too, the retirements' constants included.
  CHECK(retiring.map.cost() + retiring.map.marginalizedCost() ==
        Approx(keeping.map.cost() + keeping.map.marginalizedCost()).epsilon(kFloat ? 1e-3 : 1e-8));
  // Its condensed graph holds only what it still has, and condenses in its memory.
  std::vector<unsigned char> gbuf(ddfsam::condensed::CondensedGraph::requiredBytes(small.max_landmarks));
  ddfsam::Arena arena(gbuf.data(), gbuf.size());
  ddfsam::condensed::CondensedGraph graph;
  REQUIRE(graph.init(arena, small.max_landmarks) == Status::kOk);
  REQUIRE(retiring.map.condense(1, 1, &graph) == Status::kOk);
  CHECK(graph.numLandmarks() == retiring.map.numLandmarks());
  CHECK(retiring.map.scratchHighWater() <= LocalMap::scratchBytes(small));
}

TEST_CASE("retirement: the new prior is the Schur complement of the old one's information", "[local][retirement]") {
  const Corridor corridor(60);
  Config config;
  config.sliding_window = true;
  config.max_poses = 6;
  config.max_landmarks = 8;
  config.max_measurements = 6 * 12;
  OwnedMap m(config);
  std::uint32_t checked = 0;
  for (std::uint32_t i = 0; i < 60; ++i) {
    if (i > 0) REQUIRE(m.map.addPose(corridor.truth[i - 1].between(corridor.truth[i]), odometryInfo()).ok());
    corridor.observations(i, [&](LandmarkId id, Scalar bearing, Scalar range) {
      const std::uint32_t retired_before = m.map.retiredLandmarks();
      const DensePrior before = m.map.marginalPrior().active() ? densePrior(m.map) : DensePrior{};
      std::vector<LandmarkId> ids_before;
      for (std::uint32_t k = 0; k < m.map.numLandmarks(); ++k) ids_before.push_back(m.map.landmarkIdAt(k));
      REQUIRE(m.map.addBearingRange(i, id, bearing, range, Scalar(0.02), Scalar(0.05)) == Status::kOk);
      if (m.map.retiredLandmarks() == retired_before || before.ids.empty()) return;
      // Which id left the map, and was it in the prior?
      LandmarkId gone = 0;
      for (LandmarkId old : ids_before)
        if (!m.map.hasLandmark(old)) gone = old;
      int a = -1;
      for (std::size_t j = 0; j < before.ids.size(); ++j)
        if (before.ids[j] == gone) a = static_cast<int>(j);
      if (a < 0) return;
      const DensePrior after = densePrior(m.map);
      // Schur complement of the old information on the victim's block, in the old order.
      const int n = static_cast<int>(before.info.rows());
      std::vector<int> keep;
      for (int c = 0; c < n; ++c)
        if (c < 3 + 2 * a || c >= 5 + 2 * a) keep.push_back(c);
      const int nk = static_cast<int>(keep.size());
      MatrixXd Lbb(nk, nk), Lba(nk, 2);
      VectorXd eb(nk);
      for (int r = 0; r < nk; ++r) {
        eb(r) = before.eta(keep[r]);
        for (int c = 0; c < nk; ++c) Lbb(r, c) = before.info(keep[r], keep[c]);
        for (int c = 0; c < 2; ++c) Lba(r, c) = before.info(keep[r], 3 + 2 * a + c);
      }
      const Eigen::Matrix2d Laa = before.info.block(3 + 2 * a, 3 + 2 * a, 2, 2);
      const VectorXd ea = before.eta.segment(3 + 2 * a, 2);
      const MatrixXd schur = Lbb - Lba * Laa.inverse() * Lba.transpose();
      const VectorXd eta = eb - Lba * Laa.inverse() * ea;
      // The new prior lists the same landmarks in the same order, the victim left out.
      REQUIRE(after.ids.size() + 1 == before.ids.size());
      for (std::size_t j = 0, k = 0; j < before.ids.size(); ++j) {
        if (static_cast<int>(j) == a) continue;
        CHECK(after.ids[k++] == before.ids[j]);
      }
      const double scale = schur.norm();
      CHECK((after.info - schur).norm() <= (kFloat ? 1e-4 : 1e-11) * scale);
      CHECK((after.eta - eta).norm() <= (kFloat ? 1e-4 : 1e-11) * (1 + eta.norm()) * scale);
      ++checked;
    });
  }
  CHECK(checked > 3);
}
