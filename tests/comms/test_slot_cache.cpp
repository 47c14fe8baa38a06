// SlotCache: newer sequences replace, older and equal never do; the own slot is reserved; the
// eviction policy of slot_cache.hpp exactly (oldest timestamp, ties to the larger id, strictly
// fresher newcomers only); version counting; exact requiredBytes.
#include <catch2/catch.hpp>

#include <cstdint>
#include <map>
#include <vector>

#include "ddfsam/comms/slot_cache.hpp"
#include "ddfsam/core/arena.hpp"

using ddfsam::Arena;
using ddfsam::Span;
using ddfsam::Status;
using ddfsam::comms::kBroadcastId;
using ddfsam::comms::Slot;
using ddfsam::comms::SlotCache;
using ddfsam::comms::SlotCacheConfig;

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes blobOf(std::uint16_t robot, std::uint32_t sequence, std::size_t size = 12) {
  Bytes b(size);
  for (std::size_t k = 0; k < size; ++k) b[k] = static_cast<std::uint8_t>(robot * 31 + sequence * 7 + k);
  return b;
}

Span<const std::uint8_t> span(const Bytes& b) { return Span<const std::uint8_t>(b.data(), b.size()); }

struct Cache {
  std::vector<unsigned char> storage;
  Arena arena;
  SlotCache cache;
  explicit Cache(const SlotCacheConfig& config)
      : storage(SlotCache::requiredBytes(config)), arena(storage.data(), storage.size()) {
    REQUIRE(cache.init(arena, config) == Status::kOk);
  }
  Status offer(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp) {
    const Bytes b = blobOf(robot, sequence);
    return cache.offer(robot, sequence, timestamp, span(b), 1000 + timestamp);
  }
  std::vector<std::uint16_t> robots() const {
    std::vector<std::uint16_t> ids;
    for (std::uint32_t i = 0; i < cache.count(); ++i) ids.push_back(cache.slot(i).robot_id);
    return ids;
  }
};

SlotCacheConfig config(std::uint16_t own, std::uint32_t k, std::uint32_t max_blob = 64) {
  SlotCacheConfig c;
  c.own_robot_id = own;
  c.max_slots = k;
  c.max_blob_bytes = max_blob;
  return c;
}

}  // namespace

TEST_CASE("comms SlotCache: only a strictly newer sequence replaces a slot", "[comms][slot_cache]") {
  Cache c(config(1, 4));
  REQUIRE(c.offer(2, 5, 100) == Status::kOk);
  const std::uint32_t v = c.cache.version();
  CHECK(c.offer(2, 5, 200) == Status::kAlreadyExists);  // equal
  CHECK(c.offer(2, 4, 300) == Status::kAlreadyExists);  // older, even with a later timestamp
  CHECK(c.cache.version() == v);
  const Slot* s = c.cache.find(2);
  REQUIRE(s != nullptr);
  CHECK(s->sequence == 5);
  CHECK(s->timestamp == 100);
  CHECK(s->arrival == 1100);
  CHECK(Bytes(s->blob().begin(), s->blob().end()) == blobOf(2, 5));
  const Bytes longer = blobOf(2, 6, 40);
  REQUIRE(c.cache.offer(2, 6, 50, span(longer), 7) == Status::kOk);  // newer sequence, older timestamp: still newer
  CHECK(c.cache.version() == v + 1);
  CHECK(Bytes(c.cache.find(2)->blob().begin(), c.cache.find(2)->blob().end()) == longer);
  CHECK(c.cache.count() == 1);
  CHECK(c.cache.wouldAccept(2, 6, 999) == Status::kAlreadyExists);
  CHECK(c.cache.wouldAccept(2, 7, 0) == Status::kOk);
  CHECK(c.cache.find(3) == nullptr);
  // The own slot follows the same rule.
  const Bytes own = blobOf(1, 3);
  CHECK(c.cache.setOwn(3, 10, span(own), 0) == Status::kOk);
  CHECK(c.cache.setOwn(3, 11, span(own), 0) == Status::kAlreadyExists);
  CHECK(c.cache.offer(1, 2, 11, span(own), 0) == Status::kAlreadyExists);
  CHECK(c.cache.offer(1, 4, 11, span(own), 0) == Status::kOk);  // an offer with the own id is setOwn
  CHECK(c.cache.find(1)->sequence == 4);
}

