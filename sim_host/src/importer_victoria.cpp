// Victoria Park importer: GTSAM's preprocessed text cut into N robots. See importers.hpp for the
// conventions and ../shared/data/README.md for the format.
#include "ddfsam_sim/importers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ddfsam_sim/pose_math.hpp"
#include "import_text.hpp"

namespace ddfsam::sim {

using namespace import_text;

// --- Victoria Park ---------------------------------------------------------------------------

namespace {

struct VicOdometry {
  long long i, j;
  PoseXYT delta;
  double info[3][3];
  int line;
};

struct VicLandmark {
  long long pose, landmark;
  double x, y, vxx, vxy, vyy;
  int line;
};

// Inverse of a symmetric positive-definite 3x3 matrix by Cholesky; false unless positive definite.
bool invertSpd3(const double a[3][3], double inv[3][3]) {
  double l[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j <= i; ++j) {
      double s = a[i][j];
      for (int k = 0; k < j; ++k) s -= l[i][k] * l[j][k];
      if (i == j) {
        if (!(s > 0) || !std::isfinite(s)) return false;
        l[i][i] = std::sqrt(s);
      } else {
        l[i][j] = s / l[j][j];
      }
    }
  }
  // inv(L) lower triangular, then inv(A) = inv(L)^T inv(L).
  double li[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (int i = 0; i < 3; ++i) {
    li[i][i] = 1 / l[i][i];
    for (int j = 0; j < i; ++j) {
      double s = 0;
      for (int k = j; k < i; ++k) s -= l[i][k] * li[k][j];
      li[i][j] = s / l[i][i];
    }
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (int k = std::max(i, j); k < 3; ++k) s += li[k][i] * li[k][j];
      inv[i][j] = s;
    }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (!std::isfinite(inv[i][j])) return false;
  return true;
}

}  // namespace

bool importVictoria(const std::string& file, int robots, Scenario* out, std::string* error, ImportStats* stats) {
  std::string local_error;
  if (error == nullptr) error = &local_error;
  if (out == nullptr) {
    *error = "importVictoria: no output scenario";
    return false;
  }
  *out = Scenario{};
  if (robots < 1) {
    *error = "importVictoria: robots must be >= 1, got " + std::to_string(robots);
    return false;
  }
  std::string text;
  if (!readWholeFile(file, &text, error)) return false;
  ImportStats st;
  std::vector<VicOdometry> odometry;
  std::vector<VicLandmark> sightings;
  LineReader reader(text, file);
  std::vector<std::string_view> tok;
  while (reader.next(&tok)) {
    const std::string_view tag = tok[0];
    const bool is_odo = tag == "ODOMETRY", is_lm = tag == "LANDMARK";
    if (!is_odo && !is_lm) {
      *error = reader.where("unknown tag " + quoted(tag) + " (expected ODOMETRY or LANDMARK)");
      return false;
    }
    const std::size_t want = is_odo ? 12 : 8;
    if (tok.size() != want) {
      *error = reader.where(std::string(tag) + " needs " + std::to_string(want - 1) + " fields, got " +
                            std::to_string(tok.size() - 1));
      return false;
    }
    long long a = 0, b = 0;
    if (!parseInt(tok[1], &a) || !parseInt(tok[2], &b)) {
      *error = reader.where("ids must be integers: " + quoted(tok[1]) + " " + quoted(tok[2]));
      return false;
    }
    double v[9];
    for (std::size_t c = 3; c < want; ++c)
      if (!parseDouble(tok[c], &v[c - 3])) {
        *error = reader.where("field " + std::to_string(c) + ": not a finite number: " + quoted(tok[c]));
        return false;
      }
    if (is_odo) {
      ++st.odometry_rows;
      if (a == b) {
        *error = reader.where("ODOMETRY from pose " + std::to_string(a) + " to itself");
        return false;
      }
      VicOdometry o;
      o.i = a;
      o.j = b;
      o.delta = PoseXYT{v[0], v[1], wrapAngle(v[2])};
      // Upper triangle of the covariance: cxx cxy cxt cyy cyt ctt.
      const double cov[3][3] = {{v[3], v[4], v[5]}, {v[4], v[6], v[7]}, {v[5], v[7], v[8]}};
      if (!invertSpd3(cov, o.info)) {
        *error = reader.where("ODOMETRY covariance not positive definite");
        return false;
      }
      o.line = reader.line();
      odometry.push_back(o);
    } else {
      VicLandmark l{a, b, v[0], v[1], v[2], v[3], v[4], reader.line()};
      if (!(l.vxx > 0) || !(l.vyy > 0) || !(l.vxx * l.vyy - l.vxy * l.vxy > 0)) {
        *error = reader.where("LANDMARK covariance not positive definite");
        return false;
      }
      sightings.push_back(l);
    }
  }
  if (odometry.empty()) {
    *error = file + ": no ODOMETRY lines";
    return false;
  }

  // Poses in order of first appearance in the odometry; each pose's "parent": the odometry line
  // that introduced it from an earlier pose (-1: none), and whether it is that line's 'from' end.
  std::unordered_map<long long, int> pose_index;
  std::vector<int> parent_edge;
  std::vector<bool> parent_reversed;
  for (std::size_t e = 0; e < odometry.size(); ++e) {
    const VicOdometry& o = odometry[e];
    const bool had_i = pose_index.count(o.i) != 0, had_j = pose_index.count(o.j) != 0;
    if (!had_i) {
      pose_index.emplace(o.i, static_cast<int>(parent_edge.size()));
      parent_edge.push_back(had_j ? static_cast<int>(e) : -1);
      parent_reversed.push_back(true);
    }
    if (!had_j) {
      pose_index.emplace(o.j, static_cast<int>(parent_edge.size()));
      parent_edge.push_back(static_cast<int>(e));
      parent_reversed.push_back(false);
    }
    if (parent_edge.size() > static_cast<std::size_t>(kMaxImportPoses)) {
      *error = file + ": more than " + std::to_string(kMaxImportPoses) + " poses";
      return false;
    }
  }
  const int n = static_cast<int>(parent_edge.size());
  if (robots > n) {
    *error = "importVictoria: cannot cut " + std::to_string(n) + " poses into " + std::to_string(robots) + " pieces";
    return false;
  }
  std::vector<int> piece_of(n), local_of(n);
  std::vector<int> piece_start(robots + 1);
  for (int k = 0; k <= robots; ++k)
    piece_start[k] = static_cast<int>(static_cast<long long>(k) * n / robots);
  for (int k = 0; k < robots; ++k)
    for (int p = piece_start[k]; p < piece_start[k + 1]; ++p) {
      piece_of[p] = k;
      local_of[p] = p - piece_start[k];
    }
  out->robots.resize(robots);
  for (int k = 0; k < robots; ++k) {
    out->robots[k].id = k;
    out->robots[k].initial.resize(piece_start[k + 1] - piece_start[k]);
  }
  // Dead reckoning: each piece's first pose at its origin, every other pose from its parent when
  // the parent is in the same piece, else from the pose before it.
  std::vector<PoseXYT> dr(n);
  for (int p = 0; p < n; ++p) {
    const int k = piece_of[p];
    if (p == piece_start[k]) {
      dr[p] = PoseXYT{0, 0, 0};
    } else {
      const int e = parent_edge[p];
      const int other = e < 0 ? -1 : pose_index.at(parent_reversed[p] ? odometry[e].j : odometry[e].i);
      if (e >= 0 && other < p && piece_of[other] == k) {
        dr[p] = parent_reversed[p] ? compose(dr[other], inverse(odometry[e].delta)) : compose(dr[other], odometry[e].delta);
      } else {
        dr[p] = dr[p - 1];
      }
    }
    out->robots[k].initial[local_of[p]] = dr[p];
  }
  for (const VicOdometry& o : odometry) {
    const int a = pose_index.at(o.i), b = pose_index.at(o.j);
    if (piece_of[a] != piece_of[b]) {
      ++st.edges_across_pieces;
      continue;
    }
    Odometry e;
    e.from = local_of[a];
    e.to = local_of[b];
    e.delta = o.delta;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) e.info[r][c] = o.info[r][c];
    out->robots[piece_of[a]].odometry.push_back(e);
    ++st.odometry_edges;
  }
  std::unordered_map<long long, int> landmark_id;
  for (const VicLandmark& l : sightings) {
    const std::string where = file + ":" + std::to_string(l.line) + ": ";
    auto pit = pose_index.find(l.pose);
    if (pit == pose_index.end()) {
      *error = where + "LANDMARK from pose " + std::to_string(l.pose) + ", which no ODOMETRY line reaches";
      return false;
    }
    if (pose_index.count(l.landmark)) {
      *error = where + "id " + std::to_string(l.landmark) + " is both a pose and a landmark";
      return false;
    }
    auto lit = landmark_id.find(l.landmark);
    if (lit == landmark_id.end()) {
      if (landmark_id.size() >= 65536) {
        *error = where + "more than 65536 landmarks";
        return false;
      }
      lit = landmark_id.emplace(l.landmark, static_cast<int>(landmark_id.size())).first;
    }
    const double r2 = l.x * l.x + l.y * l.y;
    const double range = std::sqrt(r2);
    if (!(range > 1e-9)) {
      ++st.nonpositive_ranges_skipped;
      continue;
    }
    // Polar projection of the x/y covariance: J = d(bearing, range)/d(x, y).
    const double var_r = (l.x * l.x * l.vxx + 2 * l.x * l.y * l.vxy + l.y * l.y * l.vyy) / r2;
    const double var_b = (l.y * l.y * l.vxx - 2 * l.x * l.y * l.vxy + l.x * l.x * l.vyy) / (r2 * r2);
    BearingRangeMeasurement m;
    m.pose = local_of[pit->second];
    m.landmark = static_cast<std::uint16_t>(lit->second);
    m.bearing = std::atan2(l.y, l.x);
    m.range = range;
    m.sigma_bearing = std::sqrt(var_b);
    m.sigma_range = std::sqrt(var_r);
    if (!(m.sigma_bearing > 0) || !(m.sigma_range > 0) || !std::isfinite(m.sigma_bearing) ||
        !std::isfinite(m.sigma_range)) {
      *error = where + "LANDMARK covariance gives no usable bearing/range sigma";
      return false;
    }
    out->robots[piece_of[pit->second]].measurements.push_back(m);
    ++st.landmark_sightings;
  }
  st.robots = robots;
  st.poses = n;
  st.landmarks = static_cast<int>(landmark_id.size());
  if (stats != nullptr) *stats = st;
  return true;
}

}  // namespace ddfsam::sim
