// wrapAngle, Pose2 group operations against homogeneous matrices, chart round trips, the adjoint,
// and every analytic Jacobian against central finite differences (chart: geometry/pose2.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "ddfsam/geometry/angle.hpp"
#include "ddfsam/geometry/pose2.hpp"
#include "test_support/numerical_derivative.hpp"

using ddfsam::kEpsilon;
using ddfsam::kPi;
using ddfsam::Mat2;
using ddfsam::Mat23;
using ddfsam::Mat3;
using ddfsam::Scalar;
using ddfsam::Vec2;
using ddfsam::Vec3;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::geometry::wrapAngle;
using ddfsam::test::Chart;
using ddfsam::test::kFdTol;
using ddfsam::test::numericalDerivative;
using ddfsam::test::randomPoint;
using ddfsam::test::randomPose;
using ddfsam::test::refWrap;
using ddfsam::test::relativeError;
using ddfsam::test::uniform;

namespace {

// Tolerance for exact-up-to-rounding identities on poses of extent ~10.
const Scalar kTight = 1e3 * kEpsilon * 10;

using H = Eigen::Matrix<Scalar, 3, 3>;

H homogeneous(const Pose2& p) {
  const Scalar c = std::cos(p.theta());
  const Scalar s = std::sin(p.theta());
  H h;
  h << c, -s, p.x(), s, c, p.y(), 0, 0, 1;
  return h;
}

// Same pose up to `tol`, angles compared on the circle (independent of Pose2::equals).
bool samePose(const Pose2& a, const Pose2& b, Scalar tol) {
  return std::abs(a.x() - b.x()) <= tol && std::abs(a.y() - b.y()) <= tol &&
         std::abs(refWrap(a.theta() - b.theta())) <= tol;
}
bool samePose(const Pose2& a, const H& h, Scalar tol) {
  return samePose(a, Pose2(h(0, 2), h(1, 2), std::atan2(h(1, 0), h(0, 0))), tol) &&
         std::abs(h(2, 0)) <= tol && std::abs(h(2, 1)) <= tol && std::abs(h(2, 2) - 1) <= tol;
}
bool inRange(Scalar a) { return a >= -kPi && a < kPi; }

// Random poses plus poses whose angles sit at or next to the +-pi seam.
std::vector<Pose2> testPoses(std::mt19937& rng, int random_count) {
  std::vector<Pose2> poses;
  for (int i = 0; i < random_count; ++i) poses.push_back(randomPose(rng));
  for (const Scalar theta : {kPi - Scalar(1e-6), -kPi + Scalar(1e-6), -kPi, kPi - Scalar(1e-3), Scalar(0)})
    poses.emplace_back(uniform(rng, -5, 5), uniform(rng, -5, 5), theta);
  return poses;
}

// Pairs whose compositions and differences cross the seam.
std::vector<std::pair<Pose2, Pose2>> seamPairs() {
  const Scalar e = 1e-6;
  return {
      {Pose2(1, 2, kPi - e), Pose2(0.5, -1, 10 * e)},       // compose: pi - e + 10e crosses
      {Pose2(1, 2, kPi - e), Pose2(-3, 0.5, -10 * e)},      // stays below pi
      {Pose2(-1, 3, -kPi + e), Pose2(2, 1, -10 * e)},       // compose crosses -pi
      {Pose2(4, -2, kPi - e), Pose2(3, 1, -kPi + e)},       // between crosses: +2e
      {Pose2(4, -2, -kPi + e), Pose2(-1, 1, kPi - e)},      // between crosses: -2e
      {Pose2(0.3, 0.1, kPi - e), Pose2(0.3, 0.1, kPi - e)}, // identical near the seam
      {Pose2(2, 2, 3.0), Pose2(-1, 0.5, 0.2)},              // 3.2 wraps to 3.2 - 2 pi
  };
}

#define CHECK_JACOBIAN(analytic, numeric)                                         \
  do {                                                                            \
    INFO("analytic:\n" << (analytic) << "\nnumeric:\n" << (numeric));             \
    CHECK(relativeError((analytic), (numeric)) <= kFdTol);                        \
  } while (0)

}  // namespace

