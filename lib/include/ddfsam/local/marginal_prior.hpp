// MarginalPrior: the dense Gaussian factor a sliding-window LocalMap keeps in place of the poses it
// has marginalized (docs/design.md, "Bounded local window"). It lives on one pose (the oldest pose
// still in the window) and a list of landmarks (by local slot), and is stored in square-root form
// at a frozen linearization point x0:
//
//   r(x) = R (x (-) x0) - d,   cost 1/2 ||r||^2,
//
// with R upper triangular (dim() x dim(), packed by rows), columns: the pose (3), then the
// landmarks (2 each) in list order. For the pose block x (-) x0 = localCoordinates(x0, x) (the
// right-perturbation chart), for a landmark block the plain difference. Its Jacobian with respect
// to a right perturbation x (+) delta of the current estimate is R * blockdiag(J_pose, I, .., I),
// J_pose = localCoordinatesJacobian(x0^-1 x) = blockdiag(R(e_theta), 1).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/scalar.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/geometry/pose2.hpp"
#include "ddfsam/linear/linear_system.hpp"

namespace ddfsam::local {

class MarginalPrior {
 public:
  static std::size_t requiredBytes(std::uint32_t max_landmarks);
  /// Storage for a prior on one pose and up to `max_landmarks` landmarks.
  Status init(Arena& arena, std::uint32_t max_landmarks);

  /// No prior (nothing marginalized yet).
  void clear() { active_ = false; num_landmarks_ = 0; }
  bool active() const { return active_; }
  std::uint32_t maxLandmarks() const { return max_landmarks_; }

  /// Global index of the pose the prior is on.
  std::uint32_t pose() const { return pose_; }
  std::uint32_t numLandmarks() const { return num_landmarks_; }
  /// Local landmark slot of the j-th landmark block.
  std::uint32_t landmarkSlot(std::uint32_t j) const { return slots_[j]; }
  /// Columns: 3 + 2 numLandmarks().
  std::uint32_t dim() const { return 3 + 2 * num_landmarks_; }

  /// The frozen linearization point.
  const geometry::Pose2& poseLinearizationPoint() const { return x0_pose_; }
  const geometry::Point2& landmarkLinearizationPoint(std::uint32_t j) const { return x0_landmarks_[j]; }
  /// R(i, j) (0 below the diagonal) and d(i).
  Scalar R(std::uint32_t i, std::uint32_t j) const { return j < i ? Scalar(0) : r_[packedIndex(i, j)]; }
  Scalar d(std::uint32_t i) const { return d_[i]; }

  /// r = R (x (-) x0) - d into `r` (dim() entries). `landmarks` is indexed by landmark slot.
  void residual(const geometry::Pose2& pose, const geometry::Point2* landmarks, Scalar* r) const;
  /// 1/2 ||r||^2 (no scratch memory).
  Scalar cost(const geometry::Pose2& pose, const geometry::Point2* landmarks) const;
  /// Writes the whitened Jacobian R * blockdiag(J_pose, I..) and b = -r into `f`, a factor with
  /// dim() rows whose keys are the pose, then the landmarks in list order.
  void linearize(const geometry::Pose2& pose, const geometry::Point2* landmarks, const linear::FactorView& f) const;

  /// Rebuilding (LocalMap's marginalization): starts a prior on `pose` at `x0_pose` with
  /// `num_landmarks` (<= maxLandmarks()) landmark blocks, R and d zeroed; then setLandmark() for
  /// each block and R and d filled through mutableR / mutableD.
  void reset(std::uint32_t pose, const geometry::Pose2& x0_pose, std::uint32_t num_landmarks);
  void setLandmark(std::uint32_t j, std::uint32_t slot, const geometry::Point2& x0) {
    slots_[j] = slot;
    x0_landmarks_[j] = x0;
  }
  /// R(i, j) for j >= i.
  Scalar& mutableR(std::uint32_t i, std::uint32_t j) { return r_[packedIndex(i, j)]; }
  Scalar& mutableD(std::uint32_t i) { return d_[i]; }

 private:
  std::size_t packedIndex(std::uint32_t i, std::uint32_t j) const {
    const std::size_t n = dim(), ii = i;
    return ii * (2 * n - ii + 1) / 2 + (j - i);  // row i starts after rows 0..i-1 (n, n-1, ...)
  }
  // Tangent-space offset of the current estimate from x0 for column c (c >= 3: landmarks).
  Scalar landmarkDelta(std::uint32_t c, const geometry::Point2* landmarks) const;

  std::uint32_t* slots_ = nullptr;
  geometry::Point2* x0_landmarks_ = nullptr;
  Scalar* r_ = nullptr;  // packed upper triangle, row by row
  Scalar* d_ = nullptr;
  geometry::Pose2 x0_pose_;
  std::uint32_t pose_ = 0;
  std::uint32_t num_landmarks_ = 0;
  std::uint32_t max_landmarks_ = 0;
  bool active_ = false;
};

}  // namespace ddfsam::local
