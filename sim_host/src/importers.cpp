// Real-data importers (MRCLAM, Victoria Park) into the Scenario model. See importers.hpp for the
// conventions and ../shared/data/README.md for the formats and their pitfalls.
#include "ddfsam_sim/importers.hpp"
#include "ddfsam_sim/pose_math.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ddfsam_sim/random.hpp"

namespace ddfsam::sim {

namespace {

// --- MRCLAM odometry noise -------------------------------------------------------------------
// Random walk in the motion of each pose interval (see MrclamOdometryNoise):
//   sigma_xy^2 = 1e-6 + 5e-4 * distance            (0.022 m after 1 m of travel)
//   sigma_th^2 = 1e-6 + 2e-3 * |rotation| + 0 * distance   (0.045 rad after 1 rad of turning)
// How they were chosen, on Dataset 6 against its ground truth:
// - The raw commanded motion over the importer's pose intervals (mean 0.42 s) misses the true
//   motion by about sigma^2 = 1.8e-3 m^2/m per axis and 2.3e-2 rad^2/rad (least-squares fit of the
//   squared residuals, which outliers and the ~0.25 s command lead inflate); the fit gives no
//   positive heading term per metre, hence var_theta_per_m = 0.
// - The measurement sigmas are the README's (0.05 rad, 0.15 m), several times the noise of a good
//   sighting (bearing ~0.01 rad), so the odometry variances are scaled down by a similar factor to
//   keep the odometry/measurement balance. The naive Huber solve is insensitive to the exact
//   values: mean landmark error over the whole run stays <= 0.08 m for xy rates 1e-4..2e-3 and
//   heading rates 5e-4..1e-2 (0.034..0.079 m); these constants give 0.044 m (whole run) and
//   0.028 m (300 s window from 60 s).
// - The floors (1 mm, 1 mrad: a robot standing still) keep a zero-motion interval invertible.
constexpr double kMrclamVarXyFloor = 1e-6;       // m^2       (sigma 1 mm)
constexpr double kMrclamVarXyPerM = 5e-4;        // m^2 / m
constexpr double kMrclamVarThetaFloor = 1e-6;    // rad^2     (sigma 1 mrad)
constexpr double kMrclamVarThetaPerRad = 2e-3;   // rad^2 / rad
constexpr double kMrclamVarThetaPerM = 0;        // rad^2 / m

// Subjects 1..5 are the robots in all nine MRCLAM datasets.
constexpr int kMrclamRobotSubjects = 5;
// Timestamps closer than this are one instant (the files have millisecond resolution).
constexpr double kSameTime = 1e-6;
// --- text input ------------------------------------------------------------------------------

bool readWholeFile(const std::string& path, std::string* text, std::string* error) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    *error = path + ": no such file";
    return false;
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    *error = path + ": not a regular file";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  text->clear();
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size < (std::uintmax_t(1) << 32)) text->reserve(static_cast<std::size_t>(size) + 1);
  char buffer[1 << 16];
  while (in) {
    in.read(buffer, sizeof buffer);
    text->append(buffer, static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) {
    *error = path + ": read error";
    return false;
  }
  // A NUL inside the text would end strtod's view of a token early: treat it as garbage.
  if (text->find('\0') != std::string::npos) {
    *error = path + ": contains a NUL byte (not a text file)";
    return false;
  }
  return true;
}

// Splits text into lines (LF or CRLF) and lines into whitespace-separated tokens; skips blank
// lines and lines whose first token starts with '#'.
class LineReader {
 public:
  LineReader(const std::string& text, std::string name) : text_(text), name_(std::move(name)) {}

