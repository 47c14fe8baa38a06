// Wire format v1 (ddfsam/wire/blob.hpp, docs/wire-format.md): the documented layout built by hand,
// round trips per precision, the no-overconfidence guarantee of the lossy precisions (Loewner
// order, checked with Eigen in long double) and their mean-shift bound, and the decoder against
// every single-byte change, every truncation and every content check behind a valid checksum.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/random.hpp"

using ddfsam::Arena;
using ddfsam::Scalar;
using ddfsam::Span;
using ddfsam::Status;
using ddfsam::condensed::CondensedGraph;
using ddfsam::sim::Random;
using ddfsam::wire::DecodeError;
using ddfsam::wire::Precision;
namespace wire = ddfsam::wire;

namespace {

using Bytes = std::vector<std::uint8_t>;
using MatL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
using VecL = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

constexpr Precision kAllPrecisions[] = {Precision::kFloat32, Precision::kFloat16, Precision::kQuant16};
constexpr bool kFloatBuild = sizeof(Scalar) == 4;

// A CondensedGraph with its own storage.
struct OwnedGraph {
  explicit OwnedGraph(std::uint32_t capacity)
      : buffer(CondensedGraph::requiredBytes(capacity)), arena(buffer.data(), buffer.size()) {
    REQUIRE(graph.init(arena, capacity) == Status::kOk);
  }
  OwnedGraph(const OwnedGraph&) = delete;
  OwnedGraph& operator=(const OwnedGraph&) = delete;

  std::vector<std::uint8_t> buffer;
  Arena arena;
  CondensedGraph graph;
};

// Everything observable about a graph, compared bit for bit.
struct Snapshot {
  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp = 0;
  std::vector<std::uint16_t> ids;
  std::vector<Scalar> point, r, d;
};

Snapshot snapshot(const CondensedGraph& g) {
  Snapshot s;
  s.robot_id = g.robot_id;
  s.sequence = g.sequence;
  s.timestamp = g.timestamp;
  s.ids.assign(g.ids(), g.ids() + g.numLandmarks());
  s.point.assign(g.linearizationPoint(), g.linearizationPoint() + g.dim());
  s.r.assign(g.packedR(), g.packedR() + CondensedGraph::packedSize(g.numLandmarks()));
  s.d.assign(g.d(), g.d() + g.dim());
  return s;
}

bool sameBits(const std::vector<Scalar>& a, const std::vector<Scalar>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Scalar)) == 0);
}

bool operator==(const Snapshot& a, const Snapshot& b) {
  return a.robot_id == b.robot_id && a.sequence == b.sequence && a.timestamp == b.timestamp && a.ids == b.ids &&
         sameBits(a.point, b.point) && sameBits(a.r, b.r) && sameBits(a.d, b.d);
}

enum class Conditioning { kWell, kIll, kExtreme, kSlamLike };

// A random graph: ids strictly increasing, R upper triangular with nonzero diagonal.
//   kWell      diagonal in [5, 20], off-diagonals N(0, 0.5/sqrt(m)) times the row's diagonal
//   kIll       diagonal 10^U(-1.5, 1.5) in any order (condition numbers ~1e3; 10^U(-1, 1) in a
//              float build), same off-diagonals
//   kExtreme   diagonal 10^U(-3, 3) (condition numbers up to ~1e6; 10^U(-2, 2) in a float build)
//   kSlamLike  diagonal in [9, 90], off-diagonals of log-uniform size 1e-4..1 times half the
//              diagonal: roughly the profile of a condensed landmark map (diagonal 9..115,
//              about 45% of the off-diagonals below 2^-8 of it, a few percent above 1/4)
// With `negative_rows`, about a third of the rows of [R | d] are negated.
void fillRandom(CondensedGraph& g, std::uint32_t n, Conditioning kind, Random& rng, bool negative_rows = false) {
  REQUIRE(g.resize(n) == Status::kOk);
  g.robot_id = static_cast<std::uint16_t>(rng.next());
  g.sequence = static_cast<std::uint32_t>(rng.next());
  g.timestamp = rng.next();
  std::uint32_t id = static_cast<std::uint32_t>(rng.next() % 100);
  for (std::uint32_t k = 0; k < n; ++k) {
    g.ids()[k] = static_cast<std::uint16_t>(id);
    id += 1 + static_cast<std::uint32_t>(rng.next() % 5);
  }
  const std::uint32_t m = g.dim();
  const double ill = kFloatBuild ? 1.0 : 1.5, extreme = kFloatBuild ? 2.0 : 3.0;
  for (std::uint32_t j = 0; j < m; ++j) {
    g.linearizationPoint()[j] = static_cast<Scalar>(rng.uniform(-60, 60));
    g.d()[j] = static_cast<Scalar>(rng.normal(0.5));
  }
  for (std::uint32_t i = 0; i < m; ++i) {
    double diagonal = 0;
    switch (kind) {
      case Conditioning::kWell: diagonal = rng.uniform(5, 20); break;
      case Conditioning::kIll: diagonal = std::pow(10.0, rng.uniform(-ill, ill)); break;
      case Conditioning::kExtreme: diagonal = std::pow(10.0, rng.uniform(-extreme, extreme)); break;
      case Conditioning::kSlamLike: diagonal = rng.uniform(9, 90); break;
    }
    const double sign = negative_rows && rng.uniform() < 0.33 ? -1.0 : 1.0;
    g.R(i, i) = static_cast<Scalar>(sign * diagonal);
    for (std::uint32_t j = i + 1; j < m; ++j) {
      double x = 0;
      if (kind == Conditioning::kSlamLike)
        x = (rng.uniform() < 0.5 ? -0.5 : 0.5) * diagonal * std::pow(10.0, rng.uniform(-4, 0));
      else
        x = rng.normal(0.5 / std::sqrt(static_cast<double>(m))) * diagonal;
      g.R(i, j) = static_cast<Scalar>(sign * x);
    }
    if (sign < 0) g.d()[i] = -g.d()[i];
  }
}

Bytes encodeOrFail(const CondensedGraph& g, Precision p, wire::EncodeInfo* info = nullptr) {
  Bytes out(wire::encodedSize(g.numLandmarks(), p));
  std::size_t written = 0;
  const Status s = wire::encode(g, p, Span<std::uint8_t>(out.data(), out.size()), &written, info);
  INFO("precision " << wire::precisionName(p) << ": " << ddfsam::statusName(s));
  REQUIRE(s == Status::kOk);
  REQUIRE(written <= out.size());
  out.resize(written);
  return out;
}