// ------------------------------------------------------------------------------------------------
// wrapAngle

TEST_CASE("wrapAngle leaves angles in the half-open range -pi..pi alone and maps the seam to -pi", "[geometry][angle]") {
  CHECK(wrapAngle(0) == 0);
  CHECK(wrapAngle(1.25) == 1.25);
  CHECK(wrapAngle(-3.0) == -3.0);
  CHECK(wrapAngle(-kPi) == -kPi);
  CHECK(wrapAngle(kPi) == -kPi);
  const Scalar below_pi = std::nextafter(kPi, Scalar(0));
  CHECK(wrapAngle(below_pi) == below_pi);
  CHECK(wrapAngle(2 * kPi) == 0);
  CHECK(wrapAngle(-2 * kPi) == 0);
  CHECK(wrapAngle(kPi / 2 + 2 * kPi) == Approx(kPi / 2).margin(1e-15));
  CHECK(wrapAngle(-kPi / 2 - 4 * kPi) == Approx(-kPi / 2).margin(1e-14));
  // Odd multiples of pi land on the seam: -pi, or (rounding) just below +pi.
  for (const Scalar k : {3, -3, 5, -5, 101, -101}) {
    const Scalar w = wrapAngle(k * kPi);
    INFO("k = " << k << " -> " << w);
    CHECK(inRange(w));
    CHECK(std::min(std::abs(w + kPi), std::abs(w - kPi)) <= 8 * std::abs(k) * kPi * kEpsilon);
  }
}

TEST_CASE("wrapAngle stays in the half-open range -pi..pi right next to the branch points", "[geometry][angle]") {
  for (const Scalar center : {kPi, -kPi, 3 * kPi, -3 * kPi, 5 * kPi, -5 * kPi}) {
    Scalar a = center;
    for (int i = 0; i < 64; ++i) a = std::nextafter(a, -std::numeric_limits<Scalar>::infinity());
    for (int i = 0; i < 128; ++i) {
      const Scalar w = wrapAngle(a);
      INFO("angle " << a << " (center " << center << ") -> " << w);
      REQUIRE(inRange(w));
      // Same direction: difference is a multiple of 2 pi (to rounding of a few ulps of a).
      CHECK(std::abs(std::remainder(a - w, 2 * kPi)) <= 8 * std::abs(a) * kEpsilon);
      a = std::nextafter(a, std::numeric_limits<Scalar>::infinity());
    }
  }
}

TEST_CASE("wrapAngle of random and large angles", "[geometry][angle]") {
  std::mt19937 rng(11);
  for (int i = 0; i < 5000; ++i) {
    const Scalar magnitude = std::pow(Scalar(10), uniform(rng, -3, 6));
    const Scalar a = (rng() % 2 ? 1 : -1) * magnitude;
    const Scalar w = wrapAngle(a);
    INFO("angle " << a << " -> " << w);
    REQUIRE(inRange(w));
    // Reference: a - 2 pi round(a / (2 pi)) in long double, compared on the circle.
    const long double two_pi = 2.0L * static_cast<long double>(kPi);
    const long double ref = a - two_pi * std::round(static_cast<long double>(a) / two_pi);
    const long double diff = std::remainder(static_cast<long double>(w) - ref, two_pi);
    CHECK(std::abs(static_cast<double>(diff)) <= 16 * (std::abs(a) + 1) * kEpsilon);
  }
  for (const Scalar huge : {Scalar(1e15), Scalar(-1e15), std::numeric_limits<Scalar>::max() / 3,
                            -std::numeric_limits<Scalar>::max() / 3,
                            std::numeric_limits<Scalar>::max(), std::numeric_limits<Scalar>::lowest()}) {
    INFO("angle " << huge);
    CHECK(inRange(wrapAngle(huge)));
  }
}

// ------------------------------------------------------------------------------------------------
// Pose2 basics and group operations

