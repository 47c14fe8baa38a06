// Scenario directory reader/writer (format: ddfsam_sim/scenario_io.hpp). The parsers work on the
// whole text of a file, so they are easy to fuzz; every id is range-checked before it is used to
// size or index anything, and every allocation is bounded by the number of lines of the input.
#include "ddfsam_sim/scenario_io.hpp"

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <unordered_map>
#include <utility>

namespace ddfsam::sim {

std::string ParseError::str() const { return file + ":" + std::to_string(line) + ": " + reason; }

namespace {

namespace fs = std::filesystem;

constexpr int kMaxLandmarkId = 65535;
/// Bigger inputs are refused, so that line numbers always fit in an int.
constexpr std::size_t kMaxTextBytes = static_cast<std::size_t>(INT_MAX) - 1;
constexpr double kPi = 3.14159265358979323846;

// ------------------------------------------------------------------------------------------------
// Lines and tokens

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/// A token as it may appear in a message: printable, at most 40 characters.
std::string show(std::string_view t) {
  constexpr std::size_t kLimit = 40;
  std::string s;
  for (std::size_t k = 0; k < t.size() && k < kLimit; ++k) {
    const unsigned char c = static_cast<unsigned char>(t[k]);
    if (c >= 0x20 && c < 0x7f) {
      s += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(c));
      s += buf;
    }
  }
  if (t.size() > kLimit) s += "...";
  return s;
}

/// Splits a text into lines ('\n', with a '\r' before it dropped like any blank), cuts '#'
/// comments and splits the rest at blanks.
class LineSplitter {
 public:
  explicit LineSplitter(const std::string& text) : text_(text) {}

  /// False at the end of the text; a final line without '\n' counts, nothing after a final '\n'.
  bool next(std::vector<std::string_view>* tokens, int* number) {
    if (pos_ >= text_.size()) return false;
    std::size_t end = text_.find('\n', pos_);
    if (end == std::string::npos) end = text_.size();
    std::string_view line(text_.data() + pos_, end - pos_);
    pos_ = end + 1;
    ++number_;
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    tokens->clear();
    std::size_t k = 0;
    while (k < line.size()) {
      while (k < line.size() && isBlank(line[k])) ++k;
      const std::size_t start = k;
      while (k < line.size() && !isBlank(line[k])) ++k;
      if (k > start) tokens->push_back(line.substr(start, k - start));
    }
    *number = number_;
    return true;
  }

