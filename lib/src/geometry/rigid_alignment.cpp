#include "ddfsam/geometry/rigid_alignment.hpp"

#include <cmath>

namespace ddfsam::geometry {

Status alignRigid2(const Point2* a, const Point2* b, const Scalar* weights, std::size_t count, Pose2* out) {
  if (a == nullptr || b == nullptr || out == nullptr || count < 2) return Status::kInvalidArgument;
  Scalar total = 0, ax = 0, ay = 0, bx = 0, by = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const Scalar w = weights != nullptr ? weights[i] : Scalar(1);
    if (!isFinite(a[i].x) || !isFinite(a[i].y) || !isFinite(b[i].x) || !isFinite(b[i].y) || !isFinite(w))
      return Status::kNonFinite;
    if (!(w > 0)) return Status::kInvalidArgument;
    total += w;
    ax += w * a[i].x;
    ay += w * a[i].y;
    bx += w * b[i].x;
    by += w * b[i].y;
  }
  ax /= total;
  ay /= total;
  bx /= total;
  by /= total;
  // The optimal rotation maximizes sum w (b' . R a'): theta = atan2(sum w a' x b', sum w a' . b').
  Scalar dot = 0, cross = 0, spread = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const Scalar w = weights != nullptr ? weights[i] : Scalar(1);
    const Scalar pax = a[i].x - ax, pay = a[i].y - ay;
    const Scalar pbx = b[i].x - bx, pby = b[i].y - by;
    dot += w * (pax * pbx + pay * pby);
    cross += w * (pax * pby - pay * pbx);
    spread += w * (pax * pax + pay * pay);
  }
  const Scalar scale = Scalar(1) + std::abs(ax) + std::abs(ay);
  if (!(spread > Scalar(1e4) * kEpsilon * kEpsilon * scale * scale * total) || (dot == 0 && cross == 0))
    return Status::kDegenerate;
  const Scalar theta = std::atan2(cross, dot);
  const Scalar c = std::cos(theta), s = std::sin(theta);
  *out = Pose2(bx - (c * ax - s * ay), by - (s * ax + c * ay), theta);
  return Status::kOk;
}

}  // namespace ddfsam::geometry
