// Arena: alignment, failure, counting mode, high-water mark, mark/rewind.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "ddfsam/core/arena.hpp"

using ddfsam::Arena;

namespace {

struct Request {
  std::size_t bytes;
  std::size_t alignment;
  bool rewind_to_mark;  // replay: rewind to the last mark before this allocation
  bool take_mark;       // replay: take a mark before this allocation
};

std::uintptr_t addressOf(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }

std::uintptr_t alignUp(std::uintptr_t a, std::size_t alignment) {
  return (a + alignment - 1) / alignment * alignment;
}

std::vector<Request> randomSequence(std::mt19937& rng, bool with_rewinds) {
  std::uniform_int_distribution<int> length(1, 40);
  std::uniform_int_distribution<int> log_align(0, 7);  // 1..128
  std::uniform_int_distribution<int> bytes(0, 200);
  std::uniform_int_distribution<int> coin(0, 5);
  std::vector<Request> seq(static_cast<std::size_t>(length(rng)));
  for (Request& r : seq) {
    r.bytes = static_cast<std::size_t>(bytes(rng));
    r.alignment = std::size_t(1) << log_align(rng);
    r.take_mark = with_rewinds && coin(rng) == 0;
    r.rewind_to_mark = with_rewinds && coin(rng) == 0;
  }
  return seq;
}

// Replays `seq`; returns false as soon as an allocation fails or is misaligned (real arenas).
bool replay(Arena& arena, const std::vector<Request>& seq) {
  std::size_t mark = arena.mark();
  for (const Request& r : seq) {
    if (r.rewind_to_mark) arena.rewind(mark);
    if (r.take_mark) mark = arena.mark();
    void* p = arena.allocateBytes(r.bytes, r.alignment);
    if (arena.counting()) {
      if (p != nullptr) return false;
      continue;
    }
    if (p == nullptr || addressOf(p) % r.alignment != 0) return false;
    std::memset(p, 0x5a, r.bytes);  // ASan checks the block lies in the buffer
  }
  return !arena.failed();
}

struct alignas(16) Aligned16 {
  unsigned char bytes[24];
};
struct alignas(64) Aligned64 {
  int value = 7;
};
struct WithDefaults {
  int a = 11;
  double b = 2.5;
  char c = 'q';
};

}  // namespace

TEST_CASE("Arena returns aligned, disjoint blocks at the expected addresses, whatever the buffer's alignment",
          "[core][arena]") {
  alignas(256) static unsigned char storage[4096 + 256];
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int> log_align(0, 7);
  std::uniform_int_distribution<int> bytes(0, 70);
  const std::size_t capacity = 2000;
  for (std::size_t offset = 0; offset < 40; ++offset) {
    unsigned char* base = storage + offset;
    Arena arena(base, capacity);
    REQUIRE_FALSE(arena.counting());
    CHECK(arena.capacity() == capacity);
    std::uintptr_t cursor = addressOf(base);  // independent model of the arena's position
    bool saw_failure = false;
    for (int i = 0; i < 80; ++i) {
      const std::size_t n = static_cast<std::size_t>(bytes(rng));
      const std::size_t a = std::size_t(1) << log_align(rng);
      const std::uintptr_t expected = alignUp(cursor, a);
      const bool fits = expected + n <= addressOf(base) + capacity;
      const std::size_t used_before = arena.used();
      void* p = arena.allocateBytes(n, a);
      INFO("offset " << offset << " step " << i << " bytes " << n << " alignment " << a);
      if (fits) {
        REQUIRE(p != nullptr);
        CHECK(addressOf(p) == expected);
        CHECK(addressOf(p) % a == 0);
        CHECK(addressOf(p) >= cursor);  // after every earlier block
        std::memset(p, 0xab, n);
        cursor = expected + n;
        CHECK(arena.used() == cursor - addressOf(base));
        CHECK(arena.remaining() == capacity - arena.used());
      } else {
        CHECK(p == nullptr);
        CHECK(arena.used() == used_before);
        saw_failure = true;
      }
      CHECK(arena.failed() == saw_failure);
    }
  }
}