TEST_CASE("Pose2 wraps its angle and exposes its parts", "[geometry][pose2]") {
  const Pose2 p(1.5, -2.5, 3 * kPi / 2);
  CHECK(p.x() == 1.5);
  CHECK(p.y() == -2.5);
  CHECK(p.theta() == Approx(-kPi / 2).margin(1e-15));
  CHECK(Pose2(0, 0, kPi).theta() == -kPi);
  const Vec3 v = p.vector();
  CHECK(v(0) == 1.5);
  CHECK(v(1) == -2.5);
  CHECK(v(2) == p.theta());
  const Pose2 q = Pose2::fromVector(Vec3(4, 5, 7.0));
  CHECK(q.x() == 4);
  CHECK(q.theta() == Approx(7.0 - 2 * kPi).margin(1e-15));
  const Pose2 identity;
  CHECK(identity.x() == 0);
  CHECK(identity.y() == 0);
  CHECK(identity.theta() == 0);
  CHECK(p.translation().x == 1.5);
  CHECK(p.translation().y == -2.5);

  const Point2 pt = Point2::fromVector(Vec2(3, 4));
  CHECK(pt.norm() == Approx(5.0).epsilon(1e-15));
  CHECK(pt.vector() == Vec2(3, 4));

  const Mat2 r = Pose2(0, 0, 0.7).rotation();
  CHECK(r(0, 0) == Approx(std::cos(0.7)));
  CHECK(r(0, 1) == Approx(-std::sin(0.7)));
  CHECK(r(1, 0) == Approx(std::sin(0.7)));
  CHECK(r(1, 1) == Approx(std::cos(0.7)));
}

TEST_CASE("Pose2::equals compares angles on the circle", "[geometry][pose2]") {
  CHECK(Pose2(1, 2, kPi - 1e-9).equals(Pose2(1, 2, -kPi + 1e-9), 1e-8));
  CHECK_FALSE(Pose2(1, 2, kPi - 1e-6).equals(Pose2(1, 2, -kPi + 1e-6), 1e-8));
  CHECK_FALSE(Pose2(1, 2, 0).equals(Pose2(1 + 1e-6, 2, 0), 1e-8));
  CHECK_FALSE(Pose2(1, 2, 0).equals(Pose2(1, 2 - 1e-6, 0), 1e-8));
  CHECK(Pose2(1, 2, 0.5).equals(Pose2(1 + 1e-9, 2 - 1e-9, 0.5 + 1e-9), 1e-8));
}

TEST_CASE("Pose2 group operations agree with homogeneous matrices", "[geometry][pose2]") {
  std::mt19937 rng(5);
  std::vector<std::pair<Pose2, Pose2>> pairs = seamPairs();
  for (int i = 0; i < 200; ++i) pairs.emplace_back(randomPose(rng), randomPose(rng));
  for (const auto& [a, b] : pairs) {
    INFO("a = " << a.vector().transpose() << "  b = " << b.vector().transpose());
    const Pose2 ab = a.compose(b);
    CHECK(samePose(ab, homogeneous(a) * homogeneous(b), kTight));
    CHECK(inRange(ab.theta()));
    const Pose2 ai = a.inverse();
    CHECK(samePose(ai, H(homogeneous(a).inverse()), kTight));
    CHECK(inRange(ai.theta()));
    const Pose2 between = a.between(b);
    CHECK(samePose(between, H(homogeneous(a).inverse() * homogeneous(b)), kTight));
    CHECK(inRange(between.theta()));

    const Point2 p = randomPoint(rng);
    const Eigen::Matrix<Scalar, 3, 1> ph(p.x, p.y, 1);
    const Eigen::Matrix<Scalar, 3, 1> from = homogeneous(a) * ph;
    const Point2 f = a.transformFrom(p);
    CHECK(f.x == Approx(from(0)).margin(kTight));
    CHECK(f.y == Approx(from(1)).margin(kTight));
    const Eigen::Matrix<Scalar, 3, 1> to = homogeneous(a).inverse() * ph;
    const Point2 t = a.transformTo(p);
    CHECK(t.x == Approx(to(0)).margin(kTight));
    CHECK(t.y == Approx(to(1)).margin(kTight));
  }
}