Status decodeBytes(const Bytes& b, CondensedGraph* g, DecodeError* why = nullptr) {
  return wire::decode(Span<const std::uint8_t>(b.data(), b.size()), g, why);
}

// ---- independent references

std::uint32_t referenceCrc32c(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t k = 0; k < n; ++k) {
    c ^= p[k];
    for (int bit = 0; bit < 8; ++bit) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
  }
  return ~c;
}

void putLe(Bytes& b, std::uint64_t v, int bytes) {
  for (int k = 0; k < bytes; ++k) b.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}
void setLe(Bytes& b, std::size_t at, std::uint64_t v, int bytes) {
  for (int k = 0; k < bytes; ++k) b[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
}

// Rewrites the payload length and the checksum after a test has edited a blob.
void reseal(Bytes& b) {
  REQUIRE(b.size() >= 32);
  setLe(b, 24, b.size() - 32, 4);
  setLe(b, b.size() - 4, referenceCrc32c(b.data(), b.size() - 4), 4);
}

MatL denseR(const CondensedGraph& g) {
  const int m = static_cast<int>(g.dim());
  MatL r = MatL::Zero(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = i; j < m; ++j) r(i, j) = static_cast<long double>(g.R(i, j));
  return r;
}
VecL vectorOf(const Scalar* v, std::uint32_t m) {
  VecL x(m);
  for (std::uint32_t i = 0; i < m; ++i) x(i) = static_cast<long double>(v[i]);
  return x;
}

long double frobeniusCondition(const MatL& r) {
  const MatL inverse = r.triangularView<Eigen::Upper>().solve(MatL::Identity(r.rows(), r.cols()));
  return r.norm() * inverse.norm();
}

// The largest singular value of R_coded R^-1: <= 1 iff R_coded^T R_coded <= R^T R.
long double informationGain(const CondensedGraph& truth, const CondensedGraph& coded) {
  const MatL r = denseR(truth);
  const MatL inverse = r.triangularView<Eigen::Upper>().solve(MatL::Identity(r.rows(), r.cols()));
  const MatL gain = denseR(coded) * inverse;
  Eigen::JacobiSVD<MatL> svd(gain);
  return svd.singularValues()(0);
}

// Smallest eigenvalue of R^T R - R_coded^T R_coded, relative to ||R^T R||.
long double smallestEigenvalueOfLoss(const CondensedGraph& truth, const CondensedGraph& coded) {
  const MatL r = denseR(truth), rc = denseR(coded);
  const MatL info = r.transpose() * r;
  const MatL loss = info - rc.transpose() * rc;
  Eigen::SelfAdjointEigenSolver<MatL> eig(loss);
  return eig.eigenvalues()(0) / info.norm();
}

// Half a unit in the last place of `a` >= 0 in a binary format with `mantissa` fraction bits and
// smallest normal exponent `min_exponent`.
long double halfUlp(long double a, int mantissa, int min_exponent) {
  int e = min_exponent;
  if (a >= std::ldexp(1.0L, min_exponent)) {
    int k = 0;
    std::frexp(a, &k);
    e = k - 1;
  }
  return std::ldexp(1.0L, e - mantissa - 1);
}

// The documented mean-shift bound (docs/wire-format.md, "Mean shift") against the actual shift,
// both in the metric of the true Gaussian (in sigmas): ||R (mean_coded - mean)||.
struct MeanShift {
  long double mahalanobis = 0;  // actual
  long double bound = 0;        // documented bound
  long double metres = 0;       // max-norm of the shift of the mean
};

MeanShift meanShift(const CondensedGraph& truth, const CondensedGraph& coded, Precision p, Scalar delta) {
  const std::uint32_t m = truth.dim();
  MatL r = denseR(truth);
  VecL d = vectorOf(truth.d(), m);
  for (std::uint32_t i = 0; i < m; ++i)
    if (r(i, i) < 0) {  // the encoder's sign normalization (changes nothing below)
      r.row(i) = -r.row(i);
      d(i) = -d(i);
    }
  const VecL point = vectorOf(truth.linearizationPoint(), m);
  const VecL coded_point = vectorOf(coded.linearizationPoint(), m);
  const MatL rc = denseR(coded);
  const VecL dc = vectorOf(coded.d(), m);
  const VecL mean = point + r.triangularView<Eigen::Upper>().solve(d);
  const VecL coded_mean = coded_point + rc.triangularView<Eigen::Upper>().solve(dc);

  // d corrected for the float32 point, then the values the encoder rounded: s R and s d'.
  const VecL d_prime = d - r * (coded_point - point);
  const VecL mu_prime = r.triangularView<Eigen::Upper>().solve(d_prime);
  const long double s = 1.0L / (1.0L + static_cast<long double>(delta));
  const long double u = static_cast<long double>(ddfsam::kEpsilon);
  // Per-entry rounding bounds of the code (plus the rounding of the scaling by s).
  auto epsilon = [&](long double scaled, long double codedValue, long double row_step) {
    const long double a = std::max(std::fabs(scaled), std::fabs(codedValue));
    long double e = 0;
    switch (p) {
      case Precision::kFloat32: e = kFloatBuild ? 0 : halfUlp(a, 23, -126); break;
      case Precision::kFloat16: e = halfUlp(a, 10, -14); break;
      case Precision::kQuant16: e = row_step / 2; break;
    }
    return e + u * a;
  };
  long double eps_d2 = 0, eps_r2 = 0;
  for (std::uint32_t i = 0; i < m; ++i) {
    // q16 step: 2^e_i <= max(s R_ii 2^-14, s max|row| 2^-22, 2^-149).
    long double row_max = std::fabs(s * d_prime(i));
    for (std::uint32_t j = i; j < m; ++j) row_max = std::max(row_max, std::fabs(s * r(i, j)));
    const long double step =
        std::max({s * r(i, i) * std::ldexp(1.0L, -14), row_max * std::ldexp(1.0L, -22), std::ldexp(1.0L, -149)});
    for (std::uint32_t j = i; j < m; ++j) {
      const long double e = epsilon(s * r(i, j), rc(i, j), step);
      eps_r2 += e * e;
    }
    const long double e = epsilon(s * d_prime(i), dc(i), step);
    eps_d2 += e * e;
  }
  const long double dl = static_cast<long double>(delta);
  MeanShift out;
  out.mahalanobis = (r * (coded_mean - mean)).norm();
  out.bound = (std::sqrt(eps_d2) + std::sqrt(eps_r2) * mu_prime.norm()) * (1 + dl) / (1 - dl);
  out.metres = (coded_mean - mean).cwiseAbs().maxCoeff();
  return out;
}

}  // namespace