  // Raw pointers rather than string_view accessors: this loop reads ~30 MB for one MRCLAM
  // folder, and unoptimized (sanitizer) builds do not inline the accessors.
  bool next(std::vector<std::string_view>* tokens) {
    const char* const text_end = text_.data() + text_.size();
    while (pos_ < text_.size()) {
      const char* p = text_.data() + pos_;
      const char* q = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(text_end - p)));
      const char* const line_end = q != nullptr ? q : text_end;
      pos_ = static_cast<std::size_t>(line_end - text_.data()) + 1;
      ++line_;
      tokens->clear();
      while (p < line_end) {
        while (p < line_end && isSpace(*p)) ++p;
        const char* b = p;
        while (p < line_end && !isSpace(*p)) ++p;
        if (p > b) tokens->emplace_back(b, static_cast<std::size_t>(p - b));
      }
      if (tokens->empty() || (*tokens)[0][0] == '#') continue;
      return true;
    }
    return false;
  }
  int line() const { return line_; }
  /// "file:line: reason"
  std::string where(const std::string& reason) const { return name_ + ":" + std::to_string(line_) + ": " + reason; }

 private:
  static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
  const std::string& text_;
  std::string name_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

// Tokens point into a NUL-terminated buffer and end at whitespace or the buffer's end, so strtod /
// strtoll can parse them in place: they stop at the token's end, which must be where they stop.
bool parseDouble(std::string_view token, double* out) {
  if (token.empty() || token.size() > 64) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(token.data(), &end);
  if (end != token.data() + token.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool parseInt(std::string_view token, long long* out) {
  if (token.empty() || token.size() > 24) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(token.data(), &end, 10);
  if (end != token.data() + token.size() || errno == ERANGE) return false;
  *out = v;
  return true;
}

std::string quoted(std::string_view t) {
  std::string s(t.substr(0, 40));
  if (t.size() > 40) s += "...";
  return "'" + s + "'";
}

// Reads a table of exactly `cols` numeric columns; integer columns are flagged in `is_int`.
struct Row {
  double v[5];
  int line;
};

bool readTable(const std::string& path, const std::string& display, int cols, const bool* is_int,
               std::vector<Row>* rows, std::string* error) {
  std::string text;
  if (!readWholeFile(path, &text, error)) return false;
  LineReader reader(text, display);
  std::vector<std::string_view> tok;
  while (reader.next(&tok)) {
    if (static_cast<int>(tok.size()) != cols) {
      *error = reader.where("expected " + std::to_string(cols) + " columns, got " + std::to_string(tok.size()));
      return false;
    }
    Row r{};
    r.line = reader.line();
    for (int c = 0; c < cols; ++c) {
      if (is_int[c]) {
        long long n = 0;
        if (!parseInt(tok[c], &n) || n < -1000000000LL || n > 1000000000LL) {
          *error = reader.where("column " + std::to_string(c + 1) + ": not an integer: " + quoted(tok[c]));
          return false;
        }
        r.v[c] = static_cast<double>(n);
      } else if (!parseDouble(tok[c], &r.v[c])) {
        *error = reader.where("column " + std::to_string(c + 1) + ": not a finite number: " + quoted(tok[c]));
        return false;
      }
    }
    rows->push_back(r);
  }
  return true;
}

// --- MRCLAM ----------------------------------------------------------------------------------

struct Command {
  double t, v, w;
};

// Integrates piecewise-constant commands (each held from its time until the next command's time;
// zero before the first and from the last on) exactly, as unicycle arcs. Queries must come in
// increasing time.
class CommandIntegrator {
 public:
  explicit CommandIntegrator(const std::vector<Command>& cmds) : cmds_(cmds) {}

  // Motion from ta to tb in the frame of the pose at ta; distance and |rotation| travelled.
  void integrate(double ta, double tb, PoseXYT* delta, double* distance, double* rotation) {
    PoseXYT d{0, 0, 0};
    double dist = 0, rot = 0;
    // cursor_: number of commands with time <= t.
    while (cursor_ < cmds_.size() && cmds_[cursor_].t <= ta) ++cursor_;
    double t = ta;
    while (t < tb) {
      const double seg_end = cursor_ < cmds_.size() ? std::min(tb, cmds_[cursor_].t) : tb;
      const double dt = seg_end - t;
      double v = 0, w = 0;
      if (cursor_ > 0 && cursor_ < cmds_.size()) {
        v = cmds_[cursor_ - 1].v;
        w = cmds_[cursor_ - 1].w;
      }
      if (dt > 0 && (v != 0 || w != 0)) {
        const double dth = w * dt;
        PoseXYT arc;
        if (std::fabs(dth) < 1e-9) {
          arc = PoseXYT{v * dt, 0.5 * v * dt * dth, dth};
        } else {
          arc = PoseXYT{v / w * std::sin(dth), v / w * (1 - std::cos(dth)), dth};
        }
        // Compose without wrapping the accumulated heading until the end.
        const double c = std::cos(d.theta), s = std::sin(d.theta);
        d = PoseXYT{d.x + c * arc.x - s * arc.y, d.y + s * arc.x + c * arc.y, d.theta + arc.theta};
        dist += std::fabs(v) * dt;
        rot += std::fabs(dth);
      }
      t = seg_end;
      if (cursor_ < cmds_.size() && cmds_[cursor_].t <= t) ++cursor_;
    }
    d.theta = wrapAngle(d.theta);
    *delta = d;
    *distance = dist;
    *rotation = rot;
  }

 private:
  const std::vector<Command>& cmds_;
  std::size_t cursor_ = 0;
};

struct GtSample {
  double t;
  PoseXYT p;
};

// Linear interpolation (heading along the shorter arc); false outside the samples' span.
bool interpolate(const std::vector<GtSample>& gt, double t, PoseXYT* out) {
  if (gt.empty() || t < gt.front().t || t > gt.back().t) return false;
  auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const GtSample& s, double x) { return s.t < x; });
  if (it == gt.begin() || it->t == t) {
    *out = it->p;
    return true;
  }
  const GtSample& b = *it;
  const GtSample& a = *(it - 1);
  const double u = (t - a.t) / (b.t - a.t);
  out->x = a.p.x + u * (b.p.x - a.p.x);
  out->y = a.p.y + u * (b.p.y - a.p.y);
  out->theta = wrapAngle(a.p.theta + u * wrapAngle(b.p.theta - a.p.theta));
  return true;
}

