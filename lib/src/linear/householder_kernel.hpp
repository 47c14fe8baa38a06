// The Householder kernel as a template over the SIMD chunk type, included by exactly the
// translation units that instantiate it: householder.cpp (the build's own vector width) and, on
// x86-64, householder_avx.cpp (compiled with -mavx, run only where the CPU has AVX).
//
// Everything here has internal linkage on purpose. Each including file is compiled with its own
// instruction set; an inline function with external linkage would be merged by the linker across
// them, and the AVX copy could then run on a CPU without AVX.
//
// The trailing update is register-tiled: for a chunk of columns the reflector products
// w = tau v^T A(:, chunk) stay in registers across the read pass over the rows and the write pass
// A(:, chunk) -= v w^T that follows, so w never round-trips through memory. Each column is still
// summed in row order, as the plain two-pass algorithm does, whatever the chunk width: the SSE2
// and AVX instantiations give bitwise the same result (x86-64 builds use no fused multiply-add).
// Reflectors are applied in pairs when possible (compact WY with two columns): one read pass and
// one write pass apply both.
#pragma once

#include <cmath>
#include <cstring>

#include "ddfsam/core/scalar.hpp"

namespace ddfsam::linear {
namespace {

template <typename T>
inline T load(const Scalar* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename T>
inline void store(Scalar* p, const T& v) {
  std::memcpy(p, &v, sizeof v);
}
// Scalars directly: memcpy would not assume their alignment, which costs on ARM.
template <>
inline Scalar load<Scalar>(const Scalar* p) {
  return *p;
}
template <>
inline void store<Scalar>(Scalar* p, const Scalar& v) {
  *p = v;
}

// A reflector H = I - tau u u^T on rows p..p+rows-1 of one column: u_p = h, and u_i for i > p is
// stored in the column itself (below the pivot, which already holds beta).
struct Reflector {
  Scalar h;
  Scalar tau;
};

// Rows p..p+rows-1 of a chunk of columns: `col` points at (p, first column of the chunk), `u` at
// (p, reflector column).
template <typename T, int NV>
inline void applyOneChunk(Scalar* __restrict col, const Scalar* __restrict u, long stride, int rows, Reflector r) {
  constexpr int L = static_cast<int>(sizeof(T) / sizeof(Scalar));
  T w[NV];
#pragma GCC unroll 8
  for (int c = 0; c < NV; ++c) w[c] = r.h * load<T>(col + c * L);
  for (int i = 1; i < rows; ++i) {
    const Scalar ui = u[i * stride];
    const Scalar* row = col + i * stride;
#pragma GCC unroll 8
    for (int c = 0; c < NV; ++c) w[c] += ui * load<T>(row + c * L);
  }
#pragma GCC unroll 8
  for (int c = 0; c < NV; ++c) {
    w[c] *= r.tau;
    store<T>(col + c * L, load<T>(col + c * L) - r.h * w[c]);
  }
  for (int i = 1; i < rows; ++i) {
    const Scalar ui = u[i * stride];
    Scalar* row = col + i * stride;
#pragma GCC unroll 8
    for (int c = 0; c < NV; ++c) store<T>(row + c * L, load<T>(row + c * L) - ui * w[c]);
  }
}

// Two reflectors at once: u1 on rows p..p+rows1-1 (column of `u1`), u2 on rows p+1..p+rows2-1
// (column of `u2`), rows2 >= rows1 >= 2. With s = u2^T u1, H2 H1 A = A - u1 w1^T - u2 w2^T where
// w1 = tau1 A^T u1 and w2 = tau2 (A^T u2 - s w1).
template <typename T, int NV>
inline void applyTwoChunk(Scalar* __restrict col, const Scalar* __restrict u1, const Scalar* __restrict u2, long stride,
                          int rows1, int rows2, Reflector r1, Reflector r2, Scalar s) {
  constexpr int L = static_cast<int>(sizeof(T) / sizeof(Scalar));
  T w1[NV], w2[NV];
  const Scalar u11 = u1[stride];
#pragma GCC unroll 8
  for (int c = 0; c < NV; ++c) {
    const T x = load<T>(col + stride + c * L);
    w1[c] = r1.h * load<T>(col + c * L);
    w1[c] += u11 * x;
    w2[c] = r2.h * x;
  }
  int i = 2;
  for (; i < rows1; ++i) {
    const Scalar a1 = u1[i * stride];
    const Scalar a2 = u2[i * stride];
    const Scalar* row = col + i * stride;
#pragma GCC unroll 8
    for (int c = 0; c < NV; ++c) {
      const T x = load<T>(row + c * L);
      w1[c] += a1 * x;
      w2[c] += a2 * x;
    }
  }
  for (; i < rows2; ++i) {
    const Scalar a2 = u2[i * stride];
    const Scalar* row = col + i * stride;
#pragma GCC unroll 8
    for (int c = 0; c < NV; ++c) w2[c] += a2 * load<T>(row + c * L);
  }
#pragma GCC unroll 8
  for (int c = 0; c < NV; ++c) {
    w1[c] *= r1.tau;
    w2[c] = r2.tau * (w2[c] - s * w1[c]);
    store<T>(col + c * L, load<T>(col + c * L) - r1.h * w1[c]);
    store<T>(col + stride + c * L, (load<T>(col + stride + c * L) - u11 * w1[c]) - r2.h * w2[c]);
  }
  for (i = 2; i < rows1; ++i) {
    const Scalar a1 = u1[i * stride];
    const Scalar a2 = u2[i * stride];
    Scalar* row = col + i * stride;
#pragma GCC unroll 8
    for (int c = 0; c < NV; ++c) store<T>(row + c * L, (load<T>(row + c * L) - a1 * w1[c]) - a2 * w2[c]);
  }
  for (; i < rows2; ++i) {
    const Scalar a2 = u2[i * stride];
    Scalar* row = col + i * stride;
#pragma GCC unroll 8
    for (int c = 0; c < NV; ++c) store<T>(row + c * L, load<T>(row + c * L) - a2 * w2[c]);
  }
}

// Widest chunk, in Vecs: the two accumulator sets of the paired kernel (2 kWide Vecs) plus the
// reflector coefficients fit 16 registers (x86-64 SSE2/AVX, fpv5-d16).
constexpr int kWide = 4;

// Applies the reflector in column j from row p to columns first..n-1.
template <typename Vec>
void applyOne(Scalar* a, long stride, int j, int p, int rows, int first, int n, Reflector r) {
  constexpr int kLanes = static_cast<int>(sizeof(Vec) / sizeof(Scalar));
  Scalar* base = a + p * stride;
  const Scalar* u = base + j;
  int c = first;
  for (; c + kWide * kLanes <= n; c += kWide * kLanes) applyOneChunk<Vec, kWide>(base + c, u, stride, rows, r);
  if (kWide > 2 && c + 2 * kLanes <= n) {
    applyOneChunk<Vec, 2>(base + c, u, stride, rows, r);
    c += 2 * kLanes;
  }
  if (c + kLanes <= n) {
    applyOneChunk<Vec, 1>(base + c, u, stride, rows, r);
    c += kLanes;
  }
  // Fewer than kLanes columns are left: up to 7 with eight lanes (AVX floats).
  for (; c + 4 <= n; c += 4) applyOneChunk<Scalar, 4>(base + c, u, stride, rows, r);
  switch (n - c) {
    case 3: applyOneChunk<Scalar, 3>(base + c, u, stride, rows, r); break;
    case 2: applyOneChunk<Scalar, 2>(base + c, u, stride, rows, r); break;
    case 1: applyOneChunk<Scalar, 1>(base + c, u, stride, rows, r); break;
    default: break;
  }
}

// Applies H2 H1 (H1 in column j from row p, H2 in column j + 1 from row p + 1) to columns
// first..n-1.
template <typename Vec>
void applyTwo(Scalar* a, long stride, int j, int p, int rows1, int rows2, int first, int n, Reflector r1,
              Reflector r2, Scalar s) {
  Scalar* base = a + p * stride;
  const Scalar* u1 = base + j;
  const Scalar* u2 = base + j + 1;
  constexpr int kLanes = static_cast<int>(sizeof(Vec) / sizeof(Scalar));
  int c = first;
  for (; c + kWide * kLanes <= n; c += kWide * kLanes)
    applyTwoChunk<Vec, kWide>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s);
  if (kWide > 2 && c + 2 * kLanes <= n) {
    applyTwoChunk<Vec, 2>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s);
    c += 2 * kLanes;
  }
  if (c + kLanes <= n) {
    applyTwoChunk<Vec, 1>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s);
    c += kLanes;
  }
  for (; c + 4 <= n; c += 4) applyTwoChunk<Scalar, 4>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s);
  switch (n - c) {
    case 3: applyTwoChunk<Scalar, 3>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s); break;
    case 2: applyTwoChunk<Scalar, 2>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s); break;
    case 1: applyTwoChunk<Scalar, 1>(base + c, u1, u2, stride, rows1, rows2, r1, r2, s); break;
    default: break;
  }
}

