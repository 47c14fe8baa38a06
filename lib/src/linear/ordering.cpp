#include "ddfsam/linear/ordering.hpp"

namespace ddfsam::linear {

Status Ordering::init(Arena& arena, std::uint32_t max_variables) {
  order_ = arena.allocate<VarIndex>(max_variables);
  position_ = arena.allocate<std::uint32_t>(max_variables);
  size_ = 0;
  capacity_ = 0;
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  capacity_ = max_variables;
  return Status::kOk;
}

Status Ordering::set(Span<const VarIndex> order) {
  if (order.size() > capacity_) return Status::kCapacityExceeded;
  const std::uint32_t n = static_cast<std::uint32_t>(order.size());
  // Validate as a permutation before touching anything.
  for (std::uint32_t i = 0; i < n; ++i) position_[i] = n;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (order[i] >= n || position_[order[i]] != n) {
      size_ = 0;
      return Status::kInvalidArgument;
    }
    position_[order[i]] = i;
  }
  for (std::uint32_t i = 0; i < n; ++i) order_[i] = order[i];
  size_ = n;
  return Status::kOk;
}

Status Ordering::setNatural(std::uint32_t count) {
  if (count > capacity_) return Status::kCapacityExceeded;
  for (std::uint32_t i = 0; i < count; ++i) order_[i] = position_[i] = i;
  size_ = count;
  return Status::kOk;
}

namespace {

// A variable's key orders the candidates: its degree, with the last group above every other
// variable and eliminated ones above all.
constexpr std::uint32_t kLastGroupBit = 0x80000000u;
constexpr std::uint32_t kEliminated = 0xFFFFFFFFu;
// The count of an element merged into a newer one: its pool entries are garbage and its
// first names the newer one. A live count is below 2^31 (at most the variables).
constexpr std::uint32_t kAbsorbed = 0xFFFFFFFFu;
constexpr std::uint32_t kSeen = 0x80000000u;  // a live count's flag while resolve() runs
// stale_: what a variable's key is.
constexpr std::uint8_t kExact = 0;
constexpr std::uint8_t kLowerBound = 1;  // at most the exact key
constexpr std::uint8_t kUnknown = 2;     // last group, while the first lasts: recounted after

// Whether a MinimumDegree for `c` can be laid out: element ids and pool positions in 32 bits, the
// byte count in std::size_t (32 bits on the embedded targets).
bool validCapacity(const LinearSystemCapacity& c) {
  const std::uint64_t elements = std::uint64_t(c.max_factors) + c.max_variables;
  const std::uint64_t pool = std::uint64_t(c.max_keys) + c.max_variables;
  if (c.max_variables > MinimumDegree::kMaxVariables || elements > 0xFFFFFFFFu || pool > 0xFFFFFFFFu) return false;
  // In 4-byte entries: seven per variable, two per element, the incidence and the pool (< 2^36).
  const std::uint64_t entries = 7 * std::uint64_t(c.max_variables) + 2 * elements + c.max_keys + pool;
  const std::uint64_t bytes = 4 * entries + c.max_variables + 64;  // the stale flags, alignment
  return bytes <= static_cast<std::size_t>(-1);
}

}  // namespace

std::size_t MinimumDegree::requiredBytes(const LinearSystemCapacity& capacity) {
  Arena counter;
  MinimumDegree probe;
  if (probe.init(counter, capacity) != Status::kOk || counter.failed()) return 0;
  return counter.used();
}

Status MinimumDegree::init(Arena& arena, const LinearSystemCapacity& capacity) {
  capacity_ = LinearSystemCapacity();
  pool_size_ = 0;
  if (!validCapacity(capacity)) return Status::kInvalidArgument;
  const std::size_t n = capacity.max_variables;
  const std::size_t elements = std::size_t(capacity.max_factors) + n;  // no wrap: validCapacity
  // The pool holds every live element's variables. At the start of each elimination their total
  // is at most the system's keys: the factors start with exactly that, and eliminating v replaces
  // its elements (each holding v) by their union less v, which is at least one entry shorter per
  // element absorbed. The new list is written while the absorbed ones are still read, so the pool
  // needs the live total plus the new list, at most max_keys + (max_variables - 1).
  const std::size_t pool = std::size_t(capacity.max_keys) + n;
  tree_ = arena.allocate<std::uint64_t>(2 * n);
  mark_ = arena.allocate<std::uint32_t>(n);
  vars_ = arena.allocate<List>(n);
  var_elements_ = arena.allocate<std::uint32_t>(capacity.max_keys);
  elements_ = arena.allocate<List>(elements);
  pool_ = arena.allocate<std::uint32_t>(pool);
  stale_ = arena.allocate<std::uint8_t>(n);
  if (arena.counting()) return arena.failed() ? Status::kInvalidArgument : Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  capacity_ = capacity;
  pool_size_ = static_cast<std::uint32_t>(pool);
  return Status::kOk;
}

std::uint32_t MinimumDegree::nextEpoch() {
  if (++epoch_ == 0) {  // on wrap-around, forget the old marks
    for (std::uint32_t v = 0; v < n_; ++v) mark_[v] = 0;
    epoch_ = 1;
  }
  return epoch_;
}