TEST_CASE("Arena::allocate<T> aligns for T and default-constructs", "[core][arena]") {
  alignas(128) static unsigned char storage[2048];
  for (std::size_t offset : {0, 1, 3, 7, 9, 15, 33}) {
    Arena arena(storage + offset, 1500);
    char* c = arena.allocate<char>(3);
    Aligned16* a16 = arena.allocate<Aligned16>(2);
    std::uint16_t* u16 = arena.allocate<std::uint16_t>(5);
    Aligned64* a64 = arena.allocate<Aligned64>(3);
    double* d = arena.allocate<double>(4);
    WithDefaults* w = arena.allocate<WithDefaults>(2);
    REQUIRE(c != nullptr);
    REQUIRE(a16 != nullptr);
    REQUIRE(u16 != nullptr);
    REQUIRE(a64 != nullptr);
    REQUIRE(d != nullptr);
    REQUIRE(w != nullptr);
    CHECK(addressOf(a16) % 16 == 0);
    CHECK(addressOf(u16) % alignof(std::uint16_t) == 0);
    CHECK(addressOf(a64) % 64 == 0);
    CHECK(addressOf(d) % alignof(double) == 0);
    CHECK(addressOf(w) % alignof(WithDefaults) == 0);
    for (int i = 0; i < 3; ++i) CHECK(a64[i].value == 7);
    for (int i = 0; i < 4; ++i) CHECK(d[i] == 0.0);  // value-initialized
    for (int i = 0; i < 2; ++i) {
      CHECK(w[i].a == 11);
      CHECK(w[i].b == 2.5);
      CHECK(w[i].c == 'q');
    }
    // Blocks are in order and do not overlap.
    CHECK(addressOf(c) + 3 <= addressOf(a16));
    CHECK(addressOf(a16 + 2) <= addressOf(u16));
    CHECK(addressOf(u16 + 5) <= addressOf(a64));
    CHECK(addressOf(a64 + 3) <= addressOf(d));
    CHECK(addressOf(d + 4) <= addressOf(w));
    CHECK(addressOf(w + 2) <= addressOf(storage + offset) + 1500);
    CHECK_FALSE(arena.failed());
  }
}

TEST_CASE("Arena rejects alignments that are not powers of two", "[core][arena]") {
  alignas(64) unsigned char buffer[64];
  for (std::size_t bad : {0, 3, 6, 12, 24, 100}) {
    Arena real(buffer, sizeof(buffer));
    CHECK(real.allocateBytes(4, bad) == nullptr);
    CHECK(real.failed());
    CHECK(real.used() == 0);
    Arena counting;
    CHECK(counting.allocateBytes(4, bad) == nullptr);
    CHECK(counting.failed());
  }
}

TEST_CASE("Arena failure when full returns nullptr, changes nothing and is sticky until reset",
          "[core][arena]") {
  alignas(64) unsigned char buffer[64];
  Arena arena(buffer, sizeof(buffer));

  SECTION("exact fit then one byte more") {
    void* all = arena.allocateBytes(64, 1);
    CHECK(all == buffer);
    CHECK(arena.remaining() == 0);
    CHECK_FALSE(arena.failed());
    CHECK(arena.allocateBytes(1, 1) == nullptr);
    CHECK(arena.failed());
    CHECK(arena.used() == 64);
    // A zero-byte request at the very end still fits.
    CHECK(arena.allocateBytes(0, 1) == buffer + 64);
    CHECK(arena.failed());  // sticky
  }

  SECTION("a failed request leaves room for a smaller one, failed() stays set") {
    REQUIRE(arena.allocateBytes(60, 1) == buffer);
    CHECK(arena.allocateBytes(5, 1) == nullptr);
    CHECK(arena.failed());
    CHECK(arena.used() == 60);
    CHECK(arena.remaining() == 4);
    void* small = arena.allocateBytes(4, 1);
    CHECK(small == buffer + 60);
    CHECK(arena.failed());
    arena.reset();
    CHECK_FALSE(arena.failed());
    CHECK(arena.used() == 0);
    CHECK(arena.allocateBytes(64, 64) == buffer);
    CHECK_FALSE(arena.failed());
  }

  SECTION("the alignment padding itself does not fit") {
    REQUIRE(arena.allocateBytes(60, 1) == buffer);
    CHECK(arena.allocateBytes(1, 8) == nullptr);  // 4 bytes of padding, then 1 byte: 65 > 64
    CHECK(arena.failed());
    CHECK(arena.used() == 60);
    CHECK(arena.allocateBytes(0, 4) == buffer + 60);  // already aligned, zero bytes
  }

  SECTION("huge requests fail instead of wrapping around") {
    REQUIRE(arena.allocateBytes(3, 1) != nullptr);
    const std::size_t kMax = std::numeric_limits<std::size_t>::max();
    CHECK(arena.allocateBytes(kMax, 1) == nullptr);
    CHECK(arena.allocateBytes(kMax - 2, 8) == nullptr);
    CHECK(arena.allocateBytes(kMax - 60, 1) == nullptr);
    CHECK(arena.failed());
    CHECK(arena.used() == 3);
  }

  SECTION("allocate<T> that does not fit returns nullptr") {
    CHECK(arena.allocate<double>(9) == nullptr);
    CHECK(arena.failed());
    CHECK(arena.used() == 0);
    arena.reset();
    CHECK(arena.allocate<double>(8) != nullptr);
    CHECK_FALSE(arena.failed());
  }
}

