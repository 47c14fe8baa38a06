// FrameConstraint: its value is F^-1 (x) l - copy (checked against homogeneous matrices) and its
// Jacobians against central differences in the documented chart, near theta = +-pi included.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <random>

#include "ddfsam/factors/frame_constraint.hpp"
#include "test_support/numerical_derivative.hpp"

using namespace ddfsam;
using ddfsam::geometry::Point2;
using ddfsam::geometry::Pose2;
using ddfsam::test::kFdTol;
using ddfsam::test::numericalDerivative;
using ddfsam::test::randomPoint;
using ddfsam::test::randomPose;
using ddfsam::test::relativeError;

TEST_CASE("Frame constraint value and Jacobians match homogeneous matrices and finite differences", "[factors]") {
  std::mt19937 rng(77);
  for (int i = 0; i < 200; ++i) {
    Pose2 frame = randomPose(rng, 30);
    if (i % 10 == 0) frame = Pose2(frame.x(), frame.y(), (i % 20 == 0 ? 1 : -1) * (kPi - Scalar(1e-3)));
    const Point2 landmark = randomPoint(rng, 30);
    const Point2 copy = randomPoint(rng, 30);
    Mat23 J_frame;
    Mat2 J_landmark;
    const Vec2 c = factors::frameConstraint(frame, landmark, copy, &J_frame, &J_landmark);

    Eigen::Matrix<Scalar, 3, 3> h;
    h << std::cos(frame.theta()), -std::sin(frame.theta()), frame.x(), std::sin(frame.theta()), std::cos(frame.theta()),
        frame.y(), 0, 0, 1;
    const Eigen::Matrix<Scalar, 3, 1> seen = h.inverse() * Eigen::Matrix<Scalar, 3, 1>(landmark.x, landmark.y, 1);
    // Values reach ~100 (every coordinate within +-30); float's ulp there is 7.6e-6 and both sides
    // round a few times (the 3x3 inverse, the rotation), so float allows 5e-5 = 4 eps 100.
    const Scalar value_tolerance = sizeof(Scalar) == 8 ? Scalar(1e-9) : Scalar(5e-5);
    CHECK(std::fabs(c(0) - (seen(0) - copy.x)) < value_tolerance);
    CHECK(std::fabs(c(1) - (seen(1) - copy.y)) < value_tolerance);

    auto of_frame = [&](const Pose2& f) { return factors::frameConstraint(f, landmark, copy); };
    auto of_landmark = [&](const Point2& l) { return factors::frameConstraint(frame, l, copy); };
    auto of_copy = [&](const Point2& p) { return factors::frameConstraint(frame, landmark, p); };
    CHECK(relativeError(J_frame, numericalDerivative(of_frame, frame)) < kFdTol);
    CHECK(relativeError(J_landmark, numericalDerivative(of_landmark, landmark)) < kFdTol);
    // The copy enters with exactly -I: what lets the solver eliminate it from its constraint.
    CHECK(relativeError(Mat2(-Mat2::Identity()), numericalDerivative(of_copy, copy)) < kFdTol);
  }
}
