#include "ddfsam_sim/metrics.hpp"

#include <cmath>
#include <map>

#include "ddfsam/geometry/rigid_alignment.hpp"

namespace ddfsam::sim {

namespace {

MapError score(const std::vector<LandmarkTruth>& estimate, const std::vector<LandmarkTruth>& truth, bool align) {
  MapError e;
  std::map<int, const LandmarkTruth*> by_id;
  for (const LandmarkTruth& t : truth) by_id[t.id] = &t;
  std::vector<geometry::Point2> a, b;
  for (const LandmarkTruth& l : estimate) {
    auto it = by_id.find(l.id);
    if (it == by_id.end()) continue;
    a.emplace_back(Scalar(l.x), Scalar(l.y));
    b.emplace_back(Scalar(it->second->x), Scalar(it->second->y));
  }
  e.matched = static_cast<int>(a.size());
  if (a.size() < 2) return e;
  geometry::Pose2 t;
  if (align && geometry::alignRigid2(a.data(), b.data(), nullptr, a.size(), &t) != Status::kOk) return e;
  double sum = 0, sum2 = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const geometry::Point2 p = align ? t.transformFrom(a[i]) : a[i];
    const double d = std::hypot(double(p.x - b[i].x), double(p.y - b[i].y));
    sum += d;
    sum2 += d * d;
    if (d > e.max) e.max = d;
  }
  e.mean = sum / a.size();
  e.rms = std::sqrt(sum2 / a.size());
  e.ok = true;
  return e;
}

}  // namespace

MapError landmarkErrorAligned(const std::vector<LandmarkTruth>& estimate, const std::vector<LandmarkTruth>& truth) {
  return score(estimate, truth, true);
}

MapError landmarkError(const std::vector<LandmarkTruth>& estimate, const std::vector<LandmarkTruth>& truth) {
  return score(estimate, truth, false);
}

}  // namespace ddfsam::sim