TEST_CASE("A counting arena returns nullptr and counts without failing", "[core][arena]") {
  Arena counting;
  CHECK(counting.counting());
  CHECK(counting.capacity() == 0);
  CHECK(counting.remaining() == 0);
  CHECK(counting.allocateBytes(10, 8) == nullptr);
  CHECK(counting.allocate<double>(1000) == nullptr);
  CHECK_FALSE(counting.failed());
  CHECK(counting.used() >= 10 + 8000);
  CHECK(counting.highWater() == counting.used());
}

TEST_CASE("A counting arena's used() is enough for a real arena to do the same allocations",
          "[core][arena]") {
  alignas(256) static unsigned char storage[16384];
  std::mt19937 rng(99);
  for (int trial = 0; trial < 300; ++trial) {
    const std::vector<Request> seq = randomSequence(rng, false);
    Arena counting;
    REQUIRE(replay(counting, seq));
    const std::size_t needed = counting.used();
    CHECK(counting.highWater() == needed);
    // Sanity bounds: at least the payload, at most payload plus worst-case padding.
    std::size_t payload = 0;
    std::size_t worst = 0;
    for (const Request& r : seq) {
      payload += r.bytes;
      worst += r.bytes + r.alignment - 1;
    }
    CHECK(needed >= payload);
    CHECK(needed <= worst);
    REQUIRE(needed + 256 <= sizeof(storage));
    for (std::size_t offset = 0; offset < 256; offset += (trial % 7) + 1) {
      Arena real(storage + offset, needed);
      INFO("trial " << trial << " buffer offset " << offset << " needed " << needed);
      CHECK(replay(real, seq));
      CHECK(real.used() <= needed);
    }
  }
}

TEST_CASE("With mark/rewind, a counting arena's highWater() is enough for a real arena",
          "[core][arena]") {
  alignas(256) static unsigned char storage[16384];
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const std::vector<Request> seq = randomSequence(rng, true);
    Arena counting;
    REQUIRE(replay(counting, seq));
    const std::size_t needed = counting.highWater();
    CHECK(needed >= counting.used());
    REQUIRE(needed + 256 <= sizeof(storage));
    for (std::size_t offset = 0; offset < 256; offset += (trial % 11) + 1) {
      Arena real(storage + offset, needed);
      INFO("trial " << trial << " buffer offset " << offset << " needed " << needed);
      CHECK(replay(real, seq));
    }
  }
}

