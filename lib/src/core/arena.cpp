#include "ddfsam/core/arena.hpp"

namespace ddfsam {

void* Arena::allocateBytes(std::size_t bytes, std::size_t alignment) {
  if (alignment == 0 || (alignment & (alignment - 1)) != 0) {
    failed_ = true;
    return nullptr;
  }
  // Align the address, not the offset, so a caller buffer with any alignment works.
  const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(base_) + offset_;
  const std::size_t padding = (alignment - (start & (alignment - 1))) & (alignment - 1);
  if (counting()) {
    // Count the worst-case padding so that any real buffer of used() bytes, however aligned,
    // holds the same layout.
    const std::size_t room = static_cast<std::size_t>(-1) - offset_;
    if (alignment - 1 > room || bytes > room - (alignment - 1)) {  // the count would wrap
      failed_ = true;
      return nullptr;
    }
    offset_ += (alignment - 1) + bytes;
    if (offset_ > high_water_) high_water_ = offset_;
    return nullptr;
  }
  if (padding > capacity_ - offset_ || bytes > capacity_ - offset_ - padding) {
    failed_ = true;
    return nullptr;
  }
  void* result = base_ + offset_ + padding;
  offset_ += padding + bytes;
  if (offset_ > high_water_) high_water_ = offset_;
  return result;
}

}  // namespace ddfsam
