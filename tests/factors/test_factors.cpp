// Noise models, pose factors and the bearing-range factor: residuals against hand computations,
// Jacobians against central finite differences (chart: geometry/pose2.hpp).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "ddfsam/factors/bearing_range.hpp"
#include "ddfsam/factors/noise.hpp"
#include "ddfsam/factors/pose_factors.hpp"
#include "test_support/numerical_derivative.hpp"

using ddfsam::kEpsilon;
using ddfsam::kPi;
using ddfsam::Mat2;
using ddfsam::Mat23;
using ddfsam::Mat3;
using ddfsam::Scalar;
using ddfsam::Status;
using ddfsam::Vec2;
using ddfsam::Vec3;
using ddfsam::factors::BearingRange;
using ddfsam::factors::BetweenPose2;
using ddfsam::factors::PriorPose2;
using ddfsam::factors::sqrtInformation3;
using ddfsam::factors::sqrtInformationFromSigmas;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::test::kFdTol;
using ddfsam::test::numericalDerivative;
using ddfsam::test::randomPoint;
using ddfsam::test::randomPose;
using ddfsam::test::refWrap;
using ddfsam::test::relativeError;
using ddfsam::test::uniform;

namespace {

const Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
const Scalar kInf = std::numeric_limits<Scalar>::infinity();
const Scalar kTight = 1e4 * kEpsilon;
// Relative tolerance of small angle differences taken near +-pi (rounding of pi itself).
const Scalar kAngleRel = 1e5 * kEpsilon;
// Distance from the +-pi seam beyond which a finite difference cannot cross it.
const Scalar kSeamMargin = std::max(Scalar(1e-3), 10 * ddfsam::test::kFdStep);

#define CHECK_JACOBIAN(analytic, numeric)                             \
  do {                                                                \
    INFO("analytic:\n" << (analytic) << "\nnumeric:\n" << (numeric)); \
    CHECK(relativeError((analytic), (numeric)) <= kFdTol);            \
  } while (0)

// Independent local(a, b) = (R_a^T (t_b - t_a), wrap(theta_b - theta_a)).
Vec3 refLocal(const Pose2& a, const Pose2& b) {
  return Vec3(ddfsam::test::Chart<Pose2>::local(a, b));
}

// b seen from a, through homogeneous matrices.
Pose2 refBetween(const Pose2& a, const Pose2& b) {
  auto h = [](const Pose2& p) {
    Eigen::Matrix<Scalar, 3, 3> m;
    m << std::cos(p.theta()), -std::sin(p.theta()), p.x(), std::sin(p.theta()), std::cos(p.theta()), p.y(), 0, 0, 1;
    return m;
  };
  const Eigen::Matrix<Scalar, 3, 3> m = h(a).inverse() * h(b);
  return Pose2(m(0, 2), m(1, 2), std::atan2(m(1, 0), m(0, 0)));
}

Mat3 randomSpd(std::mt19937& rng) {
  Eigen::Matrix<Scalar, 3, 3> m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = uniform(rng, -2, 2);
  const Scalar scale = std::pow(Scalar(10), uniform(rng, -3, 3));
  return Mat3(scale * (m * m.transpose() + Scalar(0.05) * Eigen::Matrix<Scalar, 3, 3>::Identity()));
}

// A random upper-triangular U with positive diagonal and sizeable off-diagonal terms.
Mat3 randomSqrtInformation(std::mt19937& rng) {
  Mat3 u = Mat3::Zero();
  for (int i = 0; i < 3; ++i) {
    u(i, i) = uniform(rng, 0.5, 5);
    for (int j = i + 1; j < 3; ++j) u(i, j) = uniform(rng, -3, 3);
  }
  return u;
}

Mat3 sentinel() { return Mat3::Constant(42); }

}  // namespace

// ------------------------------------------------------------------------------------------------
// Noise