struct KeptSighting {
  double t;
  int subject;
  double range, bearing;
};

bool validOptions(const MrclamOptions& o, std::string* why) {
  auto finite = [](double v) { return std::isfinite(v); };
  const MrclamOdometryNoise& n = o.odometry_noise;
  if (!finite(o.start_s) || !finite(o.duration_s)) *why = "time window not finite";
  else if (!(o.max_pose_gap_s > 0) || !finite(o.max_pose_gap_s)) *why = "max_pose_gap_s must be > 0";
  else if (!finite(o.command_delay_s) || !finite(o.v_scale) || !finite(o.w_scale)) *why = "command model not finite";
  else if (!(n.var_xy_floor > 0) || !(n.var_theta_floor > 0) || !finite(n.var_xy_floor) || !finite(n.var_theta_floor))
    *why = "odometry variance floors must be > 0";
  else if (!(n.var_xy_per_m >= 0) || !(n.var_theta_per_rad >= 0) || !(n.var_theta_per_m >= 0) ||
           !finite(n.var_xy_per_m) || !finite(n.var_theta_per_rad) || !finite(n.var_theta_per_m))
    *why = "odometry variance rates must be >= 0";
  else if (!(o.sigma_bearing > 0) || !(o.sigma_range > 0) || !(o.sigma_range_per_m >= 0) || !finite(o.sigma_bearing) ||
           !finite(o.sigma_range) || !finite(o.sigma_range_per_m))
    *why = "measurement sigmas must be > 0";
  else if (!(o.frame_init_sigma_xy >= 0) || !(o.frame_init_sigma_theta >= 0) || !finite(o.frame_init_sigma_xy) ||
           !finite(o.frame_init_sigma_theta))
    *why = "frame_init sigmas must be >= 0";
  else return true;
  return false;
}

std::string joinPath(const std::string& dir, const std::string& name) {
  return (std::filesystem::path(dir) / name).string();
}

bool fileExists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec);
}

}  // namespace

MrclamOdometryNoise defaultMrclamOdometryNoise() {
  return MrclamOdometryNoise{kMrclamVarXyFloor, kMrclamVarXyPerM, kMrclamVarThetaFloor, kMrclamVarThetaPerRad,
                             kMrclamVarThetaPerM};
}

bool importMrclam(const std::string& src_dir, Scenario* out, std::string* error, ImportStats* stats) {
  return importMrclam(src_dir, MrclamOptions{}, out, error, stats);
}

