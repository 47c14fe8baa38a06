// LandmarkIndex: global 16-bit landmark id -> local slot, an open-addressing hash table on fixed
// memory (a 65536-entry table would cost 128 KB per robot; this costs 4 bytes per capacity).
#pragma once

#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/config.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::local {

class LandmarkIndex {
 public:
  static constexpr std::uint32_t kAbsent = 0xFFFFFFFFu;

  Status init(Arena& arena, std::uint32_t capacity);
  /// The slot of `id`, or kAbsent.
  std::uint32_t find(LandmarkId id) const;
  /// Records id -> slot; kCapacityExceeded when full, kAlreadyExists if present.
  Status insert(LandmarkId id, std::uint32_t slot);
  /// Forgets `id` (kNotFound if absent); the other entries keep working (backward-shift deletion).
  Status remove(LandmarkId id);
  /// Points a present `id` at another slot (kNotFound if absent).
  Status update(LandmarkId id, std::uint32_t slot);
  std::uint32_t size() const { return size_; }
  void clear();

 private:
  std::uint32_t bucket(LandmarkId id) const;
  LandmarkId* ids_ = nullptr;
  std::uint16_t* slots_ = nullptr;  // slot + 1; 0 marks an empty bucket
  std::uint32_t buckets_ = 0;       // a power of two, at least twice the capacity
  std::uint32_t capacity_ = 0;
  std::uint32_t size_ = 0;
};

}  // namespace ddfsam::local