TEST_CASE("Arena high-water mark is the largest used() ever, rewinds do not lower it",
          "[core][arena]") {
  alignas(64) static unsigned char storage[8192];
  std::mt19937 rng(4242);
  std::uniform_int_distribution<int> op(0, 9);
  std::uniform_int_distribution<int> bytes(0, 100);
  std::uniform_int_distribution<int> log_align(0, 6);
  for (std::size_t offset : {0, 5, 13}) {
    unsigned char* base = storage + offset;
    Arena arena(base, 6000);
    std::vector<std::size_t> marks{0};
    std::size_t model_used = 0;
    std::size_t model_high = 0;
    for (int i = 0; i < 500; ++i) {
      const int o = op(rng);
      if (o == 0) {
        const std::size_t m = arena.mark();
        CHECK(m == model_used);
        marks.push_back(m);
      } else if (o == 1) {
        const std::size_t m = marks[static_cast<std::size_t>(rng()) % marks.size()];
        arena.rewind(m);
        if (m <= model_used) model_used = m;  // a mark beyond the current position is ignored
      } else {
        const std::size_t n = static_cast<std::size_t>(bytes(rng));
        const std::size_t a = std::size_t(1) << log_align(rng);
        const std::uintptr_t start = alignUp(addressOf(base) + model_used, a);
        void* p = arena.allocateBytes(n, a);
        if (start + n <= addressOf(base) + 6000) {
          REQUIRE(p != nullptr);
          CHECK(addressOf(p) == start);
          model_used = start + n - addressOf(base);
          if (model_used > model_high) model_high = model_used;
        } else {
          CHECK(p == nullptr);
        }
      }
      REQUIRE(arena.used() == model_used);
      REQUIRE(arena.highWater() == model_high);
    }
  }
}

TEST_CASE("Arena mark/rewind gives scratch memory back", "[core][arena]") {
  alignas(64) unsigned char buffer[256];
  Arena arena(buffer, sizeof(buffer));
  void* keep = arena.allocateBytes(10, 1);
  REQUIRE(keep == buffer);
  const std::size_t mark = arena.mark();
  CHECK(mark == 10);
  void* scratch1 = arena.allocateBytes(100, 16);
  REQUIRE(scratch1 == buffer + 16);
  CHECK(arena.used() == 116);
  arena.rewind(mark);
  CHECK(arena.used() == 10);
  CHECK(arena.highWater() == 116);
  void* scratch2 = arena.allocateBytes(100, 16);
  CHECK(scratch2 == scratch1);  // the same memory again

  // Rewinding forward (past the current position) is ignored.
  arena.rewind(mark);
  arena.rewind(200);
  CHECK(arena.used() == 10);

  // Nested marks.
  const std::size_t outer = arena.mark();
  REQUIRE(arena.allocateBytes(20, 1) != nullptr);
  const std::size_t inner = arena.mark();
  REQUIRE(arena.allocateBytes(30, 1) != nullptr);
  arena.rewind(inner);
  CHECK(arena.used() == 30);
  arena.rewind(outer);
  CHECK(arena.used() == 10);
  CHECK(arena.highWater() == 116);

  // reset() empties the arena.
  arena.reset();
  CHECK(arena.used() == 0);
  CHECK(arena.allocateBytes(256, 1) == buffer);
}

TEST_CASE("allocate<T> fails when sizeof(T) * count would wrap", "[core][arena]") {
  const std::size_t kMax = std::numeric_limits<std::size_t>::max();
  alignas(64) unsigned char buffer[64];
  Arena real(buffer, sizeof(buffer));
  CHECK(real.allocate<std::uint64_t>(kMax / 8 + 2) == nullptr);  // 8 * count would wrap to 8 bytes
  CHECK(real.failed());
  CHECK(real.used() == 0);
  Arena counting;
  counting.allocate<std::uint64_t>(kMax / 8 + 2);
  INFO("used() " << counting.used());
  CHECK((counting.failed() || counting.used() > kMax / 2));
}

// A counting arena's byte count must fail rather than wrap on requests whose sum overflows
// size_t, or requiredBytes() would come out small.
TEST_CASE("A counting arena does not wrap its count on huge requests", "[core][arena]") {
  const std::size_t kMax = std::numeric_limits<std::size_t>::max();
  Arena counting;
  counting.allocateBytes(kMax / 2 + 1, 1);
  counting.allocateBytes(kMax / 2 + 1, 1);
  INFO("used() " << counting.used());
  CHECK((counting.failed() || counting.used() == kMax));
  Arena counting2;
  counting2.allocateBytes(kMax - 3, 16);  // + 15 bytes of worst-case padding wraps
  INFO("used() " << counting2.used());
  CHECK((counting2.failed() || counting2.used() == kMax));
}