enum class Pivot { kNone, kTrivial, kReflector, kScaledReflector };

// Builds the reflector that maps x = (x_0 .. x_{rows-1}) (stride apart) to beta e_0, given
// sum = sum of x_i^2 (unused when rows == 1), and stores beta in x_0.
// kNone: x is zero. kTrivial: a single row, already triangular (x untouched).
// kReflector: u_0 = x_0 - beta, u_i = x_i kept as they are, tau = 2 / u^T u.
// kScaledReflector: x was too large or too small to square safely; u = (1, x_i / (x_0 - beta))
// with the x_i rescaled in place, as LAPACK does, and the norm taken on x / max|x_i|.
Pivot makeReflector(Scalar* x, long stride, int rows, Scalar sum, Reflector* r) {
  if (rows == 1) return std::abs(x[0]) > 0 ? Pivot::kTrivial : Pivot::kNone;
  // The plain sum of squares neither overflows nor loses anything relevant to underflow while it
  // stays well inside the exponent range (bounds are powers of two, so compared exactly); the
  // window is kept narrow enough that the unnormalized u (entries up to the norm) cannot push
  // w = tau A^T u out of range before |A| itself nears it. Outside it, and for zero or NaN, the
  // careful path normalizes as before.
  constexpr Scalar kLow = sizeof(Scalar) == 4 ? Scalar(0x1p-40) : Scalar(0x1p-600);
  constexpr Scalar kHigh = sizeof(Scalar) == 4 ? Scalar(0x1p40) : Scalar(0x1p600);
  const Scalar alpha = x[0];
  if (sum >= kLow && sum <= kHigh) {
    const Scalar norm = std::sqrt(sum);
    const Scalar beta = alpha >= 0 ? -norm : norm;  // opposite sign of alpha: no cancellation
    // u^T u = (alpha - beta)^2 + sum - alpha^2 = 2 beta (beta - alpha).
    r->h = alpha - beta;
    r->tau = Scalar(1) / (beta * (beta - alpha));
    x[0] = beta;
    return Pivot::kReflector;
  }
  Scalar scale = 0;
  for (int i = 0; i < rows; ++i) {
    const Scalar v = std::abs(x[i * stride]);
    if (v > scale) scale = v;
  }
  if (scale == 0) return Pivot::kNone;
  const Scalar inv_scale = Scalar(1) / scale;
  Scalar scaled = 0;
  for (int i = 0; i < rows; ++i) {
    const Scalar v = x[i * stride] * inv_scale;
    scaled += v * v;
  }
  const Scalar norm = scale * std::sqrt(scaled);
  const Scalar beta = alpha >= 0 ? -norm : norm;
  r->h = 1;
  r->tau = (beta - alpha) / beta;
  const Scalar inv_v0 = Scalar(1) / (alpha - beta);
  for (int i = 1; i < rows; ++i) x[i * stride] *= inv_v0;
  x[0] = beta;
  return Pivot::kScaledReflector;
}