TEST_CASE("Pose2 group identities", "[geometry][pose2]") {
  std::mt19937 rng(6);
  const Pose2 identity;
  std::vector<std::pair<Pose2, Pose2>> pairs = seamPairs();
  for (int i = 0; i < 200; ++i) pairs.emplace_back(randomPose(rng), randomPose(rng));
  for (const auto& [x, y] : pairs) {
    INFO("x = " << x.vector().transpose() << "  y = " << y.vector().transpose());
    CHECK(samePose(x.compose(x.inverse()), identity, kTight));
    CHECK(samePose(x.inverse().compose(x), identity, kTight));
    CHECK(samePose(x.inverse().inverse(), x, kTight));
    CHECK(samePose(x.between(y), x.inverse().compose(y), kTight));
    CHECK(samePose(x.compose(x.between(y)), y, kTight));
    CHECK(samePose(x.between(x), identity, kTight));
    CHECK(samePose(identity.compose(x), x, 0));
    const Pose2 z = randomPose(rng);
    CHECK(samePose(x.compose(y).compose(z), x.compose(y.compose(z)), kTight));
    const Point2 p = randomPoint(rng);
    const Point2 round1 = x.transformTo(x.transformFrom(p));
    CHECK(round1.x == Approx(p.x).margin(kTight));
    CHECK(round1.y == Approx(p.y).margin(kTight));
    const Point2 round2 = x.transformFrom(x.transformTo(p));
    CHECK(round2.x == Approx(p.x).margin(kTight));
    CHECK(round2.y == Approx(p.y).margin(kTight));
    // transformFrom(compose) = transformFrom . transformFrom
    const Point2 a = x.compose(y).transformFrom(p);
    const Point2 b = x.transformFrom(y.transformFrom(p));
    CHECK(a.x == Approx(b.x).margin(kTight));
    CHECK(a.y == Approx(b.y).margin(kTight));
  }
}

// ------------------------------------------------------------------------------------------------
// Chart

TEST_CASE("retract and localCoordinates follow the documented chart", "[geometry][pose2]") {
  std::mt19937 rng(7);
  for (const Pose2& x : testPoses(rng, 100)) {
    const Vec3 xi(uniform(rng, -3, 3), uniform(rng, -3, 3), uniform(rng, -3, 3));
    INFO("x = " << x.vector().transpose() << "  xi = " << xi.transpose());
    // retract(X, xi) = (t + R(theta) [dx; dy], theta + dtheta), computed here by hand.
    const Scalar c = std::cos(x.theta());
    const Scalar s = std::sin(x.theta());
    const Pose2 expected(x.x() + c * xi(0) - s * xi(1), x.y() + s * xi(0) + c * xi(1), x.theta() + xi(2));
    CHECK(samePose(x.retract(xi), expected, kTight));
    // ... which is X * Pose2(xi).
    CHECK(samePose(x.retract(xi), homogeneous(x) * homogeneous(Pose2(xi(0), xi(1), xi(2))), kTight));

    const Pose2 y = randomPose(rng);
    const Vec3 local = x.localCoordinates(y);
    const Scalar dx = y.x() - x.x();
    const Scalar dy = y.y() - x.y();
    CHECK(local(0) == Approx(c * dx + s * dy).margin(kTight));
    CHECK(local(1) == Approx(-s * dx + c * dy).margin(kTight));
    CHECK(std::abs(refWrap(local(2) - (y.theta() - x.theta()))) <= kTight);
    CHECK(inRange(local(2)));
  }
}

