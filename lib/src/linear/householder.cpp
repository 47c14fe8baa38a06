#include "ddfsam/linear/householder.hpp"

#include <cmath>
#include <cstring>

namespace ddfsam::linear {

namespace {

// The trailing update is register-tiled: for a chunk of columns the reflector products
// w = tau v^T A(:, chunk) stay in registers across the read pass over the rows and the write pass
// A(:, chunk) -= v w^T that follows, so w never round-trips through memory. Each column is still
// summed in row order, as the plain two-pass algorithm does. Reflectors are applied in pairs when
// possible (compact WY with two columns): one read pass and one write pass apply both.
//
// GCC vector extensions keep the chunks in SIMD registers where the target has them and lower to
// scalar code elsewhere (Cortex-M7, double on ARMv7); they are plain C++ to every other tool.
typedef Scalar Vec __attribute__((vector_size(16)));
constexpr int kLanes = static_cast<int>(sizeof(Vec) / sizeof(Scalar));

// Widest chunk, in vectors: two accumulator sets of kWide vectors must fit the register file.
#if defined(__SSE2__) || defined(__aarch64__) || (defined(__ARM_NEON) && defined(DDFSAM_SCALAR_FLOAT))
constexpr int kWide = 4;
#else
constexpr int kWide = 2;
#endif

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

// Rows p..p+rows-1 of a chunk of columns: `col` points at (p, first column of the chunk), `v` at
// (p, reflector column); v_p = 1 is implicit, v_i for i > p is stored.
template <typename T, int NV>
inline void applyOneChunk(Scalar* __restrict col, const Scalar* __restrict v, long stride, int rows, Scalar tau) {
  constexpr int L = static_cast<int>(sizeof(T) / sizeof(Scalar));
  T w[NV];
#pragma GCC unroll 8
  for (int u = 0; u < NV; ++u) w[u] = load<T>(col + u * L);
  for (int i = 1; i < rows; ++i) {
    const Scalar vi = v[i * stride];
    const Scalar* r = col + i * stride;
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) w[u] += vi * load<T>(r + u * L);
  }
#pragma GCC unroll 8
  for (int u = 0; u < NV; ++u) {
    w[u] *= tau;
    store<T>(col + u * L, load<T>(col + u * L) - w[u]);
  }
  for (int i = 1; i < rows; ++i) {
    const Scalar vi = v[i * stride];
    Scalar* r = col + i * stride;
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) store<T>(r + u * L, load<T>(r + u * L) - vi * w[u]);
  }
}

// Two reflectors at once: v1 on rows p..p+rows1-1 (v1_p = 1), v2 on rows p+1..p+rows2-1
// (v2_{p+1} = 1), rows2 >= rows1 >= 2. With s = v2^T v1, H2 H1 A = A - v1 w1^T - v2 w2^T where
// w1 = tau1 A^T v1 and w2 = tau2 (A^T v2 - s w1).
template <typename T, int NV>
inline void applyTwoChunk(Scalar* __restrict col, const Scalar* __restrict v1, const Scalar* __restrict v2, long stride,
                          int rows1, int rows2, Scalar tau1, Scalar tau2, Scalar s) {
  constexpr int L = static_cast<int>(sizeof(T) / sizeof(Scalar));
  T w1[NV], w2[NV];
  {
    const Scalar v11 = v1[stride];
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) {
      w1[u] = load<T>(col + u * L);
      w2[u] = load<T>(col + stride + u * L);
      w1[u] += v11 * w2[u];
    }
  }
  int i = 2;
  for (; i < rows1; ++i) {
    const Scalar a1 = v1[i * stride];
    const Scalar a2 = v2[i * stride];
    const Scalar* r = col + i * stride;
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) {
      const T x = load<T>(r + u * L);
      w1[u] += a1 * x;
      w2[u] += a2 * x;
    }
  }
  for (; i < rows2; ++i) {
    const Scalar a2 = v2[i * stride];
    const Scalar* r = col + i * stride;
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) w2[u] += a2 * load<T>(r + u * L);
  }
  {
    const Scalar v11 = v1[stride];
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) {
      w1[u] *= tau1;
      w2[u] = tau2 * (w2[u] - s * w1[u]);
      store<T>(col + u * L, load<T>(col + u * L) - w1[u]);
      store<T>(col + stride + u * L, (load<T>(col + stride + u * L) - v11 * w1[u]) - w2[u]);
    }
  }
  for (i = 2; i < rows1; ++i) {
    const Scalar a1 = v1[i * stride];
    const Scalar a2 = v2[i * stride];
    Scalar* r = col + i * stride;
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) store<T>(r + u * L, (load<T>(r + u * L) - a1 * w1[u]) - a2 * w2[u]);
  }
  for (; i < rows2; ++i) {
    const Scalar a2 = v2[i * stride];
    Scalar* r = col + i * stride;
#pragma GCC unroll 8
    for (int u = 0; u < NV; ++u) store<T>(r + u * L, load<T>(r + u * L) - a2 * w2[u]);
  }
}