// ------------------------------------------------------------------------------------------------

TEST_CASE("CRC-32C matches the standard check value and a bitwise reference", "[wire]") {
  const char* check = "123456789";
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(check);
  CHECK(wire::crc32c(Span<const std::uint8_t>(bytes, 9)) == 0xE3069283u);
  CHECK(wire::crc32c(Span<const std::uint8_t>()) == 0u);
  Random rng(11);
  Bytes data(1000);
  for (auto& b : data) b = static_cast<std::uint8_t>(rng.next());
  for (std::size_t n : {1u, 7u, 64u, 1000u})
    CHECK(wire::crc32c(Span<const std::uint8_t>(data.data(), n)) == referenceCrc32c(data.data(), n));
}

TEST_CASE("float16 conversion: every half round-trips; nearest even; subnormals; overflow fails", "[wire]") {
  // Every finite half maps back to its own bits.
  std::vector<std::pair<double, std::uint16_t>> positives;  // all finite positive halves, increasing
  int finite = 0, mismatches = 0;
  for (std::uint32_t b = 0; b < 0x10000u; ++b) {
    const auto bits = static_cast<std::uint16_t>(b);
    const Scalar x = wire::fromFloat16(bits);
    if (((b >> 10) & 0x1F) == 0x1F) {
      CHECK_FALSE(std::isfinite(static_cast<double>(x)));
      std::uint16_t out = 0xABCD;
      CHECK_FALSE(wire::toFloat16(x, &out));
      CHECK(out == 0xABCD);
      continue;
    }
    ++finite;
    std::uint16_t back = 0;
    if (!wire::toFloat16(x, &back) || back != bits) ++mismatches;
    if (b > 0 && b < 0x7C00u) positives.emplace_back(static_cast<double>(x), bits);
  }
  CHECK(finite == 2 * 31 * 1024);
  CHECK(mismatches == 0);
  CHECK(wire::fromFloat16(0x3C00) == Scalar(1));
  CHECK(wire::fromFloat16(0x7BFF) == Scalar(65504));
  CHECK(wire::fromFloat16(0x0001) == static_cast<Scalar>(std::ldexp(1.0, -24)));
  CHECK(wire::fromFloat16(0x0400) == static_cast<Scalar>(std::ldexp(1.0, -14)));
  CHECK(std::signbit(static_cast<double>(wire::fromFloat16(0x8000))));

  auto half = [](double x) {
    std::uint16_t h = 0;
    REQUIRE(wire::toFloat16(static_cast<Scalar>(x), &h));
    return h;
  };
  // Ties go to the even mantissa, subnormals included; the subnormal/normal boundary is seamless.
  CHECK(half(std::ldexp(1.0, -25)) == 0x0000);        // half of the smallest subnormal
  CHECK(half(3 * std::ldexp(1.0, -25)) == 0x0002);    // 1.5 ulp -> 2
  CHECK(half(5 * std::ldexp(1.0, -25)) == 0x0002);    // 2.5 ulp -> 2
  CHECK(half(std::ldexp(1.0, -26)) == 0x0000);
  CHECK(half(2047 * std::ldexp(1.0, -25)) == 0x0400);  // 1023.5 ulp -> smallest normal
  CHECK(half(1.0 + std::ldexp(1.0, -11)) == 0x3C00);  // tie between 1 and 1 + 2^-10 -> 1
  CHECK(half(1.0 + 3 * std::ldexp(1.0, -11)) == 0x3C02);
  CHECK(half(2048 + 1) == 0x6800);                    // tie -> 2048 (even)
  CHECK(half(-0.0) == 0x8000);
  CHECK(half(65504) == 0x7BFF);
  CHECK(half(65519) == 0x7BFF);
  std::uint16_t h = 0x1234;
  CHECK_FALSE(wire::toFloat16(Scalar(65520), &h));  // rounds to infinity: an error
  CHECK_FALSE(wire::toFloat16(Scalar(-1e6), &h));
  CHECK_FALSE(wire::toFloat16(std::numeric_limits<Scalar>::quiet_NaN(), &h));
  CHECK_FALSE(wire::toFloat16(std::numeric_limits<Scalar>::infinity(), &h));
  CHECK(h == 0x1234);

  // Random magnitudes against the nearest half found by search (ties to even bits).
  Random rng(5);
  int wrong = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double x = static_cast<double>(static_cast<Scalar>(std::pow(2.0, rng.uniform(-27, 16))));
    if (x >= 65520) continue;
    const auto hi = std::lower_bound(positives.begin(), positives.end(), std::make_pair(x, std::uint16_t(0)));
    const double below = hi == positives.begin() ? 0.0 : (hi - 1)->first;
    const std::uint16_t below_bits = hi == positives.begin() ? 0 : (hi - 1)->second;
    std::uint16_t expected = below_bits;
    if (hi != positives.end()) {
      const double up = hi->first - x, down = x - below;
      if (up < down || (up == down && (hi->second & 1u) == 0)) expected = hi->second;
    }
    const Scalar sign = rng.uniform() < 0.5 ? Scalar(-1) : Scalar(1);
    std::uint16_t got = 0;
    if (!wire::toFloat16(sign * static_cast<Scalar>(x), &got) ||
        got != static_cast<std::uint16_t>(expected | (sign < 0 ? 0x8000u : 0u)))
      ++wrong;
  }
  CHECK(wrong == 0);
}

TEST_CASE("encodedSize: exact for f32 and f16, the worst case for q16", "[wire]") {
  auto values = [](std::size_t n) { return 2 * n * (2 * n + 1) / 2 + 2 * n; };
  for (std::uint32_t n : {0u, 1u, 3u, 48u, 64u}) {
    CHECK(wire::encodedSize(n, Precision::kFloat32) == 32 + 10 * n + 4 * values(n));
    CHECK(wire::encodedSize(n, Precision::kFloat16) == 32 + 10 * n + 2 * values(n));
    CHECK(wire::encodedSize(n, Precision::kQuant16) == 32 + 12 * n + 4 * values(n));
  }
  CHECK(wire::encodedSize(48, Precision::kFloat32) == 19520);
  CHECK(wire::encodedSize(48, Precision::kFloat16) == 10016);
  CHECK(wire::encodedSize(48, Precision::kQuant16) == 19616);
  CHECK(wire::encodedSize(3, static_cast<Precision>(0)) == 0);
  CHECK(wire::encodedSize(3, static_cast<Precision>(4)) == 0);
  CHECK(wire::encodedSize(wire::kMaxBlobLandmarks + 1, Precision::kFloat16) == 0);
  CHECK(wire::encodedSize(wire::kMaxBlobLandmarks, Precision::kQuant16) < 0xFFFFFFFFu);
  CHECK(std::string(wire::precisionName(wire::kDefaultPrecision)) == "q16");
}

