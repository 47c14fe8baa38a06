#include "ddfsam/wire/blob.hpp"

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/assert.hpp"

namespace ddfsam::wire {
namespace {

using condensed::CondensedGraph;

static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4, "float must be IEEE binary32");
static_assert(std::numeric_limits<Scalar>::is_iec559, "Scalar must be an IEEE type");

// ------------------------------------------------------------------------------------------------
// Layout constants (docs/wire-format.md).

constexpr std::size_t kOffsetVersion = 4;
constexpr std::size_t kOffsetFlags = 5;
constexpr std::size_t kOffsetRobot = 6;
constexpr std::size_t kOffsetSequence = 8;
constexpr std::size_t kOffsetTimestamp = 12;
constexpr std::size_t kOffsetCount = 20;
constexpr std::size_t kOffsetPrecision = 22;
constexpr std::size_t kOffsetReserved = 23;
constexpr std::size_t kOffsetPayloadBytes = 24;

// q16: per row i a step 2^e_i with 2^14 < R_ii / 2^e_i <= 2^15 unless a larger entry of the row
// forces a coarser step (every |value| / 2^e_i <= 2^23, so it is exact in a float32), clamped to
// [2^-149, 2^104] so that every coded value k * 2^e is a finite float32 (subnormals included).
constexpr int kQ16DiagBits = 15;
constexpr int kQ16MantissaBits = 23;
constexpr int kQ16MinExponent = -149;
constexpr int kQ16MaxExponent = 104;
constexpr int kQ16ExponentBias = 149;  // byte = e + 149, so 0..253
constexpr std::int32_t kQ16MaxDiag = std::int32_t(1) << kQ16DiagBits;
constexpr std::int32_t kQ16MaxMagnitude = std::int32_t(1) << kQ16MantissaBits;
constexpr int kMaxVarintBytes = 4;  // zigzag(|k| <= 2^23) < 2^25 needs at most 4 x 7 bits

// Deflation (docs/wire-format.md, "Deflation"). A worst-case bound from the code's rounding
// limits gives a delta that is always safe; the actual rounding errors then usually allow a
// smaller one. E changes with delta (the values rounded are R / (1 + delta)), so a smaller delta
// is accepted only after the bound evaluated at that very delta passes.
constexpr int kMaxSearchRounds = 4;        // passes over the actual errors (one is delta = 0)
constexpr int kMaxGrowRounds = 16;         // ... when there is no worst-case fallback
constexpr Scalar kDeflationGrowth = Scalar(1.125);
constexpr Scalar kSearchMargin = Scalar(1.03125);

bool validPrecision(Precision p) {
  return p == Precision::kFloat32 || p == Precision::kFloat16 || p == Precision::kQuant16;
}

struct Sizes {
  std::uint64_t n = 0;       // landmarks
  std::uint64_t m = 0;       // unknowns, 2n
  std::uint64_t values = 0;  // entries of R (packed) and d
};

Sizes sizesFor(std::uint64_t n) {
  Sizes s;
  s.n = n;
  s.m = 2 * n;
  s.values = s.m * (s.m + 1) / 2 + s.m;
  return s;
}

// Payload bytes, smallest and largest, for `n` landmarks (ids: 2 bytes, point: 8 bytes each).
void payloadRange(std::uint64_t n, Precision p, std::uint64_t* lo, std::uint64_t* hi) {
  const Sizes s = sizesFor(n);
  const std::uint64_t fixed = 10 * s.n;
  switch (p) {
    case Precision::kFloat32: *lo = *hi = fixed + 4 * s.values; return;
    case Precision::kFloat16: *lo = *hi = fixed + 2 * s.values; return;
    case Precision::kQuant16:
      *lo = fixed + s.m + s.values;
      *hi = fixed + s.m + kMaxVarintBytes * s.values;
      return;
  }
  *lo = *hi = 0;
}

// ------------------------------------------------------------------------------------------------
// Bytes, little-endian, one at a time.

class ByteWriter {
 public:
  ByteWriter(std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  // Past the end nothing is written; the position keeps counting so overflow is detectable.
  void u8(std::uint8_t v) {
    if (pos_ < size_) data_[pos_] = v;
    else overflow_ = true;
    ++pos_;
  }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v));
    u8(static_cast<std::uint8_t>(v >> 8));
  }
  void u32(std::uint32_t v) {
    for (int k = 0; k < 4; ++k) u8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void u64(std::uint64_t v) {
    for (int k = 0; k < 8; ++k) u8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void varint(std::uint32_t v) {
    while (v >= 0x80u) {
      u8(static_cast<std::uint8_t>((v & 0x7Fu) | 0x80u));
      v >>= 7;
    }
    u8(static_cast<std::uint8_t>(v));
  }
  void patchU32(std::size_t at, std::uint32_t v) {
    for (std::size_t k = 0; k < 4; ++k)
      if (at + k < size_) data_[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
  }
  std::size_t position() const { return pos_; }
  bool overflowed() const { return overflow_; }

 private:
  std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  bool overflow_ = false;
};

class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  bool u8(std::uint8_t* v) {
    if (pos_ >= size_) return false;
    *v = data_[pos_++];
    return true;
  }
  bool u16(std::uint16_t* v) {
    std::uint64_t x = 0;
    if (!little(2, &x)) return false;
    *v = static_cast<std::uint16_t>(x);
    return true;
  }
  bool u32(std::uint32_t* v) {
    std::uint64_t x = 0;
    if (!little(4, &x)) return false;
    *v = static_cast<std::uint32_t>(x);
    return true;
  }
  /// LEB128, at most kMaxVarintBytes, shortest form only.
  DecodeError varint(std::uint32_t* v) {
    std::uint32_t x = 0;
    for (int k = 0; k < kMaxVarintBytes; ++k) {
      std::uint8_t byte = 0;
      if (!u8(&byte)) return DecodeError::kBadLength;  // the payload ends inside a varint
      x |= static_cast<std::uint32_t>(byte & 0x7Fu) << (7 * k);
      if ((byte & 0x80u) == 0) {
        if (k > 0 && byte == 0) return DecodeError::kBadEncoding;  // overlong
        *v = x;
        return DecodeError::kNone;
      }
    }
    return DecodeError::kBadEncoding;
  }
  std::size_t remaining() const { return size_ - pos_; }

 private:
  bool little(int bytes, std::uint64_t* v) {
    if (size_ - pos_ < static_cast<std::size_t>(bytes)) return false;
    std::uint64_t x = 0;
    for (int k = 0; k < bytes; ++k) x |= static_cast<std::uint64_t>(data_[pos_ + k]) << (8 * k);
    pos_ += static_cast<std::size_t>(bytes);
    *v = x;
    return true;
  }
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

std::uint64_t readLittle(const std::uint8_t* p, int bytes) {
  std::uint64_t x = 0;
  for (int k = 0; k < bytes; ++k) x |= static_cast<std::uint64_t>(p[k]) << (8 * k);
  return x;
}

// ------------------------------------------------------------------------------------------------
// Number formats.

std::uint32_t floatBits(float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  return bits;
}
float floatFromBits(std::uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

Scalar absolute(Scalar x) { return x < 0 ? -x : x; }
// NaN - NaN and inf - inf are NaN (core/matrix.hpp has the same test, but pulls in Eigen).
bool finiteValue(Scalar x) { return x - x == x - x; }

// |x| <= 2^24: the nearest integer, ties to even.
std::int32_t roundHalfEven(Scalar x) {
  const bool negative = x < 0;
  const Scalar a = negative ? -x : x;
  std::int32_t i = static_cast<std::int32_t>(a);  // truncation
  const Scalar fraction = a - static_cast<Scalar>(i);  // exact
  if (fraction > Scalar(0.5) || (fraction == Scalar(0.5) && (i & 1) != 0)) ++i;
  return negative ? -i : i;
}

// The smallest t with a <= 2^t, for finite a > 0.
int ceilLog2(Scalar a) {
  int k = 0;
  const Scalar f = std::frexp(a, &k);  // a = f 2^k, f in [1/2, 1)
  return f == Scalar(0.5) ? k - 1 : k;
}

// floor(log2 a) for a normal, positive, finite a (read off the exponent bits).
int floorLog2(Scalar a) {
  if (sizeof(Scalar) == 8) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &a, sizeof bits);
    return static_cast<int>((bits >> 52) & 0x7FFu) - 1023;
  }
  std::uint32_t bits = 0;
  std::memcpy(&bits, &a, sizeof bits);
  return static_cast<int>((bits >> 23) & 0xFFu) - 127;
}

// 2^e, or the smallest positive Scalar if 2^e is below it (never rounds down to 0). Built from
// bits in the normal range: it runs in the encoder's innermost loop.
Scalar powerOfTwoAtLeast(int e) {
  Scalar x;
  if (sizeof(Scalar) == 8 && e >= -1022 && e <= 1023) {
    const std::uint64_t bits = static_cast<std::uint64_t>(e + 1023) << 52;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  }
  if (sizeof(Scalar) == 4 && e >= -126 && e <= 127) {
    const std::uint32_t bits = static_cast<std::uint32_t>(e + 127) << 23;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  }
  x = std::ldexp(Scalar(1), e);
  return x > 0 ? x : std::numeric_limits<Scalar>::denorm_min();
}

constexpr Scalar kSmallestNormal32 = Scalar(0x1p-126);
constexpr Scalar kSmallestNormal16 = Scalar(0x1p-14);

std::uint32_t zigzag(std::int32_t k) {
  return k >= 0 ? static_cast<std::uint32_t>(k) << 1 : (static_cast<std::uint32_t>(-(k + 1)) << 1) | 1u;
}
std::int32_t unzigzag(std::uint32_t z) {
  const std::int32_t half = static_cast<std::int32_t>(z >> 1);
  return (z & 1u) != 0 ? -half - 1 : half;
}

// One value in a precision: its bits on the wire (float32 bits, float16 bits or the zigzag of
// the q16 integer) and the value a decoder will read back. `exponent` is the q16 row exponent.
struct Coded {
  Scalar value = 0;
  std::uint32_t bits = 0;
};

bool codeValue(Precision precision, int exponent, Scalar x, Coded* out) {
  switch (precision) {
    case Precision::kFloat32: {
      if (!(absolute(x) <= static_cast<Scalar>(FLT_MAX))) return false;  // NaN too
      const float f = static_cast<float>(x);
      out->value = static_cast<Scalar>(f);
      out->bits = floatBits(f);
      return true;
    }
    case Precision::kFloat16: {
      std::uint16_t h = 0;
      if (!toFloat16(x, &h)) return false;
      out->value = fromFloat16(h);
      out->bits = h;
      return true;
    }
    case Precision::kQuant16: {
      const Scalar t = std::ldexp(x, -exponent);  // exact (or far below 1/2)
      if (!(absolute(t) <= static_cast<Scalar>(kQ16MaxMagnitude))) return false;
      const std::int32_t k = roundHalfEven(t);
      out->value = std::ldexp(static_cast<Scalar>(k), exponent);
      out->bits = zigzag(k);
      return true;
    }
  }
  return false;
}

// The q16 exponent of a row from its (positive) diagonal and its largest magnitude.
bool q16Exponent(Scalar diagonal, Scalar max_abs, int* exponent) {
  if (!(diagonal > 0)) return false;
  int e = ceilLog2(diagonal) - kQ16DiagBits;
  const int e_max = ceilLog2(max_abs) - kQ16MantissaBits;
  if (e_max > e) e = e_max;
  if (e < kQ16MinExponent) e = kQ16MinExponent;
  if (e > kQ16MaxExponent) return false;
  *exponent = e;
  return true;
}

// ------------------------------------------------------------------------------------------------
// Encoder: the graph as it goes on the wire. Row i of [R | d] is multiplied by the sign of R_ii
// (so the diagonal is positive) and d is corrected for the rounding of the linearization point
// to float32: with L0' = fl32(L0), d' = d - R (L0' - L0) keeps R (L - L0') - d' = R (L - L0) - d.

class Encoder {
 public:
  Encoder(const CondensedGraph& graph, Precision precision)
      : graph_(graph), precision_(precision), m_(graph.dim()) {}

  Status validate() {
    const std::uint32_t n = graph_.numLandmarks();
    for (std::uint32_t k = 1; k < n; ++k)
      if (!(graph_.ids()[k - 1] < graph_.ids()[k])) return Status::kInvalidArgument;
    for (std::uint32_t j = 0; j < m_; ++j) {
      const Scalar p = graph_.linearizationPoint()[j];
      if (!finiteValue(p) || !finiteValue(graph_.d()[j])) return Status::kNonFinite;
      if (!(absolute(p) <= static_cast<Scalar>(FLT_MAX))) return Status::kNonFinite;
      if (pointError(j) != 0) point_rounded_ = true;
    }
    const std::size_t packed = CondensedGraph::packedSize(graph_.numLandmarks());
    for (std::size_t k = 0; k < packed; ++k)
      if (!finiteValue(graph_.packedR()[k])) return Status::kNonFinite;
    for (std::uint32_t i = 0; i < m_; ++i)
      if (graph_.R(i, i) == 0) return Status::kSingular;
    for (std::uint32_t i = 0; i < m_; ++i)
      if (!finiteValue(rhs(i))) return Status::kNonFinite;
    return Status::kOk;
  }

  std::uint32_t dim() const { return m_; }

  // Sign-normalized R and corrected d.
  Scalar r(std::uint32_t i, std::uint32_t j) const {
    const Scalar x = graph_.R(i, j);
    return graph_.R(i, i) < 0 ? -x : x;
  }
  Scalar rhs(std::uint32_t i) const {
    Scalar x = graph_.d()[i];
    if (point_rounded_)
      for (std::uint32_t j = i; j < m_; ++j) x -= graph_.R(i, j) * pointError(j);
    return graph_.R(i, i) < 0 ? -x : x;
  }
  float point(std::uint32_t j) const { return static_cast<float>(graph_.linearizationPoint()[j]); }

  // The row's q16 exponent at deflation scale s (0 for the other precisions).
  Status rowExponent(std::uint32_t i, Scalar s, int* exponent) const {
    *exponent = 0;
    if (precision_ != Precision::kQuant16) return Status::kOk;
    Scalar max_abs = absolute(rhs(i) * s);
    for (std::uint32_t j = i; j < m_; ++j) {
      const Scalar a = absolute(r(i, j) * s);
      if (a > max_abs) max_abs = a;
    }
    const Scalar diagonal = r(i, i) * s;
    if (!(diagonal > 0)) return Status::kSingular;  // underflow
    return q16Exponent(diagonal, max_abs, exponent) ? Status::kOk : Status::kNonFinite;
  }

  Status code(Scalar x, int exponent, Coded* c) const {
    return codeValue(precision_, exponent, x, c) ? Status::kOk : Status::kNonFinite;
  }

  // True if every entry of R is representable as it stands: no deflation is needed.
  Status exact(bool* is_exact) const {
    *is_exact = true;
    for (std::uint32_t i = 0; i < m_ && *is_exact; ++i) {
      int e = 0;
      DDF_TRY(rowExponent(i, Scalar(1), &e));
      for (std::uint32_t j = i; j < m_; ++j) {
        Coded c;
        DDF_TRY(code(r(i, j), e, &c));
        if (c.value != r(i, j)) {
          *is_exact = false;
          break;
        }
      }
    }
    return Status::kOk;
  }

  // Half the q16 step of row i at scale 1 (0 for the other precisions).
  Status rowHalfStep(std::uint32_t i, Scalar* half_step) const {
    *half_step = 0;
    if (precision_ != Precision::kQuant16) return Status::kOk;
    int e = 0;
    DDF_TRY(rowExponent(i, Scalar(1), &e));
    *half_step = powerOfTwoAtLeast(e - 1);
    return Status::kOk;
  }

  // The largest rounding error the code can make on a value of magnitude <= |x| (q16: the row's
  // half step). It bounds the error at every scale s <= 1 too: ulps and q16 steps never grow
  // when the values shrink.
  Scalar worstError(Scalar x, Scalar row_half_step) const {
    const Scalar a = absolute(x);
    switch (precision_) {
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
  Status worstCaseBound(Scalar* z, Scalar* half_steps, Scalar* bound, Scalar* inverse_frobenius) const {
    const Scalar* packed = graph_.packedR();
    for (std::uint32_t i = 0; i < m_; ++i) DDF_TRY(rowHalfStep(i, &half_steps[i]));
    Scalar inverse = 0, sum = 0;
    for (std::uint32_t k = 0; k < m_; ++k) {
      z[k] = Scalar(1) / packed[graph_.packedIndex(k, k)];
      for (std::uint32_t i = k; i-- > 0;) {
        const Scalar* row = packed + graph_.packedIndex(i, i) - i;  // row[j] = R(i, j)
        Scalar acc = 0;
        for (std::uint32_t j = i + 1; j <= k; ++j) acc += row[j] * z[j];
        z[i] = -acc / row[i];
      }
      for (std::uint32_t i = 0; i <= k; ++i) {
        const Scalar* row = packed + graph_.packedIndex(i, i) - i;
        inverse += z[i] * z[i];
        Scalar b = 0;
        for (std::uint32_t j = i; j <= k; ++j) b += worstError(row[j], half_steps[i]) * absolute(z[j]);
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
  Status errorNorm(Scalar s, Scalar* w, Scalar* eta) const {
    const Scalar* packed = graph_.packedR();
    Scalar sum = 0;
    for (std::uint32_t i = 0; i < m_; ++i) {
      int e = 0;
      DDF_TRY(rowExponent(i, s, &e));
      std::uint32_t first = m_;  // the first column with a nonzero error in this row
      for (std::uint32_t k = i; k < m_; ++k) {
        const Scalar p = r(i, k) * s;  // exactly the value the blob codes
        Coded c;
        DDF_TRY(code(p, e, &c));
        Scalar acc = c.value - p;  // exact (Sterbenz): the coded value is within 2x of p, or 0
        if (first == m_ && acc != 0) first = k;
        if (first < m_) {
          std::size_t index = graph_.packedIndex(first, k);
          for (std::uint32_t l = first; l < k; ++l) {
            acc -= w[l] * packed[index];
            index += m_ - l - 1;  // R(l + 1, k)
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

 private:
  Scalar pointError(std::uint32_t j) const {
    const Scalar p = graph_.linearizationPoint()[j];
    return static_cast<Scalar>(static_cast<float>(p)) - p;
  }

  const CondensedGraph& graph_;
  Precision precision_;
  std::uint32_t m_;
  bool point_rounded_ = false;
};

// Picks delta (and s = 1 / (1 + delta)) with  bound(s) <= 1 - s,  where bound(s) bounds
// ||(code(fl(s R)) - s R) R^-1||_2 from above (docs/wire-format.md, "Deflation"). `z` and
// `scratch` hold m scalars each.
Status chooseDeflation(const Encoder& enc, Scalar* z, Scalar* scratch, Scalar* delta_out, Scalar* scale_out,
                       Scalar* bound_out) {
  const std::uint32_t m = enc.dim();
  Scalar r_frobenius = 0;
  for (std::uint32_t i = 0; i < m; ++i)
    for (std::uint32_t j = i; j < m; ++j) r_frobenius += enc.r(i, j) * enc.r(i, j);
  r_frobenius = std::sqrt(r_frobenius);
  Scalar worst = 0, inverse_frobenius = 0;
  DDF_TRY(enc.worstCaseBound(z, scratch, &worst, &inverse_frobenius));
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
    DDF_TRY(enc.errorNorm(s, z, &eta));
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

// ------------------------------------------------------------------------------------------------
// Decoder: one routine validates (sink == nullptr) and, run again, writes (sink != nullptr).

Status statusFor(DecodeError error) {
  switch (error) {
    case DecodeError::kNone: return Status::kOk;
    case DecodeError::kTooManyLandmarks: return Status::kCapacityExceeded;
    case DecodeError::kNonFinite: return Status::kNonFinite;
    case DecodeError::kBadDiagonal: return Status::kNonPositiveSigma;
    default: return Status::kInvalidArgument;
  }
}

DecodeError parseHeader(Span<const std::uint8_t> in, BlobHeader* h) {
  if (in.size() < kHeaderBytes) return DecodeError::kTruncated;
  const std::uint8_t* p = in.data();
  for (int k = 0; k < 4; ++k)
    if (p[k] != kMagic[k]) return DecodeError::kBadMagic;
  if (p[kOffsetVersion] != kVersion) return DecodeError::kBadVersion;
  if (p[kOffsetFlags] != 0 || p[kOffsetReserved] != 0) return DecodeError::kBadFlags;
  const Precision precision = static_cast<Precision>(p[kOffsetPrecision]);
  if (!validPrecision(precision)) return DecodeError::kBadPrecision;
  const std::uint16_t count = static_cast<std::uint16_t>(readLittle(p + kOffsetCount, 2));
  const std::uint32_t payload = static_cast<std::uint32_t>(readLittle(p + kOffsetPayloadBytes, 4));
  if (count > kMaxBlobLandmarks) return DecodeError::kBadLength;
  std::uint64_t lo = 0, hi = 0;
  payloadRange(count, precision, &lo, &hi);
  if (payload < lo || payload > hi) return DecodeError::kBadLength;
  h->version = p[kOffsetVersion];
  h->precision = precision;
  h->robot_id = static_cast<std::uint16_t>(readLittle(p + kOffsetRobot, 2));
  h->sequence = static_cast<std::uint32_t>(readLittle(p + kOffsetSequence, 4));
  h->timestamp = readLittle(p + kOffsetTimestamp, 8);
  h->num_landmarks = count;
  h->payload_bytes = payload;
  h->total_bytes = kHeaderBytes + static_cast<std::size_t>(payload) + kChecksumBytes;
  return DecodeError::kNone;
}

DecodeError parsePayload(Span<const std::uint8_t> in, const BlobHeader& h, CondensedGraph* sink) {
  ByteReader reader(in.data() + kHeaderBytes, h.payload_bytes);
  const std::uint32_t n = h.num_landmarks;
  const std::uint32_t m = 2 * n;
  if (sink != nullptr && sink->resize(n) != Status::kOk) return DecodeError::kTooManyLandmarks;

  std::uint16_t previous = 0;
  for (std::uint32_t k = 0; k < n; ++k) {
    std::uint16_t id = 0;
    if (!reader.u16(&id)) return DecodeError::kBadLength;
    if (k > 0 && !(previous < id)) return DecodeError::kIdsNotIncreasing;
    previous = id;
    if (sink != nullptr) sink->ids()[k] = id;
  }
  for (std::uint32_t j = 0; j < m; ++j) {
    std::uint32_t bits = 0;
    if (!reader.u32(&bits)) return DecodeError::kBadLength;
    const Scalar x = static_cast<Scalar>(floatFromBits(bits));
    if (!finiteValue(x)) return DecodeError::kNonFinite;
    if (sink != nullptr) sink->linearizationPoint()[j] = x;
  }

  Scalar* packed = sink != nullptr ? sink->packedR() : nullptr;
  std::size_t index = 0;
  if (h.precision == Precision::kQuant16) {
    for (std::uint32_t i = 0; i < m; ++i) {
      std::uint8_t biased = 0;
      if (!reader.u8(&biased)) return DecodeError::kBadLength;
      if (biased > kQ16MaxExponent + kQ16ExponentBias) return DecodeError::kBadEncoding;
      const int e = static_cast<int>(biased) - kQ16ExponentBias;
      for (std::uint32_t j = i; j <= m; ++j) {  // j == m: d_i
        std::uint32_t z = 0;
        const DecodeError error = reader.varint(&z);
        if (error != DecodeError::kNone) return error;
        if (z > 2u * static_cast<std::uint32_t>(kQ16MaxMagnitude)) return DecodeError::kBadEncoding;
        const std::int32_t k = unzigzag(z);
        if (j == i) {
          if (k <= 0) return DecodeError::kBadDiagonal;
          if (k > kQ16MaxDiag) return DecodeError::kBadEncoding;
        }
        const Scalar x = std::ldexp(static_cast<Scalar>(k), e);
        if (sink != nullptr) {
          if (j < m) packed[index++] = x;
          else sink->d()[i] = x;
        }
      }
    }
  } else {
    const bool half = h.precision == Precision::kFloat16;
    for (std::uint32_t i = 0; i <= m; ++i) {  // rows of R, then (i == m) d
      const std::uint32_t count = i < m ? m - i : m;
      for (std::uint32_t j = 0; j < count; ++j) {
        Scalar x = 0;
        if (half) {
          std::uint16_t bits = 0;
          if (!reader.u16(&bits)) return DecodeError::kBadLength;
          x = fromFloat16(bits);
        } else {
          std::uint32_t bits = 0;
          if (!reader.u32(&bits)) return DecodeError::kBadLength;
          x = static_cast<Scalar>(floatFromBits(bits));
        }
        if (!finiteValue(x)) return DecodeError::kNonFinite;
        if (i < m && j == 0 && !(x > 0)) return DecodeError::kBadDiagonal;
        if (sink != nullptr) {
          if (i < m) packed[index++] = x;
          else sink->d()[j] = x;
        }
      }
    }
  }
  if (reader.remaining() != 0) return DecodeError::kBadLength;
  if (sink != nullptr) {
    sink->robot_id = h.robot_id;
    sink->sequence = h.sequence;
    sink->timestamp = h.timestamp;
  }
  return DecodeError::kNone;
}

}  // namespace

const char* precisionName(Precision precision) {
  switch (precision) {
    case Precision::kFloat32: return "f32";
    case Precision::kFloat16: return "f16";
    case Precision::kQuant16: return "q16";
  }
  return "unknown";
}

const char* decodeErrorName(DecodeError error) {
  switch (error) {
    case DecodeError::kNone: return "none";
    case DecodeError::kNullOutput: return "null_output";
    case DecodeError::kTruncated: return "truncated";
    case DecodeError::kBadMagic: return "bad_magic";
    case DecodeError::kBadVersion: return "bad_version";
    case DecodeError::kBadFlags: return "bad_flags";
    case DecodeError::kBadPrecision: return "bad_precision";
    case DecodeError::kBadLength: return "bad_length";
    case DecodeError::kBadChecksum: return "bad_checksum";
    case DecodeError::kTooManyLandmarks: return "too_many_landmarks";
    case DecodeError::kIdsNotIncreasing: return "ids_not_increasing";
    case DecodeError::kNonFinite: return "non_finite";
    case DecodeError::kBadDiagonal: return "bad_diagonal";
    case DecodeError::kBadEncoding: return "bad_encoding";
  }
  return "unknown_decode_error";
}

bool toFloat16(Scalar value, std::uint16_t* bits) {
  if (!finiteValue(value)) return false;
  const std::uint16_t sign = std::signbit(value) ? 0x8000u : 0u;
  const Scalar a = absolute(value);
  if (a == 0) {
    *bits = sign;
    return true;
  }
  // 65520 = 65504 + half its ulp: it and everything above round to infinity.
  if (!(a < Scalar(65520))) return false;
  int k = 0;
  (void)std::frexp(a, &k);
  const int exponent = k - 1;                              // 2^exponent <= a < 2^(exponent + 1)
  const bool subnormal = exponent < -14;
  const int quantum = subnormal ? -24 : exponent - 10;     // ulp of the result
  std::int32_t mantissa = roundHalfEven(std::ldexp(a, -quantum));  // exact scaling, < 2^11 + 1
  if (subnormal) {
    // 0..1024; 1024 is the smallest normal, whose bits are exactly 0x0400.
    *bits = static_cast<std::uint16_t>(sign | static_cast<std::uint16_t>(mantissa));
    return true;
  }
  int biased = exponent + 15;
  if (mantissa == 2048) {  // rounded up to the next binade
    mantissa = 1024;
    ++biased;
  }
  if (biased >= 31) return false;
  *bits = static_cast<std::uint16_t>(sign | (biased << 10) | (mantissa - 1024));
  return true;
}

Scalar fromFloat16(std::uint16_t bits) {
  const int biased = (bits >> 10) & 0x1F;
  const int fraction = bits & 0x3FF;
  Scalar magnitude;
  if (biased == 31) {
    magnitude = fraction == 0 ? std::numeric_limits<Scalar>::infinity() : std::numeric_limits<Scalar>::quiet_NaN();
  } else if (biased == 0) {
    magnitude = std::ldexp(static_cast<Scalar>(fraction), -24);
  } else {
    magnitude = std::ldexp(static_cast<Scalar>(1024 + fraction), biased - 25);
  }
  return (bits & 0x8000u) != 0 ? -magnitude : magnitude;
}

std::size_t encodedSize(std::uint32_t num_landmarks, Precision precision) {
  if (!validPrecision(precision) || num_landmarks > kMaxBlobLandmarks) return 0;
  std::uint64_t lo = 0, hi = 0;
  payloadRange(num_landmarks, precision, &lo, &hi);
  return static_cast<std::size_t>(kHeaderBytes + hi + kChecksumBytes);
}

Status encode(const CondensedGraph& graph, Precision precision, Span<std::uint8_t> out, std::size_t* written,
              EncodeInfo* info) {
  if (written != nullptr) *written = 0;
  if (written == nullptr || !validPrecision(precision)) return Status::kInvalidArgument;
  const std::uint32_t n = graph.numLandmarks();
  if (n > kMaxBlobLandmarks) return Status::kCapacityExceeded;
  if (precision != Precision::kQuant16 && out.size() < encodedSize(n, precision)) return Status::kOutOfMemory;

  Encoder enc(graph, precision);
  DDF_TRY(enc.validate());
  const std::uint32_t m = enc.dim();

  // Deflation, only if some entry of R does not survive the precision as it is. The caller's
  // output buffer serves as scratch until the blob is written over it.
  Scalar delta = 0, scale = 1, bound = 0;
  bool is_exact = true;
  DDF_TRY(enc.exact(&is_exact));
  if (!is_exact) {
    Arena scratch(out.data(), out.size());
    Scalar* z = scratch.allocate<Scalar>(m);
    Scalar* more = scratch.allocate<Scalar>(m);
    if (z == nullptr || more == nullptr) return Status::kOutOfMemory;
    DDF_TRY(chooseDeflation(enc, z, more, &delta, &scale, &bound));
  }

  ByteWriter w(out.data(), out.size());
  for (int k = 0; k < 4; ++k) w.u8(kMagic[k]);
  w.u8(kVersion);
  w.u8(0);  // flags
  w.u16(graph.robot_id);
  w.u32(graph.sequence);
  w.u64(graph.timestamp);
  w.u16(static_cast<std::uint16_t>(n));
  w.u8(static_cast<std::uint8_t>(precision));
  w.u8(0);  // reserved
  w.u32(0);  // payload length, patched below
  for (std::uint32_t k = 0; k < n; ++k) w.u16(graph.ids()[k]);
  for (std::uint32_t j = 0; j < m; ++j) w.u32(floatBits(enc.point(j)));

  if (precision == Precision::kQuant16) {
    for (std::uint32_t i = 0; i < m; ++i) {
      int e = 0;
      DDF_TRY(enc.rowExponent(i, scale, &e));
      w.u8(static_cast<std::uint8_t>(e + kQ16ExponentBias));
      for (std::uint32_t j = i; j <= m; ++j) {
        Coded c;
        DDF_TRY(enc.code(j < m ? enc.r(i, j) * scale : enc.rhs(i) * scale, e, &c));
        if (j == i && !(c.value > 0)) return Status::kSingular;
        w.varint(c.bits);
      }
    }
  } else {
    const bool half = precision == Precision::kFloat16;
    for (std::uint32_t i = 0; i <= m; ++i) {
      const std::uint32_t count = i < m ? m - i : m;
      for (std::uint32_t j = 0; j < count; ++j) {
        Coded c;
        DDF_TRY(enc.code(i < m ? enc.r(i, i + j) * scale : enc.rhs(j) * scale, 0, &c));
        if (i < m && j == 0 && !(c.value > 0)) return Status::kSingular;
        if (half) w.u16(static_cast<std::uint16_t>(c.bits));
        else w.u32(c.bits);
      }
    }
  }
  const std::size_t payload = w.position() - kHeaderBytes;
  w.patchU32(kOffsetPayloadBytes, static_cast<std::uint32_t>(payload));
  if (w.overflowed() || out.size() - w.position() < kChecksumBytes) return Status::kOutOfMemory;
  w.u32(crc32c(Span<const std::uint8_t>(out.data(), w.position())));

  *written = w.position();
  if (info != nullptr) {
    info->deflation = delta;
    info->error_bound = bound;
    info->bytes = w.position();
  }
  return Status::kOk;
}

Status peekHeader(Span<const std::uint8_t> in, BlobHeader* header, DecodeError* why) {
  BlobHeader h;
  DecodeError error = header == nullptr ? DecodeError::kNullOutput : parseHeader(in, &h);
  if (why != nullptr) *why = error;
  if (error != DecodeError::kNone) return statusFor(error);
  *header = h;
  return Status::kOk;
}

Status decode(Span<const std::uint8_t> in, CondensedGraph* out, DecodeError* why) {
  BlobHeader h;
  DecodeError error = out == nullptr ? DecodeError::kNullOutput : parseHeader(in, &h);
  if (error == DecodeError::kNone) {
    if (in.size() < h.total_bytes) error = DecodeError::kTruncated;
    else if (in.size() > h.total_bytes) error = DecodeError::kBadLength;
  }
  if (error == DecodeError::kNone) {
    const std::size_t body = h.total_bytes - kChecksumBytes;
    const std::uint32_t stored = static_cast<std::uint32_t>(readLittle(in.data() + body, 4));
    if (crc32c(Span<const std::uint8_t>(in.data(), body)) != stored) error = DecodeError::kBadChecksum;
  }
  if (error == DecodeError::kNone && h.num_landmarks > out->capacity()) error = DecodeError::kTooManyLandmarks;
  if (error == DecodeError::kNone) error = parsePayload(in, h, nullptr);
  if (error == DecodeError::kNone) {
    const DecodeError written = parsePayload(in, h, out);
    DDF_ASSERT(written == DecodeError::kNone);  // the same checks passed a moment ago
  }
  if (why != nullptr) *why = error;
  return statusFor(error);
}

}  // namespace ddfsam::wire