TEST_CASE("sqrtInformation3 factors random SPD matrices: U upper triangular, U^T U = information",
          "[factors][noise]") {
  std::mt19937 rng(31);
  for (int i = 0; i < 300; ++i) {
    const Mat3 info = randomSpd(rng);
    Mat3 u = sentinel();
    INFO("information:\n" << info);
    REQUIRE(sqrtInformation3(info, &u) == Status::kOk);
    INFO("U:\n" << u);
    CHECK(u(1, 0) == 0);
    CHECK(u(2, 0) == 0);
    CHECK(u(2, 1) == 0);
    for (int k = 0; k < 3; ++k) CHECK(u(k, k) > 0);
    const Scalar scale = info.cwiseAbs().maxCoeff();
    CHECK((u.transpose() * u - info).cwiseAbs().maxCoeff() <= 100 * kEpsilon * scale);
    // Same as Eigen's Cholesky (unique for a positive diagonal).
    const Eigen::Matrix<Scalar, 3, 3> l = Eigen::Matrix<Scalar, 3, 3>(info).llt().matrixL();
    CHECK((u - Mat3(l.transpose())).cwiseAbs().maxCoeff() <= 1e4 * kEpsilon * std::sqrt(scale));
  }
}

TEST_CASE("sqrtInformation3 accepts badly scaled but definite matrices", "[factors][noise]") {
  Mat3 info = Mat3::Zero();
  info.diagonal() = Vec3(1e8, 1, 1e-8);
  Mat3 u;
  REQUIRE(sqrtInformation3(info, &u) == Status::kOk);
  CHECK(u(0, 0) == Approx(1e4).epsilon(100 * kEpsilon));
  CHECK(u(2, 2) == Approx(1e-4).epsilon(100 * kEpsilon));
  // Smallest eigenvalue 1e-9 of the largest (1e-3 in float), in a rotated basis: above rounding.
  const Scalar smallest = sizeof(Scalar) == 8 ? Scalar(1e-9) : Scalar(1e-3);
  const Eigen::Matrix<Scalar, 3, 3> q =
      Eigen::AngleAxis<Scalar>(Scalar(0.7), Eigen::Matrix<Scalar, 3, 1>(1, 2, 3).normalized()).toRotationMatrix();
  const Mat3 near = Mat3(q * Eigen::Matrix<Scalar, 3, 1>(1, 0.5, smallest).asDiagonal() * q.transpose());
  REQUIRE(sqrtInformation3(near, &u) == Status::kOk);
  CHECK((u.transpose() * u - near).cwiseAbs().maxCoeff() <= 100 * kEpsilon);
}

TEST_CASE("sqrtInformation3 reads the upper triangle only", "[factors][noise]") {
  std::mt19937 rng(32);
  for (int i = 0; i < 50; ++i) {
    const Mat3 info = randomSpd(rng);
    Mat3 garbled = info;
    garbled(1, 0) = uniform(rng, -100, 100);
    garbled(2, 0) = uniform(rng, -100, 100);
    garbled(2, 1) = uniform(rng, -100, 100);
    Mat3 u1, u2;
    REQUIRE(sqrtInformation3(info, &u1) == Status::kOk);
    REQUIRE(sqrtInformation3(garbled, &u2) == Status::kOk);
    CHECK(u1 == u2);
  }
}

TEST_CASE("sqrtInformation3 rejects non-positive-definite and non-finite input, leaving U untouched",
          "[factors][noise]") {
  std::vector<Mat3> not_pd;
  Mat3 m;
  m << 1, 0, 0, 0, -1, 0, 0, 0, 1;  // indefinite
  not_pd.push_back(m);
  not_pd.push_back(Mat3::Zero());
  not_pd.push_back(-Mat3::Identity());
  m << 1, 2, 0, 2, 1, 0, 0, 0, 1;  // positive diagonal, indefinite
  not_pd.push_back(m);
  m << 4, 2, 2, 2, 5, 3, 2, 3, 0;  // last pivot negative
  not_pd.push_back(m);
  {
    // Rank 2 (positive semi-definite): v v^T + w w^T.
    const Eigen::Matrix<Scalar, 3, 1> v(1, 2, 3), w(0, 1, 1);
    not_pd.push_back(Mat3(v * v.transpose() + w * w.transpose()));
    // Rank 1, scaled.
    not_pd.push_back(Mat3(1e6 * v * v.transpose()));
  }
  {
    // Random rank-2 matrices: the last pivot is rounding noise of either sign, and must not pass
    // for a positive definite one. Only well-conditioned ones (v, w far from parallel, null vector
    // v x w far from the e1-e2 plane), so that the leading 2x2 block does not amplify the noise.
    std::mt19937 rng(33);
    for (int i = 0; i < 300;) {
      Eigen::Matrix<Scalar, 3, 1> v, w;
      for (int k = 0; k < 3; ++k) {
        v(k) = uniform(rng, -3, 3);
        w(k) = uniform(rng, -3, 3);
      }
      const Eigen::Matrix<Scalar, 3, 1> n = v.cross(w);
      if (v.norm() < 1 || w.norm() < 1 || n.norm() < 0.5 * v.norm() * w.norm() || std::abs(n(2)) < 0.5 * n.norm())
        continue;
      ++i;
      const Scalar scale = std::pow(Scalar(10), uniform(rng, -4, 4));
      not_pd.push_back(Mat3(scale * (v * v.transpose() + w * w.transpose())));
    }
  }
  for (const Mat3& bad : not_pd) {
    INFO("information:\n" << bad);
    Mat3 u = sentinel();
    CHECK(sqrtInformation3(bad, &u) == Status::kNonPositiveSigma);
    CHECK(u == sentinel());
  }

  for (const Scalar value : {kNaN, kInf, -kInf}) {
    for (int r = 0; r < 3; ++r)
      for (int c = r; c < 3; ++c) {
        Mat3 info = Mat3::Identity();
        info(r, c) = value;
        INFO("value " << value << " at (" << r << ", " << c << ")");
        Mat3 u = sentinel();
        CHECK(sqrtInformation3(info, &u) == Status::kNonFinite);
        CHECK(u == sentinel());
      }
  }
  CHECK(sqrtInformation3(Mat3::Identity(), nullptr) == Status::kInvalidArgument);
}

