#include "ddfsam/linear/sparse_qr.hpp"

#include <cmath>
#include <cstring>

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/linear/householder.hpp"

namespace ddfsam::linear {

namespace {

constexpr std::uint32_t kContributionBit = 0x80000000u;
constexpr std::size_t kBlockAlign = 16;

std::size_t alignUp(std::size_t x, std::size_t a) { return (x + a - 1) & ~(a - 1); }

// A row block of the stack: what an original factor and a pending contribution have in common.
struct RowBlock {
  const VarIndex* keys;
  std::uint32_t num_keys;
  std::uint32_t rows;
  std::uint32_t cols;
  const Scalar* data;
  const std::uint32_t* leads;  // pending factors: each row's leading column (in the block's
                               // columns); original factors: null (dense over their keys)
};

}  // namespace

// A block: its keys, each row's leading column, then its rows.
std::size_t SparseQr::blockBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols) {
  return alignUp(sizeof(VarIndex) * num_keys, kBlockAlign) + alignUp(sizeof(std::uint32_t) * rows, kBlockAlign) +
         alignUp(sizeof(Scalar) * static_cast<std::size_t>(rows) * (cols + 1), kBlockAlign);
}

std::size_t SparseQr::denseWorkspaceBound(std::uint32_t total_dim, std::uint32_t max_factor_rows) {
  const std::size_t n = total_dim;
  const std::size_t s = sizeof(Scalar);
  // Conditionals of a dense R: n(n+1)/2 + n scalars and at most n keys each; live pending factors
  // of the same size again; the stack of one step with one factor's rows of headroom above the
  // n rows a compression leaves; the step's own outputs; alignment slack for every block.
  const std::size_t conditionals = s * (n * (n + 1) / 2 + n) + sizeof(VarIndex) * n * n;
  const std::size_t pending = conditionals;
  const std::size_t stack = s * (n + 1) * (2 * n + 1 + max_factor_rows);
  const std::size_t outputs = 2 * (s * (n + 1) * (n + 1) + sizeof(VarIndex) * n);
  const std::size_t column_scales = s * n + kBlockAlign;
  return column_scales + conditionals + pending + stack + outputs + 4 * kBlockAlign * (n + 2);
}

std::size_t SparseQr::requiredBytes(const SparseQrCapacity& capacity) {
  Arena counter;
  SparseQr probe;
  (void)probe.init(counter, capacity);
  return counter.used();
}

Status SparseQr::init(Arena& arena, const SparseQrCapacity& capacity) {
  factorized_ = false;
  const std::uint32_t nv = capacity.max_variables;
  conditionals_ = arena.allocate<Block>(nv);
  contributions_ = arena.allocate<Block>(nv);
  creation_ = arena.allocate<std::uint32_t>(2 * static_cast<std::size_t>(nv));
  head_ = arena.allocate<std::int32_t>(nv);
  next_ = arena.allocate<std::int32_t>(static_cast<std::size_t>(capacity.max_factors) + nv);
  column_ = arena.allocate<std::int32_t>(nv);
  separator_ = arena.allocate<VarIndex>(nv);
  workspace_ = static_cast<unsigned char*>(arena.allocateBytes(capacity.workspace_bytes, kBlockAlign));
  if (arena.counting()) return Status::kOk;
  if (arena.failed()) return Status::kOutOfMemory;
  capacity_ = capacity;
  workspace_bytes_ = capacity.workspace_bytes;
  high_water_ = 0;
  return Status::kOk;
}

const VarIndex* SparseQr::blockKeys(const Block& b) const {
  return reinterpret_cast<const VarIndex*>(workspace_ + b.offset);
}

std::uint32_t* SparseQr::blockLeads(const Block& b) const {
  return reinterpret_cast<std::uint32_t*>(workspace_ + b.offset + alignUp(sizeof(VarIndex) * b.num_keys, kBlockAlign));
}

Scalar* SparseQr::blockData(const Block& b) const {
  return reinterpret_cast<Scalar*>(workspace_ + b.offset + alignUp(sizeof(VarIndex) * b.num_keys, kBlockAlign) +
                                   alignUp(sizeof(std::uint32_t) * b.rows, kBlockAlign));
}