TEST_CASE("retract and localCoordinates invert each other", "[geometry][pose2]") {
  std::mt19937 rng(8);
  for (const Pose2& x : testPoses(rng, 200)) {
    const Pose2 y = randomPose(rng);
    INFO("x = " << x.vector().transpose() << "  y = " << y.vector().transpose());
    CHECK(samePose(x.retract(x.localCoordinates(y)), y, kTight));

    const Vec3 xi(uniform(rng, -20, 20), uniform(rng, -20, 20), uniform(rng, -kPi + 1e-3, kPi - 1e-3));
    const Vec3 back = x.localCoordinates(x.retract(xi));
    INFO("xi = " << xi.transpose() << "  back = " << back.transpose());
    CHECK((back - xi).cwiseAbs().maxCoeff() <= 4 * kTight);
  }
  // Rotations right next to (but inside) the seam.
  for (const Scalar theta : {kPi - Scalar(1e-6), -kPi + Scalar(1e-6), kPi - Scalar(1e4) * kEpsilon, -kPi}) {
    const Pose2 x(1, -2, 2.5);
    const Vec3 xi(0.3, -0.4, theta);
    const Vec3 back = x.localCoordinates(x.retract(xi));
    INFO("theta = " << theta << "  back = " << back.transpose());
    CHECK((back - xi).cwiseAbs().maxCoeff() <= kTight);
  }
  {
    // One ulp below pi, rounding may land on either side of the seam: equal on the circle.
    const Pose2 x(1, -2, 2.5);
    const Vec3 xi(0.3, -0.4, std::nextafter(kPi, Scalar(0)));
    const Vec3 back = x.localCoordinates(x.retract(xi));
    INFO("back = " << back.transpose());
    CHECK((back.head<2>() - xi.head<2>()).cwiseAbs().maxCoeff() <= kTight);
    CHECK(std::abs(refWrap(back(2) - xi(2))) <= kTight);
    CHECK(inRange(back(2)));
  }
  const Pose2 x(3, 4, 1);
  CHECK(x.localCoordinates(x).cwiseAbs().maxCoeff() <= kTight);
  CHECK(samePose(x.retract(Vec3::Zero()), x, 0));
}