TEST_CASE("sqrtInformationFromSigmas is diag(1/sigma) and validates", "[factors][noise]") {
  Mat3 u = sentinel();
  REQUIRE(sqrtInformationFromSigmas(Vec3(0.5, 2, 0.1), &u) == Status::kOk);
  Mat3 expected = Mat3::Zero();
  expected(0, 0) = 2;
  expected(1, 1) = 0.5;
  expected(2, 2) = 10;
  CHECK((u - expected).cwiseAbs().maxCoeff() <= kTight);

  for (const Vec3& bad : {Vec3(0, 1, 1), Vec3(1, -1, 1), Vec3(1, 1, -1e-300)}) {
    Mat3 v = sentinel();
    CHECK(sqrtInformationFromSigmas(bad, &v) == Status::kNonPositiveSigma);
  }
  for (const Vec3& bad : {Vec3(kNaN, 1, 1), Vec3(1, kInf, 1), Vec3(1, 1, -kInf)}) {
    Mat3 v = sentinel();
    CHECK(sqrtInformationFromSigmas(bad, &v) == Status::kNonFinite);
  }
  CHECK(sqrtInformationFromSigmas(Vec3(1, 1, 1), nullptr) == Status::kInvalidArgument);
}

// ------------------------------------------------------------------------------------------------
// PriorPose2 / BetweenPose2

TEST_CASE("PriorPose2 residual: zero at the measurement, U * local(measured, x) elsewhere",
          "[factors][pose_factors]") {
  std::mt19937 rng(41);
  for (int i = 0; i < 200; ++i) {
    PriorPose2 prior;
    prior.measured = randomPose(rng);
    prior.sqrt_information = randomSqrtInformation(rng);
    INFO("measured " << prior.measured.vector().transpose());
    CHECK(prior.evaluate(prior.measured).cwiseAbs().maxCoeff() <= kTight * 100);

    const Pose2 x = randomPose(rng);
    const Vec3 expected = prior.sqrt_information * refLocal(prior.measured, x);
    CHECK((prior.evaluate(x) - expected).cwiseAbs().maxCoeff() <= kTight * 100);
  }
}

TEST_CASE("PriorPose2 wraps the angle residual across the seam", "[factors][pose_factors]") {
  PriorPose2 prior;
  prior.measured = Pose2(1, 2, kPi - 0.01);
  prior.sqrt_information = Mat3::Zero();
  prior.sqrt_information.diagonal() = Vec3(1, 2, 5);
  const Vec3 r = prior.evaluate(Pose2(1, 2, -kPi + 0.01));
  CHECK(r(0) == Approx(0).margin(kTight));
  CHECK(r(1) == Approx(0).margin(kTight));
  CHECK(r(2) == Approx(5 * 0.02).epsilon(kAngleRel));

  // Non-diagonal U: the wrapped error goes through the whole matrix.
  std::mt19937 rng(42);
  prior.sqrt_information = randomSqrtInformation(rng);
  const Pose2 x(1.5, 1.0, -kPi + 0.03);
  const Vec3 e = refLocal(prior.measured, x);  // angle 0.04, not 0.04 - 2 pi
  REQUIRE(e(2) == Approx(0.04).epsilon(kAngleRel));
  CHECK((prior.evaluate(x) - prior.sqrt_information * e).cwiseAbs().maxCoeff() <= kTight);
}

