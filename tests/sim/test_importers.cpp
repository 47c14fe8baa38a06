// Real-data importers (sim_host/src/importers.cpp): MRCLAM and Victoria Park.
// - Synthetic MRCLAM folders written here check the conventions exactly (shared timestamps share a
//   pose, inserted poses, skipped sightings, exact arc integration, window, truth frames).
// - Malformed inputs of both formats: false with file:line, never a crash.
// - On the real data (../shared/data relative to the repo root, or $DDFSAM_DATA_DIR; skipped with
//   a warning when absent): counts against an independent reading of the raw files, dead reckoning
//   against ground truth, Victoria's pieces, and the naive multi-robot Huber solve on MRCLAM
//   Dataset 6's 150 s window from 60 s (landmarks <= 0.08 m after alignment). The README's 300 s
//   window (<= 0.05 m; GTSAM 4.3: 0.043 m) and whole run (<= 0.08 m; GTSAM: 0.078 m) are hidden
//   for the sake of the sanitizer build's run time: `ddfsam_tests "[import][long]"`.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "ddfsam/factors/robust.hpp"
#include "ddfsam_sim/importers.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"

namespace {

namespace fs = std::filesystem;
using ddfsam::sim::BearingRangeMeasurement;
using ddfsam::sim::ImportStats;
using ddfsam::sim::MrclamOptions;
using ddfsam::sim::Odometry;
using ddfsam::sim::PoseXYT;
using ddfsam::sim::Scenario;

constexpr double kPi = 3.14159265358979323846;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

PoseXYT compose(const PoseXYT& a, const PoseXYT& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return PoseXYT{a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap(a.theta + b.theta)};
}
PoseXYT inverse(const PoseXYT& a) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return PoseXYT{-c * a.x - s * a.y, s * a.x - c * a.y, wrap(-a.theta)};
}
PoseXYT between(const PoseXYT& a, const PoseXYT& b) { return compose(inverse(a), b); }

// The shared data folder: $DDFSAM_DATA_DIR, else <repo>/../shared/data from this file's path.
std::string dataDir() {
  if (const char* env = std::getenv("DDFSAM_DATA_DIR")) return env;
  const fs::path here(__FILE__);  // <repo>/tests/sim/test_importers.cpp
  return (here.parent_path().parent_path().parent_path().parent_path() / "shared" / "data").string();
}
std::string mrclamDir() { return dataDir() + "/mrclam/MRCLAM_Dataset6"; }
std::string victoriaFile() { return dataDir() + "/victoria_park/victoria_park.txt"; }
bool haveMrclam() {
  std::error_code ec;
  return fs::exists(mrclamDir() + "/Barcodes.dat", ec) && fs::exists(mrclamDir() + "/Robot5_Groundtruth.dat", ec);
}
bool haveVictoria() {
  std::error_code ec;
  return fs::exists(victoriaFile(), ec);
}

// A scratch folder, removed at scope exit.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("ddfsam_import_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream out(file(name), std::ios::binary);
    out << text;
  }
};

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

// --- independent reading of the raw MRCLAM files ---------------------------------------------

struct RawRow {
  std::vector<double> v;
};
std::vector<RawRow> readRaw(const std::string& path) {
  std::vector<RawRow> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string first;
    if (!(ss >> first) || first[0] == '#') continue;
    RawRow r;
    r.v.push_back(std::stod(first));
    double x;
    while (ss >> x) r.v.push_back(x);
    rows.push_back(r);
  }
  return rows;
}

struct RawCounts {
  int landmark = 0, robot = 0, unknown = 0;
  std::set<int> subjects;
  std::vector<std::vector<double>> landmark_times;  // per robot, sorted
};
RawCounts countRaw(const std::string& dir, double t_lo, double t_hi) {
  std::map<int, int> subject_of;
  for (const RawRow& r : readRaw(dir + "/Barcodes.dat")) subject_of[static_cast<int>(r.v[1])] = static_cast<int>(r.v[0]);
  RawCounts c;
  for (int n = 1; n <= 5; ++n) {
    std::vector<double> times;
    for (const RawRow& r : readRaw(dir + "/Robot" + std::to_string(n) + "_Measurement.dat")) {
      if (r.v[0] < t_lo || r.v[0] > t_hi) continue;
      auto it = subject_of.find(static_cast<int>(r.v[1]));
      if (it == subject_of.end()) ++c.unknown;
      else if (it->second <= 5) ++c.robot;
      else {
        ++c.landmark;
        c.subjects.insert(it->second);
        times.push_back(r.v[0]);
      }
    }
    std::sort(times.begin(), times.end());
    c.landmark_times.push_back(times);
  }
  return c;
}

// The imports used by several cases, done once per process.
const Scenario& mrclamWhole(ImportStats* stats_out, std::string* error_out) {
  static Scenario sc;
  static ImportStats stats;
  static std::string error;
  static bool ok = false, done = false;
  if (!done) {
    done = true;
    ok = ddfsam::sim::importMrclam(mrclamDir(), &sc, &error, &stats);
  }
  *stats_out = stats;
  *error_out = ok ? std::string() : (error.empty() ? std::string("failed") : error);
  return sc;
}

MrclamOptions windowOptions() {
  MrclamOptions o;
  o.start_s = 60;
  o.duration_s = 300;
  return o;
}

// Checks every structural promise a Scenario from the importers makes.
void checkStructure(const Scenario& sc) {
  for (const auto& robot : sc.robots) {
    const int n = static_cast<int>(robot.initial.size());
    REQUIRE(n >= 1);
    CHECK(robot.initial[0].x == 0);
    CHECK(robot.initial[0].y == 0);
    CHECK(robot.initial[0].theta == 0);
    for (const Odometry& o : robot.odometry) {
      REQUIRE(o.from >= 0);
      REQUIRE(o.from < n);
      REQUIRE(o.to >= 0);
      REQUIRE(o.to < n);
      CHECK(std::isfinite(o.delta.x));
      CHECK(std::isfinite(o.delta.theta));
      // Positive definite (diagonal dominant enough for these importers' matrices).
      CHECK(o.info[0][0] > 0);
      CHECK(o.info[1][1] > 0);
      CHECK(o.info[2][2] > 0);
      CHECK(std::isfinite(o.info[0][0]));
      CHECK(std::isfinite(o.info[2][2]));
    }
    for (const BearingRangeMeasurement& m : robot.measurements) {
      REQUIRE(m.pose >= 0);
      REQUIRE(m.pose < n);
      CHECK(m.range > 0);
      CHECK(std::fabs(m.bearing) <= kPi + 1e-12);
      CHECK(m.sigma_bearing > 0);
      CHECK(m.sigma_range > 0);
    }
  }
}