void SparseQr::compact() {
  // Slide every live block down over the dead ones, in creation order (offsets only decrease,
  // so memmove never overwrites a block not yet moved).
  std::size_t write = blocks_base_;
  for (std::uint32_t i = 0; i < num_created_; ++i) {
    const std::uint32_t id = creation_[i];
    Block& b = (id & kContributionBit) ? contributions_[id & ~kContributionBit] : conditionals_[id];
    if (!b.alive) continue;
    if (b.offset != write) std::memmove(workspace_ + write, workspace_ + b.offset, b.bytes);
    b.offset = write;
    write += b.bytes;
  }
  bottom_ = write;
}

Status SparseQr::allocateBlock(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols,
                               std::size_t reserved_top, Block* out) {
  const std::size_t bytes = blockBytes(num_keys, rows, cols);
  if (bytes > workspace_bytes_ - reserved_top - bottom_) return Status::kOutOfMemory;
  out->offset = bottom_;
  out->bytes = bytes;
  out->num_keys = num_keys;
  out->rows = rows;
  out->cols = cols;
  out->alive = 1;
  bottom_ += bytes;
  return Status::kOk;
}

Status SparseQr::factorize(const LinearSystem& system, const Ordering& ordering, const Scalar* damping,
                           const Scalar* column_squares) {
  factorized_ = false;
  if (workspace_ == nullptr) return Status::kNotInitialized;
  const std::uint32_t nv = system.numVariables();
  const std::uint32_t nf = system.numFactors();
  if (nv > capacity_.max_variables || nf > capacity_.max_factors) return Status::kCapacityExceeded;
  if (ordering.size() != nv) return Status::kInvalidArgument;
  system_ = &system;
  ordering_ = &ordering;
  residual_ = 0;
  // The first bytes of the workspace hold each unknown's column norm in the whole system (damping
  // included): the scale a pivot is judged against. A column of the current stack is no measure:
  // after earlier eliminations it can be pure rounding noise of a dependent column.
  const std::size_t norm_bytes = alignUp(sizeof(Scalar) * system.totalDim(), kBlockAlign);
  if (norm_bytes > workspace_bytes_) return Status::kOutOfMemory;
  column_scale_ = reinterpret_cast<Scalar*>(workspace_);
  if (column_squares != nullptr) {
    for (std::uint32_t i = 0; i < system.totalDim(); ++i) column_scale_[i] = column_squares[i];
  } else {
    system.columnSquaredNorms(column_scale_);
  }
  if (damping != nullptr)
    for (std::uint32_t i = 0; i < system.totalDim(); ++i) column_scale_[i] += damping[i] * damping[i];
  for (std::uint32_t i = 0; i < system.totalDim(); ++i) column_scale_[i] = std::sqrt(column_scale_[i]);
  blocks_base_ = norm_bytes;
  bottom_ = blocks_base_;
  num_created_ = 0;
  num_contributions_ = 0;
  for (std::uint32_t v = 0; v < nv; ++v) {
    head_[v] = -1;
    column_[v] = -1;
    conditionals_[v].alive = 0;
  }
  // Each factor is consumed by the first of its variables to be eliminated.
  for (std::uint32_t f = 0; f < nf; ++f) {
    const FactorView view = system.factor(f);
    VarIndex owner = view.keys[0];
    for (std::uint32_t k = 1; k < view.num_keys; ++k)
      if (ordering.position(view.keys[k]) < ordering.position(owner)) owner = view.keys[k];
    next_[f] = head_[owner];
    head_[owner] = static_cast<std::int32_t>(f);
  }
  const std::int32_t first_contribution = static_cast<std::int32_t>(capacity_.max_factors);
  auto rowBlock = [&](std::int32_t ref) {
    if (ref < first_contribution) {
      const FactorView view = system.factor(static_cast<std::uint32_t>(ref));
      return RowBlock{view.keys, view.num_keys, view.rows, view.cols, view.data, nullptr};
    }
    const Block& b = contributions_[ref - first_contribution];
    return RowBlock{blockKeys(b), b.num_keys, b.rows, b.cols, blockData(b), blockLeads(b)};
  };

  for (std::uint32_t step = 0; step < nv; ++step) {
    const VarIndex v = ordering.at(step);
    const std::uint32_t dv = system.dim(v);

    // 1. The separator: every other variable of the factors v owns, in elimination order.
    std::uint32_t ns = 0;
    std::uint32_t rows_total = damping != nullptr ? dv : 0;
    std::uint32_t max_block_rows = 0;
    column_[v] = 0;
    for (std::int32_t ref = head_[v]; ref != -1; ref = next_[ref]) {
      const RowBlock block = rowBlock(ref);
      rows_total += block.rows;
      if (block.rows > max_block_rows) max_block_rows = block.rows;
      for (std::uint32_t k = 0; k < block.num_keys; ++k) {
        const VarIndex u = block.keys[k];
        if (column_[u] == -1) {
          column_[u] = -2;
          separator_[ns++] = u;
        }
      }
    }
    for (std::uint32_t i = 1; i < ns; ++i) {
      const VarIndex u = separator_[i];
      std::uint32_t j = i;
      for (; j > 0 && ordering.position(separator_[j - 1]) > ordering.position(u); --j)
        separator_[j] = separator_[j - 1];
      separator_[j] = u;
    }
    std::uint32_t n = dv;
    for (std::uint32_t i = 0; i < ns; ++i) {
      column_[separator_[i]] = static_cast<std::int32_t>(n);
      n += system.dim(separator_[i]);
    }
    auto clearColumns = [&]() {
      column_[v] = -1;
      for (std::uint32_t i = 0; i < ns; ++i) column_[separator_[i]] = -1;
    };
    if (rows_total < dv) {
      clearColumns();
      return Status::kSingular;
    }
    const std::uint32_t width = n + 1;

    // 2. Room: the step's outputs are reserved, the stack takes what is left at the top. When the
    //    stack cannot hold every row at once it is compressed (triangularized) as it fills.
    const std::uint32_t out_rows = (rows_total < n ? rows_total : n) - dv;
    const std::size_t reserved_out = blockBytes(1 + ns, dv, n) + blockBytes(ns, out_rows, n - dv);
    // Per row: its scalars and its leading column; per column: the staircase, the pivot row and
    // the kernel's work vector.
    const std::size_t row_bytes = sizeof(Scalar) * width + sizeof(int);
    const std::size_t fixed_bytes = (3 * sizeof(int) + sizeof(Scalar)) * width + 3 * kBlockAlign;
    const std::uint32_t min_rows = (n + max_block_rows + dv < rows_total) ? n + max_block_rows + dv : rows_total;
    auto availableRows = [&]() -> std::size_t {
      const std::size_t used = bottom_ + reserved_out + fixed_bytes;
      return used >= workspace_bytes_ ? 0 : (workspace_bytes_ - used) / row_bytes;
    };
    if (availableRows() < rows_total) compact();
    std::size_t cap = availableRows();
    if (cap < min_rows) {
      clearColumns();
      return Status::kOutOfMemory;
    }
    const std::uint32_t stack_rows = cap < rows_total ? static_cast<std::uint32_t>(cap) : rows_total;
    const std::size_t stack_bytes = row_bytes * stack_rows + fixed_bytes;
    const std::size_t stack_offset = (workspace_bytes_ - stack_bytes) & ~(kBlockAlign - 1);
    // M is row-major, `width` scalars per row: rows come in and conditionals go out contiguously.
    Scalar* M = reinterpret_cast<Scalar*>(workspace_ + stack_offset);
    Scalar* work = M + static_cast<std::size_t>(stack_rows) * width;
    int* lead = reinterpret_cast<int*>(work + width);
    int* row_end = lead + stack_rows;
    int* pivot_of_column = row_end + width;
    int* column_map = pivot_of_column + width;  // the current block's columns -> stack columns
    bool block_is_contiguous = false;           // ... and whether they are consecutive there
    for (std::size_t i = 0; i < static_cast<std::size_t>(stack_rows) * width; ++i) M[i] = 0;
    const std::size_t in_use = bottom_ + reserved_out + (workspace_bytes_ - stack_offset);
    if (in_use > high_water_) high_water_ = in_use;

    // 3. Stack the rows. When they all fit they are stacked as a staircase (sorted by leading
    //    column, a counting sort), so that each reflection spans only the rows nonzero in its
    //    column: stacking an already triangular block then costs little to re-triangularize.
    const bool staircase = stack_rows == rows_total;
    std::uint32_t filled = 0;
    auto rhsOf = [&](std::uint32_t row) -> Scalar& { return M[static_cast<std::size_t>(row) * width + n]; };
    auto compress = [&]() {
      // Rows without a pivot are zero but for the right-hand side: their squares are residual.
      const std::uint32_t pivots = static_cast<std::uint32_t>(householderTriangularize(
          M, static_cast<int>(filled), static_cast<int>(width), static_cast<int>(width), static_cast<int>(n), nullptr,
          nullptr, work));
      for (std::uint32_t i = pivots; i < filled; ++i) {
        residual_ += rhsOf(i) * rhsOf(i);
        rhsOf(i) = 0;
      }
      filled = pivots;
    };
    // Visits every row to stack: the damping rows, then each block's rows (with column_map set
    // to where the block's columns go in the stack).
    auto forEachRow = [&](auto&& visit) {
      if (damping != nullptr)
        for (std::uint32_t j = 0; j < dv; ++j) visit(nullptr, j);
      for (std::int32_t ref = head_[v]; ref != -1; ref = next_[ref]) {
        const RowBlock block = rowBlock(ref);
        for (std::uint32_t k = 0, fc = 0; k < block.num_keys; ++k) {
          const std::uint32_t d = system.dim(block.keys[k]);
          for (std::uint32_t j = 0; j < d; ++j) column_map[fc + j] = column_[block.keys[k]] + static_cast<int>(j);
          fc += d;
        }
        block_is_contiguous = true;
        for (std::uint32_t c = 1; c < block.cols && block_is_contiguous; ++c)
          block_is_contiguous = column_map[c] == column_map[c - 1] + 1;
        for (std::uint32_t r = 0; r < block.rows; ++r) visit(&block, r);
      }
    };
    // A row's leading column. An original factor's rows are taken as dense over their keys, so
    // they lead at the first column of their first key in the stack (a zero there only costs a
    // little work); a pending factor knows where each of its rows starts.
    auto leadingColumn = [&](const RowBlock* block, std::uint32_t r) -> int {
      if (block == nullptr) return static_cast<int>(r);
      if (block->leads != nullptr) return block->leads[r] < block->cols ? column_map[block->leads[r]] : static_cast<int>(n);
      int best = static_cast<int>(n);
      for (std::uint32_t k = 0; k < block->num_keys; ++k)
        if (column_[block->keys[k]] < best) best = column_[block->keys[k]];
      return best;
    };
    auto placeRow = [&](const RowBlock* block, std::uint32_t r, std::uint32_t dest) {
      Scalar* dst = M + static_cast<std::size_t>(dest) * width;
      if (block == nullptr) {
        dst[r] = damping[system.offset(v) + r];
        return;
      }
      const Scalar* row = block->data + static_cast<std::size_t>(r) * (block->cols + 1);
      // A pending factor's row is zero before its lead (and the stack is zeroed already); when
      // its columns land side by side in the stack, the row is one contiguous copy.
      const std::uint32_t first = block->leads != nullptr ? block->leads[r] : 0;
      if (first < block->cols) {
        if (block_is_contiguous) {
          std::memcpy(dst + column_map[first], row + first, sizeof(Scalar) * (block->cols - first));
        } else {
          for (std::uint32_t c = first; c < block->cols; ++c) dst[column_map[c]] = row[c];
        }
      }
      dst[n] = row[block->cols];
    };
    if (staircase) {
      for (std::uint32_t c = 0; c < width; ++c) row_end[c] = 0;
      std::uint32_t src = 0;
      forEachRow([&](const RowBlock* block, std::uint32_t r) {
        lead[src] = leadingColumn(block, r);
        ++row_end[lead[src]];
        ++src;
      });
      // Exclusive prefix sums are the first destination of each leading column; after placing,
      // row_end[c] has become the number of rows with leading column <= c.
      for (std::uint32_t c = 0, total = 0; c < width; ++c) {
        const std::uint32_t count = static_cast<std::uint32_t>(row_end[c]);
        row_end[c] = static_cast<int>(total);
        total += count;
      }
      src = 0;
      forEachRow([&](const RowBlock* block, std::uint32_t r) {
        placeRow(block, r, static_cast<std::uint32_t>(row_end[lead[src++]]++));
      });
      filled = rows_total;
    } else {
      forEachRow([&](const RowBlock* block, std::uint32_t r) {
        if (filled == stack_rows) compress();
        placeRow(block, r, filled++);
      });
    }
    for (std::int32_t ref = head_[v]; ref != -1; ref = next_[ref])
      if (ref >= first_contribution) contributions_[ref - first_contribution].alive = 0;

    // 4. Eliminate every variable column: the frontal ones give the conditional, the separator
    //    ones leave a triangular factor of at most n - dv rows to pass on (the staircase keeps
    //    that cheap when the rows were triangular already). Rows without a pivot are residual.
    const std::uint32_t rows_after = static_cast<std::uint32_t>(householderTriangularize(
        M, static_cast<int>(filled), static_cast<int>(width), static_cast<int>(width), static_cast<int>(n),
        staircase ? row_end : nullptr, pivot_of_column, work));
    for (std::uint32_t i = rows_after; i < filled; ++i) residual_ += rhsOf(i) * rhsOf(i);
    for (std::uint32_t j = 0; j < dv; ++j) {
      const Scalar diag = std::abs(M[static_cast<std::size_t>(j) * width + j]);
      const Scalar scale = column_scale_[system.offset(v) + j];
      if (pivot_of_column[j] != static_cast<int>(j) || !(diag > Scalar(1e3) * kEpsilon * scale) || !isFinite(diag)) {
        clearColumns();
        return Status::kSingular;
      }
    }

    // 5. Keep the conditional (rows 0..dv-1), row-major.
    Block& cond = conditionals_[v];
    Status status = allocateBlock(1 + ns, dv, n, workspace_bytes_ - stack_offset, &cond);
    if (status != Status::kOk) {
      clearColumns();
      return status;
    }
    creation_[num_created_++] = v;
    {
      VarIndex* keys = const_cast<VarIndex*>(blockKeys(cond));
      keys[0] = v;
      for (std::uint32_t i = 0; i < ns; ++i) keys[1 + i] = separator_[i];
      Scalar* data = blockData(cond);
      std::memcpy(data, M, sizeof(Scalar) * dv * width);
    }

    // 6. The rows below become a factor on the separator, or residual if there is none.
    if (rows_after > dv) {
      if (ns == 0) {
        for (std::uint32_t i = dv; i < rows_after; ++i) residual_ += rhsOf(i) * rhsOf(i);
      } else {
        const std::uint32_t c_idx = num_contributions_++;
        Block& contrib = contributions_[c_idx];
        status = allocateBlock(ns, rows_after - dv, n - dv, workspace_bytes_ - stack_offset, &contrib);
        if (status != Status::kOk) {
          clearColumns();
          return status;
        }
        creation_[num_created_++] = kContributionBit | c_idx;
        VarIndex* keys = const_cast<VarIndex*>(blockKeys(contrib));
        for (std::uint32_t i = 0; i < ns; ++i) keys[i] = separator_[i];
        // Row r of the factor is the pivot row of some column: that column is where it starts.
        std::uint32_t* leads = blockLeads(contrib);
        for (std::uint32_t c = dv; c < n; ++c)
          if (pivot_of_column[c] >= static_cast<int>(dv)) leads[pivot_of_column[c] - static_cast<int>(dv)] = c - dv;
        Scalar* data = blockData(contrib);
        const std::uint32_t cw = n - dv + 1;
        for (std::uint32_t r = 0; r < contrib.rows; ++r)
          std::memcpy(data + static_cast<std::size_t>(r) * cw, M + static_cast<std::size_t>(dv + r) * width + dv,
                      sizeof(Scalar) * cw);
        const VarIndex owner = separator_[0];
        const std::int32_t ref = first_contribution + static_cast<std::int32_t>(c_idx);
        next_[ref] = head_[owner];
        head_[owner] = ref;
      }
    }
    clearColumns();
  }
  factorized_ = true;
  return Status::kOk;
}