// The live element that `e` was merged into, halving the path on the way.
std::uint32_t MinimumDegree::root(std::uint32_t e) {
  while (elements_[e].count == kAbsorbed) {
    const std::uint32_t parent = elements_[e].first;
    if (elements_[parent].count == kAbsorbed) elements_[e].first = elements_[parent].first;
    e = elements_[e].first;
  }
  return e;
}

// Replaces v's list by the live elements its entries stand for, each once (an entry of an
// absorbed element stands for the element that absorbed it; several may stand for the same one).
// The list can only shrink. Elements are told apart by a flag in their count while this runs.
void MinimumDegree::resolve(VarIndex v) {
  std::uint32_t* list = var_elements_ + vars_[v].first;
  std::uint32_t kept = 0;
  for (std::uint32_t i = 0; i < vars_[v].count; ++i) {
    const std::uint32_t e = root(list[i]);
    if ((elements_[e].count & kSeen) != 0) continue;
    elements_[e].count |= kSeen;
    list[kept++] = e;
  }
  for (std::uint32_t i = 0; i < kept; ++i) elements_[list[i]].count &= ~kSeen;
  vars_[v].count = kept;
}

// Degree = total dimension of the neighbours: the width of the frontal block this variable would
// create, which is what the QR's cost grows with. The neighbours are the other variables of its
// elements, each counted once.
std::uint32_t MinimumDegree::degree(const LinearSystem& system, VarIndex v) {
  resolve(v);
  const std::uint32_t epoch = nextEpoch();
  mark_[v] = epoch;
  std::uint32_t total = 0;
  const std::uint32_t* elements = var_elements_ + vars_[v].first;
  for (std::uint32_t i = 0; i < vars_[v].count; ++i) {
    const std::uint32_t* vars = pool_ + elements_[elements[i]].first;
    const std::uint32_t count = elements_[elements[i]].count;
    for (std::uint32_t j = 0; j < count; ++j) {
      if (mark_[vars[j]] == epoch) continue;
      mark_[vars[j]] = epoch;
      total += system.dim(vars[j]);
    }
  }
  return total;
}

// The tree of the least key: node n_ + v holds v's key and index as (key << 32 | v), node i below
// n_ the lesser of its children 2i and 2i+1, so node 1 holds the least key, ties to the lowest
// index: what a scan would find. (Every node below 2n_ has one parent and reaches 1, for any n_.)
// All the way up, without a branch: where a walk could stop is a coin toss.
void MinimumDegree::setKey(VarIndex v, std::uint32_t key) {
  std::uint32_t i = n_ + v;
  tree_[i] = std::uint64_t(key) << 32 | v;
  for (i >>= 1; i != 0; i >>= 1) {
    const std::uint64_t a = tree_[2 * i], b = tree_[2 * i + 1];
    tree_[i] = b < a ? b : a;
  }
}

// Compacts the live lists to the front of the pool. They lie in element order (the factors', then
// each new element's appended after everything before it) and compaction keeps that order, so
// every list moves down or stays: a forward copy is safe.
void MinimumDegree::collect() {
  std::uint32_t write = 0;
  for (std::uint32_t e = 0; e < num_elements_; ++e) {
    const std::uint32_t count = elements_[e].count;
    if (count == kAbsorbed) continue;
    const std::uint32_t read = elements_[e].first;
    if (read != write)
      for (std::uint32_t i = 0; i < count; ++i) pool_[write + i] = pool_[read + i];
    elements_[e].first = write;
    write += count;
  }
  pool_used_ = write;
  ++collections_;
}

