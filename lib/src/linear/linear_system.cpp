#include "ddfsam/linear/linear_system.hpp"

namespace ddfsam::linear {

std::size_t LinearSystem::requiredBytes(const LinearSystemCapacity& capacity) {
  Arena counter;
  LinearSystem probe;
  (void)probe.init(counter, capacity);
  return counter.used();
}

Status LinearSystem::init(Arena& arena, const LinearSystemCapacity& capacity) {
  initialized_ = false;
  capacity_ = capacity;
  dims_ = arena.allocate<std::uint8_t>(capacity.max_variables);
  offsets_ = arena.allocate<std::uint32_t>(capacity.max_variables + 1);
  headers_ = arena.allocate<Header>(capacity.max_factors);
  keys_ = arena.allocate<VarIndex>(capacity.max_keys);
  scalars_ = arena.allocate<Scalar>(capacity.max_scalars);
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  num_variables_ = 0;
  offsets_[0] = 0;
  clearFactors();
  initialized_ = true;
  return Status::kOk;
}

Status LinearSystem::setVariables(Span<const std::uint8_t> dims) {
  if (!initialized_) return Status::kNotInitialized;
  if (dims.size() > capacity_.max_variables) return Status::kCapacityExceeded;
  for (std::uint8_t d : dims)
    if (d == 0) return Status::kInvalidArgument;
  num_variables_ = static_cast<std::uint32_t>(dims.size());
  offsets_[0] = 0;
  for (std::uint32_t v = 0; v < num_variables_; ++v) {
    dims_[v] = dims[v];
    offsets_[v + 1] = offsets_[v] + dims[v];
  }
  clearFactors();
  return Status::kOk;
}

void LinearSystem::clearFactors() {
  num_factors_ = 0;
  num_keys_ = 0;
  num_scalars_ = 0;
}

Status LinearSystem::addFactor(Span<const VarIndex> keys, std::uint32_t rows, FactorView* out) {
  if (!initialized_) return Status::kNotInitialized;
  if (out == nullptr || keys.empty() || rows == 0) return Status::kInvalidArgument;
  std::uint32_t cols = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] >= num_variables_) return Status::kNotFound;
    for (std::size_t j = 0; j < i; ++j)
      if (keys[j] == keys[i]) return Status::kInvalidArgument;
    cols += dims_[keys[i]];
  }
  const std::size_t scalars = static_cast<std::size_t>(rows) * (cols + 1);
  if (num_factors_ == capacity_.max_factors || keys.size() > capacity_.max_keys - num_keys_ ||
      scalars > capacity_.max_scalars - num_scalars_) {
    return Status::kCapacityExceeded;
  }
  Header& h = headers_[num_factors_++];
  h.first_key = num_keys_;
  h.num_keys = static_cast<std::uint32_t>(keys.size());
  h.rows = rows;
  h.cols = cols;
  h.data = num_scalars_;
  for (std::size_t i = 0; i < keys.size(); ++i) keys_[num_keys_ + i] = keys[i];
  num_keys_ += h.num_keys;
  for (std::size_t i = 0; i < scalars; ++i) scalars_[num_scalars_ + i] = 0;
  num_scalars_ += scalars;
  *out = factor(num_factors_ - 1);
  return Status::kOk;
}

void LinearSystem::columnSquaredNorms(Scalar* out) const {
  for (std::uint32_t i = 0; i < totalDim(); ++i) out[i] = 0;
  for (std::uint32_t f = 0; f < num_factors_; ++f) {
    const FactorView view = factor(f);
    for (std::uint32_t k = 0, col = 0; k < view.num_keys; ++k) {
      const VarIndex v = view.keys[k];
      Scalar* o = out + offsets_[v];
      for (std::uint32_t j = 0; j < dims_[v]; ++j)
        for (std::uint32_t r = 0; r < view.rows; ++r) o[j] += view.at(r, col + j) * view.at(r, col + j);
      col += dims_[v];
    }
  }
}

Scalar LinearSystem::residualSquaredNorm(const Scalar* x) const {
  Scalar total = 0;
  for (std::uint32_t f = 0; f < num_factors_; ++f) {
    const FactorView view = factor(f);
    for (std::uint32_t r = 0; r < view.rows; ++r) {
      Scalar e = -view.rhs(r);
      std::uint32_t col = 0;
      for (std::uint32_t k = 0; k < view.num_keys; ++k) {
        const VarIndex v = view.keys[k];
        const Scalar* xv = x + offsets_[v];
        for (std::uint32_t j = 0; j < dims_[v]; ++j) e += view.at(r, col + j) * xv[j];
        col += dims_[v];
      }
      total += e * e;
    }
  }
  return total;
}

}  // namespace ddfsam::linear
