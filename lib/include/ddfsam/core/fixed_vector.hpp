// FixedVector<T>: a vector whose storage is fixed at init (carved from an Arena). The capacity is
// a run-time value, so APIs take FixedVector<T>& without templating on a size. Growing past it
// returns kCapacityExceeded and changes nothing.
#pragma once

#include <cstddef>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/assert.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam {

template <typename T>
class FixedVector {
 public:
  FixedVector() = default;

  /// Takes storage for `capacity` items from `arena`. On a counting arena this only counts.
  Status init(Arena& arena, std::size_t capacity) {
    data_ = arena.allocate<T>(capacity);
    size_ = 0;
    if (data_ == nullptr && capacity > 0 && !arena.counting()) {
      capacity_ = 0;
      return Status::kOutOfMemory;
    }
    capacity_ = arena.counting() ? 0 : capacity;
    return Status::kOk;
  }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return capacity_; }
  std::size_t available() const { return capacity_ - size_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == capacity_; }

  [[nodiscard]] Status pushBack(const T& item) {
    if (size_ == capacity_) return Status::kCapacityExceeded;
    data_[size_++] = item;
    return Status::kOk;
  }
  void popBack() {
    DDF_ASSERT(size_ > 0);
    --size_;
  }
  /// Shrinks to `size` items (never grows).
  void truncate(std::size_t size) {
    if (size < size_) size_ = size;
  }
  void clear() { size_ = 0; }

  T& operator[](std::size_t i) {
    DDF_ASSERT(i < size_);
    return data_[i];
  }
  const T& operator[](std::size_t i) const {
    DDF_ASSERT(i < size_);
    return data_[i];
  }
  T& back() {
    DDF_ASSERT(size_ > 0);
    return data_[size_ - 1];
  }
  T* data() { return data_; }
  const T* data() const { return data_; }
  T* begin() { return data_; }
  T* end() { return data_ + size_; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }
  Span<T> span() { return Span<T>(data_, size_); }
  Span<const T> span() const { return Span<const T>(data_, size_); }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace ddfsam
