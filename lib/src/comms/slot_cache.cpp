#include "ddfsam/comms/slot_cache.hpp"

#include <cstring>

#include "ddfsam/core/assert.hpp"

namespace ddfsam::comms {

Status SlotCache::layOut(Arena& arena, const SlotCacheConfig& config) {
  slots_ = arena.allocate<Slot>(config.max_slots);
  for (std::uint32_t i = 0; i < config.max_slots; ++i) {
    std::uint8_t* bytes = arena.allocate<std::uint8_t>(config.max_blob_bytes);
    if (!arena.counting() && slots_ != nullptr) slots_[i].data_ = bytes;
  }
  if (!arena.counting() && arena.failed()) return Status::kOutOfMemory;
  return Status::kOk;
}

std::size_t SlotCache::requiredBytes(const SlotCacheConfig& config) {
  Arena counter;
  SlotCache probe;
  (void)probe.layOut(counter, config);
  return counter.used();
}

Status SlotCache::init(Arena& arena, const SlotCacheConfig& config) {
  initialized_ = false;
  if (config.max_slots == 0 || config.max_blob_bytes == 0 || config.max_blob_bytes > kMaxBlobBytes ||
      config.own_robot_id == kBroadcastId)
    return Status::kInvalidArgument;
  DDF_TRY(layOut(arena, config));
  config_ = config;
  count_ = 0;
  version_ = 0;
  evictions_ = 0;
  initialized_ = true;
  return Status::kOk;
}

std::uint32_t SlotCache::lowerBound(std::uint16_t robot) const {
  std::uint32_t i = 0;
  while (i < count_ && slots_[i].robot_id < robot) ++i;  // K is small: a scan beats a search
  return i;
}

const Slot* SlotCache::find(std::uint16_t robot) const {
  if (!initialized_) return nullptr;
  const std::uint32_t i = lowerBound(robot);
  return i < count_ && slots_[i].robot_id == robot ? &slots_[i] : nullptr;
}

const Slot& SlotCache::slot(std::uint32_t i) const {
  DDF_ASSERT(i < count_);
  return slots_[i];
}

std::uint32_t SlotCache::nonOwnCount() const {
  return find(config_.own_robot_id) != nullptr ? count_ - 1 : count_;
}

std::uint32_t SlotCache::evictionCandidate() const {
  std::uint32_t best = count_;
  for (std::uint32_t i = 0; i < count_; ++i) {
    const Slot& s = slots_[i];
    if (s.robot_id == config_.own_robot_id) continue;
    // Oldest timestamp; among equals the larger id (later in the sorted order, so >= not >).
    if (best == count_ || s.timestamp <= slots_[best].timestamp) best = i;
  }
  return best;
}

Status SlotCache::wouldAccept(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp) const {
  if (!initialized_) return Status::kNotInitialized;
  if (robot == kBroadcastId) return Status::kInvalidArgument;
  if (const Slot* held = find(robot)) return sequence > held->sequence ? Status::kOk : Status::kAlreadyExists;
  if (robot == config_.own_robot_id) return Status::kOk;  // the reserved slot
  if (nonOwnCount() < config_.max_slots - 1) return Status::kOk;
  const std::uint32_t candidate = evictionCandidate();
  if (candidate == count_) return Status::kCapacityExceeded;  // K = 1: room for the own blob only
  return timestamp > slots_[candidate].timestamp ? Status::kOk : Status::kCapacityExceeded;
}

void SlotCache::store(std::uint32_t index, std::uint32_t sequence, std::uint64_t timestamp,
                      Span<const std::uint8_t> blob, std::uint64_t now) {
  Slot& s = slots_[index];
  s.sequence = sequence;
  s.timestamp = timestamp;
  s.arrival = now;
  s.length_ = static_cast<std::uint32_t>(blob.size());
  std::memcpy(s.data_, blob.data(), blob.size());
  ++version_;
}

Status SlotCache::offer(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                        Span<const std::uint8_t> blob, std::uint64_t now) {
  if (!initialized_) return Status::kNotInitialized;
  if (blob.empty() || blob.size() > config_.max_blob_bytes) return Status::kInvalidArgument;
  DDF_TRY(wouldAccept(robot, sequence, timestamp));
  std::uint32_t at = lowerBound(robot);
  if (at < count_ && slots_[at].robot_id == robot) {
    store(at, sequence, timestamp, blob, now);
    return Status::kOk;
  }
  if (robot != config_.own_robot_id && nonOwnCount() == config_.max_slots - 1) {
    // wouldAccept() said the newcomer is fresher than the candidate: evict it, keeping its buffer
    // as the spare at the end.
    const std::uint32_t victim = evictionCandidate();
    const Slot freed = slots_[victim];
    for (std::uint32_t i = victim; i + 1 < count_; ++i) slots_[i] = slots_[i + 1];
    slots_[count_ - 1] = freed;
    --count_;
    ++evictions_;
    ++version_;
    at = lowerBound(robot);
  }
  DDF_ASSERT(count_ < config_.max_slots);
  const Slot spare = slots_[count_];
  for (std::uint32_t i = count_; i > at; --i) slots_[i] = slots_[i - 1];
  slots_[at] = spare;
  slots_[at].robot_id = robot;
  ++count_;
  store(at, sequence, timestamp, blob, now);
  return Status::kOk;
}

Status SlotCache::setOwn(std::uint32_t sequence, std::uint64_t timestamp, Span<const std::uint8_t> blob,
                         std::uint64_t now) {
  if (!initialized_) return Status::kNotInitialized;
  return offer(config_.own_robot_id, sequence, timestamp, blob, now);
}

}  // namespace ddfsam::comms