// --- synthetic MRCLAM folders ------------------------------------------------------------------

const char* kHeader = "# UTIAS-like test file\n# columns\n";

// Two robots; barcodes 5 (robot 1), 14 (robot 2), 63 (subject 6), 81 (subject 7); barcode 99 unknown.
void writeSyntheticMrclam(const TempDir& d, bool with_truth) {
  d.write("Barcodes.dat", std::string(kHeader) + "  1 \t 5 \n  2 \t 14 \n  6 \t 63 \n  7 \t 81 \n");
  if (with_truth) d.write("Landmark_Groundtruth.dat", std::string(kHeader) + "6 3 1 0 0\n7 3 -1 0 0\n");
  // Robot 1: v = 0.1 m/s straight for 10 s from t = 100 (rows every 0.5 s, the last one at 110
  // with v = 0 ends the motion).
  std::ostringstream o1;
  o1 << kHeader;
  for (int i = 0; i <= 20; ++i) o1 << 100 + 0.5 * i << "\t" << (i < 20 ? 0.1 : 0.0) << "\t0\n";
  d.write("Robot1_Odometry.dat", o1.str());
  // Sightings: two in one frame at t = 101 (a landmark and robot 2), one landmark at 101, one
  // unknown barcode, a landmark at 104.5 (gap 3.5 s: poses inserted), one at 105.
  d.write("Robot1_Measurement.dat", std::string(kHeader) +
                                        "101.000\t63\t2.0\t0.5\n"
                                        "101.000\t14\t3.0\t0.1\n"
                                        "101.000\t81\t2.5\t-0.5\n"
                                        "102.000\t99\t1.0\t0.0\n"
                                        "104.500\t63\t1.8\t0.6\n"
                                        "105.000\t81\t2.2\t-0.7\n");
  // Robot 2: turning in place then an arc: v = 0.2, w = 0.5 for 4 s from t = 100.
  std::ostringstream o2;
  o2 << kHeader << "100.0\t0.2\t0.5\n104.0\t0\t0\n";
  d.write("Robot2_Odometry.dat", o2.str());
  d.write("Robot2_Measurement.dat", std::string(kHeader) + "102.0\t63\t2.0\t0.1\n104.0\t81\t2.0\t-0.1\n"
                                                           "103.0\t5\t1.0\t0.0\n");
  if (with_truth) {
    // Robot 1 at (0, 0) heading +x moving 0.1 m/s; robot 2 at (1, 2) heading +y, standing still.
    std::ostringstream g1, g2;
    g1 << kHeader;
    g2 << kHeader;
    for (int i = 0; i <= 120; ++i) {
      const double t = 99 + 0.1 * i;
      g1 << t << " " << 0.1 * std::max(0.0, std::min(10.0, t - 100)) << " 0 0\n";
      g2 << t << " 1 2 " << kPi / 2 << "\n";
    }
    d.write("Robot1_Groundtruth.dat", g1.str());
    d.write("Robot2_Groundtruth.dat", g2.str());
  }
}

}  // namespace

TEST_CASE("importMrclam on a synthetic folder: poses, sightings, odometry", "[sim][import]") {
  TempDir d("syn");
  writeSyntheticMrclam(d, true);
  Scenario sc;
  std::string error;
  ImportStats st;
  REQUIRE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error, &st));
  INFO(error);
  REQUIRE(sc.robots.size() == 2);
  checkStructure(sc);
  CHECK(st.robots == 2);
  CHECK(st.robot_sightings_skipped == 2);
  CHECK(st.unknown_barcodes_skipped == 1);
  CHECK(st.landmark_sightings == 6);
  CHECK(st.landmarks == 2);
  CHECK(st.odometry_rows == 23);
  CHECK(st.start_time == Approx(100.0));

  // Robot 1: poses from its first sighting to its last: 101 (two sightings share it), 101.875,
  // 102.75, 103.625, 104.5 (a 3.5 s gap split into 4), 105.
  const auto& r1 = sc.robots[0];
  const std::vector<double> want{1, 1.875, 2.75, 3.625, 4.5, 5};
  REQUIRE(st.pose_times[0].size() == want.size());
  for (std::size_t i = 0; i < want.size(); ++i) CHECK(st.pose_times[0][i] == Approx(want[i]).margin(1e-9));
  CHECK(st.poses_inserted == 3 + 1);  // robot 2: 103
  REQUIRE(r1.initial.size() == want.size());
  REQUIRE(r1.measurements.size() == 4);
  CHECK(r1.measurements[0].pose == 0);
  CHECK(r1.measurements[1].pose == 0);
  CHECK(r1.measurements[0].landmark == 6);
  CHECK(r1.measurements[1].landmark == 7);
  CHECK(r1.measurements[2].pose == 4);
  CHECK(r1.measurements[3].pose == 5);
  CHECK(r1.measurements[0].sigma_bearing == 0.05);
  CHECK(r1.measurements[0].sigma_range == 0.15);
  // Straight line at 0.1 m/s: dead reckoning x = 0.1 * (t - 101).
  for (std::size_t i = 0; i < want.size(); ++i) {
    CHECK(r1.initial[i].x == Approx(0.1 * (want[i] - 1)).margin(1e-12));
    CHECK(r1.initial[i].y == Approx(0).margin(1e-12));
  }
  // Odometry chain 0-1-2-..., information shrinking with the distance.
  REQUIRE(r1.odometry.size() == want.size() - 1);
  const auto noise = ddfsam::sim::defaultMrclamOdometryNoise();
  for (std::size_t i = 0; i < r1.odometry.size(); ++i) {
    const Odometry& o = r1.odometry[i];
    CHECK(o.from == static_cast<int>(i));
    CHECK(o.to == static_cast<int>(i + 1));
    const double dist = 0.1 * (want[i + 1] - want[i]);
    CHECK(o.delta.x == Approx(dist).margin(1e-12));
    CHECK(1.0 / o.info[0][0] == Approx(noise.var_xy_floor + noise.var_xy_per_m * dist));
    CHECK(1.0 / o.info[2][2] == Approx(noise.var_theta_floor + noise.var_theta_per_m * dist));
    CHECK(o.info[0][1] == 0);
  }

  // Robot 2: one exact arc, v = 0.2, w = 0.5 from 100 to 104, measured at 102 and 104.
  const auto& r2 = sc.robots[1];
  REQUIRE(st.pose_times[1].size() == 3);  // 102, 103, 104 (1 s max gap)
  for (std::size_t i = 0; i < r2.initial.size(); ++i) {
    const double t = st.pose_times[1][i] - 2, th = 0.5 * t, rad = 0.2 / 0.5;
    CHECK(r2.initial[i].x == Approx(rad * std::sin(th)).margin(1e-12));
    CHECK(r2.initial[i].y == Approx(rad * (1 - std::cos(th))).margin(1e-12));
    CHECK(r2.initial[i].theta == Approx(wrap(th)).margin(1e-12));
  }
  const Odometry& o = r2.odometry[0];
  CHECK(1.0 / o.info[2][2] == Approx(noise.var_theta_floor + noise.var_theta_per_rad * 0.5 + noise.var_theta_per_m * 0.2));

  // Truth in robot 0's frame (robot 1's first pose: world (0.1, 0) heading +x).
  REQUIRE(sc.truth.landmarks.size() == 2);
  CHECK(sc.truth.landmarks[0].id == 6);
  CHECK(sc.truth.landmarks[0].x == Approx(2.9));
  CHECK(sc.truth.landmarks[0].y == Approx(1));
  REQUIRE(sc.truth.frames.size() == 2);
  CHECK(sc.truth.frames[1].robot == 1);
  CHECK(sc.truth.frames[1].pose.x == Approx(0.9));
  CHECK(sc.truth.frames[1].pose.y == Approx(2));
  CHECK(sc.truth.frames[1].pose.theta == Approx(kPi / 2));
  REQUIRE(sc.truth.poses.size() == 2);
  REQUIRE(sc.truth.poses[0].size() == r1.initial.size());
  for (std::size_t i = 0; i < want.size(); ++i)
    CHECK(sc.truth.poses[0][i].x == Approx(0.1 * (want[i] - 1)).margin(1e-9));
  CHECK(st.truth_poses == static_cast<int>(r1.initial.size() + r2.initial.size()));
  // frames_init: robot 0 exact, robot 1 perturbed a little, the same on every call.
  REQUIRE(sc.frames_init.size() == 2);
  CHECK(sc.frames_init[0].pose.x == 0);
  CHECK(sc.frames_init[0].pose.theta == 0);
  const double dx = sc.frames_init[1].pose.x - 0.9, dy = sc.frames_init[1].pose.y - 2;
  CHECK(std::hypot(dx, dy) > 0);
  CHECK(std::hypot(dx, dy) < 1.5);
  CHECK(std::fabs(wrap(sc.frames_init[1].pose.theta - kPi / 2)) < 0.3);
  Scenario again;
  REQUIRE(ddfsam::sim::importMrclam(d.path.string(), &again, &error));
  CHECK(again.frames_init[1].pose.x == sc.frames_init[1].pose.x);
  CHECK(again.frames_init[1].pose.theta == sc.frames_init[1].pose.theta);
}

