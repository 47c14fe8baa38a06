#include "ddfsam/condensed/condensed_graph.hpp"

namespace ddfsam::condensed {

std::size_t CondensedGraph::requiredBytes(std::uint32_t max_landmarks) {
  Arena counter;
  CondensedGraph probe;
  (void)probe.init(counter, max_landmarks);
  return counter.used();
}

Status CondensedGraph::init(Arena& arena, std::uint32_t max_landmarks) {
  if (max_landmarks > 0xFFFFu) return Status::kInvalidArgument;
  ids_ = arena.allocate<LandmarkId>(max_landmarks);
  point_ = arena.allocate<Scalar>(2 * static_cast<std::size_t>(max_landmarks));
  r_ = arena.allocate<Scalar>(packedSize(max_landmarks));
  d_ = arena.allocate<Scalar>(2 * static_cast<std::size_t>(max_landmarks));
  capacity_ = 0;
  num_landmarks_ = 0;
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  capacity_ = max_landmarks;
  return Status::kOk;
}

Status CondensedGraph::resize(std::uint32_t num_landmarks) {
  if (num_landmarks > capacity_) return Status::kCapacityExceeded;
  num_landmarks_ = num_landmarks;
  return Status::kOk;
}

int CondensedGraph::find(LandmarkId id) const {
  // Ids are sorted: binary search.
  std::uint32_t lo = 0, hi = num_landmarks_;
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (ids_[mid] < id) lo = mid + 1;
    else hi = mid;
  }
  return lo < num_landmarks_ && ids_[lo] == id ? static_cast<int>(lo) : -1;
}

Status CondensedGraph::copyFrom(const CondensedGraph& other) {
  if (this == &other) return Status::kOk;
  DDF_TRY(resize(other.num_landmarks_));
  robot_id = other.robot_id;
  sequence = other.sequence;
  timestamp = other.timestamp;
  for (std::uint32_t k = 0; k < num_landmarks_; ++k) ids_[k] = other.ids_[k];
  for (std::uint32_t i = 0; i < dim(); ++i) {
    point_[i] = other.point_[i];
    d_[i] = other.d_[i];
  }
  const std::size_t packed = packedSize(num_landmarks_);
  for (std::size_t i = 0; i < packed; ++i) r_[i] = other.r_[i];
  return Status::kOk;
}

}  // namespace ddfsam::condensed