TEST_CASE("BetweenPose2 residual: zero at the measurement, U * local(measured, xi^-1 xj) elsewhere",
          "[factors][pose_factors]") {
  std::mt19937 rng(43);
  for (int i = 0; i < 200; ++i) {
    const Pose2 xi = randomPose(rng);
    const Pose2 xj = randomPose(rng);
    BetweenPose2 f;
    f.measured = refBetween(xi, xj);
    f.sqrt_information = randomSqrtInformation(rng);
    INFO("xi " << xi.vector().transpose() << "  xj " << xj.vector().transpose());
    CHECK(f.evaluate(xi, xj).cwiseAbs().maxCoeff() <= kTight * 100);

    f.measured = randomPose(rng, 3);
    const Vec3 expected = f.sqrt_information * refLocal(f.measured, refBetween(xi, xj));
    CHECK((f.evaluate(xi, xj) - expected).cwiseAbs().maxCoeff() <= kTight * 100);
  }
}

TEST_CASE("BetweenPose2 wraps the angle residual across the seam", "[factors][pose_factors]") {
  BetweenPose2 f;
  f.measured = Pose2(0, 0, kPi - 0.01);
  f.sqrt_information = Mat3::Identity();
  f.sqrt_information(2, 2) = 10;
  // xi^-1 xj has angle -pi + 0.01: the error is +0.02, not 0.02 - 2 pi.
  const Vec3 r = f.evaluate(Pose2(3, 1, 0.5), Pose2(3, 1, 0.5 - kPi + 0.01));
  CHECK(r(0) == Approx(0).margin(kTight));
  CHECK(r(1) == Approx(0).margin(kTight));
  CHECK(r(2) == Approx(10 * 0.02).epsilon(kAngleRel));
}

TEST_CASE("PriorPose2 Jacobian matches finite differences", "[factors][pose_factors][jacobian]") {
  std::mt19937 rng(44);
  std::vector<std::pair<Pose2, Pose2>> cases;  // (measured, x)
  for (int i = 0; i < 100; ++i) cases.emplace_back(randomPose(rng), randomPose(rng));
  // Near the seam, small errors (the residual is smooth there) ...
  cases.emplace_back(Pose2(1, 2, kPi - 1e-6), Pose2(1.2, 1.9, -kPi + 1e-6));
  cases.emplace_back(Pose2(-1, 0, -kPi + 1e-6), Pose2(-1.1, 0.3, kPi - 1e-3));
  cases.emplace_back(Pose2(0, 0, kPi - 0.01), Pose2(0.5, 0.5, -kPi + 0.01));
  // ... and large errors on either side.
  cases.emplace_back(Pose2(2, 1, 0.5), Pose2(-3, 4, 0.5 + kPi - kSeamMargin));
  cases.emplace_back(Pose2(2, 1, 0.5), Pose2(-3, 4, 0.5 - kPi + kSeamMargin));
  for (const auto& [measured, x] : cases) {
    PriorPose2 prior;
    prior.measured = measured;
    prior.sqrt_information = randomSqrtInformation(rng);
    INFO("measured " << measured.vector().transpose() << "  x " << x.vector().transpose());
    Mat3 J;
    const Vec3 r = prior.evaluate(x, &J);
    CHECK((r - prior.evaluate(x)).cwiseAbs().maxCoeff() == 0);
    CHECK_JACOBIAN(J, numericalDerivative([&](const Pose2& p) { return prior.evaluate(p); }, x));
  }
}