bool importMrclam(const std::string& src_dir, const MrclamOptions& options, Scenario* out, std::string* error,
                  ImportStats* stats) {
  std::string local_error;
  if (error == nullptr) error = &local_error;
  if (out == nullptr) {
    *error = "importMrclam: no output scenario";
    return false;
  }
  *out = Scenario{};
  ImportStats st;
  std::string why;
  if (!validOptions(options, &why)) {
    *error = "importMrclam: invalid options: " + why;
    return false;
  }
  {
    std::error_code ec;
    if (!std::filesystem::is_directory(src_dir, ec)) {
      *error = src_dir + ": not a directory";
      return false;
    }
  }

  // Barcodes.dat: barcode -> subject.
  const bool int2[2] = {true, true};
  std::vector<Row> rows;
  if (!readTable(joinPath(src_dir, "Barcodes.dat"), joinPath(src_dir, "Barcodes.dat"), 2, int2, &rows, error))
    return false;
  std::map<long long, int> subject_of_barcode;
  for (const Row& r : rows) {
    const long long subject = static_cast<long long>(r.v[0]), barcode = static_cast<long long>(r.v[1]);
    const std::string where = joinPath(src_dir, "Barcodes.dat") + ":" + std::to_string(r.line) + ": ";
    if (subject < 1 || subject > 65535) {
      *error = where + "subject " + std::to_string(subject) + " outside 1..65535";
      return false;
    }
    if (!subject_of_barcode.emplace(barcode, static_cast<int>(subject)).second) {
      *error = where + "barcode " + std::to_string(barcode) + " listed twice";
      return false;
    }
  }
  if (subject_of_barcode.empty()) {
    *error = joinPath(src_dir, "Barcodes.dat") + ": no data rows";
    return false;
  }

  // Robot files: Robot1, Robot2, ... while present.
  struct RobotFiles {
    std::vector<Command> cmds;
    std::vector<Row> meas;
    std::vector<GtSample> gt;
    bool has_gt = false;
  };
  std::vector<RobotFiles> files;
  const bool odo_int[3] = {false, false, false};
  const bool meas_int[4] = {false, true, false, false};
  const bool gt_int[4] = {false, false, false, false};
  for (int n = 1; n <= 1000; ++n) {
    const std::string base = "Robot" + std::to_string(n) + "_";
    const std::string odo = joinPath(src_dir, base + "Odometry.dat");
    const std::string mea = joinPath(src_dir, base + "Measurement.dat");
    const std::string gtp = joinPath(src_dir, base + "Groundtruth.dat");
    const bool have_odo = fileExists(odo), have_mea = fileExists(mea);
    if (!have_odo && !have_mea) break;
    if (!have_odo || !have_mea) {
      *error = (have_odo ? mea : odo) + ": no such file (needed with " + (have_odo ? odo : mea) + ")";
      return false;
    }
    RobotFiles f;
    std::vector<Row> r;
    if (!readTable(odo, odo, 3, odo_int, &r, error)) return false;
    if (r.empty()) {
      *error = odo + ": no data rows";
      return false;
    }
    st.odometry_rows += static_cast<int>(r.size());
    for (const Row& x : r) f.cmds.push_back(Command{x.v[0], x.v[1], x.v[2]});
    if (!readTable(mea, mea, 4, meas_int, &f.meas, error)) return false;
    if (fileExists(gtp)) {
      r.clear();
      if (!readTable(gtp, gtp, 4, gt_int, &r, error)) return false;
      for (const Row& x : r) f.gt.push_back(GtSample{x.v[0], PoseXYT{x.v[1], x.v[2], wrapAngle(x.v[3])}});
      std::stable_sort(f.gt.begin(), f.gt.end(), [](const GtSample& a, const GtSample& b) { return a.t < b.t; });
      f.has_gt = !f.gt.empty();
    }
    // Commands in time order (Dataset 9 has rows out of order).
    std::stable_sort(f.cmds.begin(), f.cmds.end(), [](const Command& a, const Command& b) { return a.t < b.t; });
    files.push_back(std::move(f));
  }
  if (files.empty()) {
    *error = joinPath(src_dir, "Robot1_Odometry.dat") + ": no such file";
    return false;
  }

  // Landmark ground truth (optional).
  std::vector<LandmarkTruth> landmarks_world;
  const std::string lm_path = joinPath(src_dir, "Landmark_Groundtruth.dat");
  if (fileExists(lm_path)) {
    const bool lm_int[5] = {true, false, false, false, false};
    rows.clear();
    if (!readTable(lm_path, lm_path, 5, lm_int, &rows, error)) return false;
    for (const Row& r : rows) {
      const long long subject = static_cast<long long>(r.v[0]);
      if (subject < 0 || subject > 65535) {
        *error = lm_path + ":" + std::to_string(r.line) + ": subject " + std::to_string(subject) + " outside 0..65535";
        return false;
      }
      landmarks_world.push_back(LandmarkTruth{static_cast<std::uint16_t>(subject), r.v[1], r.v[2]});
    }
  }

  // The dataset's start: the earliest command of any robot.
  double t0 = std::numeric_limits<double>::infinity();
  for (const RobotFiles& f : files) t0 = std::min(t0, f.cmds.front().t);
  const double window_start = t0 + options.start_s;
  const double window_end =
      options.duration_s > 0 ? window_start + options.duration_s : std::numeric_limits<double>::infinity();

  const MrclamOdometryNoise& noise = options.odometry_noise;
  std::map<int, int> landmark_seen;
  std::vector<std::vector<double>> pose_times(files.size());
  long long pose_budget = kMaxImportPoses;
  for (std::size_t k = 0; k < files.size(); ++k) {
    RobotFiles& f = files[k];
    RobotData robot;
    robot.id = static_cast<int>(k);
    // Classify the measurement rows.
    std::vector<KeptSighting> kept;
    for (const Row& r : f.meas) {
      const double t = r.v[0];
      if (t < window_start || t > window_end) {
        ++st.outside_window_skipped;
        continue;
      }
      auto it = subject_of_barcode.find(static_cast<long long>(r.v[1]));
      if (it == subject_of_barcode.end()) {
        ++st.unknown_barcodes_skipped;
        continue;
      }
      if (it->second <= kMrclamRobotSubjects) {
        ++st.robot_sightings_skipped;
        continue;
      }
      if (!(r.v[2] > 0)) {
        ++st.nonpositive_ranges_skipped;
        continue;
      }
      kept.push_back(KeptSighting{t, it->second, r.v[2], wrapAngle(r.v[3])});
    }
    std::stable_sort(kept.begin(), kept.end(), [](const KeptSighting& a, const KeptSighting& b) { return a.t < b.t; });

    // Pose times: every distinct measurement time (the first and last sightings are the first
    // and last poses: odometry-only poses before the first sighting would only loosen the
    // robot's frame), with inserted poses so that no gap exceeds max_pose_gap_s. A robot without
    // sightings gets poses from max(window start, first command) to min(window end, last command).
    double t_start = kept.empty() ? std::max(window_start, f.cmds.front().t) : kept.front().t;
    double t_end = kept.empty() ? std::min(window_end, f.cmds.back().t) : kept.back().t;
    t_end = std::max(t_end, t_start);
    const double estimate = (t_end - t_start) / options.max_pose_gap_s + static_cast<double>(kept.size()) + 2;
    if (!(estimate < static_cast<double>(pose_budget))) {
      *error = "Robot" + std::to_string(k + 1) + ": time span of " + std::to_string(t_end - t_start) +
               " s needs more than " + std::to_string(kMaxImportPoses) + " poses";
      return false;
    }
    std::vector<double>& times = pose_times[k];
    times.push_back(t_start);
    auto addPose = [&](double t) {
      const double gap = t - times.back();
      if (gap > options.max_pose_gap_s) {
        const long long n = static_cast<long long>(std::ceil(gap / options.max_pose_gap_s));
        const double last = times.back();
        for (long long i = 1; i < n; ++i) {
          times.push_back(last + gap * static_cast<double>(i) / static_cast<double>(n));
          ++st.poses_inserted;
        }
      }
      times.push_back(t);
    };
    for (const KeptSighting& s : kept) {
      if (s.t - times.back() > kSameTime) addPose(s.t);
      BearingRangeMeasurement m;
      m.pose = static_cast<int>(times.size()) - 1;
      m.landmark = static_cast<std::uint16_t>(s.subject);
      m.bearing = s.bearing;
      m.range = s.range;
      m.sigma_bearing = options.sigma_bearing;
      m.sigma_range = options.sigma_range + options.sigma_range_per_m * s.range;
      robot.measurements.push_back(m);
      ++landmark_seen[s.subject];
    }
    if (t_end - times.back() > kSameTime) addPose(t_end);
    pose_budget -= static_cast<long long>(times.size());

    // Odometry and dead reckoning.
    std::vector<Command> model = f.cmds;
    for (Command& c : model) {
      c.t += options.command_delay_s;
      c.v *= options.v_scale;
      c.w *= options.w_scale;
    }
    CommandIntegrator integrator(model);
    PoseXYT dr{0, 0, 0};
    robot.initial.push_back(dr);
    for (std::size_t i = 0; i + 1 < times.size(); ++i) {
      Odometry o;
      o.from = static_cast<int>(i);
      o.to = static_cast<int>(i + 1);
      double dist = 0, rot = 0;
      integrator.integrate(times[i], times[i + 1], &o.delta, &dist, &rot);
      const double var_xy = noise.var_xy_floor + noise.var_xy_per_m * dist;
      const double var_th = noise.var_theta_floor + noise.var_theta_per_rad * rot + noise.var_theta_per_m * dist;
      for (auto& row : o.info)
        for (double& v : row) v = 0;
      o.info[0][0] = o.info[1][1] = 1.0 / var_xy;
      o.info[2][2] = 1.0 / var_th;
      robot.odometry.push_back(o);
      dr = compose(dr, o.delta);
      robot.initial.push_back(dr);
    }
    st.poses += static_cast<int>(robot.initial.size());
    st.odometry_edges += static_cast<int>(robot.odometry.size());
    st.landmark_sightings += static_cast<int>(robot.measurements.size());
    out->robots.push_back(std::move(robot));
  }
  st.robots = static_cast<int>(out->robots.size());
  st.landmarks = static_cast<int>(landmark_seen.size());
  st.start_time = t0;
  for (const std::vector<double>& times : pose_times) {
    std::vector<double> rel;
    rel.reserve(times.size());
    for (double t : times) rel.push_back(t - t0);
    st.pose_times.push_back(std::move(rel));
  }

  // Truth in robot 0's frame.
  PoseXYT r0_world;
  const bool have_r0 = files[0].has_gt && interpolate(files[0].gt, pose_times[0][0], &r0_world);
  if (have_r0) {
    const PoseXYT world_to_r0 = inverse(r0_world);
    for (const LandmarkTruth& l : landmarks_world) {
      const PoseXYT p = compose(world_to_r0, PoseXYT{l.x, l.y, 0});
      out->truth.landmarks.push_back(LandmarkTruth{l.id, p.x, p.y});
    }
    Random rng(options.seed);
    for (std::size_t k = 0; k < files.size(); ++k) {
      std::vector<PoseXYT> poses;
      if (files[k].has_gt) {
        for (double t : pose_times[k]) {
          PoseXYT p;
          if (!interpolate(files[k].gt, t, &p)) break;
          poses.push_back(compose(world_to_r0, p));
        }
      }
      st.truth_poses += static_cast<int>(poses.size());
      if (!poses.empty()) {
        FramePose frame{static_cast<int>(k), poses[0]};
        out->truth.frames.push_back(frame);
        if (k != 0) {
          const PoseXYT n{rng.normal(options.frame_init_sigma_xy), rng.normal(options.frame_init_sigma_xy),
                          rng.normal(options.frame_init_sigma_theta)};
          frame.pose = compose(frame.pose, n);
        }
        out->frames_init.push_back(frame);
      }
      out->truth.poses.push_back(std::move(poses));
    }
  } else {
    out->truth.landmarks = landmarks_world;  // the dataset's world frame
  }
  if (stats != nullptr) *stats = st;
  return true;
}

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