 private:
  const std::string& text_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

/// A finite number; the whole token must be one.
bool parseNumber(std::string_view token, double* value, std::string* reason) {
  const std::string s(token);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || end != s.c_str() + s.size()) {
    *reason = "not a number: '" + show(token) + "'";
    return false;
  }
  if (!std::isfinite(v)) {  // also an overflow (ERANGE, +-HUGE_VAL)
    *reason = "NaN or infinite value: '" + show(token) + "'";
    return false;
  }
  *value = v;
  return true;
}

/// A decimal integer id in 0..max; `what` names it in messages ("pose", "landmark", "robot").
bool parseId(std::string_view token, const char* what, long long max, int* value, std::string* reason) {
  const std::string s(token);
  const std::string range = " out of range 0.." + std::to_string(max);
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (end != s.c_str() && end == s.c_str() + s.size()) {
    if (errno == ERANGE || v < 0 || v > max) {
      *reason = std::string(what) + " id " + show(token) + range;
      return false;
    }
    *value = static_cast<int>(v);
    return true;
  }
  // Not an integer: say why, more precisely than "not a number" when it is one.
  end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (end != s.c_str() && end == s.c_str() + s.size()) {
    if (!std::isfinite(d)) {
      *reason = std::string(what) + " id: NaN or infinite value: '" + show(token) + "'";
    } else if (d < 0 || d > static_cast<double>(max)) {
      *reason = std::string(what) + " id " + show(token) + range;
    } else {
      *reason = std::string(what) + " id '" + show(token) + "' is not a decimal integer";
    }
    return false;
  }
  *reason = std::string(what) + " id: not a number: '" + show(token) + "'";
  return false;
}

/// tokens[first .. first + n) as numbers.
bool parseNumbers(const std::vector<std::string_view>& tokens, std::size_t first, std::size_t n, double* out,
                  std::string* reason) {
  for (std::size_t k = 0; k < n; ++k)
    if (!parseNumber(tokens[first + k], &out[k], reason)) return false;
  return true;
}

bool fieldCount(const std::vector<std::string_view>& tokens, std::size_t needed, std::string* reason) {
  if (tokens.size() - 1 == needed) return true;
  *reason = std::string(tokens[0]) + " needs " + std::to_string(needed) + " numbers, got " +
            std::to_string(tokens.size() - 1);
  return false;
}

bool fail(ParseError* error, const std::string& file, int line, std::string reason) {
  if (error != nullptr) {
    error->file = file;
    error->line = line;
    error->reason = std::move(reason);
  }
  return false;
}

bool tooBig(const std::string& text, const std::string& file, ParseError* error) {
  if (text.size() <= kMaxTextBytes) return false;
  fail(error, file, 0, "file too large (" + std::to_string(text.size()) + " bytes)");
  return true;
}

/// Cholesky of the symmetric matrix: every pivot must be finite and positive, and more than
/// rounding noise: a pivot below 1e-12 of its diagonal entry (a correlation within 5e-13 of +-1)
/// is taken for a singular matrix.
bool positiveDefinite(const double a[3][3]) {
  constexpr double kRelative = 1e-12;
  const double d1 = a[0][0];
  if (!(d1 > 0) || !std::isfinite(d1)) return false;
  const double l11 = std::sqrt(d1);
  const double l21 = a[1][0] / l11, l31 = a[2][0] / l11;
  const double d2 = a[1][1] - l21 * l21;
  if (!(d2 > kRelative * a[1][1]) || !std::isfinite(d2)) return false;
  const double l22 = std::sqrt(d2);
  const double l32 = (a[2][1] - l31 * l21) / l22;
  const double d3 = a[2][2] - l31 * l31 - l32 * l32;
  return d3 > kRelative * a[2][2] && std::isfinite(d3);
}

double wrap(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

PoseXYT compose(const PoseXYT& a, const PoseXYT& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return PoseXYT{a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap(a.theta + b.theta)};
}

bool finitePose(const PoseXYT& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta); }

// ------------------------------------------------------------------------------------------------
// Robot files

struct VertexLine {
  int id;
  PoseXYT pose;
  int line;
};
struct EdgeLine {
  Odometry odometry;
  int line;
};
struct BrLine {
  BearingRangeMeasurement measurement;
  int line;
};

bool parseRobotLine(const std::vector<std::string_view>& t, std::unordered_map<int, int>* vertex_lines, int line,
                    std::vector<VertexLine>* vertices, std::vector<EdgeLine>* edges, std::vector<BrLine>* brs,
                    bool* unknown, std::string* reason) {
  const std::string_view tag = t[0];
  if (tag == "VERTEX_SE2") {
    if (!fieldCount(t, 4, reason)) return false;
    VertexLine v;
    double p[3];
    if (!parseId(t[1], "pose", kMaxPoseId, &v.id, reason) || !parseNumbers(t, 2, 3, p, reason)) return false;
    const auto [it, inserted] = vertex_lines->emplace(v.id, line);
    if (!inserted) {
      *reason = "duplicate VERTEX_SE2 " + std::to_string(v.id) + " (first at line " + std::to_string(it->second) + ")";
      return false;
    }
    v.pose = PoseXYT{p[0], p[1], p[2]};
    v.line = line;
    vertices->push_back(v);
    return true;
  }
  if (tag == "EDGE_SE2") {
    if (!fieldCount(t, 11, reason)) return false;
    EdgeLine e;
    Odometry& o = e.odometry;
    double v[9];
    if (!parseId(t[1], "pose", kMaxPoseId, &o.from, reason) || !parseId(t[2], "pose", kMaxPoseId, &o.to, reason) ||
        !parseNumbers(t, 3, 9, v, reason))
      return false;
    if (o.from == o.to) {
      *reason = "EDGE_SE2 from pose " + std::to_string(o.from) + " to itself";
      return false;
    }
    o.delta = PoseXYT{v[0], v[1], v[2]};
    o.info[0][0] = v[3];
    o.info[0][1] = o.info[1][0] = v[4];
    o.info[0][2] = o.info[2][0] = v[5];
    o.info[1][1] = v[6];
    o.info[1][2] = o.info[2][1] = v[7];
    o.info[2][2] = v[8];
    if (!positiveDefinite(o.info)) {
      *reason = "information matrix not positive definite";
      return false;
    }
    e.line = line;
    edges->push_back(e);
    return true;
  }
  if (tag == "BR") {
    if (!fieldCount(t, 6, reason)) return false;
    BrLine b;
    BearingRangeMeasurement& m = b.measurement;
    int landmark = 0;
    double v[4];
    if (!parseId(t[1], "pose", kMaxPoseId, &m.pose, reason) ||
        !parseId(t[2], "landmark", kMaxLandmarkId, &landmark, reason) || !parseNumbers(t, 3, 4, v, reason))
      return false;
    if (!(v[2] > 0) || !(v[3] > 0)) {
      *reason = "non-positive sigma (bearing " + show(t[5]) + ", range " + show(t[6]) + ")";
      return false;
    }
    m.landmark = static_cast<std::uint16_t>(landmark);
    m.bearing = v[0];
    m.range = v[1];
    m.sigma_bearing = v[2];
    m.sigma_range = v[3];
    b.line = line;
    brs->push_back(b);
    return true;
  }
  *unknown = true;
  return true;
}

// ------------------------------------------------------------------------------------------------
// truth.txt / frames_init.txt

struct Shape {
  const std::vector<int>* pose_counts = nullptr;  ///< truth.txt with known pose counts
  int robot_count = -1;                           ///< -1: unknown
};

struct PoseLine {
  int robot;
  int index;
  PoseXYT pose;
};

bool parseRobotIndex(std::string_view token, const Shape& shape, const char* tag, int* r, std::string* reason) {
  if (!parseId(token, "robot", kMaxRobotIndex, r, reason)) return false;
  if (shape.robot_count >= 0 && *r >= shape.robot_count) {
    *reason = std::string(tag) + " for unknown robot " + std::to_string(*r) +
              (shape.robot_count == 0 ? std::string(" (no robots)")
                                      : " (robots 0.." + std::to_string(shape.robot_count - 1) + ")");
    return false;
  }
  return true;
}

/// One implementation for both files: `truth` set for truth.txt, `frames` for frames_init.txt
/// (where only FRAME is a known tag).
bool parseFrameText(const std::string& text, const std::string& file, const Shape& shape, ScenarioTruth* truth,
                    std::vector<FramePose>* frames, ParseError* error, ReadStats* stats) {
  ReadStats local;
  if (tooBig(text, file, error)) return false;
  std::vector<FramePose> frame_list;
  std::vector<PoseLine> pose_list;
  std::vector<LandmarkTruth> landmarks;
  std::unordered_map<int, int> frame_lines, landmark_lines;
  std::unordered_map<long long, int> pose_lines;
  std::vector<std::string_view> t;
  int line = 0;
  LineSplitter lines(text);
  while (lines.next(&t, &line)) {
    if (t.empty()) {
      ++local.comment_or_blank_lines;
      continue;
    }
    std::string reason;
    const std::string_view tag = t[0];
    if (tag == "FRAME") {
      FramePose f;
      double p[3];
      if (!fieldCount(t, 4, &reason) || !parseRobotIndex(t[1], shape, "FRAME", &f.robot, &reason) ||
          !parseNumbers(t, 2, 3, p, &reason))
        return fail(error, file, line, reason);
      const auto [it, inserted] = frame_lines.emplace(f.robot, line);
      if (!inserted)
        return fail(error, file, line,
                    "duplicate FRAME " + std::to_string(f.robot) + " (first at line " + std::to_string(it->second) + ")");
      f.pose = PoseXYT{p[0], p[1], p[2]};
      frame_list.push_back(f);
    } else if (truth != nullptr && tag == "POSE") {
      PoseLine pl;
      double p[3];
      if (!fieldCount(t, 5, &reason) || !parseRobotIndex(t[1], shape, "POSE", &pl.robot, &reason) ||
          !parseId(t[2], "pose", kMaxPoseId, &pl.index, &reason) || !parseNumbers(t, 3, 3, p, &reason))
        return fail(error, file, line, reason);
      if (shape.pose_counts != nullptr) {
        const int n = (*shape.pose_counts)[static_cast<std::size_t>(pl.robot)];
        if (pl.index >= n)
          return fail(error, file, line,
                      "POSE for unknown pose " + std::to_string(pl.index) + " of robot " + std::to_string(pl.robot) +
                          (n == 0 ? std::string(" (it has no poses)") : " (poses 0.." + std::to_string(n - 1) + ")"));
      }
      const long long key = static_cast<long long>(pl.robot) * (kMaxPoseId + 1LL) + pl.index;
      const auto [it, inserted] = pose_lines.emplace(key, line);
      if (!inserted)
        return fail(error, file, line,
                    "duplicate POSE " + std::to_string(pl.robot) + " " + std::to_string(pl.index) + " (first at line " +
                        std::to_string(it->second) + ")");
      pl.pose = PoseXYT{p[0], p[1], p[2]};
      pose_list.push_back(pl);
    } else if (truth != nullptr && tag == "LANDMARK") {
      int id = 0;
      double p[2];
      if (!fieldCount(t, 3, &reason) || !parseId(t[1], "landmark", kMaxLandmarkId, &id, &reason) ||
          !parseNumbers(t, 2, 2, p, &reason))
        return fail(error, file, line, reason);
      const auto [it, inserted] = landmark_lines.emplace(id, line);
      if (!inserted)
        return fail(error, file, line,
                    "duplicate LANDMARK " + std::to_string(id) + " (first at line " + std::to_string(it->second) + ")");
      landmarks.push_back(LandmarkTruth{static_cast<std::uint16_t>(id), p[0], p[1]});
    } else {
      ++local.unknown_tags_skipped;
    }
  }

  std::stable_sort(frame_list.begin(), frame_list.end(),
                   [](const FramePose& a, const FramePose& b) { return a.robot < b.robot; });
  if (truth == nullptr) {
    *frames = std::move(frame_list);
    if (stats != nullptr) *stats = local;
    return true;
  }

  // Poses: per robot either none or all of them.
  std::vector<std::vector<PoseXYT>> poses;
  if (!pose_list.empty()) {
    std::unordered_map<int, int> count, max_index;
    int max_robot = 0;
    for (const PoseLine& p : pose_list) {
      ++count[p.robot];
      int& m = max_index.emplace(p.robot, 0).first->second;
      m = std::max(m, p.index);
      max_robot = std::max(max_robot, p.robot);
    }
    const std::size_t robots =
        shape.pose_counts != nullptr ? shape.pose_counts->size() : static_cast<std::size_t>(max_robot) + 1;
    poses.resize(robots);
    // Robots in increasing order, so that the error (if any) does not depend on hashing.
    std::vector<int> with_poses;
    for (const auto& kv : count) with_poses.push_back(kv.first);
    std::sort(with_poses.begin(), with_poses.end());
    for (const int r : with_poses) {
      const int have = count[r];
      const int want = shape.pose_counts != nullptr ? (*shape.pose_counts)[static_cast<std::size_t>(r)]
                                                    : max_index[r] + 1;
      if (have != want) {
        // `have` distinct indices below `want` (> have): one of 0..have is missing.
        std::vector<char> seen(static_cast<std::size_t>(have) + 1, 0);
        for (const PoseLine& p : pose_list)
          if (p.robot == r && p.index <= have) seen[static_cast<std::size_t>(p.index)] = 1;
        int missing = 0;
        while (seen[static_cast<std::size_t>(missing)]) ++missing;
        return fail(error, file, 0,
                    "robot " + std::to_string(r) + " has POSE lines for " + std::to_string(have) + " of " +
                        std::to_string(want) + " poses: no POSE " + std::to_string(r) + " " + std::to_string(missing));
      }
      poses[static_cast<std::size_t>(r)].resize(static_cast<std::size_t>(want));
    }
    for (const PoseLine& p : pose_list)
      poses[static_cast<std::size_t>(p.robot)][static_cast<std::size_t>(p.index)] = p.pose;
  }
  std::stable_sort(landmarks.begin(), landmarks.end(),
                   [](const LandmarkTruth& a, const LandmarkTruth& b) { return a.id < b.id; });
  truth->frames = std::move(frame_list);
  truth->poses = std::move(poses);
  truth->landmarks = std::move(landmarks);
  if (stats != nullptr) *stats = local;
  return true;
}

// ------------------------------------------------------------------------------------------------
// Writing

void appendf(std::string* s, const char* format, ...) __attribute__((format(printf, 2, 3)));
void appendf(std::string* s, const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  if (n < 0) return;
  if (static_cast<std::size_t>(n) < sizeof buf) {
    s->append(buf, static_cast<std::size_t>(n));
    return;
  }
  std::vector<char> big(static_cast<std::size_t>(n) + 1);
  va_start(args, format);
  std::vsnprintf(big.data(), big.size(), format, args);
  va_end(args);
  s->append(big.data(), static_cast<std::size_t>(n));
}

bool writeFile(const fs::path& path, const std::string& text, std::string* error) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (out) out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) {
    if (error != nullptr) *error = "cannot write " + path.string();
    return false;
  }
  return true;
}

