// Robust kernels: weights and costs against their formulas, rho'(e) = w(e) e by finite differences,
// and the reweighting of a linearized bearing-range factor against a direct computation.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "ddfsam/factors/robust.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/nonlinear/factor_linearization.hpp"

using ddfsam::Scalar;
using ddfsam::Status;
using ddfsam::factors::RobustKernel;
using ddfsam::factors::RobustType;

TEST_CASE("RobustKernel::make validates the threshold", "[factors][robust]") {
  RobustKernel k;
  CHECK(RobustKernel::make(RobustType::kHuber, 1.345, &k) == Status::kOk);
  CHECK(k.type == RobustType::kHuber);
  CHECK(RobustKernel::make(RobustType::kHuber, 0, &k) == Status::kInvalidArgument);
  CHECK(RobustKernel::make(RobustType::kCauchy, -1, &k) == Status::kInvalidArgument);
  CHECK(RobustKernel::make(RobustType::kCauchy, NAN, &k) == Status::kInvalidArgument);
  CHECK(RobustKernel::make(RobustType::kCauchy, INFINITY, &k) == Status::kInvalidArgument);
  CHECK(RobustKernel::make(RobustType::kNone, -5, &k) == Status::kOk);  // no threshold to check
  CHECK(RobustKernel::make(RobustType::kHuber, 1, nullptr) == Status::kInvalidArgument);
}

TEST_CASE("Robust kernels match their formulas and rho'(e) = w(e) e", "[factors][robust]") {
  const double kh = 1.345, kc = 2.3849;
  RobustKernel none, huber, cauchy;
  REQUIRE(RobustKernel::make(RobustType::kNone, 1, &none) == Status::kOk);
  REQUIRE(RobustKernel::make(RobustType::kHuber, kh, &huber) == Status::kOk);
  REQUIRE(RobustKernel::make(RobustType::kCauchy, kc, &cauchy) == Status::kOk);
  for (double e : {0.0, 0.3, 1.0, 1.344, 1.346, 2.0, 5.0, 40.0}) {
    INFO("e = " << e);
    const double s = e * e;
    CHECK(none.cost(s) == Approx(0.5 * s));
    CHECK(none.weight(s) == 1.0);
    CHECK(huber.cost(s) == Approx(e <= kh ? 0.5 * s : kh * (e - 0.5 * kh)));
    CHECK(huber.weight(s) == Approx(e <= kh ? 1.0 : kh / e));
    CHECK(cauchy.cost(s) == Approx(0.5 * kc * kc * std::log(1 + s / (kc * kc))));
    CHECK(cauchy.weight(s) == Approx(1.0 / (1 + s / (kc * kc))));
    if (e > 0) {
      // The kernels take and return Scalar. In float (eps 1.2e-7) a 1e-6 step vanishes in the
      // rounding of (e + h)^2, so the step becomes 1e-3 max(1, e). Roundoff is then eps e / (2 h)
      // = 6e-5 relative on the quadratic part, twice that with the rounded argument, and the two
      // e within 0.001 of Huber's kink (where rho is only C1) add (h - 0.001)^2 / (4 h) = 2e-5:
      // float allows 3e-4 (4.6e-5 seen).
      const double h = sizeof(Scalar) == 8 ? 1e-6 : 1e-3 * std::max(1.0, e);
      const double tolerance = sizeof(Scalar) == 8 ? 1e-5 : 3e-4;
      for (const RobustKernel* k : {&none, &huber, &cauchy}) {
        const double derivative = (k->cost((e + h) * (e + h)) - k->cost((e - h) * (e - h))) / (2 * h);
        CHECK(derivative == Approx(k->weight(s) * e).epsilon(tolerance));
      }
    }
  }
  // Huber is continuous at the threshold; both kernels grow slower than the square.
  CHECK(huber.cost(kh * kh * (1 + 1e-12)) == Approx(huber.cost(kh * kh)));
  CHECK(huber.cost(100.0 * 100.0) < none.cost(100.0 * 100.0));
  CHECK(cauchy.cost(100.0 * 100.0) < huber.cost(100.0 * 100.0));
}

TEST_CASE("A robust bearing-range factor's rows are the plain rows scaled by sqrt(w)", "[factors][robust]") {
  using namespace ddfsam;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-3, 3);
  RobustKernel none, huber;
  REQUIRE(RobustKernel::make(factors::RobustType::kNone, 1, &none) == Status::kOk);
  REQUIRE(RobustKernel::make(factors::RobustType::kHuber, 1.345, &huber) == Status::kOk);
  std::vector<unsigned char> buffer(4096);
  for (int trial = 0; trial < 50; ++trial) {
    Arena arena(buffer.data(), buffer.size());
    linear::LinearSystem plain, robust;
    linear::LinearSystemCapacity cap{2, 1, 2, 12};
    REQUIRE(plain.init(arena, cap) == Status::kOk);
    REQUIRE(robust.init(arena, cap) == Status::kOk);
    const std::uint8_t dims[2] = {3, 2};
    REQUIRE(plain.setVariables(Span<const std::uint8_t>(dims, 2)) == Status::kOk);
    REQUIRE(robust.setVariables(Span<const std::uint8_t>(dims, 2)) == Status::kOk);
    const geometry::Pose2 pose(u(rng), u(rng), u(rng));
    const geometry::Point2 landmark(u(rng) + 5, u(rng));
    factors::BearingRange br;
    // Some measurements far off, so that the kernel bites.
    REQUIRE(factors::BearingRange::make(u(rng), 4 + u(rng), 0.02, 0.1, &br) == Status::kOk);
    REQUIRE(nonlinear::addBearingRange(plain, 0, 1, br, none, pose, landmark) == Status::kOk);
    REQUIRE(nonlinear::addBearingRange(robust, 0, 1, br, huber, pose, landmark) == Status::kOk);
    Vec2 r;
    REQUIRE(br.evaluate(pose, landmark, &r) == Status::kOk);
    const double e = std::sqrt(double(r.squaredNorm()));
    const double w = e <= 1.345 ? 1.0 : 1.345 / e;  // Huber weight, written out
    const linear::FactorView a = plain.factor(0), b = robust.factor(0);
    for (std::uint32_t row = 0; row < 2; ++row) {
      for (std::uint32_t col = 0; col < 5; ++col) CHECK(b.at(row, col) == Approx(std::sqrt(w) * a.at(row, col)));
      CHECK(b.rhs(row) == Approx(std::sqrt(w) * a.rhs(row)));
      CHECK(a.rhs(row) == Approx(-r(row)));
    }
    CHECK(nonlinear::bearingRangeCost(br, huber, pose, landmark) == Approx(huber.cost(r.squaredNorm())));
  }
}
