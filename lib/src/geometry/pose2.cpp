#include "ddfsam/geometry/pose2.hpp"

namespace ddfsam::geometry {

Mat2 Pose2::rotation() const {
  const Scalar c = std::cos(theta_);
  const Scalar s = std::sin(theta_);
  Mat2 r;
  r << c, -s, s, c;
  return r;
}

Mat3 Pose2::adjoint() const {
  const Scalar c = std::cos(theta_);
  const Scalar s = std::sin(theta_);
  Mat3 ad;
  ad << c, -s, y_,  //
      s, c, -x_,    //
      0, 0, 1;
  return ad;
}

Pose2 Pose2::compose(const Pose2& other, Mat3* J_out_this, Mat3* J_out_other) const {
  const Scalar c = std::cos(theta_);
  const Scalar s = std::sin(theta_);
  // (X (+) d) * Y = (X * Y) (+) (Ad(Y^-1) d): a right perturbation of X moves through Y.
  if (J_out_this != nullptr) *J_out_this = other.inverse().adjoint();
  if (J_out_other != nullptr) J_out_other->setIdentity();
  return Pose2(x_ + c * other.x_ - s * other.y_, y_ + s * other.x_ + c * other.y_, theta_ + other.theta_);
}

Pose2 Pose2::inverse(Mat3* J_out_this) const {
  const Scalar c = std::cos(theta_);
  const Scalar s = std::sin(theta_);
  // (X (+) d)^-1 = Exp(-d) X^-1 = X^-1 (+) (-Ad(X) d).
  if (J_out_this != nullptr) *J_out_this = -adjoint();
  return Pose2(-c * x_ - s * y_, s * x_ - c * y_, -theta_);
}

Pose2 Pose2::between(const Pose2& other, Mat3* J_out_this, Mat3* J_out_other) const {
  const Pose2 result = inverse().compose(other);
  // (X (+) d)^-1 Y = Exp(-d) X^-1 Y = B (+) (-Ad(B^-1) d), with B = X^-1 Y.
  if (J_out_this != nullptr) *J_out_this = -result.inverse().adjoint();
  if (J_out_other != nullptr) J_out_other->setIdentity();
  return result;
}

Point2 Pose2::transformFrom(const Point2& p, Mat23* J_out_this, Mat2* J_out_p) const {
  const Scalar c = std::cos(theta_);
  const Scalar s = std::sin(theta_);
  const Scalar rx = c * p.x - s * p.y;  // R p
  const Scalar ry = s * p.x + c * p.y;
  if (J_out_this != nullptr) {
    // t + R d_t + R (I + [dtheta]x) p  =>  [R | R (-p_y, p_x)^T] = [R | (-ry, rx)^T]
    *J_out_this << c, -s, -ry,  //
        s, c, rx;
  }
  if (J_out_p != nullptr) *J_out_p << c, -s, s, c;
  return Point2(x_ + rx, y_ + ry);
}

Point2 Pose2::transformTo(const Point2& p, Mat23* J_out_this, Mat2* J_out_p) const {
  const Scalar c = std::cos(theta_);
  const Scalar s = std::sin(theta_);
  const Scalar dx = p.x - x_;
  const Scalar dy = p.y - y_;
  const Scalar qx = c * dx + s * dy;  // R^T (p - t)
  const Scalar qy = -s * dx + c * dy;
  if (J_out_this != nullptr) {
    // (R R_d)^T (p - t - R d_t) = R_d^T (q - d_t)  =>  [-I | (q_y, -q_x)^T]
    *J_out_this << -1, 0, qy,  //
        0, -1, -qx;
  }
  if (J_out_p != nullptr) *J_out_p << c, s, -s, c;
  return Point2(qx, qy);
}

Pose2 Pose2::retract(const Vec3& xi) const { return compose(Pose2(xi(0), xi(1), xi(2))); }

Vec3 Pose2::localCoordinates(const Pose2& other) const { return between(other).vector(); }

bool Pose2::equals(const Pose2& other, Scalar tol) const {
  return std::abs(x_ - other.x_) <= tol && std::abs(y_ - other.y_) <= tol &&
         std::abs(wrapAngle(theta_ - other.theta_)) <= tol;
}

Mat3 localCoordinatesJacobian(const Pose2& error_pose) {
  // vector(E * Pose2(d)) = (t_E + R_E d_t, theta_E + d_theta)
  Mat3 j = Mat3::Identity();
  j.topLeftCorner<2, 2>() = error_pose.rotation();
  return j;
}

}  // namespace ddfsam::geometry