Status MinimumDegree::compute(const LinearSystem& system, Span<const std::uint8_t> last_group,
                              Ordering* out) {
  const std::uint32_t n = system.numVariables();
  const std::uint32_t m = system.numFactors();
  if (out == nullptr) return Status::kInvalidArgument;
  if (n > capacity_.max_variables || n > out->capacity_ || m > capacity_.max_factors)
    return Status::kCapacityExceeded;
  if (!last_group.empty() && last_group.size() != n) return Status::kInvalidArgument;
  collections_ = 0;

  // The incidence both ways: element f is factor f, each variable lists its factors in order.
  for (std::uint32_t v = 0; v < n; ++v) vars_[v].count = 0;
  std::uint64_t keys = 0;
  for (std::uint32_t f = 0; f < m; ++f) {
    const FactorView view = system.factor(f);
    keys += view.num_keys;
    for (std::uint32_t k = 0; k < view.num_keys; ++k) ++vars_[view.keys[k]].count;
  }
  if (keys > capacity_.max_keys) return Status::kCapacityExceeded;
  n_ = n;
  std::uint32_t first = 0;
  for (std::uint32_t v = 0; v < n; ++v) {
    vars_[v].first = first;
    first += vars_[v].count;
    vars_[v].count = 0;
  }
  pool_used_ = 0;
  for (std::uint32_t f = 0; f < m; ++f) {
    const FactorView view = system.factor(f);
    elements_[f].first = pool_used_;
    elements_[f].count = view.num_keys;
    for (std::uint32_t k = 0; k < view.num_keys; ++k) {
      const VarIndex v = view.keys[k];
      pool_[pool_used_++] = v;
      var_elements_[vars_[v].first + vars_[v].count++] = f;
    }
  }
  num_elements_ = m;
  for (std::uint32_t v = 0; v < n; ++v) mark_[v] = 0;
  epoch_ = 0;
  auto group = [&](VarIndex v) { return !last_group.empty() && last_group[v] != 0 ? kLastGroupBit : 0u; };
  std::uint32_t first_group_left = 0;
  for (std::uint32_t v = 0; v < n; ++v) {
    tree_[n + v] = std::uint64_t(degree(system, v) | group(v)) << 32 | v;
    stale_[v] = kExact;
    if (group(v) == 0) ++first_group_left;
  }
  for (std::uint32_t i = n; i-- > 1;) tree_[i] = tree_[2 * i + 1] < tree_[2 * i] ? tree_[2 * i + 1] : tree_[2 * i];

  for (std::uint32_t step = 0; step < n; ++step) {
    // The least key: least degree, from the first group while it lasts; ties to the lowest index.
    // A stale key (below) is a lower bound of the exact one: if it is the least, its exact key is
    // counted and the least taken again. An exact least key is below or equal to every other
    // variable's bound, hence to its exact key: the variable an exact scan would pick.
    VarIndex best = least();
    while (stale_[best] != kExact) {
      stale_[best] = kExact;
      setKey(best, degree(system, best) | group(best));
      best = least();
    }
    out->order_[step] = best;
    out->position_[best] = step;
    setKey(best, kEliminated);
    if (group(best) == 0 && --first_group_left == 0) {
      // The last group's turn: the keys left unknown meanwhile are counted now.
      for (VarIndex v = 0; v < n; ++v) {
        if (stale_[v] != kUnknown) continue;
        stale_[v] = kExact;
        setKey(v, degree(system, v) | group(v));
      }
    }

    // Eliminating `best` merges its elements into one: their variables less `best`, the clique
    // the elimination graph would get. Room for it first: at most the other variables of those
    // elements, and at most the variables left.
    resolve(best);
    const std::uint32_t* elements = var_elements_ + vars_[best].first;
    const std::uint32_t count = vars_[best].count;
    std::uint64_t bound = 0;
    for (std::uint32_t i = 0; i < count; ++i) bound += elements_[elements[i]].count - 1;  // each holds best
    if (bound > n - 1 - step) bound = n - 1 - step;
    if (bound > pool_size_ - pool_used_) {
      collect();
      if (bound > pool_size_ - pool_used_) {  // never within capacity: see init()
        out->size_ = 0;
        return Status::kOutOfMemory;
      }
    }
    const std::uint32_t start = pool_used_;
    const std::uint32_t epoch = nextEpoch();
    mark_[best] = epoch;
    std::uint32_t merged_dim = 0;
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::uint32_t* vars = pool_ + elements_[elements[i]].first;
      const std::uint32_t size = elements_[elements[i]].count;
      for (std::uint32_t j = 0; j < size; ++j) {
        if (mark_[vars[j]] == epoch) continue;
        mark_[vars[j]] = epoch;
        pool_[pool_used_++] = vars[j];
        merged_dim += system.dim(vars[j]);
      }
    }
    // The absorbed elements point to the new one. Each variable of the new element had one of
    // them in its list, so its entries stand for the new element from now on: no list grows
    // (resolve()). If best had no neighbours, they held best alone and nothing else refers to them.
    vars_[best].count = 0;
    for (std::uint32_t i = 0; i < count; ++i) elements_[elements[i]].count = kAbsorbed;
    if (pool_used_ == start) continue;
    const std::uint32_t merged = num_elements_++;
    for (std::uint32_t i = 0; i < count; ++i) elements_[elements[i]].first = merged;
    elements_[merged].first = start;
    elements_[merged].count = pool_used_ - start;
    // Only these variables' neighbourhoods changed; each one's degree is counted again once it
    // could be the least (above). Until then a lower bound stands in: it lost `best` and nothing
    // else, and it neighbours the rest of the new element. The last group's degrees cannot matter
    // before the first group is done: they are left unknown until then.
    const std::uint32_t best_dim = system.dim(best);
    for (std::uint32_t i = start; i < pool_used_; ++i) {
      const VarIndex u = pool_[i];
      if (first_group_left != 0 && group(u) != 0) {
        stale_[u] = kUnknown;
        continue;
      }
      const std::uint32_t old = key(u) & ~kLastGroupBit;
      std::uint32_t lower = old > best_dim ? old - best_dim : 0;
      if (lower < merged_dim - system.dim(u)) lower = merged_dim - system.dim(u);
      stale_[u] = kLowerBound;
      setKey(u, lower | group(u));
    }
  }
  out->size_ = n;
  return Status::kOk;
}

}  // namespace ddfsam::linear
