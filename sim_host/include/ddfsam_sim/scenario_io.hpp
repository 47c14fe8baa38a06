// Scenario directories: per robot r, robot_<r>.g2o (VERTEX_SE2, EDGE_SE2, BR lines, in the
// conventions of g2o and GTSAM's load2D), truth.txt and frames_init.txt (optional). The reader
// accepts files written by other tools: any line order, '#' comments, blank lines, extra spaces;
// unknown tags are skipped and counted. A malformed line is rejected with file:line and the
// reason. No input crashes it.
//
// Robot file (one item per line; ids are decimal integers, values strtod numbers, finite):
//   VERTEX_SE2 i x y theta                           initial estimate of pose i, own frame
//   EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33  odometry i -> j, upper triangle of its
//                                                    information matrix (positive definite)
//   BR i l bearing range sigma_bearing sigma_range   pose i observes landmark l (sigmas > 0)
// Pose ids are 0..kMaxPoseId and the VERTEX_SE2 ids must be exactly 0..N-1 (no gaps, no
// duplicates); landmark ids 0..65535. EDGE_SE2 and BR must refer to existing vertices. A file with
// no VERTEX_SE2 line at all gets its initial estimates by dead reckoning from pose 0 at the origin
// along the edges i -> i+1 (the first such edge in file order). Odometry is kept in file order,
// measurements are stably sorted by pose.
// truth.txt: FRAME r x y theta, POSE r i x y theta, LANDMARK l x y (all in robot 0's frame).
// frames_init.txt: FRAME r x y theta. Frames come out sorted by robot, landmarks by id; a robot
// with POSE lines needs one for each of its poses (poses[r] is then full, otherwise empty;
// poses is empty when there is no POSE line at all).
#pragma once

#include <string>
#include <vector>

#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

/// Largest pose id accepted (10,000,000 poses per robot), so no input allocates without bound.
constexpr int kMaxPoseId = 9999999;
/// Largest robot index in truth.txt / frames_init.txt (when the robot count is not known).
constexpr int kMaxRobotIndex = 65535;

struct ParseError {
  std::string file;
  int line = 0;          ///< 1-based; 0 when the problem is not tied to a line
  std::string reason;
  /// "file:line: reason"
  std::string str() const;
};

/// What a read skipped. On success, every function below sets it to the counts of its own input
/// (for readScenarioDir, summed over the files it read).
struct ReadStats {
  int unknown_tags_skipped = 0;
  int comment_or_blank_lines = 0;
};

/// Writes `scenario` under `dir` (created if missing): robot_<r>.g2o for each robot (index r;
/// RobotData::id is not written), truth.txt when the truth is not empty, frames_init.txt when
/// frames_init is not empty; stale robot_<k>.g2o (k >= robot count), truth.txt and frames_init.txt
/// left in `dir` by an earlier write are removed. Numbers are written with %.17g, so a read gives
/// back the same doubles. False with `*error` on an I/O failure, or when the scenario would not
/// read back (e.g. no robots, a NaN, an odometry edge to a pose that does not exist); nothing is
/// written then.
bool writeScenarioDir(const Scenario& scenario, const std::string& dir, std::string* error);

/// Reads a scenario directory: every robot_<r>.g2o in it (r = 0, 1, ... consecutive), and
/// truth.txt / frames_init.txt when present. robots[r].id = r. `*out` is only changed on success.
bool readScenarioDir(const std::string& dir, Scenario* out, ParseError* error, ReadStats* stats = nullptr);

/// Parses the text of one robot file (what readScenarioDir does per file; the fuzz target's entry).
/// `*out` is only changed on success (its id is left as it was).
bool parseRobotFile(const std::string& text, const std::string& file_name, RobotData* out, ParseError* error,
                    ReadStats* stats = nullptr);

/// Parses truth.txt / frames_init.txt text into `truth` / `frames`. Without the robots' pose counts,
/// the robot indices go up to kMaxRobotIndex and a robot's POSE indices must form 0..N-1.
bool parseTruthFile(const std::string& text, const std::string& file_name, ScenarioTruth* truth, ParseError* error,
                    ReadStats* stats = nullptr);
bool parseFramesFile(const std::string& text, const std::string& file_name, std::vector<FramePose>* frames,
                     ParseError* error, ReadStats* stats = nullptr);

/// The same with the scenario's shape known (what readScenarioDir uses): robot r must be below
/// pose_counts.size() / robot_count, and POSE r i needs i < pose_counts[r].
bool parseTruthFile(const std::string& text, const std::string& file_name, const std::vector<int>& pose_counts,
                    ScenarioTruth* truth, ParseError* error, ReadStats* stats = nullptr);
bool parseFramesFile(const std::string& text, const std::string& file_name, int robot_count,
                     std::vector<FramePose>* frames, ParseError* error, ReadStats* stats = nullptr);

/// The exact text writeScenarioDir writes for one robot / truth.txt / frames_init.txt.
std::string formatRobotFile(const RobotData& robot);
std::string formatTruthFile(const ScenarioTruth& truth);
std::string formatFramesFile(const std::vector<FramePose>& frames);

}  // namespace ddfsam::sim