bool readFile(const fs::path& path, std::string* text, std::string* why) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    *why = "not a regular file";
    return false;
  }
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) {
    *why = "cannot read (" + ec.message() + ")";
    return false;
  }
  if (size > kMaxTextBytes) {
    *why = "file too large (" + std::to_string(size) + " bytes)";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *why = "cannot open";
    return false;
  }
  text->assign(static_cast<std::size_t>(size), '\0');
  if (size > 0) in.read(&(*text)[0], static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) {
    *why = "cannot read (short read)";
    return false;
  }
  return true;
}

/// robot_<r>.g2o with r written canonically (no sign, no leading zero): r, or -1 when `name` is
/// not of that form at all, or -2 when it looks like one but is not canonical or too large.
int robotFileIndex(const std::string& name) {
  const std::string prefix = "robot_", suffix = ".g2o";
  if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return -1;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  for (const char c : digits)
    if (c < '0' || c > '9') return -1;
  if ((digits.size() > 1 && digits[0] == '0') || digits.size() > 5) return -2;
  const int r = std::atoi(digits.c_str());
  return r <= kMaxRobotIndex ? r : -2;
}

std::string robotFileName(std::size_t r) { return "robot_" + std::to_string(r) + ".g2o"; }

}  // namespace

// ------------------------------------------------------------------------------------------------