TEST_CASE("importMrclam: window, options, no ground truth, truth ending early", "[sim][import]") {
  TempDir d("syn2");
  writeSyntheticMrclam(d, false);
  std::string error;
  ImportStats st;
  // No ground truth at all: no truth, no frames_init (solveNaive aligns shared landmarks).
  Scenario sc;
  REQUIRE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error, &st));
  CHECK(sc.truth.empty());
  CHECK(sc.frames_init.empty());
  CHECK(st.truth_poses == 0);

  // Window [100.5, 104.6]: robot 1 loses its sighting at 105.
  MrclamOptions opt;
  opt.start_s = 0.5;
  opt.duration_s = 4.1;
  REQUIRE(ddfsam::sim::importMrclam(d.path.string(), opt, &sc, &error, &st));
  CHECK(st.outside_window_skipped == 1);
  REQUIRE(sc.robots[0].measurements.size() == 3);
  CHECK(st.pose_times[0].front() == Approx(1));
  CHECK(st.pose_times[0].back() == Approx(4.5));
  CHECK(sc.robots[0].initial.back().x == Approx(0.1 * 3.5).margin(1e-12));
  // Window [101.5, 104.6]: robot 1 keeps one sighting, so one pose and no odometry.
  opt.start_s = 1.5;
  opt.duration_s = 3.1;
  REQUIRE(ddfsam::sim::importMrclam(d.path.string(), opt, &sc, &error, &st));
  CHECK(st.outside_window_skipped == 4);  // robot 1: the three rows at 101 and the one at 105
  REQUIRE(sc.robots[0].measurements.size() == 1);
  CHECK(sc.robots[0].initial.size() == 1);
  CHECK(sc.robots[0].odometry.empty());
  CHECK(sc.robots[1].initial.size() == 3);

  // Command model: delay and scales.
  opt = MrclamOptions{};
  opt.command_delay_s = 0.5;
  opt.v_scale = 0.5;
  opt.sigma_range_per_m = 0.1;
  REQUIRE(ddfsam::sim::importMrclam(d.path.string(), opt, &sc, &error, &st));
  // Robot 1 between its poses at 101 and 105 has moved at 0.05 m/s for 4 s (from 100.5 to 110.5).
  CHECK(sc.robots[0].initial.back().x == Approx(0.05 * 4).margin(1e-12));
  CHECK(sc.robots[0].measurements[0].sigma_range == Approx(0.15 + 0.1 * 2.0));

  // Invalid options are rejected, not crashed on.
  opt = MrclamOptions{};
  opt.max_pose_gap_s = 0;
  CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), opt, &sc, &error));
  CHECK(contains(error, "max_pose_gap_s"));
  opt = MrclamOptions{};
  opt.odometry_noise.var_xy_floor = 0;
  CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), opt, &sc, &error));
  opt = MrclamOptions{};
  opt.sigma_bearing = std::nan("");
  CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), opt, &sc, &error));

  // Robot 1's ground truth ends at 103: truth.poses[0] is the prefix it covers.
  TempDir e("syn3");
  writeSyntheticMrclam(e, true);
  std::ostringstream g1;
  g1 << kHeader << "99 0 0 0\n103 0.3 0 0\n";
  e.write("Robot1_Groundtruth.dat", g1.str());
  REQUIRE(ddfsam::sim::importMrclam(e.path.string(), &sc, &error, &st));
  REQUIRE(sc.truth.poses.size() == 2);
  CHECK(sc.truth.poses[0].size() == 3);  // 101, 101.875, 102.75
  CHECK(sc.truth.poses[1].size() == sc.robots[1].initial.size());
  CHECK(sc.frames_init.size() == 2);
}

