#include "ddfsam/local/marginal_prior.hpp"

namespace ddfsam::local {

using geometry::Point2;
using geometry::Pose2;

std::size_t MarginalPrior::requiredBytes(std::uint32_t max_landmarks) {
  Arena counter;
  MarginalPrior probe;
  (void)probe.init(counter, max_landmarks);
  return counter.used();
}

Status MarginalPrior::init(Arena& arena, std::uint32_t max_landmarks) {
  active_ = false;
  num_landmarks_ = 0;
  const std::size_t n = 3 + 2 * static_cast<std::size_t>(max_landmarks);
  slots_ = arena.allocate<std::uint32_t>(max_landmarks);
  x0_landmarks_ = arena.allocate<Point2>(max_landmarks);
  r_ = arena.allocate<Scalar>(n * (n + 1) / 2);
  d_ = arena.allocate<Scalar>(n);
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  max_landmarks_ = max_landmarks;
  return Status::kOk;
}

void MarginalPrior::reset(std::uint32_t pose, const Pose2& x0_pose, std::uint32_t num_landmarks) {
  pose_ = pose;
  x0_pose_ = x0_pose;
  num_landmarks_ = num_landmarks;
  const std::size_t n = dim();
  for (std::size_t i = 0; i < n * (n + 1) / 2; ++i) r_[i] = 0;
  for (std::size_t i = 0; i < n; ++i) d_[i] = 0;
  active_ = true;
}

Scalar MarginalPrior::landmarkDelta(std::uint32_t c, const Point2* landmarks) const {
  const std::uint32_t j = (c - 3) / 2;
  const Point2& l = landmarks[slots_[j]];
  return ((c - 3) & 1u) == 0 ? l.x - x0_landmarks_[j].x : l.y - x0_landmarks_[j].y;
}

void MarginalPrior::residual(const Pose2& pose, const Point2* landmarks, Scalar* r) const {
  const std::uint32_t n = dim();
  const Vec3 e = x0_pose_.localCoordinates(pose);
  for (std::uint32_t i = 0; i < n; ++i) {
    const Scalar* row = r_ + packedIndex(i, i) - i;  // row[j] = R(i, j) for j >= i
    Scalar s = -d_[i];
    for (std::uint32_t c = i; c < 3; ++c) s += row[c] * e(c);
    for (std::uint32_t c = i < 3 ? 3 : i; c < n; ++c) s += row[c] * landmarkDelta(c, landmarks);
    r[i] = s;
  }
}

Scalar MarginalPrior::cost(const Pose2& pose, const Point2* landmarks) const {
  const std::uint32_t n = dim();
  const Vec3 e = x0_pose_.localCoordinates(pose);
  Scalar total = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const Scalar* row = r_ + packedIndex(i, i) - i;
    Scalar s = -d_[i];
    for (std::uint32_t c = i; c < 3; ++c) s += row[c] * e(c);
    for (std::uint32_t c = i < 3 ? 3 : i; c < n; ++c) s += row[c] * landmarkDelta(c, landmarks);
    total += s * s;
  }
  return Scalar(0.5) * total;
}

void MarginalPrior::linearize(const Pose2& pose, const Point2* landmarks, const linear::FactorView& f) const {
  const std::uint32_t n = dim();
  const Vec3 e = x0_pose_.localCoordinates(pose);
  const Mat3 J = geometry::localCoordinatesJacobian(x0_pose_.between(pose));
  for (std::uint32_t i = 0; i < n; ++i) {
    const Scalar* row = r_ + packedIndex(i, i) - i;
    Scalar s = -d_[i];
    for (std::uint32_t c = 0; c < 3; ++c) {
      Scalar a = 0;
      for (std::uint32_t k = i; k < 3; ++k) a += row[k] * J(k, c);
      f.at(i, c) = a;
    }
    for (std::uint32_t c = i; c < 3; ++c) s += row[c] * e(c);
    for (std::uint32_t c = 3; c < i; ++c) f.at(i, c) = 0;
    for (std::uint32_t c = i < 3 ? 3 : i; c < n; ++c) {
      f.at(i, c) = row[c];
      s += row[c] * landmarkDelta(c, landmarks);
    }
    f.rhs(i) = -s;
  }
}

}  // namespace ddfsam::local