TEST_CASE("comms SlotCache: slots in increasing robot id, own slot reserved and never evicted", "[comms][slot_cache]") {
  Cache c(config(5, 3));
  REQUIRE(c.offer(9, 1, 10) == Status::kOk);
  REQUIRE(c.offer(2, 1, 20) == Status::kOk);
  CHECK(c.robots() == std::vector<std::uint16_t>{2, 9});
  // K - 1 = 2 other robots are held: a third one competes with them, never with the reserved slot.
  CHECK(c.offer(7, 1, 5) == Status::kCapacityExceeded);
  const Bytes own = blobOf(5, 1);
  REQUIRE(c.cache.setOwn(1, 0, span(own), 0) == Status::kOk);  // timestamp 0, oldest of all: still admitted
  CHECK(c.robots() == std::vector<std::uint16_t>{2, 5, 9});
  for (std::uint16_t r = 10; r < 30; ++r) {
    (void)c.offer(r, 1, 1000 + r);  // fresher and fresher newcomers evict others, never the own slot
    CHECK(c.cache.count() <= 3);
    CHECK(c.cache.find(5) != nullptr);
  }
  CHECK(c.robots() == std::vector<std::uint16_t>{5, 28, 29});
  CHECK(c.cache.evictions() == 20);
  SECTION("K = 1 keeps the own blob only") {
    Cache one(config(5, 1));
    CHECK(one.offer(2, 1, 100) == Status::kCapacityExceeded);
    CHECK(one.cache.wouldAccept(2, 1, 100) == Status::kCapacityExceeded);
    REQUIRE(one.cache.setOwn(1, 0, span(own), 0) == Status::kOk);
    CHECK(one.offer(2, 1, 100) == Status::kCapacityExceeded);
    CHECK(one.robots() == std::vector<std::uint16_t>{5});
  }
}

TEST_CASE("comms SlotCache: the eviction policy exactly as documented", "[comms][slot_cache]") {
  // K = 4, own robot 1: three other slots. Candidate = oldest timestamp, ties to the larger id;
  // a newcomer is admitted only if strictly newer than the candidate.
  Cache c(config(1, 4));
  const Bytes own = blobOf(1, 1);
  REQUIRE(c.cache.setOwn(1, 0, span(own), 0) == Status::kOk);
  REQUIRE(c.offer(3, 1, 100) == Status::kOk);
  REQUIRE(c.offer(6, 1, 100) == Status::kOk);
  REQUIRE(c.offer(8, 1, 200) == Status::kOk);
  const std::uint32_t v = c.cache.version();
  // Candidate: 3 and 6 tie at 100, so 6 (the larger id).
  CHECK(c.offer(4, 1, 100) == Status::kCapacityExceeded);  // equal timestamp: refused, no churn
  CHECK(c.offer(4, 1, 99) == Status::kCapacityExceeded);
  CHECK(c.cache.version() == v);
  CHECK(c.cache.wouldAccept(4, 1, 101) == Status::kOk);
  REQUIRE(c.offer(4, 1, 101) == Status::kOk);
  CHECK(c.robots() == std::vector<std::uint16_t>{1, 3, 4, 8});
  CHECK(c.cache.version() > v);
  CHECK(c.cache.evictions() == 1);
  // Now the candidate is 3 (100). A held robot updating to a new sequence is no newcomer: no eviction.
  REQUIRE(c.offer(3, 2, 50) == Status::kOk);
  CHECK(c.cache.evictions() == 1);
  CHECK(c.robots() == std::vector<std::uint16_t>{1, 3, 4, 8});
  // Candidate 3 (timestamp 50 now).
  REQUIRE(c.offer(2, 1, 51) == Status::kOk);
  CHECK(c.robots() == std::vector<std::uint16_t>{1, 2, 4, 8});
  // Randomized against a model of the documented rule.
  std::map<std::uint16_t, std::pair<std::uint32_t, std::uint64_t>> model;  // robot -> (sequence, timestamp)
  for (std::uint32_t i = 0; i < c.cache.count(); ++i)
    if (c.cache.slot(i).robot_id != 1) model[c.cache.slot(i).robot_id] = {c.cache.slot(i).sequence, c.cache.slot(i).timestamp};
  std::uint64_t state = 12345;
  for (int step = 0; step < 3000; ++step) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const std::uint16_t robot = static_cast<std::uint16_t>(2 + (state >> 33) % 9);
    const std::uint32_t sequence = static_cast<std::uint32_t>((state >> 20) % 20);
    const std::uint64_t timestamp = (state >> 40) % 500;
    Status expect;
    auto held = model.find(robot);
    if (held != model.end()) {
      expect = sequence > held->second.first ? Status::kOk : Status::kAlreadyExists;
    } else if (model.size() < 3) {
      expect = Status::kOk;
    } else {
      auto candidate = model.begin();
      for (auto it = model.begin(); it != model.end(); ++it)
        if (it->second.second <= candidate->second.second) candidate = it;  // ascending ids: ties to the larger
      expect = timestamp > candidate->second.second ? Status::kOk : Status::kCapacityExceeded;
      if (expect == Status::kOk) model.erase(candidate);
    }
    if (expect == Status::kOk) model[robot] = {sequence, timestamp};
    REQUIRE(c.offer(robot, sequence, timestamp) == expect);
    REQUIRE(c.cache.count() == model.size() + 1);
    for (const auto& [id, st] : model) {
      const Slot* s = c.cache.find(id);
      REQUIRE(s != nullptr);
      REQUIRE(s->sequence == st.first);
      REQUIRE(s->timestamp == st.second);
      REQUIRE(Bytes(s->blob().begin(), s->blob().end()) == blobOf(id, st.first));
    }
    REQUIRE(c.cache.find(1) != nullptr);
  }
}