TEST_CASE("importMrclam rejects malformed folders with file:line", "[sim][import]") {
  Scenario sc;
  std::string error;
  CHECK_FALSE(ddfsam::sim::importMrclam("/nonexistent/ddfsam/folder", &sc, &error));
  CHECK(contains(error, "not a directory"));
  CHECK_FALSE(ddfsam::sim::importMrclam("/nonexistent", nullptr, &error));
  {
    TempDir d("empty");
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "Barcodes.dat"));
    d.write("Barcodes.dat", "");
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "no data rows"));
    d.write("Barcodes.dat", "1 5\n6 63\n");
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "Robot1_Odometry.dat"));
    d.write("Robot1_Odometry.dat", "# header only\n");
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "Robot1_Measurement.dat"));
    d.write("Robot1_Measurement.dat", "");
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "no data rows"));
    d.write("Robot1_Odometry.dat", "0 0 0\n1 0.1 0\n");
    REQUIRE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));  // a robot that sees nothing
    CHECK(sc.robots.size() == 1);
    CHECK(sc.robots[0].measurements.empty());
    fs::create_directories(d.path / "Robot1_Groundtruth.dat");  // a directory where a file should be
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "not a regular file"));
  }
  struct Bad {
    std::string file;
    std::string text;
    std::string reason;
  };
  const std::string with_nul = std::string("1 63 2.0 0.1\n") + '\0' + "\n";
  const Bad bad[] = {
      {"Barcodes.dat", "# h\n1 5\n6 sixty\n", "Barcodes.dat:3: column 2: not an integer"},
      {"Barcodes.dat", "1 5\n6 63 7\n", "Barcodes.dat:2: expected 2 columns, got 3"},
      {"Barcodes.dat", "1 5\n6 5\n", "Barcodes.dat:2: barcode 5 listed twice"},
      {"Barcodes.dat", "1 5\n70000 63\n", "Barcodes.dat:2: subject 70000 outside"},
      {"Barcodes.dat", "1 5\n6 2.5\n", "not an integer"},
      {"Robot1_Odometry.dat", "0 0 0\n1 nan 0\n", "Robot1_Odometry.dat:2: column 2: not a finite number"},
      {"Robot1_Odometry.dat", "0 0 0\n1 1e999 0\n", "Robot1_Odometry.dat:2: column 2"},
      {"Robot1_Odometry.dat", "0 0\n", "Robot1_Odometry.dat:1: expected 3 columns, got 2"},
      {"Robot1_Odometry.dat", "0 0 0\n1 0x 0\n", "Robot1_Odometry.dat:2:"},
      {"Robot1_Measurement.dat", "1 63 2.0\n", "Robot1_Measurement.dat:1: expected 4 columns"},
      {"Robot1_Measurement.dat", "1 6.3 2.0 0.1\n", "Robot1_Measurement.dat:1: column 2: not an integer"},
      {"Robot1_Measurement.dat", "\x01\x02\xff garbage \x7f\n", "Robot1_Measurement.dat:1:"},
      {"Robot1_Groundtruth.dat", "0 0 0\n", "Robot1_Groundtruth.dat:1: expected 4 columns"},
      {"Landmark_Groundtruth.dat", "6 1 2 0\n", "Landmark_Groundtruth.dat:1: expected 5 columns"},
      {"Landmark_Groundtruth.dat", "-6 1 2 0 0\n", "Landmark_Groundtruth.dat:1: subject -6 outside"},
      {"Robot1_Measurement.dat", with_nul, "NUL"},
      {"Robot2_Odometry.dat", "0 0 0\n", "Robot2_Measurement.dat: no such file"},
  };
  for (const Bad& b : bad) {
    TempDir d("bad");
    d.write("Barcodes.dat", "1 5\n6 63\n");
    d.write("Robot1_Odometry.dat", "0 0 0\n1 0.1 0\n");
    d.write("Robot1_Measurement.dat", "0.5 63 2.0 0.1\n");
    d.write(b.file, b.text);
    INFO(b.file << ": " << b.text);
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    INFO(error);
    CHECK(contains(error, b.reason));
  }
  // Garbage timestamps cannot make it allocate without bound.
  {
    TempDir d("huge");
    d.write("Barcodes.dat", "1 5\n6 63\n");
    d.write("Robot1_Odometry.dat", "0 0 0\n1e300 0.1 0\n");
    d.write("Robot1_Measurement.dat", "0.5 63 2.0 0.1\n1e299 63 2.0 0.1\n");
    CHECK_FALSE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error));
    CHECK(contains(error, "poses"));
    // Negative ranges and out-of-order rows are handled, not rejected.
    d.write("Robot1_Odometry.dat", "1 0.1 0\n0 0.1 0\n2 0 0\n");
    d.write("Robot1_Measurement.dat", "1.5 63 -2.0 0.1\n0.5 63 2.0 7.0\n");
    ImportStats st;
    REQUIRE(ddfsam::sim::importMrclam(d.path.string(), &sc, &error, &st));
    CHECK(st.nonpositive_ranges_skipped == 1);
    REQUIRE(sc.robots[0].measurements.size() == 1);
    CHECK(sc.robots[0].measurements[0].bearing == Approx(7.0 - 2 * kPi));
  }
}

