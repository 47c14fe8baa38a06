#include "wire_graph.hpp"

#include <cfloat>

#include "float_codecs.hpp"
#include "ieee_math.hpp"
#include "q16_codec.hpp"

namespace ddfsam::wire::detail {
namespace {

bool codeValue(Precision precision, int exponent, Scalar x, Coded* out) {
  switch (precision) {
    case Precision::kFloat32: return codeFloat32(x, out);
    case Precision::kFloat16: return codeFloat16(x, out);
    case Precision::kQuant16: return codeQ16(x, exponent, out);
  }
  return false;
}

}  // namespace

Status WireGraph::validate() {
  const std::uint32_t n = graph_.numLandmarks();
  for (std::uint32_t k = 1; k < n; ++k)
    if (!(graph_.ids()[k - 1] < graph_.ids()[k])) return Status::kInvalidArgument;
  for (std::uint32_t j = 0; j < m_; ++j) {
    const Scalar p = graph_.linearizationPoint()[j];
    if (!finiteValue(p) || !finiteValue(graph_.d()[j])) return Status::kNonFinite;
    if (!(absolute(p) <= static_cast<Scalar>(FLT_MAX))) return Status::kNonFinite;
    if (pointError(j) != 0) point_rounded_ = true;
  }
  const std::size_t packed = condensed::CondensedGraph::packedSize(graph_.numLandmarks());
  for (std::size_t k = 0; k < packed; ++k)
    if (!finiteValue(graph_.packedR()[k])) return Status::kNonFinite;
  for (std::uint32_t i = 0; i < m_; ++i)
    if (graph_.R(i, i) == 0) return Status::kSingular;
  for (std::uint32_t i = 0; i < m_; ++i)
    if (!finiteValue(rhs(i))) return Status::kNonFinite;
  return Status::kOk;
}

Status WireGraph::rowExponent(std::uint32_t i, Scalar s, int* exponent) const {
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

Status WireGraph::code(Scalar x, int exponent, Coded* c) const {
  return codeValue(precision_, exponent, x, c) ? Status::kOk : Status::kNonFinite;
}

Status WireGraph::exact(bool* is_exact) const {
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

}  // namespace ddfsam::wire::detail
