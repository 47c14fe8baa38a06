// The graph as it goes on the wire. Row i of [R | d] is multiplied by the sign of R_ii (so the
// diagonal is positive) and d is corrected for the rounding of the linearization point to
// float32: with L0' = fl32(L0), d' = d - R (L0' - L0) keeps R (L - L0') - d' = R (L - L0) - d.
// The codecs write these values, the deflation bound measures their rounding. Private to
// lib/src/wire.
#pragma once

#include <cstdint>

#include "coded_value.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/wire/blob.hpp"

namespace ddfsam::wire::detail {

class WireGraph {
 public:
  WireGraph(const condensed::CondensedGraph& graph, Precision precision)
      : graph_(graph), precision_(precision), m_(graph.dim()) {}

  // What encode() refuses, in its order: ids not strictly increasing (kInvalidArgument), a NaN
  // or infinity or a point beyond float32 (kNonFinite), a zero diagonal (kSingular), a corrected
  // d that is not finite (kNonFinite). Must pass before anything else is called.
  Status validate();

  const condensed::CondensedGraph& graph() const { return graph_; }
  Precision precision() const { return precision_; }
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
  Status rowExponent(std::uint32_t i, Scalar s, int* exponent) const;

  // x in the graph's precision (q16: at row exponent `exponent`); kNonFinite if out of range.
  Status code(Scalar x, int exponent, Coded* c) const;

  // True if every entry of R is representable as it stands: no deflation is needed.
  Status exact(bool* is_exact) const;

 private:
  Scalar pointError(std::uint32_t j) const {
    const Scalar p = graph_.linearizationPoint()[j];
    return static_cast<Scalar>(static_cast<float>(p)) - p;
  }

  const condensed::CondensedGraph& graph_;
  Precision precision_;
  std::uint32_t m_;
  bool point_rounded_ = false;
};

}  // namespace ddfsam::wire::detail