bool parseRobotFile(const std::string& text, const std::string& file_name, RobotData* out, ParseError* error,
                    ReadStats* stats) {
  ReadStats local;
  if (tooBig(text, file_name, error)) return false;
  std::vector<VertexLine> vertices;
  std::vector<EdgeLine> edges;
  std::vector<BrLine> brs;
  std::unordered_map<int, int> vertex_lines;
  std::vector<std::string_view> tokens;
  int line = 0;
  LineSplitter lines(text);
  while (lines.next(&tokens, &line)) {
    if (tokens.empty()) {
      ++local.comment_or_blank_lines;
      continue;
    }
    bool unknown = false;
    std::string reason;
    if (!parseRobotLine(tokens, &vertex_lines, line, &vertices, &edges, &brs, &unknown, &reason))
      return fail(error, file_name, line, reason);
    if (unknown) ++local.unknown_tags_skipped;
  }

  std::vector<PoseXYT> initial;
  std::string dead_reckoning_note;
  if (!vertices.empty()) {
    // Ids are distinct and there are n of them: they are 0..n-1 unless one is >= n.
    const std::size_t n = vertices.size();
    const VertexLine* beyond = nullptr;
    std::vector<char> seen(n, 0);
    for (const VertexLine& v : vertices) {
      if (static_cast<std::size_t>(v.id) < n) {
        seen[static_cast<std::size_t>(v.id)] = 1;
      } else if (beyond == nullptr) {
        beyond = &v;
      }
    }
    if (beyond != nullptr) {
      std::size_t missing = 0;
      while (seen[missing]) ++missing;
      return fail(error, file_name, beyond->line,
                  "VERTEX_SE2 ids must be 0.." + std::to_string(n - 1) + " without gaps: VERTEX_SE2 " +
                      std::to_string(missing) + " is missing (this line has VERTEX_SE2 " + std::to_string(beyond->id) +
                      ")");
    }
    initial.resize(n);
    for (const VertexLine& v : vertices) initial[static_cast<std::size_t>(v.id)] = v.pose;
  } else if (!edges.empty()) {
    // No vertices (GTSAM writes them optionally): dead reckoning along i -> i+1 from the origin.
    std::unordered_map<int, const EdgeLine*> chain;
    for (const EdgeLine& e : edges)
      if (e.odometry.to == e.odometry.from + 1) chain.emplace(e.odometry.from, &e);
    initial.push_back(PoseXYT{0, 0, 0});
    for (int k = 0;; ++k) {
      const auto it = chain.find(k);
      if (it == chain.end()) break;
      const PoseXYT next = compose(initial.back(), it->second->odometry.delta);
      if (!finitePose(next))
        return fail(error, file_name, it->second->line,
                    "dead reckoning overflows at pose " + std::to_string(k + 1) + " (no VERTEX_SE2 lines)");
      initial.push_back(next);
    }
    dead_reckoning_note = " (no VERTEX_SE2 lines, and dead reckoning along EDGE_SE2 i i+1 reaches poses 0.." +
                          std::to_string(initial.size() - 1) + " only)";
  } else {
    return fail(error, file_name, 0, "no VERTEX_SE2 or EDGE_SE2 lines: the robot has no poses");
  }

  // References, checked once every vertex is known; the first offending line is reported.
  const int n = static_cast<int>(initial.size());
  int bad_line = 0;
  std::string bad_reason;
  for (const EdgeLine& e : edges) {
    const int bad = e.odometry.from >= n ? e.odometry.from : e.odometry.to >= n ? e.odometry.to : -1;
    if (bad < 0) continue;
    bad_line = e.line;
    bad_reason = std::string("EDGE_SE2 ") + (e.odometry.from >= n ? "from" : "to") + " unknown pose " +
                 std::to_string(bad) + dead_reckoning_note;
    break;
  }
  for (const BrLine& b : brs) {
    if (b.measurement.pose < n) continue;
    if (bad_line == 0 || b.line < bad_line) {
      bad_line = b.line;
      bad_reason = "BR from unknown pose " + std::to_string(b.measurement.pose) + dead_reckoning_note;
    }
    break;
  }
  if (bad_line != 0) return fail(error, file_name, bad_line, bad_reason);

  std::stable_sort(brs.begin(), brs.end(),
                   [](const BrLine& a, const BrLine& b) { return a.measurement.pose < b.measurement.pose; });
  out->initial = std::move(initial);
  out->odometry.clear();
  out->odometry.reserve(edges.size());
  for (const EdgeLine& e : edges) out->odometry.push_back(e.odometry);
  out->measurements.clear();
  out->measurements.reserve(brs.size());
  for (const BrLine& b : brs) out->measurements.push_back(b.measurement);
  if (stats != nullptr) *stats = local;
  return true;
}