TEST_CASE("the bytes follow the documented layout, built here by hand", "[wire]") {
  // One landmark, every value exact in all three precisions:
  //   R = [2  -3*2^-14; 0  0.25],  d = (1, -0.5),  point (1.5, -2).
  OwnedGraph g(2);
  REQUIRE(g.graph.resize(1) == Status::kOk);
  g.graph.robot_id = 0x0102;
  g.graph.sequence = 0x03040506u;
  g.graph.timestamp = 0x0708090A0B0C0D0Eull;
  g.graph.ids()[0] = 7;
  g.graph.linearizationPoint()[0] = Scalar(1.5);
  g.graph.linearizationPoint()[1] = Scalar(-2);
  g.graph.R(0, 0) = Scalar(2);
  g.graph.R(0, 1) = Scalar(-3.0 / 16384.0);
  g.graph.R(1, 1) = Scalar(0.25);
  g.graph.d()[0] = Scalar(1);
  g.graph.d()[1] = Scalar(-0.5);

  auto header = [](std::uint8_t precision, std::uint32_t payload) {
    Bytes b = {'D', 'D', 'F', 'C', 1, 0};
    putLe(b, 0x0102, 2);                 // robot id
    putLe(b, 0x03040506u, 4);            // sequence
    putLe(b, 0x0708090A0B0C0D0Eull, 8);  // timestamp
    putLe(b, 1, 2);                      // landmarks
    b.push_back(precision);
    b.push_back(0);                      // reserved
    putLe(b, payload, 4);
    REQUIRE(b.size() == wire::kHeaderBytes);
    putLe(b, 7, 2);                      // ids
    putLe(b, 0x3FC00000u, 4);            // 1.5f
    putLe(b, 0xC0000000u, 4);            // -2.0f
    return b;
  };
  auto seal = [](Bytes b) {
    putLe(b, referenceCrc32c(b.data(), b.size()), 4);
    return b;
  };

  Bytes f32 = header(1, 2 + 8 + 5 * 4);
  for (std::uint32_t v : {0x40000000u, 0xB9400000u, 0x3E800000u,  // R row 0 (2, -3*2^-14), row 1 (0.25)
                          0x3F800000u, 0xBF000000u})               // d
    putLe(f32, v, 4);
  f32 = seal(f32);

  Bytes f16 = header(2, 2 + 8 + 5 * 2);
  for (std::uint16_t v : {0x4000, 0x8A00, 0x3400, 0x3C00, 0xB800}) putLe(f16, v, 2);
  f16 = seal(f16);

  // q16 row 0: step 2^-14 (byte 149 - 14 = 135): 2 -> 32768 (zigzag 65536 = 80 80 04),
  //   -3*2^-14 -> -3 (zigzag 5), d 1 -> 16384 (zigzag 32768 = 80 80 02);
  // row 1: step 2^-17 (byte 132): 0.25 -> 32768 (80 80 04), d -0.5 -> -65536 (zigzag 131071 = FF FF 07).
  Bytes q16 = header(3, 2 + 8 + 8 + 7);
  for (std::uint8_t v : {135, 0x80, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02, 132, 0x80, 0x80, 0x04, 0xFF, 0xFF, 0x07})
    q16.push_back(v);
  q16 = seal(q16);

  const std::pair<Precision, Bytes*> cases[] = {
      {Precision::kFloat32, &f32}, {Precision::kFloat16, &f16}, {Precision::kQuant16, &q16}};
  for (const auto& c : cases) {
    INFO(wire::precisionName(c.first));
    wire::EncodeInfo info;
    const Bytes encoded = encodeOrFail(g.graph, c.first, &info);
    CHECK(encoded == *c.second);
    CHECK(info.deflation == 0);  // every value was exact
    CHECK(info.bytes == encoded.size());
    OwnedGraph back(1);
    DecodeError why = DecodeError::kBadMagic;
    REQUIRE(decodeBytes(*c.second, &back.graph, &why) == Status::kOk);
    CHECK(why == DecodeError::kNone);
    CHECK(snapshot(back.graph) == snapshot(g.graph));

    wire::BlobHeader h;
    REQUIRE(wire::peekHeader(Span<const std::uint8_t>(c.second->data(), wire::kHeaderBytes), &h) == Status::kOk);
    CHECK(h.version == 1);
    CHECK(h.precision == c.first);
    CHECK(h.robot_id == 0x0102);
    CHECK(h.sequence == 0x03040506u);
    CHECK(h.timestamp == 0x0708090A0B0C0D0Eull);
    CHECK(h.num_landmarks == 1);
    CHECK(h.total_bytes == c.second->size());
  }
  wire::BlobHeader h;
  DecodeError why = DecodeError::kNone;
  CHECK(wire::peekHeader(Span<const std::uint8_t>(f32.data(), wire::kHeaderBytes - 1), &h, &why) ==
        Status::kInvalidArgument);
  CHECK(why == DecodeError::kTruncated);
  CHECK(wire::peekHeader(Span<const std::uint8_t>(f32.data(), f32.size()), nullptr, &why) == Status::kInvalidArgument);
  CHECK(why == DecodeError::kNullOutput);
}

TEST_CASE("f32 round trip: bitwise in a float build, within float rounding in a double build", "[wire]") {
  Random rng(21);
  for (std::uint32_t n : {0u, 1u, 2u, 5u, 12u}) {
    for (Conditioning kind : {Conditioning::kWell, Conditioning::kIll, Conditioning::kExtreme}) {
      INFO("n " << n << " kind " << static_cast<int>(kind));
      OwnedGraph g(16), back(16);
      fillRandom(g.graph, n, kind, rng);
      wire::EncodeInfo info;
      const Bytes blob = encodeOrFail(g.graph, Precision::kFloat32, &info);
      CHECK(blob.size() == wire::encodedSize(n, Precision::kFloat32));
      REQUIRE(decodeBytes(blob, &back.graph) == Status::kOk);
      const Snapshot a = snapshot(g.graph), b = snapshot(back.graph);
      if (kFloatBuild) {
        CHECK(info.deflation == 0);
        CHECK(a == b);
        continue;
      }
      CHECK(a.robot_id == b.robot_id);
      CHECK(a.sequence == b.sequence);
      CHECK(a.timestamp == b.timestamp);
      CHECK(a.ids == b.ids);
      for (std::size_t j = 0; j < a.point.size(); ++j)
        CHECK(b.point[j] == static_cast<Scalar>(static_cast<float>(a.point[j])));
      // Deflation for float32 rounding alone is tiny, and each entry is within float rounding
      // of the deflated value.
      if (n == 0) continue;
      CHECK(info.deflation > 0);
      CHECK(info.deflation < (kind == Conditioning::kWell ? 1e-5 : 1e-3));
      const double s = 1.0 / (1.0 + static_cast<double>(info.deflation));
      int far = 0;
      for (std::size_t k = 0; k < a.r.size(); ++k)
        if (std::fabs(b.r[k] - s * a.r[k]) > 6e-8 * std::fabs(a.r[k])) ++far;
      CHECK(far == 0);
      CHECK(informationGain(g.graph, back.graph) <= 1.0L);
      const MeanShift shift = meanShift(g.graph, back.graph, Precision::kFloat32, info.deflation);
      CHECK(shift.mahalanobis <= shift.bound);
    }
  }
}

