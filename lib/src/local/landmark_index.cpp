#include "ddfsam/local/landmark_index.hpp"

namespace ddfsam::local {

Status LandmarkIndex::init(Arena& arena, std::uint32_t capacity) {
  if (capacity > 0xFFFEu) return Status::kInvalidArgument;  // slots are stored in 16 bits
  std::uint32_t buckets = 4;
  while (buckets < 2 * capacity) buckets *= 2;
  ids_ = arena.allocate<LandmarkId>(buckets);
  slots_ = arena.allocate<std::uint16_t>(buckets);
  buckets_ = 0;
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  buckets_ = buckets;
  capacity_ = capacity;
  clear();
  return Status::kOk;
}

void LandmarkIndex::clear() {
  for (std::uint32_t b = 0; b < buckets_; ++b) slots_[b] = 0;
  size_ = 0;
}

std::uint32_t LandmarkIndex::bucket(LandmarkId id) const {
  // Fibonacci hashing spreads consecutive ids, which is how ids are usually handed out.
  return (static_cast<std::uint32_t>(id) * 2654435769u) & (buckets_ - 1);
}

std::uint32_t LandmarkIndex::find(LandmarkId id) const {
  if (buckets_ == 0) return kAbsent;
  for (std::uint32_t b = bucket(id);; b = (b + 1) & (buckets_ - 1)) {
    if (slots_[b] == 0) return kAbsent;
    if (ids_[b] == id) return slots_[b] - 1u;
  }
}

Status LandmarkIndex::insert(LandmarkId id, std::uint32_t slot) {
  if (buckets_ == 0) return Status::kNotInitialized;
  if (size_ == capacity_) return Status::kCapacityExceeded;
  if (slot >= 0xFFFFu) return Status::kInvalidArgument;
  std::uint32_t b = bucket(id);
  for (; slots_[b] != 0; b = (b + 1) & (buckets_ - 1))
    if (ids_[b] == id) return Status::kAlreadyExists;
  ids_[b] = id;
  slots_[b] = static_cast<std::uint16_t>(slot + 1);
  ++size_;
  return Status::kOk;
}

Status LandmarkIndex::update(LandmarkId id, std::uint32_t slot) {
  if (buckets_ == 0) return Status::kNotInitialized;
  if (slot >= 0xFFFFu) return Status::kInvalidArgument;
  for (std::uint32_t b = bucket(id);; b = (b + 1) & (buckets_ - 1)) {
    if (slots_[b] == 0) return Status::kNotFound;
    if (ids_[b] == id) {
      slots_[b] = static_cast<std::uint16_t>(slot + 1);
      return Status::kOk;
    }
  }
}

// Linear probing without tombstones: after emptying a bucket, every later entry of the same run
// whose home is not between the hole and itself moves back into the hole, so no probe sequence
// ever meets a gap before its key.
Status LandmarkIndex::remove(LandmarkId id) {
  if (buckets_ == 0) return Status::kNotInitialized;
  const std::uint32_t mask = buckets_ - 1;
  std::uint32_t hole = bucket(id);
  for (;; hole = (hole + 1) & mask) {
    if (slots_[hole] == 0) return Status::kNotFound;
    if (ids_[hole] == id) break;
  }
  slots_[hole] = 0;
  --size_;
  for (std::uint32_t j = (hole + 1) & mask; slots_[j] != 0; j = (j + 1) & mask) {
    const std::uint32_t home = bucket(ids_[j]);
    // Distances along the probe direction: the entry may fill the hole unless its home lies in
    // (hole, j].
    const std::uint32_t from_home = (j - home) & mask, from_hole = (j - hole) & mask;
    if (from_home >= from_hole) {
      ids_[hole] = ids_[j];
      slots_[hole] = slots_[j];
      slots_[j] = 0;
      hole = j;
    }
  }
  return Status::kOk;
}

}  // namespace ddfsam::local
