// Span<T> and FixedVector<T>.
#include <catch2/catch.hpp>

#include <cstdint>
#include <random>
#include <vector>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/fixed_vector.hpp"
#include "ddfsam/core/span.hpp"
#include "test_support/assert_catcher.hpp"

using ddfsam::Arena;
using ddfsam::FixedVector;
using ddfsam::Span;
using ddfsam::Status;
using ddfsam::test::assertFires;

namespace {

struct Item {
  std::int32_t id = -1;
  double weight = 0;
  bool operator==(const Item& o) const { return id == o.id && weight == o.weight; }
};

template <typename T>
bool sameContents(const FixedVector<T>& v, const std::vector<T>& model) {
  if (v.size() != model.size()) return false;
  for (std::size_t i = 0; i < model.size(); ++i)
    if (!(v[i] == model[i])) return false;
  std::size_t n = 0;
  for (const T& x : v) {
    if (!(x == model[n])) return false;
    ++n;
  }
  return n == model.size();
}

}  // namespace

TEST_CASE("Span views contiguous items", "[core][span]") {
  const Span<int> empty;
  CHECK(empty.empty());
  CHECK(empty.size() == 0);
  CHECK(empty.data() == nullptr);
  CHECK(empty.begin() == empty.end());

  int array[5] = {10, 20, 30, 40, 50};
  Span<int> s = array;
  CHECK(s.size() == 5);
  CHECK(s.data() == array);
  CHECK_FALSE(s.empty());
  CHECK(s[0] == 10);
  CHECK(s[4] == 50);
  s[2] = 33;
  CHECK(array[2] == 33);
  int sum = 0;
  for (int v : s) sum += v;
  CHECK(sum == 10 + 20 + 33 + 40 + 50);

  const Span<int> p(array + 1, 3);
  CHECK(p.size() == 3);
  CHECK(p[0] == 20);
  CHECK(p.end() == array + 4);

  const Span<const int> c = s;  // const conversion
  CHECK(c.data() == array);
  CHECK(c.size() == 5);
  CHECK(c[1] == 20);
}

TEST_CASE("Span::subspan clamps to the span", "[core][span]") {
  int array[6] = {0, 1, 2, 3, 4, 5};
  const Span<int> s = array;
  Span<int> a = s.subspan(1, 3);
  CHECK(a.data() == array + 1);
  CHECK(a.size() == 3);
  CHECK(a[2] == 3);

  Span<int> tail = s.subspan(4, 100);  // count clamped
  CHECK(tail.data() == array + 4);
  CHECK(tail.size() == 2);

  Span<int> at_end = s.subspan(6, 1);
  CHECK(at_end.size() == 0);
  CHECK(at_end.data() == array + 6);

  Span<int> past = s.subspan(50, 3);  // offset clamped to the end
  CHECK(past.size() == 0);
  CHECK(past.data() == array + 6);

  Span<int> huge = s.subspan(2, static_cast<std::size_t>(-1));  // no overflow in offset + count
  CHECK(huge.size() == 4);

  Span<int> nested = a.subspan(1, 5);
  CHECK(nested.data() == array + 2);
  CHECK(nested.size() == 2);
}

namespace {
int g_span_array[3] = {1, 2, 3};
void spanOutOfRange() {
  const Span<int> s = g_span_array;
  (void)s[3];
}
void spanInRange() {
  const Span<int> s = g_span_array;
  (void)s[2];
}
void emptySpanIndex() {
  const Span<int> s;
  (void)s[0];
}
}  // namespace

TEST_CASE("Span bounds-checks its index operator", "[core][span]") {
  CHECK(assertFires(spanOutOfRange));
  CHECK_FALSE(assertFires(spanInRange));
  CHECK(assertFires(emptySpanIndex));
}

