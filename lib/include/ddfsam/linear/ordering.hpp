// Elimination orderings for the sparse solver. An Ordering lists the variables in the order they
// are eliminated; the fill it causes decides the solver's cost. The minimum-degree heuristic here
// works on the quotient graph of the factors with degrees weighted by variable dimension, on memory
// fixed at init, and can be told to keep a group of variables last (condensing needs poses first,
// landmarks last).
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

/// Minimum-degree ordering on the quotient graph: every factor of the system is an element (a
/// clique of its keys) and eliminating a variable merges its elements into one, so the graph never
/// grows. Degrees are exact integers: the total dimension of a variable's neighbours in the
/// elimination graph. Ties go to the lowest index, so it is deterministic, and the order is the
/// one a recount of every degree after every elimination would give.
///
/// Memory is linear in the capacity it is sized for: 41 bytes per variable, 8 per factor and 8 per
/// key (max_variables, max_factors, max_keys), plus at most 22 of alignment: the incidence both
/// ways (variable -> elements, element -> variables), room for the elements elimination creates,
/// and per-variable headers (degree, a tree of the least degree, a marker, list bounds).
/// Time: O(sum over factors of num_keys^2) to start; eliminating v costs the sizes of its elements
/// plus O(log n) per variable of the new element. A degree is recounted (the sizes of the
/// variable's elements) only when it could be the least; until then a lower bound stands in.
class MinimumDegree {
 public:
  /// Bytes for a MinimumDegree that orders any system within `capacity` (max_scalars is not used).
  /// 0 if a size does not fit in std::size_t or the indices in 32 bits, or if max_variables is
  /// above kMaxVariables.
  static std::size_t requiredBytes(const LinearSystemCapacity& capacity);
  /// kInvalidArgument where requiredBytes() is 0, kOutOfMemory if the arena is too small.
  Status init(Arena& arena, const LinearSystemCapacity& capacity);

  /// The most variables: weighted degrees (at most 255 per neighbour) stay below 2^31, under the
  /// bit that puts the last group last.
  static constexpr std::uint32_t kMaxVariables = 1 + 0x7FFFFFFFu / 255;

  /// Orders the variables of `system`. If `last_group` is non-empty (one flag per variable), every
  /// variable with a nonzero flag is eliminated after every variable without one.
  /// kCapacityExceeded if the system or `out` exceeds what they were sized for.
  Status compute(const LinearSystem& system, Span<const std::uint8_t> last_group, Ordering* out);

  /// How often the last compute() compacted its element pool (for tests and profiling).
  std::uint32_t collections() const { return collections_; }

 private:
  std::uint32_t degree(const LinearSystem& system, VarIndex v);
  std::uint32_t nextEpoch();
  std::uint32_t root(std::uint32_t e);
  void resolve(VarIndex v);
  std::uint32_t key(VarIndex v) const { return static_cast<std::uint32_t>(tree_[n_ + v] >> 32); }
  VarIndex least() const { return static_cast<VarIndex>(tree_[1]); }
  void setKey(VarIndex v, std::uint32_t key);
  void collect();

  std::uint64_t* tree_ = nullptr;           // 2 per variable: the keys (see compute()), the least
  std::uint32_t* mark_ = nullptr;           // per variable: == epoch_ when seen in the current pass
  struct List {
    std::uint32_t first;  // where it starts
    std::uint32_t count;  // how many
  };
  List* vars_ = nullptr;                    // per variable: its elements in var_elements_ (never grows)
  std::uint32_t* var_elements_ = nullptr;   // max_keys: the elements of each variable
  List* elements_ = nullptr;                // per element: its variables in the pool; count kAbsorbed:
                                            // merged into the element `first`
  std::uint32_t* pool_ = nullptr;           // max_keys + max_variables: the variables of each element
  std::uint8_t* stale_ = nullptr;           // per variable: whether its key is exact (see compute())
  LinearSystemCapacity capacity_;           // max_scalars unused
  std::uint32_t pool_size_ = 0;
  std::uint32_t pool_used_ = 0;     // end of the last list written
  std::uint32_t num_elements_ = 0;  // factors, then one per elimination that made a clique
  std::uint32_t n_ = 0;             // variables of the system being ordered
  std::uint32_t epoch_ = 0;
  std::uint32_t collections_ = 0;
};

}  // namespace ddfsam::linear