TEST_CASE("comms SlotCache: arguments, capacity and exact requiredBytes", "[comms][slot_cache]") {
  SlotCache uninit;
  CHECK(uninit.wouldAccept(1, 1, 1) == Status::kNotInitialized);
  const Bytes b = blobOf(1, 1);
  CHECK(uninit.offer(1, 1, 1, span(b), 0) == Status::kNotInitialized);
  CHECK(uninit.find(1) == nullptr);
  {
    Arena counting;
    CHECK(uninit.init(counting, config(1, 0)) == Status::kInvalidArgument);
    CHECK(uninit.init(counting, config(kBroadcastId, 2)) == Status::kInvalidArgument);
    CHECK(uninit.init(counting, config(1, 2, 0)) == Status::kInvalidArgument);
    CHECK(uninit.init(counting, config(1, 2, ddfsam::comms::kMaxBlobBytes + 1)) == Status::kInvalidArgument);
  }
  Cache c(config(1, 3, 16));
  const Bytes max = blobOf(2, 1, 16);
  const Bytes over = blobOf(2, 1, 17);
  CHECK(c.cache.offer(2, 1, 1, span(over), 0) == Status::kInvalidArgument);
  CHECK(c.cache.offer(2, 1, 1, Span<const std::uint8_t>(), 0) == Status::kInvalidArgument);
  CHECK(c.cache.offer(kBroadcastId, 1, 1, span(max), 0) == Status::kInvalidArgument);
  CHECK(c.cache.count() == 0);
  CHECK(c.cache.version() == 0);
  CHECK(c.cache.offer(2, 1, 1, span(max), 0) == Status::kOk);

  for (const SlotCacheConfig& cfg : {config(1, 1, 1), config(3, 5, 100), config(7, 16, 999)}) {
    const std::size_t required = SlotCache::requiredBytes(cfg);
    CHECK(required >= cfg.max_slots * (cfg.max_blob_bytes + sizeof(Slot)));
    for (const std::size_t misalign : {0, 1, 3, 7}) {
      std::vector<unsigned char> storage(required + misalign);
      Arena arena(storage.data() + misalign, required);
      SlotCache cache;
      REQUIRE(cache.init(arena, cfg) == Status::kOk);
      const std::size_t used = arena.used();
      // Fill every slot with a full-size blob: all of it inside the buffer (ASan checks).
      for (std::uint16_t r = 0; r < cfg.max_slots + 2; ++r) {
        const Bytes blob = blobOf(r, 1, cfg.max_blob_bytes);
        (void)cache.offer(r, 1, r, span(blob), 0);
      }
      CHECK(cache.count() <= cfg.max_slots);
      Arena smaller(storage.data() + misalign, used - 1);
      SlotCache too_small;
      CHECK(too_small.init(smaller, cfg) == Status::kOutOfMemory);
      CHECK(too_small.find(1) == nullptr);
    }
  }
}