// Applies H = I - tau v v^T (v in column j from row p, see applyOneChunk) to columns first..n-1.
void applyOne(Scalar* a, long stride, int j, int p, int rows, int first, int n, Scalar tau) {
  Scalar* base = a + p * stride;
  const Scalar* v = base + j;
  int c = first;
  for (; c + kWide * kLanes <= n; c += kWide * kLanes) applyOneChunk<Vec, kWide>(base + c, v, stride, rows, tau);
  if (kWide > 2 && c + 2 * kLanes <= n) {
    applyOneChunk<Vec, 2>(base + c, v, stride, rows, tau);
    c += 2 * kLanes;
  }
  if (c + kLanes <= n) {
    applyOneChunk<Vec, 1>(base + c, v, stride, rows, tau);
    c += kLanes;
  }
  switch (n - c) {
    case 3: applyOneChunk<Scalar, 3>(base + c, v, stride, rows, tau); break;
    case 2: applyOneChunk<Scalar, 2>(base + c, v, stride, rows, tau); break;
    case 1: applyOneChunk<Scalar, 1>(base + c, v, stride, rows, tau); break;
    default: break;
  }
}

// Applies H2 H1 (v1 in column j from row p, v2 in column j + 1 from row p + 1) to columns first..n-1.
void applyTwo(Scalar* a, long stride, int j, int p, int rows1, int rows2, int first, int n, Scalar tau1, Scalar tau2,
              Scalar s) {
  Scalar* base = a + p * stride;
  const Scalar* v1 = base + j;
  const Scalar* v2 = base + j + 1;
  int c = first;
  for (; c + kWide * kLanes <= n; c += kWide * kLanes)
    applyTwoChunk<Vec, kWide>(base + c, v1, v2, stride, rows1, rows2, tau1, tau2, s);
  if (kWide > 2 && c + 2 * kLanes <= n) {
    applyTwoChunk<Vec, 2>(base + c, v1, v2, stride, rows1, rows2, tau1, tau2, s);
    c += 2 * kLanes;
  }
  if (c + kLanes <= n) {
    applyTwoChunk<Vec, 1>(base + c, v1, v2, stride, rows1, rows2, tau1, tau2, s);
    c += kLanes;
  }
  switch (n - c) {
    case 3: applyTwoChunk<Scalar, 3>(base + c, v1, v2, stride, rows1, rows2, tau1, tau2, s); break;
    case 2: applyTwoChunk<Scalar, 2>(base + c, v1, v2, stride, rows1, rows2, tau1, tau2, s); break;
    case 1: applyTwoChunk<Scalar, 1>(base + c, v1, v2, stride, rows1, rows2, tau1, tau2, s); break;
    default: break;
  }
}

enum class Pivot { kNone, kTrivial, kReflector };

