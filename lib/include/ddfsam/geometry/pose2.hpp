// Pose2 (SE(2): x, y, theta) and Point2, with the Lie-group verbs and analytic Jacobians.
//
// Jacobian convention, used everywhere in ddfsam (and documented only here):
//   * Tangent vectors of a pose are xi = (dx, dy, dtheta) expressed in the pose's own frame.
//   * Perturbations are on the right:  X (+) xi  =  X * Pose2(dx, dy, dtheta), i.e.
//       retract(X, xi) = (t + R(theta) * [dx; dy],  theta + dtheta).
//     This chart agrees with the exponential map to first order and is its own exact inverse
//     through local(), which keeps the optimizer's steps and Jacobians consistent.
//   * A Jacobian J_out_in is d local(out0, out(in0 (+) delta)) / d delta at delta = 0, with the
//     same right-perturbation chart on both sides; points perturb additively.
//   * Jacobians are nullable output pointers named J_<out>_<in>: pass nullptr to skip one.
#pragma once

#include <cmath>

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/geometry/angle.hpp"

namespace ddfsam::geometry {

struct Point2 {
  Scalar x = 0;
  Scalar y = 0;

  Point2() = default;
  Point2(Scalar x_in, Scalar y_in) : x(x_in), y(y_in) {}
  Vec2 vector() const { return Vec2(x, y); }
  static Point2 fromVector(const Vec2& v) { return Point2(v(0), v(1)); }
  Scalar norm() const { return std::sqrt(x * x + y * y); }
};

class Pose2 {
 public:
  Pose2() = default;
  /// theta is wrapped into [-pi, pi).
  Pose2(Scalar x, Scalar y, Scalar theta) : x_(x), y_(y), theta_(wrapAngle(theta)) {}
  static Pose2 fromVector(const Vec3& v) { return Pose2(v(0), v(1), v(2)); }

  Scalar x() const { return x_; }
  Scalar y() const { return y_; }
  Scalar theta() const { return theta_; }
  Point2 translation() const { return Point2(x_, y_); }
  Vec3 vector() const { return Vec3(x_, y_, theta_); }
  Mat2 rotation() const;

  /// this * other.
  Pose2 compose(const Pose2& other, Mat3* J_out_this = nullptr, Mat3* J_out_other = nullptr) const;
  /// this^-1 * other: `other` seen from this pose.
  Pose2 between(const Pose2& other, Mat3* J_out_this = nullptr, Mat3* J_out_other = nullptr) const;
  Pose2 inverse(Mat3* J_out_this = nullptr) const;

  /// A point given in this pose's frame, expressed in the world frame: t + R p.
  Point2 transformFrom(const Point2& p, Mat23* J_out_this = nullptr, Mat2* J_out_p = nullptr) const;
  /// A point given in the world frame, expressed in this pose's frame: R^T (p - t).
  Point2 transformTo(const Point2& p, Mat23* J_out_this = nullptr, Mat2* J_out_p = nullptr) const;

  /// this (+) xi (see the convention above).
  Pose2 retract(const Vec3& xi) const;
  /// The xi with this->retract(xi) == other (angle wrapped). Exact inverse of retract.
  Vec3 localCoordinates(const Pose2& other) const;

  /// Adjoint matrix: Ad * xi moves a tangent vector from this pose's frame to the world frame.
  Mat3 adjoint() const;

  bool equals(const Pose2& other, Scalar tol) const;

 private:
  Scalar x_ = 0;
  Scalar y_ = 0;
  Scalar theta_ = 0;
};

/// d localCoordinates(identity, E (+) delta) / d delta, for E = the pose with tangent `e`:
/// blockdiag(R(e_theta), 1). Factors whose error is a pose use it to map a right perturbation of
/// the error pose into the error vector.
Mat3 localCoordinatesJacobian(const Pose2& error_pose);

}  // namespace ddfsam::geometry