bool parseTruthFile(const std::string& text, const std::string& file_name, ScenarioTruth* truth, ParseError* error,
                    ReadStats* stats) {
  return parseFrameText(text, file_name, Shape{}, truth, nullptr, error, stats);
}

bool parseTruthFile(const std::string& text, const std::string& file_name, const std::vector<int>& pose_counts,
                    ScenarioTruth* truth, ParseError* error, ReadStats* stats) {
  Shape shape;
  shape.pose_counts = &pose_counts;
  shape.robot_count = static_cast<int>(std::min<std::size_t>(pose_counts.size(), kMaxRobotIndex + 1));
  return parseFrameText(text, file_name, shape, truth, nullptr, error, stats);
}

bool parseFramesFile(const std::string& text, const std::string& file_name, std::vector<FramePose>* frames,
                     ParseError* error, ReadStats* stats) {
  return parseFrameText(text, file_name, Shape{}, nullptr, frames, error, stats);
}

bool parseFramesFile(const std::string& text, const std::string& file_name, int robot_count,
                     std::vector<FramePose>* frames, ParseError* error, ReadStats* stats) {
  Shape shape;
  shape.robot_count = std::max(0, robot_count);
  return parseFrameText(text, file_name, shape, nullptr, frames, error, stats);
}

std::string formatRobotFile(const RobotData& robot) {
  std::string s;
  for (std::size_t i = 0; i < robot.initial.size(); ++i) {
    const PoseXYT& p = robot.initial[i];
    appendf(&s, "VERTEX_SE2 %zu %.17g %.17g %.17g\n", i, p.x, p.y, p.theta);
  }
  for (const Odometry& o : robot.odometry) {
    appendf(&s, "EDGE_SE2 %d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", o.from, o.to, o.delta.x,
            o.delta.y, o.delta.theta, o.info[0][0], o.info[0][1], o.info[0][2], o.info[1][1], o.info[1][2],
            o.info[2][2]);
  }
  for (const BearingRangeMeasurement& m : robot.measurements) {
    appendf(&s, "BR %d %u %.17g %.17g %.17g %.17g\n", m.pose, static_cast<unsigned>(m.landmark), m.bearing, m.range,
            m.sigma_bearing, m.sigma_range);
  }
  return s;
}