TEST_CASE("FixedVector init takes its storage from an arena", "[core][fixed_vector]") {
  alignas(64) unsigned char buffer[1024];
  Arena arena(buffer, sizeof(buffer));
  FixedVector<Item> a;
  CHECK(a.capacity() == 0);
  CHECK(a.pushBack(Item{1, 1.0}) == Status::kCapacityExceeded);  // not initialized: no room

  REQUIRE(a.init(arena, 10) == Status::kOk);
  CHECK(a.capacity() == 10);
  CHECK(a.size() == 0);
  CHECK(a.empty());
  CHECK_FALSE(a.full());
  CHECK(a.available() == 10);
  CHECK(arena.used() >= 10 * sizeof(Item));
  const std::uintptr_t a_begin = reinterpret_cast<std::uintptr_t>(a.data());
  CHECK(a_begin >= reinterpret_cast<std::uintptr_t>(buffer));
  CHECK(a_begin % alignof(Item) == 0);

  FixedVector<std::uint16_t> b;
  REQUIRE(b.init(arena, 7) == Status::kOk);
  for (int i = 0; i < 10; ++i) REQUIRE(a.pushBack(Item{i, i * 0.5}) == Status::kOk);
  for (std::uint16_t i = 0; i < 7; ++i) REQUIRE(b.pushBack(static_cast<std::uint16_t>(1000 + i)) == Status::kOk);
  // Storage of the two does not overlap.
  for (int i = 0; i < 10; ++i) CHECK(a[static_cast<std::size_t>(i)] == Item{i, i * 0.5});
  for (std::uint16_t i = 0; i < 7; ++i) CHECK(b[i] == 1000 + i);
  CHECK(a.full());
  CHECK(b.full());

  FixedVector<Item> zero;
  CHECK(zero.init(arena, 0) == Status::kOk);
  CHECK(zero.capacity() == 0);
  CHECK(zero.pushBack(Item{}) == Status::kCapacityExceeded);
}

TEST_CASE("FixedVector init fails cleanly when the arena is too small", "[core][fixed_vector]") {
  alignas(64) unsigned char buffer[64];
  Arena arena(buffer, sizeof(buffer));
  FixedVector<double> v;
  CHECK(v.init(arena, 9) == Status::kOutOfMemory);
  CHECK(v.capacity() == 0);
  CHECK(v.size() == 0);
  CHECK(v.pushBack(1.0) == Status::kCapacityExceeded);
  CHECK(arena.failed());
}

TEST_CASE("FixedVector on a counting arena only counts", "[core][fixed_vector]") {
  Arena counting;
  FixedVector<double> v;
  CHECK(v.init(counting, 100) == Status::kOk);
  CHECK(counting.used() >= 100 * sizeof(double));
  CHECK_FALSE(counting.failed());
  CHECK(v.capacity() == 0);
  CHECK(v.pushBack(1.0) == Status::kCapacityExceeded);

  // The counted size is enough for the real thing.
  alignas(64) static unsigned char storage[2048];
  REQUIRE(counting.used() + 7 <= sizeof(storage));
  Arena real(storage + 7, counting.used());
  FixedVector<double> w;
  CHECK(w.init(real, 100) == Status::kOk);
  CHECK(w.capacity() == 100);
}