Status SparseQr::solve(Scalar* x) const {
  if (!factorized_) return Status::kNotInitialized;
  if (x == nullptr) return Status::kInvalidArgument;
  backSubstitute(x, false);
  return Status::kOk;
}

// R x = y in reverse elimination order, y the conditionals' d, or (y_in_x) the values x holds on
// entry: y_v is read row by row from the bottom before x_v overwrites it.
void SparseQr::backSubstitute(Scalar* x, bool y_in_x) const {
  const LinearSystem& system = *system_;
  for (std::uint32_t step = ordering_->size(); step-- > 0;) {
    const VarIndex v = ordering_->at(step);
    const ConditionalView cond = conditional(v);
    const std::uint32_t dv = cond.rows;
    Scalar* xv = x + system.offset(v);
    for (std::uint32_t i = dv; i-- > 0;) {
      Scalar s = y_in_x ? xv[i] : cond.rhs(i);
      std::uint32_t col = dv;
      for (std::uint32_t k = 1; k < cond.num_keys; ++k) {
        const VarIndex u = cond.keys[k];
        const Scalar* xu = x + system.offset(u);
        for (std::uint32_t j = 0; j < system.dim(u); ++j) s -= cond.at(i, col + j) * xu[j];
        col += system.dim(u);
      }
      for (std::uint32_t j = i + 1; j < dv; ++j) s -= cond.at(i, j) * xv[j];
      xv[i] = s / cond.at(i, i);
    }
  }
}