TEST_CASE("importVictoria on synthetic text: pieces, conversions, errors", "[sim][import]") {
  TempDir d("vic");
  // Poses 0,1,2,4,5 (3 and 6 are landmarks); a loop-closing edge 5 -> 0.
  const std::string good =
      "ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\n"
      "LANDMARK 1 3 3 4 0.5 0 0.5\n"
      "ODOMETRY 1 2 1 0 1.5707963267948966 0.04 0.001 0 0.01 0 0.0004\n"
      "# comment\n\n"
      "ODOMETRY 2 4 1 0 0 0.01 0 0 0.01 0 0.001\n"
      "LANDMARK 4 6 0 2 0.5 0.1 0.5\n"
      "ODOMETRY 4 5 1 0 0 0.01 0 0 0.01 0 0.001\n"
      "LANDMARK 5 3 1 1 0.5 0 0.5\n"
      "ODOMETRY 5 0 1 0 0 0.01 0 0 0.01 0 0.001\n";
  d.write("v.txt", good);
  Scenario sc;
  std::string error;
  ImportStats st;
  REQUIRE(ddfsam::sim::importVictoria(d.file("v.txt"), 1, &sc, &error, &st));
  checkStructure(sc);
  CHECK(st.poses == 5);
  CHECK(st.landmark_sightings == 3);
  CHECK(st.landmarks == 2);
  CHECK(st.odometry_rows == 5);
  REQUIRE(sc.robots.size() == 1);
  const auto& r = sc.robots[0];
  REQUIRE(r.initial.size() == 5);
  CHECK(r.initial[2].x == Approx(2));
  CHECK(r.initial[3].x == Approx(2));
  CHECK(r.initial[3].y == Approx(1));
  CHECK(r.initial[3].theta == Approx(kPi / 2));
  REQUIRE(r.odometry.size() == 5);
  // Covariance inverted: [0.04 0.001 0; 0.001 0.01 0; 0 0 0.0004].
  const Odometry& o = r.odometry[1];
  const double det = 0.04 * 0.01 - 0.001 * 0.001;
  CHECK(o.info[0][0] == Approx(0.01 / det));
  CHECK(o.info[0][1] == Approx(-0.001 / det));
  CHECK(o.info[1][0] == Approx(-0.001 / det));
  CHECK(o.info[1][1] == Approx(0.04 / det));
  CHECK(o.info[2][2] == Approx(2500));
  CHECK(o.info[0][2] == Approx(0).margin(1e-9));
  // The loop closure 5 -> 0 kept as an odometry entry between pose indices 4 and 0.
  CHECK(r.odometry[4].from == 4);
  CHECK(r.odometry[4].to == 0);
  // Landmarks renumbered by first appearance: file id 3 -> 0, 6 -> 1.
  REQUIRE(r.measurements.size() == 3);
  CHECK(r.measurements[0].landmark == 0);
  CHECK(r.measurements[1].landmark == 1);
  CHECK(r.measurements[2].landmark == 0);
  CHECK(r.measurements[0].pose == 1);
  CHECK(r.measurements[0].range == Approx(5));
  CHECK(r.measurements[0].bearing == Approx(std::atan2(4, 3)));
  // Isotropic covariance 0.5: sigma_range = sqrt(0.5), sigma_bearing = sqrt(0.5) / range.
  CHECK(r.measurements[0].sigma_range == Approx(std::sqrt(0.5)));
  CHECK(r.measurements[0].sigma_bearing == Approx(std::sqrt(0.5) / 5));
  // At (0, 2) with vxy = 0.1: var_range = vyy, var_bearing = vxx / 4 / ... = 0.5 / 4.
  CHECK(r.measurements[1].sigma_range == Approx(std::sqrt(0.5)));
  CHECK(r.measurements[1].sigma_bearing == Approx(std::sqrt(0.5) / 2));

  // Two pieces: poses {0,1} and {2,4,5}; the edges 1->2 and 5->0 join them and are dropped.
  REQUIRE(ddfsam::sim::importVictoria(d.file("v.txt"), 2, &sc, &error, &st));
  checkStructure(sc);
  REQUIRE(sc.robots.size() == 2);
  CHECK(sc.robots[0].initial.size() == 2);
  CHECK(sc.robots[1].initial.size() == 3);
  CHECK(st.edges_across_pieces == 2);
  CHECK(st.odometry_edges == 3);
  CHECK(sc.robots[1].initial[1].x == Approx(1));
  CHECK(sc.robots[1].measurements[0].pose == 1);
  CHECK(sc.robots[1].measurements[1].pose == 2);
  CHECK(sc.truth.empty());
  CHECK(sc.frames_init.empty());

  // Bad input.
  CHECK_FALSE(ddfsam::sim::importVictoria(d.file("v.txt"), 0, &sc, &error));
  CHECK_FALSE(ddfsam::sim::importVictoria(d.file("v.txt"), 6, &sc, &error));
  CHECK(contains(error, "cannot cut 5 poses into 6"));
  CHECK_FALSE(ddfsam::sim::importVictoria(d.file("missing.txt"), 1, &sc, &error));
  CHECK(contains(error, "no such file"));
  CHECK_FALSE(ddfsam::sim::importVictoria(d.path.string(), 1, &sc, &error));
  CHECK(contains(error, "not a regular file"));
  CHECK_FALSE(ddfsam::sim::importVictoria(d.file("v.txt"), 1, nullptr, &error));
  d.write("empty.txt", "");
  CHECK_FALSE(ddfsam::sim::importVictoria(d.file("empty.txt"), 1, &sc, &error));
  CHECK(contains(error, "no ODOMETRY"));
  struct Bad {
    const char* text;
    const char* reason;
  };
  const Bad bad[] = {
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0\n", "b.txt:1: ODOMETRY needs 11 fields, got 10"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\nLANDMARK 1 3 3 4 0.5 0\n", "b.txt:2: LANDMARK needs 7 fields"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\nVERTEX 1 0 0 0\n", "b.txt:2: unknown tag 'VERTEX'"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 -0.01 0 0.001\n", "b.txt:1: ODOMETRY covariance not positive definite"},
      {"ODOMETRY 0 1 1 0 0 0.01 0.1 0 0.01 0 0.001\n", "covariance not positive definite"},
      {"ODOMETRY 0 1 1 0 0 0 0 0 0 0 0\n", "covariance not positive definite"},
      {"ODOMETRY 0 0 1 0 0 0.01 0 0 0.01 0 0.001\n", "b.txt:1: ODOMETRY from pose 0 to itself"},
      {"ODOMETRY 0 x 1 0 0 0.01 0 0 0.01 0 0.001\n", "b.txt:1: ids must be integers"},
      {"ODOMETRY 0 99999999999999999999999 1 0 0 0.01 0 0 0.01 0 0.001\n", "b.txt:1: ids must be integers"},
      {"ODOMETRY 0 1 1 inf 0 0.01 0 0 0.01 0 0.001\n", "b.txt:1: field 4: not a finite number"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\nLANDMARK 7 3 3 4 0.5 0 0.5\n", "b.txt:2: LANDMARK from pose 7"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\nLANDMARK 1 0 3 4 0.5 0 0.5\n", "b.txt:2: id 0 is both a pose"},
      {"ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\nLANDMARK 1 3 3 4 0.5 0.6 0.5\n",
       "b.txt:2: LANDMARK covariance not positive definite"},
      {"\xef\xbb\xbfODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\n", "b.txt:1: unknown tag"},
      {"LANDMARK 1 3 3 4 0.5 0 0.5\n", "no ODOMETRY"},
  };
  for (const Bad& b : bad) {
    d.write("b.txt", b.text);
    INFO(b.text);
    CHECK_FALSE(ddfsam::sim::importVictoria(d.file("b.txt"), 1, &sc, &error));
    INFO(error);
    CHECK(contains(error, b.reason));
  }
  // A sighting at the pose itself is skipped (no bearing), not an error.
  d.write("z.txt", "ODOMETRY 0 1 1 0 0 0.01 0 0 0.01 0 0.001\nLANDMARK 1 3 0 0 0.5 0 0.5\n");
  REQUIRE(ddfsam::sim::importVictoria(d.file("z.txt"), 1, &sc, &error, &st));
  CHECK(st.nonpositive_ranges_skipped == 1);
  CHECK(sc.robots[0].measurements.empty());
}

