#include "ddfsam/linear/sparse_qr.hpp"

#include <cmath>
#include <cstring>

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/linear/householder.hpp"

namespace ddfsam::linear {

namespace {

constexpr std::uint32_t kContributionBit = 0x80000000u;
constexpr std::size_t kBlockAlign = 16;

constexpr std::uint64_t alignUp(std::uint64_t x, std::uint64_t a) { return (x + a - 1) & ~(a - 1); }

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
// A pending factor is upper trapezoidal (row r leads at column >= r), so it is stored packed:
// each row from its leading column to the right-hand side. Its size is the structural maximum
// (leads r, r+1, ...): rows(cols + 1) - rows(rows - 1)/2 scalars, rows <= cols.
std::uint64_t SparseQr::blockBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols, bool packed) {
  const std::uint64_t full = std::uint64_t(rows) * (std::uint64_t(cols) + 1);
  const std::uint64_t scalars = packed && rows > 0 ? full - std::uint64_t(rows) * (rows - 1) / 2 : full;
  return alignUp(std::uint64_t(sizeof(VarIndex)) * num_keys, kBlockAlign) +
         alignUp(std::uint64_t(sizeof(std::uint32_t)) * rows, kBlockAlign) +
         alignUp(std::uint64_t(sizeof(Scalar)) * scalars, kBlockAlign);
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
  // Whole blocks only: every offset and size in the workspace is a multiple of kBlockAlign, which
  // makes the live accounting below exact (the counting mode and the real run agree to the byte).
  workspace_bytes_ = capacity.workspace_bytes & ~(kBlockAlign - 1);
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

// A block is accounted (live_bytes_) at its full size; it occupies that much of the workspace,
// or in the counting mode only its keys.
Status SparseQr::allocateBlock(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols, bool packed,
                               std::size_t reserved_top, Block* out) {
  const std::uint64_t full = blockBytes(num_keys, rows, cols, packed);
  const std::uint64_t bytes = symbolic_ ? alignUp(std::uint64_t(sizeof(VarIndex)) * num_keys, kBlockAlign) : full;
  if (bytes > workspace_bytes_ - reserved_top - bottom_) {
    if (!symbolic_) return Status::kOutOfMemory;
    compact();  // the count stores keys only: room for them is the count's own concern
    if (bytes > workspace_bytes_ - reserved_top - bottom_) return Status::kOutOfMemory;
  }
  out->offset = bottom_;
  out->bytes = static_cast<std::size_t>(bytes);
  out->num_keys = num_keys;
  out->rows = rows;
  out->cols = cols;
  out->alive = 1;
  out->packed = packed ? 1 : 0;
  bottom_ += bytes;
  live_bytes_ += full;
  return Status::kOk;
}

void SparseQr::release(Block& block) {
  if (!block.alive) return;
  block.alive = 0;
  live_bytes_ -= blockBytes(block.num_keys, block.rows, block.cols, block.packed != 0);
}

Status SparseQr::factorize(const LinearSystem& system, const Ordering& ordering, const Scalar* damping,
                           const Scalar* column_squares) {
  return eliminate(system, ordering, damping != nullptr, damping, column_squares, /*symbolic=*/false);
}

Status SparseQr::countWorkspace(const LinearSystem& system, const Ordering& ordering, bool damped,
                                std::size_t* bytes) {
  if (bytes == nullptr) return Status::kInvalidArgument;
  *bytes = 0;
  const std::size_t high_water = high_water_;
  const Status status = eliminate(system, ordering, damped, nullptr, nullptr, /*symbolic=*/true);
  *bytes = count_peak_ > static_cast<std::size_t>(-1) ? static_cast<std::size_t>(-1) : static_cast<std::size_t>(count_peak_);
  high_water_ = high_water;  // a count is not a use
  return status;
}

std::uint64_t SparseQr::stackBytes(std::uint32_t rows, std::uint32_t columns) {
  const std::uint64_t width = std::uint64_t(columns) + 1;
  // Per row: its scalars and its leading column; per column: the staircase, the pivot row, the
  // column map and the kernel's work vector.
  const std::uint64_t row_bytes = sizeof(Scalar) * width + sizeof(int);
  // (The fixed part is aligned on its own so that the rows that fit a given room are exactly
  // (room - stackBytes(0, n)) / row_bytes: factorize() relies on it to fit a counted peak.)
  const std::uint64_t fixed_bytes = alignUp((3 * sizeof(int) + sizeof(Scalar)) * width + 3 * kBlockAlign, kBlockAlign);
  return alignUp(row_bytes * rows + fixed_bytes, kBlockAlign);
}

std::uint64_t SparseQr::columnScaleBytes(std::uint32_t total_dim) {
  return alignUp(std::uint64_t(sizeof(Scalar)) * total_dim, kBlockAlign);
}

std::uint64_t SparseQr::conditionalBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols) {
  return blockBytes(num_keys, rows, cols, false);
}

std::uint64_t SparseQr::pendingBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols) {
  return blockBytes(num_keys, rows, cols, true);
}

