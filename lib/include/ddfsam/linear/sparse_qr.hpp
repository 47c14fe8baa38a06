// SparseQr: least squares by variable elimination with Householder QR (sparse multifrontal-style
// QR one variable at a time, as in GTSAM's EliminateQR).
//
// For each variable v in the ordering, the factors that touch v and no earlier variable are
// stacked into one dense column-major block over v and its separator S, and v's columns are
// triangularized by Householder reflections. The top rows are the conditional
//   R_v x_v + S_v x_S = d_v
// (kept, in the workspace), the rows below become a new factor on S, owned by the first variable
// of S in the ordering. Back-substitution in reverse order solves the conditionals. Normal
// equations are never formed.
//
// Memory: one workspace buffer. Conditionals and pending factors grow from its bottom, the dense
// block being eliminated sits at its top; pending factors that have been consumed are reclaimed by
// compacting when the two would meet. Exhausting it is a status (kOutOfMemory), never a crash.
// What a factorization needs depends only on the structure and the ordering, never on the
// numbers: countWorkspace() computes it from the structure alone (docs/memory.md), and a
// workspace of that size always suffices for factorize() on the same structure.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/scalar.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/linear/linear_system.hpp"
#include "ddfsam/linear/ordering.hpp"

namespace ddfsam::linear {

struct SparseQrCapacity {
  std::uint32_t max_variables = 0;
  std::uint32_t max_factors = 0;  ///< Factors of the LinearSystem it is given.
  std::size_t workspace_bytes = 0;
};

/// A conditional R_v x_v + S x_S = d of the eliminated system (a view into the solver).
struct ConditionalView {
  const VarIndex* keys = nullptr;  ///< keys[0] is the frontal variable, then its separator
  std::uint32_t num_keys = 0;      ///< in elimination order.
  std::uint32_t rows = 0;          ///< = dim of the frontal variable.
  std::uint32_t cols = 0;          ///< Sum of the dims of all keys.
  const Scalar* data = nullptr;    ///< rows x (cols + 1), row-major; last column is d.
  Scalar at(std::uint32_t row, std::uint32_t col) const { return data[row * (cols + 1) + col]; }
  Scalar rhs(std::uint32_t row) const { return data[row * (cols + 1) + cols]; }
};

class SparseQr {
 public:
  /// The pieces a workspace is made of, for bounds derived from capacities (docs/memory.md):
  /// the column scales of `total_dim` unknowns; a conditional or pending factor of `num_keys`
  /// variables, `rows` rows and `cols` columns (stored dense); the dense stack of `rows` rows over `columns`
  /// variable columns (with its per-row and per-column bookkeeping).
  /// 64-bit so that bounds over large capacities cannot wrap on 32-bit targets.
  static std::uint64_t columnScaleBytes(std::uint32_t total_dim);
  static std::uint64_t conditionalBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols);
  static std::uint64_t stackBytes(std::uint32_t rows, std::uint32_t columns);
  /// A pending factor (upper trapezoidal, stored packed) of at most `rows` <= `cols` rows.
  static std::uint64_t pendingBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols);

  static std::size_t requiredBytes(const SparseQrCapacity& capacity);
  Status init(Arena& arena, const SparseQrCapacity& capacity);

  /// Eliminates every variable of `system` in `ordering` (which must cover all of them). If
  /// `damping` is given (system.totalDim() entries), the rows diag(damping) x = 0 are added on
  /// each variable, which is how Levenberg-Marquardt damps without forming normal equations.
  /// kSingular if a variable is not determined by its rows. `column_squares`, if given, is
  /// system.columnSquaredNorms() (callers that have it already save recomputing it).
  Status factorize(const LinearSystem& system, const Ordering& ordering, const Scalar* damping = nullptr,
                   const Scalar* column_squares = nullptr);

  /// The counting mode: the workspace factorize() needs for this system's structure and ordering
  /// (`damped`: with damping rows), from the structure alone (no numeric work). It is exactly
  /// the live peak factorize() then reaches (workspaceHighWater()), and with a workspace at least
  /// this large factorize() cannot run out of memory. The count itself stores only keys in the
  /// workspace, so it runs in any workspace the factorization would fit; kOutOfMemory only if
  /// even the keys do not fit (*bytes is then a lower bound), kSingular for a variable with
  /// fewer rows than unknowns. Uses the workspace: a previous factorization is gone.
  Status countWorkspace(const LinearSystem& system, const Ordering& ordering, bool damped, std::size_t* bytes);

  /// Back-substitution: x (system.totalDim() entries, variables at system.offset(v)) minimizing
  /// the factorized system. Requires a successful factorize().
  Status solve(Scalar* x) const;

  /// x = (R^T R)^-1 rhs for the factorized R (both totalDim() entries, may alias): forward
  /// substitution through R^T in elimination order, then back-substitution. With an undamped
  /// factorization this applies the covariance (A^T A)^-1 without forming it; marginal
  /// covariances are its columns.
  Status solveNormal(const Scalar* rhs, Scalar* x) const;

  /// Minimum of the factorized objective, ||A x* - b||^2 (+ damping rows), from the rows the
  /// elimination set aside.
  Scalar residualSquaredNorm() const { return residual_; }
  /// The conditional of variable v after factorize().
  ConditionalView conditional(VarIndex v) const;
  /// Largest live workspace use of a factorization so far, in bytes: the column scales, every
  /// block not yet consumed and the step's stack, at the step where their sum peaks (space that
  /// only awaits compaction is not counted). Counts do not move it.
  std::size_t workspaceHighWater() const { return high_water_; }
  std::size_t workspaceCapacity() const { return workspace_bytes_; }

 private:
  struct Block {
    std::size_t offset = 0;  // into workspace_, bytes
    std::size_t bytes = 0;
    std::uint32_t num_keys = 0;
    std::uint32_t rows = 0;
    std::uint32_t cols = 0;
    std::uint8_t alive = 0;
    std::uint8_t packed = 0;  // a pending factor: rows stored from their leads
  };
  const VarIndex* blockKeys(const Block& b) const;
  std::uint32_t* blockLeads(const Block& b) const;
  Scalar* blockData(const Block& b) const;
  static std::uint64_t blockBytes(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols, bool packed);
  Status allocateBlock(std::uint32_t num_keys, std::uint32_t rows, std::uint32_t cols, bool packed,
                       std::size_t reserved_top, Block* out);
  void release(Block& block);
  void compact();
  Status eliminate(const LinearSystem& system, const Ordering& ordering, bool damped, const Scalar* damping,
                   const Scalar* column_squares, bool symbolic);
  void backSubstitute(Scalar* x, bool y_in_x) const;

  SparseQrCapacity capacity_;
  unsigned char* workspace_ = nullptr;
  std::size_t workspace_bytes_ = 0;
  std::size_t blocks_base_ = 0;  // blocks start after the column scales
  std::size_t bottom_ = 0;
  Scalar* column_scale_ = nullptr;
  std::size_t high_water_ = 0;
  std::uint64_t live_bytes_ = 0;   // blocks alive, at their full size
  std::uint64_t count_peak_ = 0;   // the counting mode's result
  bool symbolic_ = false;        // counting: blocks hold their keys only

  Block* conditionals_ = nullptr;   // by variable
  Block* contributions_ = nullptr;  // by creation
  std::uint32_t* creation_ = nullptr;  // blocks in creation order: v (conditional) or kContribBit|c
  std::uint32_t num_created_ = 0;
  std::uint32_t num_contributions_ = 0;
  std::int32_t* head_ = nullptr;    // first factor owned by variable (-1: none)
  std::int32_t* next_ = nullptr;    // next factor of the same owner; originals then contributions
  std::int32_t* column_ = nullptr;  // column of a variable in the current stack (-1: absent)
  VarIndex* separator_ = nullptr;
  const LinearSystem* system_ = nullptr;
  const Ordering* ordering_ = nullptr;
  Scalar residual_ = 0;
  bool factorized_ = false;
};

}  // namespace ddfsam::linear