// Builds the reflector that maps x = (x_0 .. x_{rows-1}) (stride apart) to beta e_0:
// H = I - tau v v^T with v_0 = 1, v_i = x_i / (x_0 - beta). Stores beta in x_0 and v_i in x_i.
// kNone: x is zero. kTrivial: a single row, already triangular (x untouched).
Pivot makeReflector(Scalar* x, long stride, int rows, Scalar* tau) {
  Scalar scale = 0;
  Scalar sum = 0;
  for (int i = 0; i < rows; ++i) {
    const Scalar v = x[i * stride];
    const Scalar av = std::abs(v);
    if (av > scale) scale = av;
    sum += v * v;
  }
  if (scale == 0) return Pivot::kNone;
  if (rows == 1) return Pivot::kTrivial;
  // The plain sum of squares can neither overflow nor lose anything relevant to underflow when the
  // largest entry is well inside the exponent range (checked against powers of two, so exactly);
  // otherwise sum again scaled by the largest entry, which matters in float builds.
  constexpr Scalar kLow = sizeof(Scalar) == 4 ? Scalar(0x1p-40) : Scalar(0x1p-450);
  constexpr Scalar kHigh = sizeof(Scalar) == 4 ? Scalar(0x1p40) : Scalar(0x1p450);
  Scalar norm;
  if (scale >= kLow && scale <= kHigh) {
    norm = std::sqrt(sum);
  } else {
    const Scalar inv_scale = Scalar(1) / scale;
    Scalar scaled = 0;
    for (int i = 0; i < rows; ++i) {
      const Scalar v = x[i * stride] * inv_scale;
      scaled += v * v;
    }
    norm = scale * std::sqrt(scaled);
  }
  const Scalar alpha = x[0];
  const Scalar beta = alpha >= 0 ? -norm : norm;  // opposite sign of alpha: no cancellation
  *tau = (beta - alpha) / beta;
  const Scalar inv_v0 = Scalar(1) / (alpha - beta);
  for (int i = 1; i < rows; ++i) x[i * stride] *= inv_v0;
  x[0] = beta;
  return Pivot::kReflector;
}

inline void zeroBelow(Scalar* x, long stride, int rows) {
  for (int i = 1; i < rows; ++i) x[i * stride] = 0;
}

}  // namespace

int householderTriangularize(Scalar* a, int m, int n, int stride, int k, const int* row_end,
                             int* pivot_of_column, Scalar* work) {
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
    Scalar tau1 = 0;
    const Pivot r1 = makeReflector(x1, ld, rows1, &tau1);
    if (r1 == Pivot::kNone) {
      setPivot(j, -1);
      ++j;
      continue;
    }
    setPivot(j, p);
    if (r1 == Pivot::kTrivial) {
      ++p;
      ++j;
      continue;
    }
    const int end2 = j + 1 < k ? endOf(j + 1) : 0;
    if (end2 >= end1) {
      // Pair: bring column j + 1 up to date with H1, build its reflector, then apply both to the
      // rest in one read pass and one write pass.
      const int rows2 = end2 - p;  // counted from row p; H2 spans rows p+1..end2-1
      Scalar* x2 = x1 + 1;
      Scalar w = x2[0];
      for (int i = 1; i < rows1; ++i) w += x1[i * ld] * x2[i * ld];
      w *= tau1;
      x2[0] -= w;
      for (int i = 1; i < rows1; ++i) x2[i * ld] -= x1[i * ld] * w;
      Scalar tau2 = 0;
      const Pivot r2 = makeReflector(x2 + ld, ld, rows2 - 1, &tau2);
      setPivot(j + 1, r2 == Pivot::kNone ? -1 : p + 1);
      if (r2 == Pivot::kReflector) {
        Scalar s = x1[ld];  // v2_{p+1} = 1
        for (int i = 2; i < rows1; ++i) s += x2[i * ld] * x1[i * ld];
        applyTwo(a, ld, j, p, rows1, rows2, j + 2, n, tau1, tau2, s);
        zeroBelow(x2 + ld, ld, rows2 - 1);
      } else {
        applyOne(a, ld, j, p, rows1, j + 2, n, tau1);
      }
      zeroBelow(x1, ld, rows1);
      p += r2 == Pivot::kNone ? 1 : 2;
      j += 2;
      continue;
    }
    applyOne(a, ld, j, p, rows1, j + 1, n, tau1);
    zeroBelow(x1, ld, rows1);
    ++p;
    ++j;
  }
  return p;
}

}  // namespace ddfsam::linear
