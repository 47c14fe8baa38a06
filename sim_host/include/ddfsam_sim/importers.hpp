// Real-data importers: MRCLAM (UTIAS multi-robot dataset folders) and Victoria Park (GTSAM's
// preprocessed text), converted to the Scenario model. Formats and pitfalls:
// ../shared/data/README.md.
//
// Both readers reject a malformed line with "file:line: reason" in *error and return false; a
// missing or unreadable file is reported as "file: reason". No input crashes them (sizes are
// bounded: a time span that would need more than kMaxImportPoses poses is rejected).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct ImportStats {
  int robots = 0;
  int poses = 0;                 ///< over all robots
  int landmark_sightings = 0;    ///< bearing-range measurements kept
  int robot_sightings_skipped = 0;
  int unknown_barcodes_skipped = 0;
  int odometry_rows = 0;         ///< MRCLAM: rows read from the odometry files; Victoria: ODOMETRY lines
  // Added by the importers' implementation:
  int landmarks = 0;             ///< distinct landmark ids among the kept sightings
  int odometry_edges = 0;        ///< Odometry entries produced, over all robots
  int poses_inserted = 0;        ///< MRCLAM: poses added only to keep the spacing <= max_pose_gap_s
  int outside_window_skipped = 0;  ///< MRCLAM: measurement rows outside the time window (any kind)
  int nonpositive_ranges_skipped = 0;  ///< landmark sightings with range <= 0 (or, Victoria, ~0)
  int truth_poses = 0;           ///< MRCLAM: poses with an interpolated ground-truth pose
  int edges_across_pieces = 0;   ///< Victoria: ODOMETRY lines joining two pieces (dropped: the cuts)
  double start_time = 0;         ///< MRCLAM: the dataset's start (earliest odometry row), Unix seconds
  /// MRCLAM: per robot index, the time of each pose in seconds after start_time (Victoria: empty).
  std::vector<std::vector<double>> pose_times;
};

/// Hard bound on the poses an import may create (over all robots), so that garbage timestamps
/// cannot exhaust memory.
constexpr int kMaxImportPoses = 4000000;

/// Odometry noise of the MRCLAM importer, a random walk in the motion of each interval:
///   sigma_xy^2    = var_xy_floor + var_xy_per_m * distance             (both x and y, m^2)
///   sigma_theta^2 = var_theta_floor + var_theta_per_rad * |rotation| + var_theta_per_m * distance
/// where distance = integral |v| dt and |rotation| = integral |w| dt over the interval (after
/// the delay and scales of MrclamOptions). The floors keep a zero-motion interval (a robot
/// standing still) non-singular. Defaults: see importers.cpp (kMrclam* constants) for how they
/// were chosen.
struct MrclamOdometryNoise {
  double var_xy_floor;
  double var_xy_per_m;
  double var_theta_floor;
  double var_theta_per_rad;
  double var_theta_per_m;
};

/// The defaults used by MrclamOptions (documented in importers.cpp).
MrclamOdometryNoise defaultMrclamOdometryNoise();

struct MrclamOptions {
  /// Time window, seconds after the dataset's start (the earliest odometry row of any robot).
  /// Measurements outside [start_s, start_s + duration_s] are skipped; duration_s <= 0 means
  /// "to the end". The README's short window is start_s = 60, duration_s = 300.
  double start_s = 0;
  double duration_s = 0;
  /// A pose at every measurement time, plus inserted poses so no gap exceeds this (> 0).
  double max_pose_gap_s = 1.0;
  /// Model of the commanded velocities: the command of time t acts from t + command_delay_s, at
  /// v_scale * v and w_scale * w. Defaults: the raw commands (README: ~0.25 s, ~0.92, ~0.95 fit
  /// the ground truth of Dataset 6, but fitting them needs either ground truth or a calibration).
  double command_delay_s = 0;
  double v_scale = 1;
  double w_scale = 1;
  MrclamOdometryNoise odometry_noise = defaultMrclamOdometryNoise();
  /// Bearing-range sigmas: sigma_range = sigma_range + sigma_range_per_m * range.
  double sigma_bearing = 0.05;
  double sigma_range = 0.15;
  double sigma_range_per_m = 0;
  /// frames_init = ground-truth frames perturbed by these (seeded, deterministic); robot 0's is
  /// the identity.
  double frame_init_sigma_xy = 0.2;
  double frame_init_sigma_theta = 0.05;
  std::uint64_t seed = 1;
};

/// MRCLAM dataset folder (Barcodes.dat, Landmark_Groundtruth.dat, RobotN_{Odometry,Measurement,
/// Groundtruth}.dat). Landmark observations only; a pose at each measurement time and at least one
/// per second; odometry integrated from the commanded velocities with an information matrix that
/// shrinks with the motion; truth from the ground-truth files (landmark truth alone without them);
/// frames_init from perturbed ground truth, or from aligning shared landmarks when there is none.
///
/// Conventions (details in importers.cpp):
/// - Robots: robots[k] is RobotN_*.dat with N = k + 1 (consecutive from 1, both Odometry and
///   Measurement files required); robots[k].id = k. Subjects 1..5 are robots (all nine MRCLAM
///   datasets); their sightings are skipped, as are barcodes absent from Barcodes.dat.
/// - Landmark ids are the MRCLAM subject numbers (6..20 in Dataset 6).
/// - Robot k's poses run from its first to its last kept landmark sighting (without sightings:
///   from max(window start, first command) to min(window end, last command)).
/// - Truth, all in robot 0's frame (the ground truth of robot 0's first pose): landmarks from
///   Landmark_Groundtruth.dat; truth.poses[k] holds the ground truth of robot k's poses 0..n-1 for
///   the longest prefix its ground-truth file covers (Robot 1's ends early, so its vector is
///   shorter than its pose list); truth.frames[k] = robot k's first pose. Without robot 0's
///   ground truth there are no frames or poses, and landmarks stay in the dataset's world frame.
/// - frames_init: one entry per robot whose frame truth exists (perturbed); empty otherwise
///   (solveNaive then aligns shared landmarks).
bool importMrclam(const std::string& src_dir, Scenario* out, std::string* error, ImportStats* stats = nullptr);
bool importMrclam(const std::string& src_dir, const MrclamOptions& options, Scenario* out, std::string* error,
                  ImportStats* stats = nullptr);

/// Victoria Park (ODOMETRY / LANDMARK lines) cut into `robots` consecutive pieces, each a robot in
/// its own frame (its first pose at its origin).
///
/// Conventions (details in importers.cpp): poses are numbered in order of first appearance in the
/// ODOMETRY chain; piece k holds poses [k*n/robots, (k+1)*n/robots); ODOMETRY covariances are
/// inverted to information; LANDMARK x/y become bearing = atan2(y, x), range = hypot(x, y), with
/// sigmas from the x/y covariance projected to polar coordinates; landmark ids are renumbered
/// 0, 1, ... in order of first appearance (the file's ids share one namespace with the poses).
/// No ground truth; frames_init empty.
bool importVictoria(const std::string& file, int robots, Scenario* out, std::string* error,
                    ImportStats* stats = nullptr);

}  // namespace ddfsam::sim