TEST_CASE("Adjoint moves a right perturbation to the left: X * Pose2(xi) = Pose2(Ad xi) * X to first order",
          "[geometry][pose2]") {
  std::mt19937 rng(9);
  for (const Pose2& x : testPoses(rng, 100)) {
    const Mat3 ad = x.adjoint();
    for (int k = 0; k < 5; ++k) {
      Vec3 u(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
      const Scalar scale = sizeof(Scalar) == 8 ? Scalar(1e-6) : Scalar(1e-3);
      const Vec3 xi = scale * u;
      const Vec3 moved = ad * xi;
      const Pose2 right = x.compose(Pose2(xi(0), xi(1), xi(2)));
      const Pose2 left = Pose2(moved(0), moved(1), moved(2)).compose(x);
      // A wrong adjoint leaves an O(scale) mismatch (1e-6 in double); the true one
      // O(scale^2 |t|) ~ 1e-11 plus rounding.
      const Scalar tolerance = sizeof(Scalar) == 8 ? Scalar(1e-9) : Scalar(1e-4);
      INFO("x = " << x.vector().transpose() << "  xi = " << xi.transpose());
      CHECK(samePose(right, left, tolerance));
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Jacobians vs central finite differences

TEST_CASE("compose Jacobians match finite differences", "[geometry][pose2][jacobian]") {
  std::mt19937 rng(21);
  std::vector<std::pair<Pose2, Pose2>> pairs = seamPairs();
  const std::vector<Pose2> poses = testPoses(rng, 100);
  for (const Pose2& p : poses) pairs.emplace_back(p, randomPose(rng));
  for (const Pose2& p : poses) pairs.emplace_back(randomPose(rng), p);
  for (const auto& [a, b] : pairs) {
    INFO("a = " << a.vector().transpose() << "  b = " << b.vector().transpose());
    Mat3 J_a, J_b;
    a.compose(b, &J_a, &J_b);
    CHECK_JACOBIAN(J_a, numericalDerivative([&](const Pose2& x) { return x.compose(b); }, a));
    CHECK_JACOBIAN(J_b, numericalDerivative([&](const Pose2& x) { return a.compose(x); }, b));
  }
}

TEST_CASE("between Jacobians match finite differences", "[geometry][pose2][jacobian]") {
  std::mt19937 rng(22);
  std::vector<std::pair<Pose2, Pose2>> pairs = seamPairs();
  const std::vector<Pose2> poses = testPoses(rng, 100);
  for (const Pose2& p : poses) pairs.emplace_back(p, randomPose(rng));
  for (const Pose2& p : poses) pairs.emplace_back(randomPose(rng), p);
  for (const auto& [a, b] : pairs) {
    INFO("a = " << a.vector().transpose() << "  b = " << b.vector().transpose());
    Mat3 J_a, J_b;
    a.between(b, &J_a, &J_b);
    CHECK_JACOBIAN(J_a, numericalDerivative([&](const Pose2& x) { return x.between(b); }, a));
    CHECK_JACOBIAN(J_b, numericalDerivative([&](const Pose2& x) { return a.between(x); }, b));
  }
}

TEST_CASE("inverse Jacobian matches finite differences", "[geometry][pose2][jacobian]") {
  std::mt19937 rng(23);
  for (const Pose2& a : testPoses(rng, 150)) {
    INFO("a = " << a.vector().transpose());
    Mat3 J;
    a.inverse(&J);
    CHECK_JACOBIAN(J, numericalDerivative([](const Pose2& x) { return x.inverse(); }, a));
  }
}

TEST_CASE("transformFrom / transformTo Jacobians match finite differences", "[geometry][pose2][jacobian]") {
  std::mt19937 rng(24);
  for (const Pose2& a : testPoses(rng, 150)) {
    const Point2 p = randomPoint(rng);
    INFO("a = " << a.vector().transpose() << "  p = " << p.x << ", " << p.y);
    Mat23 J_pose;
    Mat2 J_point;
    a.transformFrom(p, &J_pose, &J_point);
    CHECK_JACOBIAN(J_pose, numericalDerivative([&](const Pose2& x) { return x.transformFrom(p); }, a));
    CHECK_JACOBIAN(J_point, numericalDerivative([&](const Point2& q) { return a.transformFrom(q); }, p));

    a.transformTo(p, &J_pose, &J_point);
    CHECK_JACOBIAN(J_pose, numericalDerivative([&](const Pose2& x) { return x.transformTo(p); }, a));
    CHECK_JACOBIAN(J_point, numericalDerivative([&](const Point2& q) { return a.transformTo(q); }, p));
  }
}

TEST_CASE("Jacobians are optional and do not change the result", "[geometry][pose2][jacobian]") {
  const Pose2 a(1, 2, 0.3);
  const Pose2 b(-2, 0.5, 2.9);
  Mat3 J1, J2;
  CHECK(samePose(a.compose(b, &J1, nullptr), a.compose(b), 0));
  CHECK(samePose(a.compose(b, nullptr, &J2), a.compose(b), 0));
  CHECK(samePose(a.between(b, &J1, &J2), a.between(b), 0));
  CHECK(samePose(a.inverse(&J1), a.inverse(), 0));
  Mat23 Jp;
  const Point2 p(0.5, -0.25);
  const Point2 f = a.transformFrom(p, &Jp, nullptr);
  CHECK(f.x == a.transformFrom(p).x);
  const Point2 t = a.transformTo(p, nullptr, nullptr);
  CHECK(t.y == a.transformTo(p, &Jp).y);
}

TEST_CASE("localCoordinatesJacobian matches finite differences of local(identity, E (+) d)",
          "[geometry][pose2][jacobian]") {
  std::mt19937 rng(25);
  const Pose2 identity;
  for (const Pose2& e : testPoses(rng, 100)) {
    // Keep the error's angle off the seam, where local(identity, .) is discontinuous.
    if (std::abs(e.theta()) > kPi - 10 * ddfsam::test::kFdStep) continue;
    INFO("e = " << e.vector().transpose());
    const Mat3 J = ddfsam::geometry::localCoordinatesJacobian(e);
    CHECK_JACOBIAN(J, numericalDerivative([&](const Pose2& x) -> Vec3 { return Chart<Pose2>::local(identity, x); }, e));
  }
}