std::string formatFramesFile(const std::vector<FramePose>& frames) {
  std::string s;
  for (const FramePose& f : frames)
    appendf(&s, "FRAME %d %.17g %.17g %.17g\n", f.robot, f.pose.x, f.pose.y, f.pose.theta);
  return s;
}

std::string formatTruthFile(const ScenarioTruth& truth) {
  std::string s = formatFramesFile(truth.frames);
  for (std::size_t r = 0; r < truth.poses.size(); ++r)
    for (std::size_t i = 0; i < truth.poses[r].size(); ++i) {
      const PoseXYT& p = truth.poses[r][i];
      appendf(&s, "POSE %zu %zu %.17g %.17g %.17g\n", r, i, p.x, p.y, p.theta);
    }
  for (const LandmarkTruth& l : truth.landmarks)
    appendf(&s, "LANDMARK %u %.17g %.17g\n", static_cast<unsigned>(l.id), l.x, l.y);
  return s;
}

bool writeScenarioDir(const Scenario& scenario, const std::string& dir, std::string* error) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  const std::size_t robots = scenario.robots.size();
  if (robots == 0) {
    *error = "scenario has no robots";
    return false;
  }
  if (robots > static_cast<std::size_t>(kMaxRobotIndex) + 1) {
    *error = "scenario has " + std::to_string(robots) + " robots, more than " + std::to_string(kMaxRobotIndex + 1);
    return false;
  }
  // Format everything and parse it back first: a directory that would not read back is refused
  // before anything is written.
  std::vector<std::string> robot_texts;
  std::vector<int> pose_counts;
  for (std::size_t r = 0; r < robots; ++r) {
    robot_texts.push_back(formatRobotFile(scenario.robots[r]));
    RobotData check;
    ParseError e;
    if (!parseRobotFile(robot_texts.back(), robotFileName(r), &check, &e)) {
      *error = "robot " + std::to_string(r) + " would not read back: " + e.str();
      return false;
    }
    pose_counts.push_back(static_cast<int>(check.initial.size()));
  }
  const bool has_truth = !scenario.truth.empty(), has_frames = !scenario.frames_init.empty();
  std::string truth_text, frames_text;
  if (has_truth) {
    truth_text = formatTruthFile(scenario.truth);
    ScenarioTruth check;
    ParseError e;
    if (!parseTruthFile(truth_text, "truth.txt", pose_counts, &check, &e)) {
      *error = "truth would not read back: " + e.str();
      return false;
    }
  }
  if (has_frames) {
    frames_text = formatFramesFile(scenario.frames_init);
    std::vector<FramePose> check;
    ParseError e;
    if (!parseFramesFile(frames_text, "frames_init.txt", static_cast<int>(robots), &check, &e)) {
      *error = "frames_init would not read back: " + e.str();
      return false;
    }
  }

  std::error_code ec;
  const fs::path root(dir);
  fs::create_directories(root, ec);
  if (ec || !fs::is_directory(root, ec)) {
    *error = "cannot create directory " + dir + (ec ? " (" + ec.message() + ")" : std::string());
    return false;
  }
  for (std::size_t r = 0; r < robots; ++r)
    if (!writeFile(root / robotFileName(r), robot_texts[r], error)) return false;
  if (has_truth && !writeFile(root / "truth.txt", truth_text, error)) return false;
  if (has_frames && !writeFile(root / "frames_init.txt", frames_text, error)) return false;

  // Stale files of an earlier write would change what a read returns.
  std::vector<fs::path> stale;
  fs::directory_iterator it(root, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const int r = robotFileIndex(name);
    if (r >= 0 && static_cast<std::size_t>(r) >= robots) stale.push_back(it->path());
  }
  if (ec) {
    *error = "cannot list directory " + dir + " (" + ec.message() + ")";
    return false;
  }
  if (!has_truth) stale.push_back(root / "truth.txt");
  if (!has_frames) stale.push_back(root / "frames_init.txt");
  for (const fs::path& p : stale) {
    fs::remove(p, ec);
    if (ec) {
      *error = "cannot remove stale " + p.string() + " (" + ec.message() + ")";
      return false;
    }
  }
  return true;
}

