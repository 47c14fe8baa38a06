// MRCLAM importer: a UTIAS multi-robot dataset folder into the Scenario model. See importers.hpp
// for the conventions and ../shared/data/README.md for the format and its pitfalls.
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
#include "ddfsam_sim/random.hpp"
#include "import_text.hpp"

namespace ddfsam::sim {

using namespace import_text;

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

}  // namespace ddfsam::sim