TEST_CASE("BetweenPose2 Jacobians match finite differences", "[factors][pose_factors][jacobian]") {
  std::mt19937 rng(45);
  struct Case {
    Pose2 measured, xi, xj;
  };
  std::vector<Case> cases;
  for (int i = 0; i < 100; ++i) cases.push_back({randomPose(rng, 3), randomPose(rng), randomPose(rng)});
  for (int i = 0; i < 30; ++i) {  // near-consistent measurements, as in a converged problem
    const Pose2 xi = randomPose(rng);
    const Pose2 xj = randomPose(rng);
    const Pose2 noise(uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1));
    cases.push_back({refBetween(xi, xj).compose(noise), xi, xj});
  }
  const Scalar e = 1e-6;
  cases.push_back({Pose2(1, 0, 2 * e), Pose2(0, 0, kPi - e), Pose2(-1, 0, -kPi + e)});   // crosses
  cases.push_back({Pose2(1, 0.5, -2 * e), Pose2(4, 2, -kPi + e), Pose2(3, 2, kPi - e)});
  cases.push_back({Pose2(0.5, 0.2, kPi - 0.01), Pose2(1, 1, 0.2), Pose2(2, 1.5, 0.2 - kPi + 0.01)});
  cases.push_back({Pose2(0.5, 0.2, -kPi + 1e-3), Pose2(1, 1, kPi - e), Pose2(2, 1.5, 0.2)});
  for (const Case& c : cases) {
    BetweenPose2 f;
    f.measured = c.measured;
    f.sqrt_information = randomSqrtInformation(rng);
    INFO("measured " << c.measured.vector().transpose() << "  xi " << c.xi.vector().transpose()
                     << "  xj " << c.xj.vector().transpose());
    Mat3 J_i, J_j;
    const Vec3 r = f.evaluate(c.xi, c.xj, &J_i, &J_j);
    CHECK((r - f.evaluate(c.xi, c.xj)).cwiseAbs().maxCoeff() == 0);
    CHECK_JACOBIAN(J_i, numericalDerivative([&](const Pose2& p) { return f.evaluate(p, c.xj); }, c.xi));
    CHECK_JACOBIAN(J_j, numericalDerivative([&](const Pose2& p) { return f.evaluate(c.xi, p); }, c.xj));
    Mat3 J_only_j;
    f.evaluate(c.xi, c.xj, nullptr, &J_only_j);
    CHECK(J_only_j == J_j);
  }
}

// ------------------------------------------------------------------------------------------------
// BearingRange