TEST_CASE("importMrclam on Dataset 6: counts against the raw files, pose spacing, truth", "[sim][import]") {
  if (!haveMrclam()) {
    WARN("MRCLAM Dataset 6 not found under " << mrclamDir() << " (set DDFSAM_DATA_DIR): skipped");
    return;
  }
  ImportStats st;
  std::string error;
  const Scenario& sc = mrclamWhole(&st, &error);
  INFO(error);
  REQUIRE(error.empty());
  checkStructure(sc);
  const RawCounts raw = countRaw(mrclamDir(), -1e300, 1e300);
  CHECK(st.robots == 5);
  REQUIRE(sc.robots.size() == 5);
  CHECK(st.landmark_sightings == raw.landmark);
  CHECK(st.robot_sightings_skipped == raw.robot);
  CHECK(st.unknown_barcodes_skipped == raw.unknown);
  CHECK(st.outside_window_skipped == 0);
  CHECK(raw.landmark > 10000);  // sanity of the independent count (15383 in Dataset 6)
  CHECK(st.landmarks == static_cast<int>(raw.subjects.size()));
  int poses = 0, sightings = 0;
  for (std::size_t k = 0; k < sc.robots.size(); ++k) {
    const auto& robot = sc.robots[k];
    CHECK(robot.id == static_cast<int>(k));
    poses += static_cast<int>(robot.initial.size());
    sightings += static_cast<int>(robot.measurements.size());
    // Landmarks only, subjects 6..20.
    for (const BearingRangeMeasurement& m : robot.measurements) {
      CHECK(m.landmark >= 6);
      CHECK(m.landmark <= 20);
    }
    // Pose times increase, at most 1 s apart; each sighting sits on the pose of its own time (so
    // sightings of one camera frame share a pose).
    const std::vector<double>& times = st.pose_times[k];
    REQUIRE(times.size() == robot.initial.size());
    double max_gap = 0;
    for (std::size_t i = 1; i < times.size(); ++i) {
      CHECK(times[i] > times[i - 1]);
      max_gap = std::max(max_gap, times[i] - times[i - 1]);
    }
    CHECK(max_gap <= 1.0 + 1e-9);
    const std::vector<double>& raw_times = raw.landmark_times[k];
    REQUIRE(raw_times.size() == robot.measurements.size());
    std::set<int> distinct_poses;
    std::set<double> distinct_times(raw_times.begin(), raw_times.end());
    for (std::size_t i = 0; i < raw_times.size(); ++i) {
      CHECK(times[robot.measurements[i].pose] + st.start_time == Approx(raw_times[i]).margin(1e-6));
      distinct_poses.insert(robot.measurements[i].pose);
    }
    CHECK(distinct_poses.size() == distinct_times.size());
    CHECK(distinct_poses.size() < robot.measurements.size());  // shared timestamps exist
  }
  CHECK(poses == st.poses);
  CHECK(sightings == st.landmark_sightings);
  for (int s : raw.subjects) {
    CHECK(s >= 6);
    CHECK(s <= 20);
  }

  // Truth: 15 landmarks (subject ids), robot 0's frame; every robot's frame and poses.
  REQUIRE(sc.truth.landmarks.size() == 15);
  for (std::size_t i = 0; i < 15; ++i) CHECK(sc.truth.landmarks[i].id == 6 + i);
  REQUIRE(sc.truth.frames.size() == 5);
  REQUIRE(sc.truth.poses.size() == 5);
  CHECK(sc.truth.frames[0].pose.x == Approx(0).margin(1e-12));
  CHECK(sc.truth.frames[0].pose.theta == Approx(0).margin(1e-12));
  for (std::size_t k = 0; k < 5; ++k) {
    REQUIRE(!sc.truth.poses[k].empty());
    CHECK(sc.truth.poses[k].size() <= sc.robots[k].initial.size());
    CHECK(sc.truth.frames[k].pose.x == sc.truth.poses[k][0].x);
    // Every robot's last sighting falls inside its ground truth (Robot 1's truth ends ~128 s
    // before its odometry, but after its last sighting).
    CHECK(sc.truth.poses[k].size() == sc.robots[k].initial.size());
  }
  REQUIRE(sc.frames_init.size() == 5);
  for (std::size_t k = 1; k < 5; ++k) {
    const PoseXYT e = between(sc.truth.frames[k].pose, sc.frames_init[k].pose);
    CHECK(std::hypot(e.x, e.y) < 1.0);
    CHECK(std::fabs(e.theta) < 0.25);
  }
  // The ground-truth landmarks seen from the ground-truth poses agree with the sightings (a check
  // of the barcode mapping and the bearing convention): median bearing error < 0.05 rad.
  std::map<int, const ddfsam::sim::LandmarkTruth*> lm;
  for (const auto& l : sc.truth.landmarks) lm[l.id] = &l;
  std::vector<double> bearing_err, range_err;
  for (std::size_t k = 0; k < 5; ++k)
    for (const BearingRangeMeasurement& m : sc.robots[k].measurements) {
      const PoseXYT& x = sc.truth.poses[k][m.pose];
      const PoseXYT q = between(x, PoseXYT{lm[m.landmark]->x, lm[m.landmark]->y, 0});
      bearing_err.push_back(std::fabs(wrap(std::atan2(q.y, q.x) - m.bearing)));
      range_err.push_back(std::fabs(std::hypot(q.x, q.y) - m.range));
    }
  std::nth_element(bearing_err.begin(), bearing_err.begin() + bearing_err.size() / 2, bearing_err.end());
  std::nth_element(range_err.begin(), range_err.begin() + range_err.size() / 2, range_err.end());
  CHECK(bearing_err[bearing_err.size() / 2] < 0.05);
  CHECK(range_err[range_err.size() / 2] < 0.15);
}