bool readScenarioDir(const std::string& dir, Scenario* out, ParseError* error, ReadStats* stats) {
  std::error_code ec;
  const fs::path root(dir);
  if (!fs::is_directory(root, ec)) return fail(error, dir, 0, "no such directory: '" + dir + "'");

  // Robot files: robot_0.g2o, robot_1.g2o, ... consecutive.
  std::vector<int> indices;
  fs::directory_iterator it(root, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const int r = robotFileIndex(name);
    if (r == -2)
      return fail(error, (root / name).string(), 0,
                  "unexpected robot file name '" + show(name) + "' (expected robot_<r>.g2o, r = 0, 1, ...)");
    if (r >= 0) indices.push_back(r);
  }
  if (ec) return fail(error, dir, 0, "cannot list directory '" + dir + "' (" + ec.message() + ")");
  std::sort(indices.begin(), indices.end());
  if (indices.empty() || indices[0] != 0) return fail(error, dir, 0, "no robot_0.g2o in directory '" + dir + "'");
  for (std::size_t k = 0; k < indices.size(); ++k)
    if (indices[k] != static_cast<int>(k))
      return fail(error, (root / robotFileName(k)).string(), 0,
                  robotFileName(k) + " is missing (robot files must be consecutive, but " +
                      robotFileName(static_cast<std::size_t>(indices[k])) + " is in '" + dir + "')");

  Scenario scenario;
  ReadStats total;
  std::vector<int> pose_counts;
  std::string text, why;
  for (std::size_t r = 0; r < indices.size(); ++r) {
    const std::string path = (root / robotFileName(r)).string();
    if (!readFile(path, &text, &why)) return fail(error, path, 0, why);
    RobotData robot;
    robot.id = static_cast<int>(r);
    ReadStats s;
    if (!parseRobotFile(text, path, &robot, error, &s)) return false;
    total.unknown_tags_skipped += s.unknown_tags_skipped;
    total.comment_or_blank_lines += s.comment_or_blank_lines;
    pose_counts.push_back(static_cast<int>(robot.initial.size()));
    scenario.robots.push_back(std::move(robot));
  }
  const fs::path truth_path = root / "truth.txt";
  if (fs::exists(truth_path, ec)) {
    if (!readFile(truth_path, &text, &why)) return fail(error, truth_path.string(), 0, why);
    ReadStats s;
    if (!parseTruthFile(text, truth_path.string(), pose_counts, &scenario.truth, error, &s)) return false;
    total.unknown_tags_skipped += s.unknown_tags_skipped;
    total.comment_or_blank_lines += s.comment_or_blank_lines;
  }
  const fs::path frames_path = root / "frames_init.txt";
  if (fs::exists(frames_path, ec)) {
    if (!readFile(frames_path, &text, &why)) return fail(error, frames_path.string(), 0, why);
    ReadStats s;
    if (!parseFramesFile(text, frames_path.string(), static_cast<int>(indices.size()), &scenario.frames_init, error,
                         &s))
      return false;
    total.unknown_tags_skipped += s.unknown_tags_skipped;
    total.comment_or_blank_lines += s.comment_or_blank_lines;
  }
  *out = std::move(scenario);
  if (stats != nullptr) *stats = total;
  return true;
}

}  // namespace ddfsam::sim
