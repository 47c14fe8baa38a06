// A seeded random source whose streams are identical on every platform and standard library
// (std::normal_distribution is not: its algorithm is implementation-defined), so the same seed
// gives the same scenario files everywhere.
#pragma once

#include <cmath>
#include <cstdint>

namespace ddfsam::sim {

class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed ^ 0x9E3779B97F4A7C15ull) {}

  /// splitmix64: small, fast, and specified down to the bit.
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1), 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Standard normal by Box-Muller (one value per call; the pair's twin is discarded so a
  /// stream's values do not depend on call parity).
  double normal() {
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double normal(double sigma) { return sigma * normal(); }

 private:
  std::uint64_t state_;
};

}  // namespace ddfsam::sim