TEST_CASE("f16 and q16 never make the receiver overconfident and keep the mean within the bound", "[wire]") {
  Random rng(33);
  struct Case {
    std::uint32_t n;
    Conditioning kind;
    bool negative_rows;
  };
  const Case cases[] = {{1, Conditioning::kWell, false},     {3, Conditioning::kWell, true},
                        {8, Conditioning::kWell, false},     {16, Conditioning::kWell, true},
                        {3, Conditioning::kIll, false},      {8, Conditioning::kIll, true},
                        {16, Conditioning::kIll, false},     {3, Conditioning::kExtreme, false},
                        {8, Conditioning::kExtreme, true},   {16, Conditioning::kExtreme, false},
                        {8, Conditioning::kSlamLike, false}, {16, Conditioning::kSlamLike, true}};
  int encoded = 0, refused = 0;
  for (const Case& c : cases) {
    OwnedGraph g(16);
    fillRandom(g.graph, c.n, c.kind, rng, c.negative_rows);
    const long double kappa = frobeniusCondition(denseR(g.graph));
    for (Precision p : {Precision::kFloat16, Precision::kQuant16, Precision::kFloat32}) {
      INFO("n " << c.n << " kind " << static_cast<int>(c.kind) << " " << wire::precisionName(p) << " kappa_F "
                << static_cast<double>(kappa));
      Bytes blob(wire::encodedSize(c.n, p));
      std::size_t written = 0;
      wire::EncodeInfo info;
      const Status s = wire::encode(g.graph, p, Span<std::uint8_t>(blob.data(), blob.size()), &written, &info);
      if (s == Status::kSingular && c.kind == Conditioning::kExtreme && p != Precision::kFloat32) {
        ++refused;  // refusing is allowed; sending something unsafe is not
        continue;
      }
      REQUIRE(s == Status::kOk);
      ++encoded;
      blob.resize(written);
      OwnedGraph back(16);
      REQUIRE(decodeBytes(blob, &back.graph) == Status::kOk);
      CHECK(info.error_bound <= info.deflation / (1 + info.deflation));
      // The price of the guarantee: small for the R a condensed map produces, growing with the
      // conditioning (float16's 11 bits cost most).
      if (c.kind == Conditioning::kWell || c.kind == Conditioning::kSlamLike) CHECK(info.deflation < Scalar(0.05));
      if (c.kind == Conditioning::kIll) CHECK(info.deflation < Scalar(0.25));
      for (std::uint32_t i = 0; i < back.graph.dim(); ++i) CHECK(back.graph.R(i, i) > 0);

      // Loewner order: R_coded^T R_coded <= R^T R, in the scale-free form sigma_max(R_c R^-1) <= 1
      // and as the smallest eigenvalue of the difference.
      const long double tolerance = 16 * static_cast<long double>(2 * c.n) * kappa *
                                    std::numeric_limits<long double>::epsilon();
      const long double gain = informationGain(g.graph, back.graph);
      CHECK(gain <= 1.0L + tolerance);
      CHECK(smallestEigenvalueOfLoss(g.graph, back.graph) >= -tolerance);
      // ... and no more pessimistic than the deflation (give or take the rounding error).
      if (p != Precision::kFloat32 || !kFloatBuild)
        CHECK(gain >= 1.0L / (1.0L + info.deflation) - 2 * info.error_bound);

      const MeanShift shift = meanShift(g.graph, back.graph, p, info.deflation);
      INFO("mean shift " << static_cast<double>(shift.mahalanobis) << " sigma (bound "
                         << static_cast<double>(shift.bound) << "), " << static_cast<double>(shift.metres) << " m");
      CHECK(shift.mahalanobis <= shift.bound * (1 + 1e-6L) + 1e-12L);
    }
  }
  CHECK(encoded >= 30);  // of 36; only extreme conditioning may be refused, and not always
  CHECK(encoded + refused == 36);
}

TEST_CASE("q16 of a condensed-map-like R with 48 landmarks is under half of dense float32", "[wire]") {
  Random rng(48);
  OwnedGraph g(48);
  fillRandom(g.graph, 48, Conditioning::kSlamLike, rng);
  for (std::uint32_t j = 0; j < g.graph.dim(); ++j) g.graph.d()[j] = static_cast<Scalar>(rng.normal(1e-4));
  const double dense = 4.0 * (96.0 * 97.0 / 2.0 + 96.0);
  CHECK(dense == 19008);
  wire::EncodeInfo info;
  const Bytes blob = encodeOrFail(g.graph, wire::kDefaultPrecision, &info);
  INFO("q16: " << blob.size() << " bytes = " << 100.0 * static_cast<double>(blob.size()) / dense
               << "% of dense float32, deflation " << static_cast<double>(info.deflation));
  CHECK(static_cast<double>(blob.size()) <= 0.5 * dense);
  CHECK(info.deflation < Scalar(0.02));
  OwnedGraph back(48);
  REQUIRE(decodeBytes(blob, &back.graph) == Status::kOk);
  const MeanShift shift = meanShift(g.graph, back.graph, wire::kDefaultPrecision, info.deflation);
  CHECK(shift.mahalanobis <= shift.bound);
  CHECK(shift.metres < 2e-5L);  // 0.02 mm
}