// sum over i in [from, to) of a_i b_i, entries `stride` apart. Down a column the loads are strided
// and each term is cheap, so one running sum would wait on its own additions (the latency of
// an add per row); four interleaved sums keep the FPU busy. The order is fixed: deterministic.
inline Scalar stridedDot(const Scalar* a, const Scalar* b, long stride, int from, int to) {
  Scalar s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int i = from;
  for (; i + 4 <= to; i += 4) {
    s0 += a[i * stride] * b[i * stride];
    s1 += a[(i + 1) * stride] * b[(i + 1) * stride];
    s2 += a[(i + 2) * stride] * b[(i + 2) * stride];
    s3 += a[(i + 3) * stride] * b[(i + 3) * stride];
  }
  for (; i < to; ++i) s0 += a[i * stride] * b[i * stride];
  return (s0 + s1) + (s2 + s3);
}

inline Scalar sumOfSquares(const Scalar* x, long stride, int rows) { return stridedDot(x, x, stride, 0, rows); }

inline bool isReflector(Pivot r) { return r == Pivot::kReflector || r == Pivot::kScaledReflector; }


// The whole triangularization with chunks of type Vec (see householder.hpp for the contract).
template <typename Vec>
int triangularize(Scalar* a, int m, int n, int stride, int k, const int* row_end, int* pivot_of_column,
                  Scalar* work) {
  (void)work;  // the reflector products live in registers
  const long ld = stride;
  auto endOf = [&](int j) {
    const int end = row_end != nullptr ? row_end[j] : m;
    return end > m ? m : end;
  };
  auto setPivot = [&](int j, int row) {
    if (pivot_of_column != nullptr) pivot_of_column[j] = row;
  };
  int p = 0;
  int j = 0;
  while (j < k) {
    const int end1 = endOf(j);
    if (p >= end1) {
      setPivot(j, -1);
      ++j;
      continue;
    }
    Scalar* x1 = a + p * ld + j;
    const int rows1 = end1 - p;
    Reflector r1{};
    const Pivot k1 = makeReflector(x1, ld, rows1, rows1 > 1 ? sumOfSquares(x1, ld, rows1) : Scalar(0), &r1);
    if (k1 == Pivot::kNone) {
      setPivot(j, -1);
      ++j;
      continue;
    }
    setPivot(j, p);
    if (k1 == Pivot::kTrivial) {
      ++p;
      ++j;
      continue;
    }
    const int end2 = j + 1 < k ? endOf(j + 1) : 0;
    if (end2 >= end1) {
      // Pair: bring column j + 1 up to date with H1 (summing its squares below row p on the way),
      // build its reflector, then apply both to the rest in one read pass and one write pass.
      const int rows2 = end2 - p;  // counted from row p; H2 spans rows p+1..end2-1
      Scalar* x2 = x1 + 1;
      Scalar w = r1.h * x2[0] + stridedDot(x1, x2, ld, 1, rows1);
      w *= r1.tau;
      x2[0] -= r1.h * w;
      x2[ld] -= x1[ld] * w;
      // Two interleaved partial sums each, for the reason given at stridedDot.
      Scalar sum2a = x2[ld] * x2[ld], sum2b = 0;
      Scalar dota = 0, dotb = 0;  // sum over rows below p+1 of u1_i x2_i
      int i = 2;
      for (; i + 2 <= rows1; i += 2) {
        const Scalar va = x2[i * ld] - x1[i * ld] * w;
        const Scalar vb = x2[(i + 1) * ld] - x1[(i + 1) * ld] * w;
        x2[i * ld] = va;
        x2[(i + 1) * ld] = vb;
        sum2a += va * va;
        sum2b += vb * vb;
        dota += x1[i * ld] * va;
        dotb += x1[(i + 1) * ld] * vb;
      }
      for (; i < rows1; ++i) {
        const Scalar v = x2[i * ld] - x1[i * ld] * w;
        x2[i * ld] = v;
        sum2a += v * v;
        dota += x1[i * ld] * v;
      }
      Scalar dot = dota + dotb;
      const Scalar sum2 = (sum2a + sum2b) + stridedDot(x2, x2, ld, i, rows2);
      Reflector r2{};
      const Pivot k2 = makeReflector(x2 + ld, ld, rows2 - 1, sum2, &r2);
      setPivot(j + 1, k2 == Pivot::kNone ? -1 : p + 1);
      if (isReflector(k2)) {
        if (k2 == Pivot::kScaledReflector) {
          dot = stridedDot(x1, x2, ld, 2, rows1);
        }
        const Scalar s = r2.h * x1[ld] + dot;
        applyTwo<Vec>(a, ld, j, p, rows1, rows2, j + 2, n, r1, r2, s);
        for (i = 1; i < rows1; ++i) x1[i * ld] = 0;
        for (i = 2; i < rows2; ++i) x2[i * ld] = 0;
      } else {
        applyOne<Vec>(a, ld, j, p, rows1, j + 2, n, r1);
        for (i = 1; i < rows1; ++i) x1[i * ld] = 0;
      }
      p += k2 == Pivot::kNone ? 1 : 2;
      j += 2;
      continue;
    }
    applyOne<Vec>(a, ld, j, p, rows1, j + 1, n, r1);
    for (int i = 1; i < rows1; ++i) x1[i * ld] = 0;
    ++p;
    ++j;
  }
  return p;
}

}  // namespace
}  // namespace ddfsam::linear