TEST_CASE("FixedVector behaves like std::vector within its capacity", "[core][fixed_vector]") {
  alignas(64) static unsigned char buffer[4096];
  std::mt19937 rng(2024);
  std::uniform_int_distribution<int> op(0, 99);
  for (const std::size_t capacity : {std::size_t(1), std::size_t(5), std::size_t(37)}) {
    Arena arena(buffer + 3, sizeof(buffer) - 3);
    FixedVector<Item> v;
    REQUIRE(v.init(arena, capacity) == Status::kOk);
    std::vector<Item> model;
    int exceeded = 0;
    for (int step = 0; step < 4000; ++step) {
      // Alternate growing and shrinking phases so the vector both fills up and empties.
      const bool growing = (step / 250) % 2 == 0;
      int o = op(rng);
      if (growing && o >= 55 && o < 85 && o % 3 != 0) o = 0;  // mostly push
      INFO("capacity " << capacity << " step " << step << " op " << o);
      if (o < 55) {
        const Item item{step, step * 0.25};
        const Status s = v.pushBack(item);
        if (model.size() == capacity) {
          REQUIRE(s == Status::kCapacityExceeded);
          ++exceeded;
        } else {
          REQUIRE(s == Status::kOk);
          model.push_back(item);
        }
      } else if (o < 85) {
        if (!model.empty()) {
          v.popBack();
          model.pop_back();
        }
      } else if (o < 95) {
        const std::size_t n = static_cast<std::size_t>(rng()) % (capacity + 4);
        v.truncate(n);
        if (n < model.size()) model.resize(n);
      } else if (o < 97) {
        v.clear();
        model.clear();
      } else if (!model.empty()) {
        const std::size_t i = static_cast<std::size_t>(rng()) % model.size();
        v[i].weight = -1.0 * step;
        model[i].weight = -1.0 * step;
      }
      REQUIRE(sameContents(v, model));
      REQUIRE(v.size() == model.size());
      REQUIRE(v.capacity() == capacity);
      REQUIRE(v.available() == capacity - model.size());
      REQUIRE(v.full() == (model.size() == capacity));
      REQUIRE(v.empty() == model.empty());
      if (!model.empty()) REQUIRE(v.back() == model.back());
      const Span<const Item> span = static_cast<const FixedVector<Item>&>(v).span();
      REQUIRE(span.size() == model.size());
      REQUIRE(span.data() == v.data());
    }
    CHECK(exceeded > 0);  // the capacity limit was actually exercised
  }
}

TEST_CASE("FixedVector past capacity returns kCapacityExceeded and leaves contents unchanged",
          "[core][fixed_vector]") {
  alignas(64) unsigned char buffer[256];
  Arena arena(buffer, sizeof(buffer));
  FixedVector<int> v;
  REQUIRE(v.init(arena, 4) == Status::kOk);
  for (int i = 0; i < 4; ++i) REQUIRE(v.pushBack(i * 7) == Status::kOk);
  const std::size_t used = arena.used();
  for (int k = 0; k < 3; ++k) CHECK(v.pushBack(99) == Status::kCapacityExceeded);
  CHECK(v.size() == 4);
  for (int i = 0; i < 4; ++i) CHECK(v[static_cast<std::size_t>(i)] == i * 7);
  CHECK(arena.used() == used);  // no hidden allocation
  v.truncate(10);  // truncate never grows
  CHECK(v.size() == 4);
  v.truncate(2);
  CHECK(v.size() == 2);
  CHECK(v.pushBack(5) == Status::kOk);
  CHECK(v[2] == 5);
  Span<int> s = v.span();
  s[0] = -3;
  CHECK(v[0] == -3);
}

namespace {
alignas(64) unsigned char g_fv_buffer[128];
FixedVector<int>* g_fv = nullptr;
void popEmpty() { g_fv->popBack(); }
void indexPastSize() { (void)(*g_fv)[g_fv->size()]; }
void backOfEmpty() { (void)g_fv->back(); }
void indexInRange() { (void)(*g_fv)[0]; }
}  // namespace

TEST_CASE("FixedVector asserts on misuse", "[core][fixed_vector]") {
  Arena arena(g_fv_buffer, sizeof(g_fv_buffer));
  static FixedVector<int> v;  // static: the assert path longjmps
  REQUIRE(v.init(arena, 4) == Status::kOk);
  g_fv = &v;
  CHECK(assertFires(popEmpty));
  CHECK(assertFires(backOfEmpty));
  CHECK(assertFires(indexPastSize));
  REQUIRE(v.pushBack(1) == Status::kOk);
  CHECK_FALSE(assertFires(indexInRange));
  CHECK(assertFires(indexPastSize));
  CHECK(v.size() == 1);
  g_fv = nullptr;
}