TEST_CASE("re-encoding a decoded graph at its precision reproduces it exactly", "[wire]") {
  Random rng(44);
  int cases = 0;
  for (Conditioning kind : {Conditioning::kWell, Conditioning::kIll, Conditioning::kSlamLike}) {
    for (std::uint32_t n : {1u, 4u, 10u}) {
      OwnedGraph g(16);
      fillRandom(g.graph, n, kind, rng, true);
      for (Precision p : kAllPrecisions) {
        INFO(wire::precisionName(p) << " n " << n << " kind " << static_cast<int>(kind));
        OwnedGraph once(16), twice(16);
        const Bytes first = encodeOrFail(g.graph, p);
        REQUIRE(decodeBytes(first, &once.graph) == Status::kOk);
        wire::EncodeInfo info;
        const Bytes second = encodeOrFail(once.graph, p, &info);
        CHECK(info.deflation == 0);
        REQUIRE(decodeBytes(second, &twice.graph) == Status::kOk);
        CHECK(snapshot(once.graph) == snapshot(twice.graph));
        if (p != Precision::kQuant16) CHECK(first == second);  // fixed codes are canonical
        ++cases;
      }
    }
  }
  CHECK(cases == 27);
}

TEST_CASE("sign normalization: rows with a negative diagonal are negated with their d", "[wire]") {
  OwnedGraph g(2);
  REQUIRE(g.graph.resize(1) == Status::kOk);
  g.graph.ids()[0] = 3;
  g.graph.R(0, 0) = Scalar(-4);
  g.graph.R(0, 1) = Scalar(1);
  g.graph.R(1, 1) = Scalar(-0.5);
  g.graph.d()[0] = Scalar(2);
  g.graph.d()[1] = Scalar(0.25);
  for (Precision p : kAllPrecisions) {
    OwnedGraph back(1);
    REQUIRE(decodeBytes(encodeOrFail(g.graph, p), &back.graph) == Status::kOk);
    CHECK(back.graph.R(0, 0) == Scalar(4));
    CHECK(back.graph.R(0, 1) == Scalar(-1));
    CHECK(back.graph.R(1, 1) == Scalar(0.5));
    CHECK(back.graph.d()[0] == Scalar(-2));
    CHECK(back.graph.d()[1] == Scalar(-0.25));
  }
}

TEST_CASE("encode rejects what the contract forbids", "[wire]") {
  Random rng(55);
  OwnedGraph g(4);
  fillRandom(g.graph, 3, Conditioning::kWell, rng);
  Bytes out(wire::encodedSize(3, Precision::kFloat32) + 64);
  const Span<std::uint8_t> span(out.data(), out.size());
  std::size_t written = 99;

  CHECK(wire::encode(g.graph, Precision::kFloat32, span, nullptr) == Status::kInvalidArgument);
  CHECK(wire::encode(g.graph, static_cast<Precision>(0), span, &written) == Status::kInvalidArgument);
  CHECK(written == 0);
  for (Precision p : kAllPrecisions) {
    INFO(wire::precisionName(p));
    OwnedGraph bad(4);
    REQUIRE(bad.graph.copyFrom(g.graph) == Status::kOk);
    bad.graph.ids()[2] = bad.graph.ids()[1];
    CHECK(wire::encode(bad.graph, p, span, &written) == Status::kInvalidArgument);

    REQUIRE(bad.graph.copyFrom(g.graph) == Status::kOk);
    bad.graph.R(1, 4) = std::numeric_limits<Scalar>::quiet_NaN();
    CHECK(wire::encode(bad.graph, p, span, &written) == Status::kNonFinite);

    REQUIRE(bad.graph.copyFrom(g.graph) == Status::kOk);
    bad.graph.d()[5] = std::numeric_limits<Scalar>::infinity();
    CHECK(wire::encode(bad.graph, p, span, &written) == Status::kNonFinite);

    REQUIRE(bad.graph.copyFrom(g.graph) == Status::kOk);
    bad.graph.linearizationPoint()[0] = -std::numeric_limits<Scalar>::infinity();
    CHECK(wire::encode(bad.graph, p, span, &written) == Status::kNonFinite);

    REQUIRE(bad.graph.copyFrom(g.graph) == Status::kOk);
    bad.graph.R(3, 3) = 0;
    CHECK(wire::encode(bad.graph, p, span, &written) == Status::kSingular);
    CHECK(written == 0);
  }
  // float16 tops out at 65504: overflow is an error, never an infinity on the wire.
  OwnedGraph big(4);
  REQUIRE(big.graph.copyFrom(g.graph) == Status::kOk);
  big.graph.R(0, 0) = Scalar(70000);
  CHECK(wire::encode(big.graph, Precision::kFloat16, span, &written) == Status::kNonFinite);
  CHECK(wire::encode(big.graph, Precision::kQuant16, span, &written) == Status::kOk);
  CHECK(wire::encode(big.graph, Precision::kFloat32, span, &written) == Status::kOk);

  // An R far too ill-conditioned for float16 is refused rather than sent unsafe.
  OwnedGraph ill(4);
  REQUIRE(ill.graph.copyFrom(g.graph) == Status::kOk);
  ill.graph.R(0, 0) = Scalar(1e-3);
  ill.graph.R(0, 1) = Scalar(1e3);
  ill.graph.R(1, 1) = Scalar(1e-3);
  CHECK(wire::encode(ill.graph, Precision::kFloat16, span, &written) == Status::kSingular);
}

TEST_CASE("encode into a too small span fails and never writes past it", "[wire]") {
  Random rng(66);
  OwnedGraph g(4);
  fillRandom(g.graph, 3, Conditioning::kWell, rng);
  constexpr std::size_t kGuard = 32;
  for (Precision p : kAllPrecisions) {
    INFO(wire::precisionName(p));
    const Bytes reference = encodeOrFail(g.graph, p);
    int failures = 0, guard_hits = 0;
    for (std::size_t size = 0; size <= reference.size(); ++size) {
      Bytes buffer(size + kGuard, 0xA5);
      std::size_t written = 12345;
      const Status s = wire::encode(g.graph, p, Span<std::uint8_t>(buffer.data(), size), &written);
      for (std::size_t k = size; k < buffer.size(); ++k)
        if (buffer[k] != 0xA5) ++guard_hits;
      if (size < reference.size()) {
        if (s != Status::kOutOfMemory || written != 0) ++failures;
      } else {
        // Exactly the blob's size suffices, even below q16's worst case.
        CHECK(s == Status::kOk);
        CHECK(written == reference.size());
        CHECK(Bytes(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(size)) == reference);
      }
    }
    CHECK(failures == 0);
    CHECK(guard_hits == 0);
  }
}

