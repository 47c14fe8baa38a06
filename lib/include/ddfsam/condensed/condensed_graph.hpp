// CondensedGraph: the contract between robots. The exact Gaussian marginal of one robot's map on
// its landmarks, in square-root form at a linearization point:
//   p(L) ~ exp(-1/2 || R (L (-) L0) - d ||^2)
// with L0 the linearization point (landmarks are points, so L (-) L0 = L - L0) and R upper
// triangular (nonzero diagonal, either sign) over the 2n unknowns (x_0, y_0, x_1, y_1, ...) of the
// n landmarks in increasing id order. Plus who sent it and when. Nothing else crosses the radio.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/config.hpp"
#include "ddfsam/core/scalar.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::condensed {

class CondensedGraph {
 public:
  /// Storage for up to `max_landmarks` landmarks (R has (2n)(2n+1)/2 entries).
  static std::size_t requiredBytes(std::uint32_t max_landmarks);
  Status init(Arena& arena, std::uint32_t max_landmarks);

  /// Sets the size (clears nothing else: callers fill ids, linearization point, R and d).
  /// kCapacityExceeded beyond capacity.
  Status resize(std::uint32_t num_landmarks);
  std::uint32_t capacity() const { return capacity_; }

  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;     ///< increases with every condense of the same robot
  std::uint64_t timestamp = 0;    ///< sender's clock, microseconds

  std::uint32_t numLandmarks() const { return num_landmarks_; }
  std::uint32_t dim() const { return 2 * num_landmarks_; }
  /// Landmark ids, strictly increasing.
  LandmarkId* ids() { return ids_; }
  const LandmarkId* ids() const { return ids_; }
  /// Linearization point: x, y per landmark (2n scalars).
  Scalar* linearizationPoint() { return point_; }
  const Scalar* linearizationPoint() const { return point_; }
  /// R packed by rows: row i holds R(i, i..2n-1); (2n)(2n+1)/2 scalars.
  Scalar* packedR() { return r_; }
  const Scalar* packedR() const { return r_; }
  Scalar& R(std::uint32_t i, std::uint32_t j) { return r_[packedIndex(i, j)]; }
  Scalar R(std::uint32_t i, std::uint32_t j) const { return r_[packedIndex(i, j)]; }
  Scalar* d() { return d_; }
  const Scalar* d() const { return d_; }

  /// Index of R(i, j), i <= j < dim(), in the packed storage.
  std::size_t packedIndex(std::uint32_t i, std::uint32_t j) const {
    const std::size_t n = dim();
    return static_cast<std::size_t>(i) * n - static_cast<std::size_t>(i) * (i - 1) / 2 + (j - i);
  }
  static std::size_t packedSize(std::uint32_t num_landmarks) {
    const std::size_t n = 2 * static_cast<std::size_t>(num_landmarks);
    return n * (n + 1) / 2;
  }
  /// The slot of landmark `id`, or -1.
  int find(LandmarkId id) const;
  /// Copies everything from `other` (kCapacityExceeded if it does not fit).
  Status copyFrom(const CondensedGraph& other);

 private:
  LandmarkId* ids_ = nullptr;
  Scalar* point_ = nullptr;
  Scalar* r_ = nullptr;
  Scalar* d_ = nullptr;
  std::uint32_t capacity_ = 0;
  std::uint32_t num_landmarks_ = 0;
};

}  // namespace ddfsam::condensed