TEST_CASE("BearingRange::make validates and stores the measurement", "[factors][bearing_range]") {
  BearingRange m;
  REQUIRE(BearingRange::make(0.5, 3.0, 0.1, 0.25, &m) == Status::kOk);
  CHECK(m.bearing == 0.5);
  CHECK(m.range == 3.0);
  CHECK(m.inv_sigma_bearing == Approx(10.0).epsilon(1e-15));
  CHECK(m.inv_sigma_range == Approx(4.0).epsilon(1e-15));

  REQUIRE(BearingRange::make(3 * kPi / 2, 1.0, 0.1, 0.1, &m) == Status::kOk);
  CHECK(m.bearing == Approx(-kPi / 2).margin(1e-15));  // stored wrapped
  CHECK(BearingRange::make(0.1, 0.0, 0.1, 0.1, &m) == Status::kOk);  // zero range is allowed

  BearingRange x;
  CHECK(BearingRange::make(kNaN, 1, 0.1, 0.1, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, kNaN, 0.1, 0.1, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, 1, kNaN, 0.1, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, 1, 0.1, kNaN, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(kInf, 1, 0.1, 0.1, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, kInf, 0.1, 0.1, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, 1, -kInf, 0.1, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, 1, 0.1, kInf, &x) == Status::kNonFinite);
  CHECK(BearingRange::make(0.1, 1, 0, 0.1, &x) == Status::kNonPositiveSigma);
  CHECK(BearingRange::make(0.1, 1, 0.1, 0, &x) == Status::kNonPositiveSigma);
  CHECK(BearingRange::make(0.1, 1, -0.1, 0.1, &x) == Status::kNonPositiveSigma);
  CHECK(BearingRange::make(0.1, 1, 0.1, -2, &x) == Status::kNonPositiveSigma);
  CHECK(BearingRange::make(0.1, -1e-9, 0.1, 0.1, &x) == Status::kInvalidArgument);
  CHECK(BearingRange::make(0.1, -5, 0.1, 0.1, &x) == Status::kInvalidArgument);
  CHECK(BearingRange::make(0.1, 1, 0.1, 0.1, nullptr) == Status::kInvalidArgument);
}

TEST_CASE("BearingRange residual against a hand computation", "[factors][bearing_range]") {
  std::mt19937 rng(51);
  for (int i = 0; i < 300; ++i) {
    const Pose2 pose = randomPose(rng);
    const Point2 landmark = randomPoint(rng, 20);
    BearingRange m;
    REQUIRE(BearingRange::make(uniform(rng, -kPi, kPi), uniform(rng, 0, 20), uniform(rng, 0.01, 1),
                               uniform(rng, 0.05, 2), &m) == Status::kOk);
    const Scalar dx = landmark.x - pose.x();
    const Scalar dy = landmark.y - pose.y();
    const Scalar predicted_bearing = std::atan2(dy, dx) - pose.theta();
    const Scalar predicted_range = std::hypot(dx, dy);
    Vec2 r;
    REQUIRE(m.evaluate(pose, landmark, &r) == Status::kOk);
    INFO("pose " << pose.vector().transpose() << "  landmark " << landmark.x << ", " << landmark.y);
    CHECK(r(0) == Approx(refWrap(predicted_bearing - m.bearing) * m.inv_sigma_bearing).margin(kTight * 100));
    CHECK(r(1) == Approx((predicted_range - m.range) * m.inv_sigma_range).margin(kTight * 100));
    CHECK(std::abs(r(0)) <= kPi * m.inv_sigma_bearing);
  }
}

TEST_CASE("BearingRange wraps the bearing residual", "[factors][bearing_range]") {
  const Scalar sigma = 0.05;
  BearingRange m;
  REQUIRE(BearingRange::make(kPi - 0.01, 5, sigma, 1, &m) == Status::kOk);
  // Predicted bearing -pi + 0.01 from the identity pose.
  const Point2 landmark(5 * std::cos(-kPi + 0.01), 5 * std::sin(-kPi + 0.01));
  Vec2 r;
  REQUIRE(m.evaluate(Pose2(), landmark, &r) == Status::kOk);
  CHECK(r(0) == Approx(0.02 / sigma).epsilon(kAngleRel));
  CHECK(r(1) == Approx(0).margin(kTight));

  // The other way round (measured -pi + 0.01, predicted pi - 0.01), from a turned pose.
  REQUIRE(BearingRange::make(-kPi + 0.01, 2, sigma, 1, &m) == Status::kOk);
  const Pose2 pose(1, 1, kPi / 2);
  const Point2 ahead_left = pose.transformFrom(Point2(2 * std::cos(kPi - 0.01), 2 * std::sin(kPi - 0.01)));
  REQUIRE(m.evaluate(pose, ahead_left, &r) == Status::kOk);
  CHECK(r(0) == Approx(-0.02 / sigma).epsilon(kAngleRel));
}

TEST_CASE("BearingRange is degenerate when the landmark sits on the pose", "[factors][bearing_range]") {
  BearingRange m;
  REQUIRE(BearingRange::make(0.3, 1, 0.1, 0.1, &m) == Status::kOk);
  for (const Pose2& pose : {Pose2(), Pose2(3, -4, 1), Pose2(1e3, 2e3, -2)}) {
    Vec2 r = Vec2::Constant(42);
    Mat23 J_pose = Mat23::Constant(42);
    Mat2 J_landmark = Mat2::Constant(42);
    CHECK(m.evaluate(pose, pose.translation(), &r, &J_pose, &J_landmark) == Status::kDegenerate);
    CHECK(r == Vec2::Constant(42));
    CHECK(J_pose == Mat23::Constant(42));
    CHECK(J_landmark == Mat2::Constant(42));
    CHECK(m.evaluate(pose, pose.translation(), nullptr) == Status::kDegenerate);
  }
  // Within rounding of the pose's own coordinates counts as on the pose.
  {
    const Pose2 pose(1e3, -2e3, 0.5);
    const Point2 one_ulp(std::nextafter(pose.x(), Scalar(1e4)), pose.y());
    Vec2 r = Vec2::Constant(42);
    CHECK(m.evaluate(pose, one_ulp, &r) == Status::kDegenerate);
    CHECK(r == Vec2::Constant(42));
  }
  // Just off the pose (1e-6 in double) is fine.
  Vec2 r;
  const Scalar just_off = sizeof(Scalar) == 8 ? Scalar(1e-6) : Scalar(0.1);
  CHECK(m.evaluate(Pose2(3, -4, 1), Point2(3 + just_off, -4), &r) == Status::kOk);
}

TEST_CASE("BearingRange Jacobians match finite differences", "[factors][bearing_range][jacobian]") {
  std::mt19937 rng(52);
  struct Case {
    Pose2 pose;
    Point2 landmark;
  };
  std::vector<Case> cases;
  for (int i = 0; i < 150; ++i) {
    const Pose2 pose = randomPose(rng);
    Point2 landmark = randomPoint(rng, 15);
    if (std::hypot(landmark.x - pose.x(), landmark.y - pose.y()) < 0.5) landmark.x += 1;
    cases.push_back({pose, landmark});
  }
  // Landmark straight behind: the predicted bearing sits on the atan2 seam.
  cases.push_back({Pose2(0, 0, 0), Point2(-3, 1e-9)});
  cases.push_back({Pose2(0, 0, 0), Point2(-3, -1e-9)});
  cases.push_back({Pose2(1, 2, kPi - 1e-6), Point2(4, 2)});
  cases.push_back({Pose2(1, 2, -kPi + 1e-6), Point2(-2, 2.1)});
  for (const Case& c : cases) {
    // Measurement near the prediction (as after initialization), and a random one.
    const Point2 q = c.pose.transformTo(c.landmark);
    for (const Scalar offset : {Scalar(0.01), uniform(rng, -kPi, kPi)}) {
      BearingRange m;
      REQUIRE(BearingRange::make(std::atan2(q.y, q.x) + offset, q.norm() * 1.1, 0.05, 0.2, &m) == Status::kOk);
      INFO("pose " << c.pose.vector().transpose() << "  landmark " << c.landmark.x << ", " << c.landmark.y
                   << "  measured bearing " << m.bearing);
      Vec2 r;
      Mat23 J_pose;
      Mat2 J_landmark;
      REQUIRE(m.evaluate(c.pose, c.landmark, &r, &J_pose, &J_landmark) == Status::kOk);
      // Skip the measurement if the residual itself sits on its wrap (discontinuous there).
      if (std::abs(r(0)) > (kPi - kSeamMargin) * m.inv_sigma_bearing) continue;
      auto residual_at = [&](const Pose2& p, const Point2& l) {
        Vec2 out;
        const Status s = m.evaluate(p, l, &out);
        (void)s;
        return out;
      };
      CHECK_JACOBIAN(J_pose, numericalDerivative([&](const Pose2& p) { return residual_at(p, c.landmark); }, c.pose));
      CHECK_JACOBIAN(J_landmark,
                     numericalDerivative([&](const Point2& l) { return residual_at(c.pose, l); }, c.landmark));
      Vec2 r_only;
      Mat2 J_landmark_only;
      REQUIRE(m.evaluate(c.pose, c.landmark, &r_only, nullptr, &J_landmark_only) == Status::kOk);
      CHECK(r_only == r);
      CHECK(J_landmark_only == J_landmark);
    }
  }
}

TEST_CASE("BearingRange::landmarkFrom inverts the measurement", "[factors][bearing_range]") {
  std::mt19937 rng(53);
  for (int i = 0; i < 300; ++i) {
    const Pose2 pose = randomPose(rng);
    Scalar bearing = uniform(rng, -kPi, kPi);
    if (i == 0) bearing = kPi - 1e-9;
    if (i == 1) bearing = -kPi;
    const Scalar range = uniform(rng, 0.1, 30);
    BearingRange m;
    REQUIRE(BearingRange::make(bearing, range, 0.1, 0.3, &m) == Status::kOk);
    const Point2 l = m.landmarkFrom(pose);
    // Hand computation: t + range * (cos(theta + bearing), sin(theta + bearing)).
    INFO("pose " << pose.vector().transpose() << "  bearing " << bearing << "  range " << range);
    CHECK(l.x == Approx(pose.x() + range * std::cos(pose.theta() + bearing)).margin(kTight * (1 + range)));
    CHECK(l.y == Approx(pose.y() + range * std::sin(pose.theta() + bearing)).margin(kTight * (1 + range)));
    // And the factor's residual there is zero.
    Vec2 r;
    REQUIRE(m.evaluate(pose, l, &r) == Status::kOk);
    CHECK(std::abs(r(0)) <= kTight * m.inv_sigma_bearing * (1 + 10 / range));
    CHECK(std::abs(r(1)) <= kTight * m.inv_sigma_range * (1 + range));
  }
}
