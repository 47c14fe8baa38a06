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

std::size_t MinimumDegree::requiredBytes(std::uint32_t max_variables) {
  Arena counter;
  MinimumDegree probe;
  (void)probe.init(counter, max_variables);
  return counter.used();
}

Status MinimumDegree::init(Arena& arena, std::uint32_t max_variables) {
  const std::uint32_t words = (max_variables + 63) / 64;
  adjacency_ = arena.allocate<std::uint64_t>(static_cast<std::size_t>(words) * max_variables);
  key_ = arena.allocate<std::uint32_t>(max_variables);
  capacity_ = 0;
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  capacity_ = max_variables;
  words_ = words;
  return Status::kOk;
}

namespace {

int lowestBit(std::uint64_t word) { return __builtin_ctzll(word); }

// A variable's key orders the candidates: its degree, with the last group above every other
// variable and eliminated ones above all.
constexpr std::uint32_t kLastGroupBit = 0x80000000u;
constexpr std::uint32_t kEliminated = 0xFFFFFFFFu;

}  // namespace

Status MinimumDegree::compute(const LinearSystem& system, Span<const std::uint8_t> last_group,
                              Ordering* out) {
  const std::uint32_t n = system.numVariables();
  if (out == nullptr) return Status::kInvalidArgument;
  if (n > capacity_ || n > out->capacity_) return Status::kCapacityExceeded;
  if (!last_group.empty() && last_group.size() != n) return Status::kInvalidArgument;
  const std::uint32_t words = (n + 63) / 64;
  auto row = [&](std::uint32_t v) { return adjacency_ + static_cast<std::size_t>(v) * words_; };

  for (std::uint32_t v = 0; v < n; ++v) {
    std::uint64_t* r = row(v);
    for (std::uint32_t w = 0; w < words; ++w) r[w] = 0;
  }
  for (std::uint32_t f = 0; f < system.numFactors(); ++f) {
    const FactorView view = system.factor(f);
    for (std::uint32_t a = 0; a < view.num_keys; ++a)
      for (std::uint32_t b = 0; b < view.num_keys; ++b)
        if (a != b) row(view.keys[a])[view.keys[b] / 64] |= std::uint64_t(1) << (view.keys[b] % 64);
  }
  // Degree = total dimension of the neighbours: the width of the frontal block this variable
  // would create, which is what the QR's cost grows with. (Below 2^31: at most 255 per variable.)
  auto dimensionOf = [&](const std::uint64_t* r) {
    std::uint32_t total = 0;
    for (std::uint32_t w = 0; w < words; ++w)
      for (std::uint64_t bits = r[w]; bits != 0; bits &= bits - 1)
        total += system.dim(w * 64 + static_cast<std::uint32_t>(lowestBit(bits)));
    return total;
  };
  for (std::uint32_t v = 0; v < n; ++v)
    key_[v] = dimensionOf(row(v)) | (!last_group.empty() && last_group[v] != 0 ? kLastGroupBit : 0);

  for (std::uint32_t step = 0; step < n; ++step) {
    // The least key: least degree, from the first group while it lasts; ties to the lowest index.
    std::uint32_t best = 0;
    for (std::uint32_t v = 1; v < n; ++v)
      if (key_[v] < key_[best]) best = v;
    out->order_[step] = best;
    out->position_[best] = step;
    key_[best] = kEliminated;
    // Eliminating `best` joins its neighbours into a clique and removes it from the graph. Each
    // neighbour's degree changes by what it gains (best's other neighbours it did not have) and
    // loses (best itself): exact integer updates, the same as recounting.
    const std::uint64_t* rb = row(best);
    const std::uint32_t best_dim = system.dim(best);
    for (std::uint32_t w = 0; w < words; ++w) {
      for (std::uint64_t bits = rb[w]; bits != 0; bits &= bits - 1) {
        const std::uint32_t u = w * 64 + static_cast<std::uint32_t>(lowestBit(bits));
        std::uint64_t* ru = row(u);
        ru[u / 64] |= std::uint64_t(1) << (u % 64);  // so that u does not count itself as gained
        std::uint32_t gained = 0;
        for (std::uint32_t x = 0; x < words; ++x) {
          for (std::uint64_t add = rb[x] & ~ru[x]; add != 0; add &= add - 1)
            gained += system.dim(x * 64 + static_cast<std::uint32_t>(lowestBit(add)));
          ru[x] |= rb[x];
        }
        ru[u / 64] &= ~(std::uint64_t(1) << (u % 64));
        ru[best / 64] &= ~(std::uint64_t(1) << (best % 64));
        key_[u] = key_[u] + gained - best_dim;
      }
    }
  }
  out->size_ = n;
  return Status::kOk;
}

}  // namespace ddfsam::linear