Status SparseQr::solveNormal(const Scalar* rhs, Scalar* x) const {
  if (!factorized_) return Status::kNotInitialized;
  if (rhs == nullptr || x == nullptr) return Status::kInvalidArgument;
  const LinearSystem& system = *system_;
  if (x != rhs)
    for (std::uint32_t i = 0; i < system.totalDim(); ++i) x[i] = rhs[i];
  // R^T y = rhs. Block row v of R^T holds R_v^T and, for each earlier conditional u with v in its
  // separator, S_u(v)^T: solving in elimination order and pushing each y_u into the separators'
  // entries leaves y in x.
  for (std::uint32_t step = 0; step < ordering_->size(); ++step) {
    const VarIndex v = ordering_->at(step);
    const ConditionalView cond = conditional(v);
    const std::uint32_t dv = cond.rows;
    Scalar* yv = x + system.offset(v);
    for (std::uint32_t i = 0; i < dv; ++i) {
      Scalar s = yv[i];
      for (std::uint32_t j = 0; j < i; ++j) s -= cond.at(j, i) * yv[j];
      yv[i] = s / cond.at(i, i);
    }
    std::uint32_t col = dv;
    for (std::uint32_t k = 1; k < cond.num_keys; ++k) {
      const VarIndex u = cond.keys[k];
      Scalar* xu = x + system.offset(u);
      for (std::uint32_t j = 0; j < system.dim(u); ++j) {
        Scalar s = 0;
        for (std::uint32_t i = 0; i < dv; ++i) s += cond.at(i, col + j) * yv[i];
        xu[j] -= s;
      }
      col += system.dim(u);
    }
  }
  backSubstitute(x, true);
  return Status::kOk;
}

ConditionalView SparseQr::conditional(VarIndex v) const {
  DDF_ASSERT(factorized_ && v < system_->numVariables());
  const Block& b = conditionals_[v];
  ConditionalView view;
  view.keys = blockKeys(b);
  view.num_keys = b.num_keys;
  view.rows = b.rows;
  view.cols = b.cols;
  view.data = blockData(b);
  return view;
}

}  // namespace ddfsam::linear