TEST_CASE("decode into a graph of smaller capacity fails and leaves it unchanged", "[wire]") {
  Random rng(77);
  OwnedGraph g(8), small(4);
  fillRandom(g.graph, 5, Conditioning::kWell, rng);
  fillRandom(small.graph, 2, Conditioning::kWell, rng);
  const Snapshot before = snapshot(small.graph);
  for (Precision p : kAllPrecisions) {
    const Bytes blob = encodeOrFail(g.graph, p);
    DecodeError why = DecodeError::kNone;
    CHECK(decodeBytes(blob, &small.graph, &why) == Status::kCapacityExceeded);
    CHECK(why == DecodeError::kTooManyLandmarks);
    CHECK(small.graph.numLandmarks() == 2);
    CHECK(snapshot(small.graph) == before);
    OwnedGraph exact(5);
    CHECK(decodeBytes(blob, &exact.graph, &why) == Status::kOk);
  }
  CHECK(decodeBytes(encodeOrFail(g.graph, Precision::kFloat32), nullptr, nullptr) == Status::kInvalidArgument);
}

TEST_CASE("every single-byte change and every truncation of a small blob is rejected", "[wire]") {
  Random rng(88);
  OwnedGraph g(3);
  fillRandom(g.graph, 3, Conditioning::kWell, rng, true);
  OwnedGraph target(8);
  fillRandom(target.graph, 4, Conditioning::kWell, rng);
  const Snapshot before = snapshot(target.graph);
  const std::vector<std::uint8_t> storage_before = target.buffer;

  for (Precision p : kAllPrecisions) {
    INFO(wire::precisionName(p));
    Bytes blob = encodeOrFail(g.graph, p);
    OwnedGraph check(3);
    REQUIRE(decodeBytes(blob, &check.graph) == Status::kOk);

    int accepted = 0, changed = 0, unnamed = 0;
    for (std::size_t pos = 0; pos < blob.size(); ++pos) {
      const std::uint8_t original = blob[pos];
      for (int x = 1; x < 256; ++x) {
        blob[pos] = static_cast<std::uint8_t>(original ^ x);
        DecodeError why = DecodeError::kNone;
        if (decodeBytes(blob, &target.graph, &why) == Status::kOk) ++accepted;
        if (why == DecodeError::kNone) ++unnamed;
        if (target.buffer != storage_before || target.graph.numLandmarks() != 4 ||
            target.graph.robot_id != before.robot_id || target.graph.sequence != before.sequence ||
            target.graph.timestamp != before.timestamp)
          ++changed;
      }
      blob[pos] = original;
    }
    CHECK(accepted == 0);
    CHECK(unnamed == 0);
    CHECK(changed == 0);

    int truncated_accepted = 0;
    for (std::size_t len = 0; len < blob.size(); ++len) {
      DecodeError why = DecodeError::kNone;
      if (wire::decode(Span<const std::uint8_t>(blob.data(), len), &target.graph, &why) == Status::kOk)
        ++truncated_accepted;
      if (why != DecodeError::kTruncated) ++truncated_accepted;
    }
    CHECK(truncated_accepted == 0);
    Bytes longer = blob;
    longer.push_back(0);
    DecodeError why = DecodeError::kNone;
    CHECK(decodeBytes(longer, &target.graph, &why) == Status::kInvalidArgument);
    CHECK(why == DecodeError::kBadLength);
    CHECK(snapshot(target.graph) == before);
  }
}

