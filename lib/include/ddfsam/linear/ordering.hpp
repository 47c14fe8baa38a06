// Elimination orderings for the sparse solver. An Ordering lists the variables in the order they
// are eliminated; the fill it causes decides the solver's cost. The minimum-degree heuristic here
// works on the variable graph with degrees weighted by variable dimension, on memory fixed at init,
// and can be told to keep a group of variables last (condensing needs poses first, landmarks last).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/linear/linear_system.hpp"

namespace ddfsam::linear {

class Ordering {
 public:
  Status init(Arena& arena, std::uint32_t max_variables);

  /// Sets the order explicitly: `order` must be a permutation of 0..order.size()-1.
  Status set(Span<const VarIndex> order);
  /// The natural order 0, 1, ..., count-1.
  Status setNatural(std::uint32_t count);

  std::uint32_t size() const { return size_; }
  /// The variable eliminated at step `step`.
  VarIndex at(std::uint32_t step) const { return order_[step]; }
  /// The step at which variable `v` is eliminated.
  std::uint32_t position(VarIndex v) const { return position_[v]; }

 private:
  friend class MinimumDegree;
  VarIndex* order_ = nullptr;
  std::uint32_t* position_ = nullptr;
  std::uint32_t capacity_ = 0;
  std::uint32_t size_ = 0;
};

/// Minimum-degree ordering on an explicit adjacency bitset: memory max_variables^2 / 8 bytes,
/// time O(n^2 * average degree / 64) words. Meant for the problem sizes one robot holds (a few
/// hundred to a few thousand variables); ties go to the lowest index, so it is deterministic.
class MinimumDegree {
 public:
  static std::size_t requiredBytes(std::uint32_t max_variables);
  Status init(Arena& arena, std::uint32_t max_variables);

  /// Orders the variables of `system`. If `last_group` is non-empty (one flag per variable), every
  /// variable with a nonzero flag is eliminated after every variable without one.
  Status compute(const LinearSystem& system, Span<const std::uint8_t> last_group, Ordering* out);

 private:
  std::uint64_t* adjacency_ = nullptr;  // row v: neighbours of v
  std::uint32_t* key_ = nullptr;        // see compute()
  std::uint32_t capacity_ = 0;
  std::uint32_t words_ = 0;
};

}  // namespace ddfsam::linear
