// Arena: a bump allocator over one buffer the caller owns. It is how the library gets all of its
// memory: a module lays itself out with allocate<T>() at init and never frees piecewise.
// An arena constructed without a buffer only counts bytes; running the same layout code against
// it is how requiredBytes() is computed, so the size and the layout can never disagree.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>

namespace ddfsam {

class Arena {
 public:
  /// A counting arena: allocations succeed and return nullptr; used() reports what is needed.
  Arena() = default;
  /// An arena over [buffer, buffer + bytes). The buffer must outlive every allocation.
  Arena(void* buffer, std::size_t bytes) : base_(static_cast<unsigned char*>(buffer)), capacity_(bytes) {}

  bool counting() const { return base_ == nullptr; }

  /// Raw, aligned storage. Returns nullptr if it does not fit (or always, when counting: then
  /// check failed() instead). `alignment` must be a power of two.
  void* allocateBytes(std::size_t bytes, std::size_t alignment);

  /// Storage for `count` default-constructed T. T must be trivially destructible: the arena
  /// never runs destructors.
  template <typename T>
  T* allocate(std::size_t count) {
    if (count > static_cast<std::size_t>(-1) / sizeof(T)) {  // the byte count would wrap
      failed_ = true;
      return nullptr;
    }
    void* raw = allocateBytes(sizeof(T) * count, alignof(T));
    if (raw == nullptr) return nullptr;
    T* items = static_cast<T*>(raw);
    for (std::size_t i = 0; i < count; ++i) new (items + i) T();
    return items;
  }

  /// Bytes handed out so far, alignment padding included.
  std::size_t used() const { return offset_; }
  /// The largest used() ever seen (rewinds do not lower it).
  std::size_t highWater() const { return high_water_; }
  std::size_t capacity() const { return capacity_; }
  std::size_t remaining() const { return counting() ? 0 : capacity_ - offset_; }
  /// True once an allocation did not fit (a real arena) — sticky until reset().
  bool failed() const { return failed_; }

  /// A point to rewind to: scratch memory taken after mark() is given back by rewind(mark).
  std::size_t mark() const { return offset_; }
  void rewind(std::size_t mark) {
    if (mark <= offset_) offset_ = mark;
  }
  void reset() {
    offset_ = 0;
    failed_ = false;
  }

 private:
  unsigned char* base_ = nullptr;
  std::size_t capacity_ = 0;
  std::size_t offset_ = 0;
  std::size_t high_water_ = 0;
  bool failed_ = false;
};

}  // namespace ddfsam
