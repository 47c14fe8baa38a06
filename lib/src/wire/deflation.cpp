#include "deflation.hpp"

#include <cmath>

#include "ieee_math.hpp"

namespace ddfsam::wire::detail {
namespace {

// A worst-case bound from the code's rounding limits gives a delta that is always safe; the
// actual rounding errors then usually allow a smaller one. E changes with delta (the values
// rounded are R / (1 + delta)), so a smaller delta is accepted only after the bound evaluated at
// that very delta passes.
constexpr int kMaxSearchRounds = 4;        // passes over the actual errors (one is delta = 0)
constexpr int kMaxGrowRounds = 16;         // ... when there is no worst-case fallback
constexpr Scalar kDeflationGrowth = Scalar(1.125);
constexpr Scalar kSearchMargin = Scalar(1.03125);

constexpr Scalar kSmallestNormal32 = Scalar(0x1p-126);
constexpr Scalar kSmallestNormal16 = Scalar(0x1p-14);

// Half the q16 step of row i at scale 1 (0 for the other precisions).
Status rowHalfStep(const WireGraph& enc, std::uint32_t i, Scalar* half_step) {
  *half_step = 0;
  if (enc.precision() != Precision::kQuant16) return Status::kOk;
  int e = 0;
  DDF_TRY(enc.rowExponent(i, Scalar(1), &e));
  *half_step = powerOfTwoAtLeast(e - 1);
  return Status::kOk;
}

// The largest rounding error the code can make on a value of magnitude <= |x| (q16: the row's
// half step). It bounds the error at every scale s <= 1 too: ulps and q16 steps never grow
// when the values shrink.
Scalar worstError(Precision precision, Scalar x, Scalar row_half_step) {
  const Scalar a = absolute(x);
  switch (precision) {
    case Precision::kFloat32:
      if (a < kSmallestNormal32) return powerOfTwoAtLeast(-150);
      return powerOfTwoAtLeast(floorLog2(a) - 24);
    case Precision::kFloat16:
      if (a < kSmallestNormal16) return powerOfTwoAtLeast(-25);
      return powerOfTwoAtLeast(floorLog2(a) - 11);
    case Precision::kQuant16:
      return row_half_step;
  }
  return 0;
}

// By columns z_k = R^-1 e_k (back substitution, z supported on 0..k): ||R^-1||_F and the
// worst-case bound || W |R^-1| ||_F >= ||E R^-1||_F, W_ij = worstError(R_ij). The signs of the
// rows do not matter here (|R^-1| and the norms are the same for S R), so this works on the
// graph's R directly, row by row in its packed storage. `half_steps` holds m scalars.
Status worstCaseBound(const WireGraph& enc, Scalar* z, Scalar* half_steps, Scalar* bound,
                      Scalar* inverse_frobenius) {
  const condensed::CondensedGraph& graph = enc.graph();
  const Precision precision = enc.precision();
  const std::uint32_t m = enc.dim();
  const Scalar* packed = graph.packedR();
  for (std::uint32_t i = 0; i < m; ++i) DDF_TRY(rowHalfStep(enc, i, &half_steps[i]));
  Scalar inverse = 0, sum = 0;
  for (std::uint32_t k = 0; k < m; ++k) {
    z[k] = Scalar(1) / packed[graph.packedIndex(k, k)];
    for (std::uint32_t i = k; i-- > 0;) {
      const Scalar* row = packed + graph.packedIndex(i, i) - i;  // row[j] = R(i, j)
      Scalar acc = 0;
      for (std::uint32_t j = i + 1; j <= k; ++j) acc += row[j] * z[j];
      z[i] = -acc / row[i];
    }
    for (std::uint32_t i = 0; i <= k; ++i) {
      const Scalar* row = packed + graph.packedIndex(i, i) - i;
      inverse += z[i] * z[i];
      Scalar b = 0;
      for (std::uint32_t j = i; j <= k; ++j) b += worstError(precision, row[j], half_steps[i]) * absolute(z[j]);
      sum += b * b;
    }
  }
  *bound = std::sqrt(sum);
  *inverse_frobenius = std::sqrt(inverse);
  return Status::kOk;
}

// ||E R^-1||_F for the actual rounding error E = code(s S R) - s S R (S: the row signs), by
// rows: row i of E (S R)^-1 solves y^T S R = e_i^T E. With w = S y this is w^T R = e_i^T E,
// so the substitution runs on the graph's R, walking column k down its packed storage, and
// |w| = |y|. (The rounding of s R itself is accounted by the caller.)
Status errorNorm(const WireGraph& enc, Scalar s, Scalar* w, Scalar* eta) {
  const condensed::CondensedGraph& graph = enc.graph();
  const std::uint32_t m = enc.dim();
  const Scalar* packed = graph.packedR();
  Scalar sum = 0;
  for (std::uint32_t i = 0; i < m; ++i) {
    int e = 0;
    DDF_TRY(enc.rowExponent(i, s, &e));
    std::uint32_t first = m;  // the first column with a nonzero error in this row
    for (std::uint32_t k = i; k < m; ++k) {
      const Scalar p = enc.r(i, k) * s;  // exactly the value the blob codes
      Coded c;
      DDF_TRY(enc.code(p, e, &c));
      Scalar acc = c.value - p;  // exact (Sterbenz): the coded value is within 2x of p, or 0
      if (first == m && acc != 0) first = k;
      if (first < m) {
        std::size_t index = graph.packedIndex(first, k);
        for (std::uint32_t l = first; l < k; ++l) {
          acc -= w[l] * packed[index];
          index += m - l - 1;  // R(l + 1, k)
        }
        acc /= packed[index];  // R(k, k)
      }
      w[k] = acc;
      sum += acc * acc;
    }
  }
  *eta = std::sqrt(sum);
  return Status::kOk;
}

}  // namespace

Status chooseDeflation(const WireGraph& enc, Scalar* z, Scalar* scratch, Scalar* delta_out, Scalar* scale_out,
                       Scalar* bound_out) {
  const std::uint32_t m = enc.dim();
  Scalar r_frobenius = 0;
  for (std::uint32_t i = 0; i < m; ++i)
    for (std::uint32_t j = i; j < m; ++j) r_frobenius += enc.r(i, j) * enc.r(i, j);
  r_frobenius = std::sqrt(r_frobenius);
  Scalar worst = 0, inverse_frobenius = 0;
  DDF_TRY(worstCaseBound(enc, z, scratch, &worst, &inverse_frobenius));
  // kappa_F = ||R||_F ||R^-1||_F bounds the Skeel condition number || |R| |R^-1| ||_2, which
  // governs both the rounding of s R (u kappa_F) and the error of the substitutions (relative
  // m u kappa_F); both are added to every bound below.
  const Scalar kappa = r_frobenius * inverse_frobenius;
  const Scalar u = kEpsilon / 2;
  const Scalar c = static_cast<Scalar>(m) * u * kappa;
  if (!(c < Scalar(0.25))) return Status::kSingular;  // the bound itself would be unreliable
  auto safeBound = [&](Scalar eta) { return eta * (Scalar(1) + 2 * c) + u * kappa; };

  bool found = false;
  auto accept = [&](Scalar delta, Scalar s, Scalar bound) {
    found = true;
    *delta_out = delta;
    *scale_out = s;
    *bound_out = bound;
  };
  // The worst case holds at every delta: delta = B / (1 - B) is safe without a look at E.
  const Scalar fallback = safeBound(worst);
  if (fallback < Scalar(0.5)) {
    Scalar delta = fallback / (Scalar(1) - fallback);
    for (int k = 0; k < 4 && !found; ++k, delta *= kSearchMargin) {  // absorbs the rounding of s
      const Scalar s = Scalar(1) / (Scalar(1) + delta);
      if (fallback <= Scalar(1) - s) accept(delta, s, fallback);
    }
  }

  // Actual errors: delta = 0 first (never safe here: some entry is inexact), then candidates
  // just above what the last pass measured, or halfway between the largest unsafe delta and the
  // best safe one.
  Scalar delta = 0, unsafe = 0;
  const int rounds = found ? kMaxSearchRounds : kMaxGrowRounds;
  for (int round = 0; round < rounds; ++round) {
    const Scalar s = Scalar(1) / (Scalar(1) + delta);
    Scalar eta = 0;
    DDF_TRY(errorNorm(enc, s, z, &eta));
    const Scalar bound = safeBound(eta);
    const bool finite_bound = bound < Scalar(0.5);
    if (finite_bound && bound <= Scalar(1) - s) {
      if (!found || delta < *delta_out) accept(delta, s, bound);
    } else if (delta > unsafe) {
      unsafe = delta;
    }
    const Scalar need = finite_bound ? bound / (Scalar(1) - bound) * kSearchMargin : Scalar(0);
    if (found) {
      const Scalar best = *delta_out;
      Scalar next = need;
      if (!(next > unsafe && next < best / kSearchMargin)) next = (unsafe + best) / 2;
      if (!(next < best / kSearchMargin)) break;  // no worthwhile improvement left
      delta = next;
    } else {
      if (!finite_bound && round > 0) break;
      delta = (need > delta * kDeflationGrowth ? need : delta * kDeflationGrowth);
      if (!(delta > 0)) break;
    }
  }
  return found ? Status::kOk : Status::kSingular;
}

}  // namespace ddfsam::wire::detail