// The one elimination loop. Numeric: factorize. Symbolic (the counting mode): the same steps on
// the structure only; every block is accounted at its full size but stores only its keys (what
// later separators are read from), no stack is built and nothing is triangularized. The sizes of
// every block and stack depend only on the structure (a pending factor always gets the
// structural number of rows, zero rows standing in for pivots the numbers did not produce), so
// the symbolic peak is the live peak of the numeric run, to the byte.
Status SparseQr::eliminate(const LinearSystem& system, const Ordering& ordering, bool damped, const Scalar* damping,
                           const Scalar* column_squares, bool symbolic) {
  factorized_ = false;
  count_peak_ = 0;
  if (workspace_ == nullptr) return Status::kNotInitialized;
  const std::uint32_t nv = system.numVariables();
  const std::uint32_t nf = system.numFactors();
  if (nv > capacity_.max_variables || nf > capacity_.max_factors) return Status::kCapacityExceeded;
  if (ordering.size() != nv) return Status::kInvalidArgument;
  system_ = &system;
  ordering_ = &ordering;
  symbolic_ = symbolic;
  residual_ = 0;
  live_bytes_ = 0;
  // The first bytes of the workspace hold each unknown's column norm in the whole system (damping
  // included): the scale a pivot is judged against. A column of the current stack is no measure:
  // after earlier eliminations it can be pure rounding noise of a dependent column.
  const std::size_t norm_bytes = static_cast<std::size_t>(columnScaleBytes(system.totalDim()));
  if (norm_bytes > workspace_bytes_) return Status::kOutOfMemory;
  column_scale_ = reinterpret_cast<Scalar*>(workspace_);
  if (!symbolic) {
    if (column_squares != nullptr) {
      for (std::uint32_t i = 0; i < system.totalDim(); ++i) column_scale_[i] = column_squares[i];
    } else {
      system.columnSquaredNorms(column_scale_);
    }
    if (damping != nullptr)
      for (std::uint32_t i = 0; i < system.totalDim(); ++i) column_scale_[i] += damping[i] * damping[i];
    for (std::uint32_t i = 0; i < system.totalDim(); ++i) column_scale_[i] = std::sqrt(column_scale_[i]);
  }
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
    return RowBlock{blockKeys(b), b.num_keys, b.rows, b.cols, symbolic ? nullptr : blockData(b),
                    symbolic ? nullptr : blockLeads(b)};
  };

  for (std::uint32_t step = 0; step < nv; ++step) {
    const VarIndex v = ordering.at(step);
    const std::uint32_t dv = system.dim(v);

    // 1. The separator: every other variable of the factors v owns, in elimination order.
    std::uint32_t ns = 0;
    std::uint32_t rows_total = damped ? dv : 0;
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
    //    stack cannot hold every row at once it is compressed (triangularized) as it fills. The
    //    pending factor passed on has the structural row count, min(rows, columns) - dv.
    const std::uint32_t out_rows = (rows_total < n ? rows_total : n) - dv;
    const std::uint64_t reserved_out64 =
        blockBytes(1 + ns, dv, n, false) + (out_rows > 0 ? blockBytes(ns, out_rows, n - dv, true) : 0);
    if (symbolic) {
      // What the numeric step holds alive at its peak: the column scales, every live block (the
      // ones this step consumes included), its reserved outputs and the whole staircase stack.
      const std::uint64_t live = norm_bytes + live_bytes_ + reserved_out64 + stackBytes(rows_total, n);
      if (live > count_peak_) count_peak_ = live;
    } else if (reserved_out64 > workspace_bytes_) {
      clearColumns();
      return Status::kOutOfMemory;
    }
    const std::size_t reserved_out = static_cast<std::size_t>(reserved_out64);
    Scalar* M = nullptr;
    Scalar* work = nullptr;
    int* lead = nullptr;
    int* row_end = nullptr;
    int* pivot_of_column = nullptr;
    int* column_map = nullptr;       // the current block's columns -> stack columns
    bool block_is_contiguous = false;  // ... and whether they are consecutive there
    std::size_t stack_offset = workspace_bytes_;
    std::uint32_t stack_rows = rows_total;
    if (!symbolic) {
      const std::size_t row_bytes = sizeof(Scalar) * width + sizeof(int);
      const std::size_t fixed_bytes = static_cast<std::size_t>(stackBytes(0, n));
      const std::uint32_t min_rows = (n + max_block_rows + dv < rows_total) ? n + max_block_rows + dv : rows_total;
      auto availableRows = [&]() -> std::size_t {
        const std::size_t used = bottom_ + reserved_out + fixed_bytes;
        return used >= workspace_bytes_ ? 0 : (workspace_bytes_ - used) / row_bytes;
      };
      if (availableRows() < rows_total) compact();
      const std::size_t cap = availableRows();
      if (cap < min_rows) {
        clearColumns();
        return Status::kOutOfMemory;
      }
      stack_rows = cap < rows_total ? static_cast<std::uint32_t>(cap) : rows_total;
      stack_offset = workspace_bytes_ - static_cast<std::size_t>(stackBytes(stack_rows, n));
      // M is row-major, `width` scalars per row: rows come in and conditionals go out contiguously.
      M = reinterpret_cast<Scalar*>(workspace_ + stack_offset);
      work = M + static_cast<std::size_t>(stack_rows) * width;
      lead = reinterpret_cast<int*>(work + width);
      row_end = lead + stack_rows;
      pivot_of_column = row_end + width;
      column_map = pivot_of_column + width;
      for (std::size_t i = 0; i < static_cast<std::size_t>(stack_rows) * width; ++i) M[i] = 0;
      const std::size_t live = static_cast<std::size_t>(norm_bytes + live_bytes_ + reserved_out + (workspace_bytes_ - stack_offset));
      if (live > high_water_) high_water_ = live;
    }

    // 3. Stack the rows. When they all fit they are stacked as a staircase (sorted by leading
    //    column, a counting sort), so that each reflection spans only the rows nonzero in its
    //    column: stacking an already triangular block then costs little to re-triangularize.
    std::uint32_t rows_after = dv + out_rows;
    if (!symbolic) {
      const bool staircase = stack_rows == rows_total;
      std::uint32_t filled = 0;
      auto rhsOf = [&](std::uint32_t row) -> Scalar& { return M[static_cast<std::size_t>(row) * width + n]; };
      auto compress = [&]() {
        // Rows without a pivot are zero but for the right-hand side: their squares are residual.
        const std::uint32_t pivots = static_cast<std::uint32_t>(householderTriangularize(
            M, static_cast<int>(filled), static_cast<int>(width), static_cast<int>(width), static_cast<int>(n),
            nullptr, nullptr, work));
        for (std::uint32_t i = pivots; i < filled; ++i) {
          residual_ += rhsOf(i) * rhsOf(i);
          rhsOf(i) = 0;
        }
        filled = pivots;
      };
      // Visits every row to stack: the damping rows, then each block's rows (with column_map set
      // to where the block's columns go in the stack).
      auto forEachRow = [&](auto&& visit) {
        if (damped)
          for (std::uint32_t j = 0; j < dv; ++j) visit(nullptr, j, nullptr);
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
          // A pending factor's rows are packed (each from its lead); an original factor's are not.
          const Scalar* row = block.data;
          for (std::uint32_t r = 0; r < block.rows; ++r) {
            visit(&block, r, row);
            row += block.leads != nullptr ? block.cols - block.leads[r] + 1 : block.cols + 1;
          }
        }
      };
      // A row's leading column. An original factor's rows are taken as dense over their keys, so
      // they lead at the first column of their first key in the stack (a zero there only costs a
      // little work); a pending factor knows where each of its rows starts (its zero rows at n).
      auto leadingColumn = [&](const RowBlock* block, std::uint32_t r) -> int {
        if (block == nullptr) return static_cast<int>(r);
        if (block->leads != nullptr)
          return block->leads[r] < block->cols ? column_map[block->leads[r]] : static_cast<int>(n);
        int best = static_cast<int>(n);
        for (std::uint32_t k = 0; k < block->num_keys; ++k)
          if (column_[block->keys[k]] < best) best = column_[block->keys[k]];
        return best;
      };
      auto placeRow = [&](const RowBlock* block, std::uint32_t r, const Scalar* row, std::uint32_t dest) {
        Scalar* dst = M + static_cast<std::size_t>(dest) * width;
        if (block == nullptr) {
          dst[r] = damping[system.offset(v) + r];
          return;
        }
        // A pending factor's row is zero before its lead (and the stack is zeroed already) and
        // stored from there; when its columns land side by side in the stack, the row is one
        // contiguous copy.
        const std::uint32_t first = block->leads != nullptr ? block->leads[r] : 0;
        const Scalar* from = row - first;  // from[c] is column c, for c >= first
        if (first < block->cols) {
          if (block_is_contiguous) {
            std::memcpy(dst + column_map[first], row, sizeof(Scalar) * (block->cols - first));
          } else {
            for (std::uint32_t c = first; c < block->cols; ++c) dst[column_map[c]] = from[c];
          }
        }
        dst[n] = from[block->cols];
      };
      if (staircase) {
        for (std::uint32_t c = 0; c < width; ++c) row_end[c] = 0;
        std::uint32_t src = 0;
        forEachRow([&](const RowBlock* block, std::uint32_t r, const Scalar*) {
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
        forEachRow([&](const RowBlock* block, std::uint32_t r, const Scalar* row) {
          placeRow(block, r, row, static_cast<std::uint32_t>(row_end[lead[src++]]++));
        });
        filled = rows_total;
      } else {
        forEachRow([&](const RowBlock* block, std::uint32_t r, const Scalar* row) {
          if (filled == stack_rows) compress();
          placeRow(block, r, row, filled++);
        });
      }

      // 4. Eliminate every variable column: the frontal ones give the conditional, the separator
      //    ones leave a triangular factor of at most n - dv rows to pass on (the staircase keeps
      //    that cheap when the rows were triangular already). Rows without a pivot are residual.
      rows_after = static_cast<std::uint32_t>(householderTriangularize(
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
    }
    for (std::int32_t ref = head_[v]; ref != -1; ref = next_[ref])
      if (ref >= first_contribution) release(contributions_[ref - first_contribution]);

    // 5. Keep the conditional (rows 0..dv-1), row-major.
    Block& cond = conditionals_[v];
    Status status = allocateBlock(1 + ns, dv, n, false, workspace_bytes_ - stack_offset, &cond);
    if (status != Status::kOk) {
      clearColumns();
      return status;
    }
    creation_[num_created_++] = v;
    {
      VarIndex* keys = const_cast<VarIndex*>(blockKeys(cond));
      keys[0] = v;
      for (std::uint32_t i = 0; i < ns; ++i) keys[1 + i] = separator_[i];
      if (!symbolic) std::memcpy(blockData(cond), M, sizeof(Scalar) * dv * width);
    }

    // 6. The rows below become a factor on the separator: the pivot rows found, then zero rows up
    //    to the structural count (rank the numbers did not have).
    if (out_rows > 0) {
      const std::uint32_t c_idx = num_contributions_++;
      Block& contrib = contributions_[c_idx];
      status = allocateBlock(ns, out_rows, n - dv, true, workspace_bytes_ - stack_offset, &contrib);
      if (status != Status::kOk) {
        clearColumns();
        return status;
      }
      creation_[num_created_++] = kContributionBit | c_idx;
      VarIndex* keys = const_cast<VarIndex*>(blockKeys(contrib));
      for (std::uint32_t i = 0; i < ns; ++i) keys[i] = separator_[i];
      if (!symbolic) {
        const std::uint32_t found = rows_after - dv;
        const std::uint32_t cw = n - dv + 1;
        // Row r of the factor is the pivot row of some column: that column is where it starts.
        std::uint32_t* leads = blockLeads(contrib);
        for (std::uint32_t r = found; r < out_rows; ++r) leads[r] = n - dv;
        for (std::uint32_t c = dv; c < n; ++c)
          if (pivot_of_column[c] >= static_cast<int>(dv)) leads[pivot_of_column[c] - static_cast<int>(dv)] = c - dv;
        // Packed: row r from its lead to the right-hand side; zero rows hold their rhs (0) only.
        Scalar* data = blockData(contrib);
        for (std::uint32_t r = 0; r < out_rows; ++r) {
          const std::uint32_t length = cw - leads[r];
          if (r < found) {
            std::memcpy(data, M + static_cast<std::size_t>(dv + r) * width + dv + leads[r], sizeof(Scalar) * length);
          } else {
            data[0] = 0;
          }
          data += length;
        }
      }
      const VarIndex owner = separator_[0];
      const std::int32_t ref = first_contribution + static_cast<std::int32_t>(c_idx);
      next_[ref] = head_[owner];
      head_[owner] = ref;
    }
    clearColumns();
  }
  if (symbolic) return Status::kOk;  // the structure is counted; nothing was factorized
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