TEST_CASE("importMrclam on Dataset 6: dead reckoning drifts plausibly from the ground truth", "[sim][import]") {
  if (!haveMrclam()) {
    WARN("MRCLAM Dataset 6 not found under " << mrclamDir() << " (set DDFSAM_DATA_DIR): skipped");
    return;
  }
  ImportStats st;
  std::string error;
  const Scenario& sc = mrclamWhole(&st, &error);
  REQUIRE(error.empty());
  for (std::size_t k = 0; k < sc.robots.size(); ++k) {
    const auto& robot = sc.robots[k];
    const auto& truth = sc.truth.poses[k];
    INFO("robot " << k);
    // The odometry chain composes to the dead reckoning.
    for (const Odometry& o : robot.odometry) {
      const PoseXYT p = compose(robot.initial[o.from], o.delta);
      CHECK(p.x == Approx(robot.initial[o.to].x).margin(1e-9));
      CHECK(p.y == Approx(robot.initial[o.to].y).margin(1e-9));
    }
    // Path length: the commands overstate the speed by ~8 % (README: scale ~0.92).
    double dr_len = 0, gt_len = 0;
    for (std::size_t i = 1; i < truth.size(); ++i) {
      dr_len += std::hypot(robot.initial[i].x - robot.initial[i - 1].x, robot.initial[i].y - robot.initial[i - 1].y);
      gt_len += std::hypot(truth[i].x - truth[i - 1].x, truth[i].y - truth[i - 1].y);
    }
    CHECK(gt_len > 20);
    CHECK(dr_len / gt_len > 0.95);
    CHECK(dr_len / gt_len < 1.25);
    // Relative motion over ~10 s: a few centimetres to decimetres, a few hundredths of a radian.
    double sum_t = 0, sum_r = 0;
    int n = 0;
    const auto& times = st.pose_times[k];
    std::size_t j = 0;
    for (std::size_t i = 0; i < truth.size(); i += 10) {
      while (j < truth.size() && times[j] < times[i] + 10) ++j;
      if (j >= truth.size()) break;
      const PoseXYT d = between(robot.initial[i], robot.initial[j]);
      const PoseXYT g = between(truth[i], truth[j]);
      sum_t += (d.x - g.x) * (d.x - g.x) + (d.y - g.y) * (d.y - g.y);
      sum_r += wrap(d.theta - g.theta) * wrap(d.theta - g.theta);
      ++n;
    }
    REQUIRE(n > 20);
    const double rms_t = std::sqrt(sum_t / n), rms_r = std::sqrt(sum_r / n);
    INFO("10 s drift: rms " << rms_t << " m, " << rms_r << " rad");
    CHECK(rms_t > 0.005);
    CHECK(rms_t < 0.3);
    CHECK(rms_r > 0.005);
    CHECK(rms_r < 0.3);
    // Whole run: drifts metres, not tens of metres (README: up to 8 m).
    const PoseXYT end = between(truth[0], truth.back());
    const double drift = std::hypot(end.x - robot.initial[truth.size() - 1].x, end.y - robot.initial[truth.size() - 1].y);
    CHECK(drift < 10);
  }
}

TEST_CASE("importVictoria on the real file: counts and consecutive pieces", "[sim][import]") {
  if (!haveVictoria()) {
    WARN("Victoria Park not found at " << victoriaFile() << " (set DDFSAM_DATA_DIR): skipped");
    return;
  }
  Scenario whole, cut;
  std::string error;
  ImportStats st1, st4;
  REQUIRE(ddfsam::sim::importVictoria(victoriaFile(), 1, &whole, &error, &st1));
  REQUIRE(ddfsam::sim::importVictoria(victoriaFile(), 4, &cut, &error, &st4));
  checkStructure(whole);
  checkStructure(cut);
  CHECK(st1.poses == 6969);
  CHECK(st1.landmark_sightings == 3640);
  CHECK(st1.landmarks == 151);
  CHECK(st1.odometry_rows == 6968);
  CHECK(st1.odometry_edges == 6968);
  CHECK(st4.poses == 6969);
  CHECK(st4.landmark_sightings == 3640);
  CHECK(st4.landmarks == 151);
  CHECK(st4.edges_across_pieces == 3);
  REQUIRE(cut.robots.size() == 4);
  std::set<int> ids;
  std::size_t start = 0, sightings = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    const auto& piece = cut.robots[k];
    INFO("piece " << k);
    CHECK(piece.id == static_cast<int>(k));
    CHECK((piece.initial.size() == 6969 / 4 || piece.initial.size() == 6969 / 4 + 1));
    // Piece k is whole poses [start, start + n) re-expressed in its first pose's frame.
    const PoseXYT origin = whole.robots[0].initial[start];
    for (std::size_t i = 0; i < piece.initial.size(); i += 97) {
      const PoseXYT want = between(origin, whole.robots[0].initial[start + i]);
      CHECK(piece.initial[i].x == Approx(want.x).margin(1e-6));
      CHECK(piece.initial[i].y == Approx(want.y).margin(1e-6));
      CHECK(wrap(piece.initial[i].theta - want.theta) == Approx(0).margin(1e-9));
    }
    for (const auto& m : piece.measurements) ids.insert(m.landmark);
    sightings += piece.measurements.size();
    start += piece.initial.size();
  }
  CHECK(start == 6969);
  CHECK(sightings == 3640);
  CHECK(ids.size() == 151);
  CHECK(*ids.rbegin() == 150);
  // The pieces share landmarks: every piece can be placed by aligning them.
  std::vector<int> unplaced;
  const auto frames = ddfsam::sim::initialFrames(cut, true, &unplaced);
  CHECK(unplaced.empty());
  CHECK(frames.size() == 4);
}