TEST_CASE("decode names the first failed check, including those behind a valid checksum", "[wire]") {
  Random rng(99);
  OwnedGraph g(3);
  fillRandom(g.graph, 3, Conditioning::kWell, rng);
  OwnedGraph target(4);
  const std::size_t n = 3, m = 6, packed = 21;
  const std::size_t ids = 28, point = ids + 2 * n, r = point + 4 * m;

  auto expect = [&](const Bytes& b, DecodeError expected, Status status) {
    DecodeError why = DecodeError::kNone;
    INFO("expected " << wire::decodeErrorName(expected));
    CHECK(decodeBytes(b, &target.graph, &why) == status);
    CHECK(std::string(wire::decodeErrorName(why)) == wire::decodeErrorName(expected));
  };
  const Status kBad = Status::kInvalidArgument;

  const Bytes f32 = encodeOrFail(g.graph, Precision::kFloat32);
  {
    Bytes b = f32;
    b[0] ^= 1;
    expect(b, DecodeError::kBadMagic, kBad);
    b = f32;
    b[4] = 2;
    expect(b, DecodeError::kBadVersion, kBad);
    b = f32;
    b[5] = 1;
    expect(b, DecodeError::kBadFlags, kBad);
    b = f32;
    b[23] = 0x80;
    expect(b, DecodeError::kBadFlags, kBad);
    for (std::uint8_t code : {0, 4, 255}) {
      b = f32;
      b[22] = code;
      expect(b, DecodeError::kBadPrecision, kBad);
    }
    b = f32;
    b[24] += 1;  // payload length no longer that of 3 landmarks in f32
    expect(b, DecodeError::kBadLength, kBad);
    b = f32;
    setLe(b, 20, 9000, 2);  // more than kMaxBlobLandmarks
    expect(b, DecodeError::kBadLength, kBad);
    b = f32;
    b[b.size() - 1] ^= 0x10;
    expect(b, DecodeError::kBadChecksum, kBad);

    b = f32;
    setLe(b, ids + 2, b[ids] | (b[ids + 1] << 8), 2);  // id 1 == id 0
    reseal(b);
    expect(b, DecodeError::kIdsNotIncreasing, kBad);
    b = f32;
    setLe(b, point + 4, 0x7FC00000u, 4);  // NaN
    reseal(b);
    expect(b, DecodeError::kNonFinite, Status::kNonFinite);
    b = f32;
    setLe(b, r + 4, 0x7F800000u, 4);  // +inf off the diagonal
    reseal(b);
    expect(b, DecodeError::kNonFinite, Status::kNonFinite);
    b = f32;
    setLe(b, r + 4 * (packed + 2), 0xFF800000u, 4);  // -inf in d
    reseal(b);
    expect(b, DecodeError::kNonFinite, Status::kNonFinite);
    for (std::uint32_t bits : {0x00000000u, 0x80000000u, 0xBF800000u}) {  // +0, -0, -1 on the diagonal
      b = f32;
      setLe(b, r + 4 * 6, bits, 4);  // R(1, 1): row 0 has 6 entries
      reseal(b);
      expect(b, DecodeError::kBadDiagonal, Status::kNonPositiveSigma);
    }
  }
  const Bytes f16 = encodeOrFail(g.graph, Precision::kFloat16);
  {
    Bytes b = f16;
    setLe(b, r, 0x7C00, 2);
    reseal(b);
    expect(b, DecodeError::kNonFinite, Status::kNonFinite);
    b = f16;
    setLe(b, r, 0x8000, 2);
    reseal(b);
    expect(b, DecodeError::kBadDiagonal, Status::kNonPositiveSigma);
    b = f16;
    setLe(b, r + 2 * 3, 0x7E01, 2);  // NaN off the diagonal
    reseal(b);
    expect(b, DecodeError::kNonFinite, Status::kNonFinite);
    b = f16;
    setLe(b, r, 0x0001, 2);  // the smallest subnormal is a valid (tiny) diagonal
    reseal(b);
    expect(b, DecodeError::kNone, Status::kOk);
  }
  // q16: a one-landmark blob from the layout test, edited byte by byte (then resealed).
  auto q16 = [](std::initializer_list<std::uint8_t> rows) {
    Bytes b = {'D', 'D', 'F', 'C', 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 3, 0, 0, 0, 0, 0};
    putLe(b, 7, 2);
    putLe(b, 0x3FC00000u, 4);
    putLe(b, 0xC0000000u, 4);
    b.insert(b.end(), rows);
    putLe(b, 0, 4);
    reseal(b);
    return b;
  };
  const std::uint8_t kRow1[] = {132, 0x80, 0x80, 0x04, 0xFF, 0xFF, 0x07};
  auto withRow1 = [&](std::initializer_list<std::uint8_t> row0) {
    std::vector<std::uint8_t> rows(row0);
    rows.insert(rows.end(), std::begin(kRow1), std::end(kRow1));
    Bytes b = {'D', 'D', 'F', 'C', 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 3, 0, 0, 0, 0, 0};
    putLe(b, 7, 2);
    putLe(b, 0x3FC00000u, 4);
    putLe(b, 0xC0000000u, 4);
    b.insert(b.end(), rows.begin(), rows.end());
    putLe(b, 0, 4);
    reseal(b);
    return b;
  };
  expect(withRow1({135, 0x80, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02}), DecodeError::kNone, Status::kOk);
  expect(withRow1({253, 0x80, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02}), DecodeError::kNone, Status::kOk);  // e = 104
  expect(withRow1({254, 0x80, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02}), DecodeError::kBadEncoding, kBad);
  expect(withRow1({135, 0x00, 0x05, 0x80, 0x80, 0x02}), DecodeError::kBadDiagonal, Status::kNonPositiveSigma);
  expect(withRow1({135, 0x01, 0x05, 0x80, 0x80, 0x02}), DecodeError::kBadDiagonal, Status::kNonPositiveSigma);
  expect(withRow1({135, 0x82, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02}), DecodeError::kBadEncoding, kBad);  // 2^15 + 1
  expect(withRow1({135, 0x80, 0x80, 0x04, 0x85, 0x00, 0x80, 0x80, 0x02}), DecodeError::kBadEncoding, kBad);  // overlong
  expect(withRow1({135, 0x80, 0x80, 0x04, 0x80, 0x80, 0x80, 0x80, 0x01, 0x80, 0x80, 0x02}), DecodeError::kBadEncoding,
         kBad);  // five bytes
  expect(withRow1({135, 0x80, 0x80, 0x04, 0x81, 0x80, 0x80, 0x08, 0x80, 0x80, 0x02}), DecodeError::kBadEncoding,
         kBad);  // zigzag 2^24 + 1: |k| > 2^23
  expect(withRow1({135, 0x80, 0x80, 0x04, 0x80, 0x80, 0x80, 0x08, 0x80, 0x80, 0x02}), DecodeError::kNone,
         Status::kOk);  // zigzag 2^24: k = 2^23, the largest magnitude
  // The payload ends inside the last varint / has a byte left over.
  expect(q16({135, 0x80, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02, 132, 0x80, 0x80, 0x04, 0xFF, 0xFF}),
         DecodeError::kBadLength, kBad);
  expect(q16({135, 0x80, 0x80, 0x04, 0x05, 0x80, 0x80, 0x02, 132, 0x80, 0x80, 0x04, 0xFF, 0xFF, 0x07, 0x00}),
         DecodeError::kBadLength, kBad);
  // Header-level payload bounds for q16: below one byte per value, above four.
  Bytes tiny = q16({135, 1, 1, 1, 132, 1});
  expect(tiny, DecodeError::kBadLength, kBad);

  for (int e = 0; e <= static_cast<int>(DecodeError::kBadEncoding); ++e)
    CHECK(std::string(wire::decodeErrorName(static_cast<DecodeError>(e))) != "unknown_decode_error");
}

TEST_CASE("an empty graph encodes and decodes", "[wire]") {
  OwnedGraph g(1), back(1);
  g.graph.robot_id = 9;
  for (Precision p : kAllPrecisions) {
    const Bytes blob = encodeOrFail(g.graph, p);
    CHECK(blob.size() == wire::kHeaderBytes + wire::kChecksumBytes);
    REQUIRE(decodeBytes(blob, &back.graph) == Status::kOk);
    CHECK(back.graph.numLandmarks() == 0);
    CHECK(back.graph.robot_id == 9);
  }
}

// Writes the fuzz seed corpus (hidden; run by hand):
//   DDFSAM_WIRE_CORPUS_DIR=tests/fuzz/corpus/blob_decode build/test/tests/ddfsam_tests "[.wire-corpus]"
TEST_CASE("write the blob_decode fuzz seed corpus", "[.wire-corpus]") {
  const char* dir = std::getenv("DDFSAM_WIRE_CORPUS_DIR");
  if (dir == nullptr) {
    WARN("set DDFSAM_WIRE_CORPUS_DIR");
    return;
  }
  Random rng(2024);
  struct Seed {
    std::uint32_t n;
    Conditioning kind;
    const char* name;
  };
  const Seed seeds[] = {{0, Conditioning::kWell, "empty"},
                        {1, Conditioning::kWell, "one"},
                        {3, Conditioning::kWell, "three"},
                        {5, Conditioning::kIll, "five_ill"},
                        {8, Conditioning::kSlamLike, "eight_slam"}};
  for (const Seed& s : seeds) {
    OwnedGraph g(8);
    fillRandom(g.graph, s.n, s.kind, rng, true);
    for (Precision p : kAllPrecisions) {
      const Bytes blob = encodeOrFail(g.graph, p);
      const std::string path = std::string(dir) + "/" + s.name + "_" + wire::precisionName(p) + ".bin";
      std::ofstream file(path, std::ios::binary);
      file.write(reinterpret_cast<const char*>(blob.data()), static_cast<std::streamsize>(blob.size()));
      REQUIRE(file.good());
    }
  }
}
