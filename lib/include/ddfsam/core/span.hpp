// Span<T>: a non-owning view of contiguous items (pointer + count), bounds-checked on access.
#pragma once

#include <cstddef>

#include "ddfsam/core/assert.hpp"

namespace ddfsam {

template <typename T>
class Span {
 public:
  Span() = default;
  Span(T* data, std::size_t size) : data_(data), size_(size) {}
  template <std::size_t N>
  Span(T (&array)[N]) : data_(array), size_(N) {}  // NOLINT: implicit by design

  T* data() const { return data_; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  T& operator[](std::size_t i) const {
    DDF_ASSERT(i < size_);
    return data_[i];
  }
  T* begin() const { return data_; }
  T* end() const { return data_ + size_; }
  /// Items [offset, offset + count), clamped to the span.
  Span subspan(std::size_t offset, std::size_t count) const {
    if (offset > size_) offset = size_;
    if (count > size_ - offset) count = size_ - offset;
    return Span(data_ + offset, count);
  }
  operator Span<const T>() const { return Span<const T>(data_, size_); }  // NOLINT

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace ddfsam
