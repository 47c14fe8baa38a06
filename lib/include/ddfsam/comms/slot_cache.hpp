// SlotCache: the K slots of a robot (METHOD.md, Communication): at most one opaque blob per robot,
// own included, each with its sequence and timestamp. Bounded memory whatever the team size.
// The cache never looks inside a blob; checking one is the protocol's validator's job.
//
// Policy (docs/protocol.md, "Slot cache"):
//   - A robot's slot is replaced only by a strictly newer sequence (sequences increase per robot).
//   - One of the K slots is reserved for the own robot, so it is never evicted and other robots
//     hold at most K - 1 slots (K = 1: the cache keeps the own blob only).
//   - When those K - 1 slots are all held and a new robot arrives, the eviction candidate is the
//     non-own slot with the oldest timestamp (ties: the larger robot id). The newcomer replaces it
//     only if its timestamp is strictly newer; otherwise it is refused (kCapacityExceeded). So the
//     cache favours fresh information, and two robots of equal age can never churn each other out.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/comms/limits.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::comms {

struct SlotCacheConfig {
  std::uint16_t own_robot_id = 0;   ///< any id but kBroadcastId
  std::uint32_t max_slots = 8;      ///< K >= 1, own slot included
  std::uint32_t max_blob_bytes = 8192;  ///< 1..kMaxBlobBytes; each slot reserves this much
};

/// One held blob. Read-only to users (the cache owns the bytes).
class Slot {
 public:
  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp = 0;  ///< sender's clock, microseconds (what eviction compares)
  std::uint64_t arrival = 0;    ///< receiver's clock when the blob entered the cache
  Span<const std::uint8_t> blob() const { return Span<const std::uint8_t>(data_, length_); }
  std::uint32_t length() const { return length_; }

 private:
  friend class SlotCache;
  std::uint8_t* data_ = nullptr;  // max_blob_bytes of storage, fixed at init
  std::uint32_t length_ = 0;
};

class SlotCache {
 public:
  /// Bytes init() takes from its arena for `config` (exact, whatever the arena's alignment).
  static std::size_t requiredBytes(const SlotCacheConfig& config);
  /// kInvalidArgument for K = 0, max_blob_bytes outside 1..kMaxBlobBytes or the broadcast id;
  /// kOutOfMemory if the arena is too small. Starts empty.
  [[nodiscard]] Status init(Arena& arena, const SlotCacheConfig& config);

  /// What offer() would do with a blob of `robot` at (sequence, timestamp), without the blob:
  /// kOk (it would be stored), kAlreadyExists (the slot holds this sequence or a newer one),
  /// kCapacityExceeded (no room and the eviction candidate is at least as fresh), kInvalidArgument
  /// (the broadcast id), kNotInitialized.
  [[nodiscard]] Status wouldAccept(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp) const;
  /// Stores a copy of `blob` for `robot` if wouldAccept() says kOk (returns its status otherwise,
  /// changing nothing); a blob of 0 bytes or over max_blob_bytes is kInvalidArgument. `now` is
  /// the arrival time. An offer with the own id is setOwn().
  [[nodiscard]] Status offer(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                             Span<const std::uint8_t> blob, std::uint64_t now);
  /// The own robot's blob: stored if `sequence` is newer than the own slot's (kAlreadyExists
  /// otherwise); never refused for capacity.
  [[nodiscard]] Status setOwn(std::uint32_t sequence, std::uint64_t timestamp, Span<const std::uint8_t> blob,
                              std::uint64_t now);

  /// The slot of `robot`, or nullptr.
  const Slot* find(std::uint16_t robot) const;
  /// Slots held, in increasing robot id (the order is part of the determinism promise).
  std::uint32_t count() const { return count_; }
  const Slot& slot(std::uint32_t i) const;
  /// Increments on every change of contents (a store or an eviction), never otherwise: a reader
  /// that remembers it knows when to rebuild what it derived from the slots.
  std::uint32_t version() const { return version_; }
  /// Blobs removed to make room for a fresher robot, since init.
  std::uint32_t evictions() const { return evictions_; }

  const SlotCacheConfig& config() const { return config_; }
  bool initialized() const { return initialized_; }

 private:
  Status layOut(Arena& arena, const SlotCacheConfig& config);
  std::uint32_t lowerBound(std::uint16_t robot) const;  // first i with slot(i).robot_id >= robot
  std::uint32_t nonOwnCount() const;
  std::uint32_t evictionCandidate() const;  // index into slots_; count_ if none
  void store(std::uint32_t index, std::uint32_t sequence, std::uint64_t timestamp, Span<const std::uint8_t> blob,
             std::uint64_t now);

  SlotCacheConfig config_;
  Slot* slots_ = nullptr;  // the first count_ are held, sorted by robot id; the rest keep spare buffers
  std::uint32_t count_ = 0;
  std::uint32_t version_ = 0;
  std::uint32_t evictions_ = 0;
  bool initialized_ = false;
};

}  // namespace ddfsam::comms