namespace {

struct SolveScore {
  ddfsam::sim::MapError map;
  double pose_error_solved = 0;  // mean position error of every 10th pose, after alignment
  double pose_error_dr = 0;      // the same for dead reckoning placed by the true frames
  double ms = 0;
  unsigned iterations = 0;
};

// The naive multi-robot solve with Huber (k = 1.345), scored against the truth: landmarks after
// the rigid alignment of metrics.hpp, poses after the same alignment (the map's gauge is weakly
// observed on MRCLAM: robot 0's first pose sees one landmark).
SolveScore solveAndScore(const Scenario& sc) {
  ddfsam::sim::NaiveOptions options;
  REQUIRE(ddfsam::factors::RobustKernel::make(ddfsam::factors::RobustType::kHuber, 1.345, &options.robust) ==
          ddfsam::Status::kOk);
  const ddfsam::sim::NaiveResult result = ddfsam::sim::solveNaive(sc, options);
  INFO(result.message);
  REQUIRE(result.status == ddfsam::Status::kOk);
  SolveScore score;
  score.ms = result.total_ms;
  score.iterations = result.summary.iterations;
  score.map = ddfsam::sim::landmarkErrorAligned(result.landmarks, sc.truth.landmarks);
  // Closed-form rigid alignment of the estimated landmarks onto the true ones.
  std::map<int, ddfsam::sim::LandmarkTruth> truth;
  for (const auto& l : sc.truth.landmarks) truth[l.id] = l;
  double ax = 0, ay = 0, bx = 0, by = 0;
  int n = 0;
  for (const auto& l : result.landmarks) {
    ax += l.x, ay += l.y, bx += truth[l.id].x, by += truth[l.id].y;
    ++n;
  }
  ax /= n, ay /= n, bx /= n, by /= n;
  double dot = 0, cross = 0;
  for (const auto& l : result.landmarks) {
    const double px = l.x - ax, py = l.y - ay, qx = truth[l.id].x - bx, qy = truth[l.id].y - by;
    dot += px * qx + py * qy;
    cross += px * qy - py * qx;
  }
  const double th = std::atan2(cross, dot), c = std::cos(th), sn = std::sin(th);
  auto align = [&](const PoseXYT& p) {
    return PoseXYT{bx + c * (p.x - ax) - sn * (p.y - ay), by + sn * (p.x - ax) + c * (p.y - ay), wrap(p.theta + th)};
  };
  double solved = 0, dr = 0;
  int m = 0;
  for (std::size_t k = 0; k < sc.robots.size(); ++k) {
    const PoseXYT& f = sc.truth.frames[k].pose;
    for (std::size_t i = 0; i < sc.truth.poses[k].size(); i += 10, ++m) {
      const PoseXYT& t = sc.truth.poses[k][i];
      const PoseXYT s = align(result.poses[k][i]);
      const PoseXYT d = compose(f, sc.robots[k].initial[i]);
      solved += std::hypot(s.x - t.x, s.y - t.y);
      dr += std::hypot(d.x - t.x, d.y - t.y);
    }
  }
  score.pose_error_solved = solved / m;
  score.pose_error_dr = dr / m;
  return score;
}

}  // namespace

// In the suite: a 150 s window (60 s to 210 s), ~3 s under ASan. The README's 300 s window and the
// whole run are the hidden cases below (~6 s and ~20 s under ASan; 0.2 s and 0.7 s in Release).
TEST_CASE("naive Huber solve on MRCLAM Dataset 6, 150 s window from 60 s: landmarks within 0.08 m", "[sim][import]") {
  if (!haveMrclam()) {
    WARN("MRCLAM Dataset 6 not found under " << mrclamDir() << " (set DDFSAM_DATA_DIR): skipped");
    return;
  }
  Scenario sc;
  std::string error;
  ImportStats st;
  MrclamOptions options;
  options.start_s = 60;
  options.duration_s = 150;
  REQUIRE(ddfsam::sim::importMrclam(mrclamDir(), options, &sc, &error, &st));
  // The window holds exactly the raw landmark rows in [t0 + 60, t0 + 210].
  const RawCounts raw = countRaw(mrclamDir(), st.start_time + 60, st.start_time + 210);
  CHECK(st.landmark_sightings == raw.landmark);
  CHECK(st.landmarks == 15);
  for (const auto& times : st.pose_times) {
    CHECK(times.front() >= 60 - 1e-9);
    CHECK(times.back() <= 210 + 1e-9);
  }
  const SolveScore score = solveAndScore(sc);
  INFO("landmarks: mean " << score.map.mean << " m, max " << score.map.max << " m; poses: solved "
                          << score.pose_error_solved << " m, dead reckoning " << score.pose_error_dr << " m; "
                          << score.iterations << " iterations, " << score.ms << " ms");
  CHECK(score.map.matched == 15);
  CHECK(score.map.mean <= 0.08);  // measured 0.057 m
  CHECK(score.map.max <= 0.2);    // measured 0.149 m
  CHECK(score.pose_error_solved < 0.2);  // measured 0.14 m (dead reckoning from true frames: 0.47 m)
  CHECK(score.pose_error_solved < 0.5 * score.pose_error_dr);
}

TEST_CASE("naive Huber solve on MRCLAM Dataset 6, 300 s window from 60 s: landmarks within 0.05 m",
          "[.][sim][import][long]") {
  if (!haveMrclam()) {
    WARN("MRCLAM Dataset 6 not found under " << mrclamDir() << " (set DDFSAM_DATA_DIR): skipped");
    return;
  }
  Scenario sc;
  std::string error;
  REQUIRE(ddfsam::sim::importMrclam(mrclamDir(), windowOptions(), &sc, &error));
  const SolveScore score = solveAndScore(sc);
  WARN("landmarks: mean " << score.map.mean << " m, max " << score.map.max << " m; poses: solved "
                          << score.pose_error_solved << " m, dead reckoning " << score.pose_error_dr << " m; "
                          << score.iterations << " iterations, " << score.ms << " ms");
  CHECK(score.map.matched == 15);
  CHECK(score.map.mean <= 0.05);  // measured 0.028 m (GTSAM 4.3 with Huber: 0.043 m)
  CHECK(score.pose_error_solved < 0.25 * score.pose_error_dr);
}

TEST_CASE("naive Huber solve on the whole MRCLAM Dataset 6 run: landmarks within 0.08 m", "[.][sim][import][long]") {
  if (!haveMrclam()) {
    WARN("MRCLAM Dataset 6 not found under " << mrclamDir() << " (set DDFSAM_DATA_DIR): skipped");
    return;
  }
  ImportStats st;
  std::string error;
  const Scenario& sc = mrclamWhole(&st, &error);
  REQUIRE(error.empty());
  const SolveScore score = solveAndScore(sc);
  WARN("landmarks: mean " << score.map.mean << " m, max " << score.map.max << " m; poses: solved "
                          << score.pose_error_solved << " m, dead reckoning " << score.pose_error_dr << " m; "
                          << score.iterations << " iterations, " << score.ms << " ms");
  CHECK(score.map.matched == 15);
  CHECK(score.map.mean <= 0.08);  // measured 0.044 m (GTSAM 4.3 with Huber: 0.078 m)
  CHECK(score.pose_error_solved < 0.25 * score.pose_error_dr);
}
