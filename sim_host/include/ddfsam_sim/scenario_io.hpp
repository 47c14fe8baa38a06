// Scenario directories: per robot r, robot_<r>.g2o (VERTEX_SE2, EDGE_SE2, BR lines, in the
// conventions of g2o and GTSAM's load2D), truth.txt and frames_init.txt (optional). The reader
// accepts files written by other tools: any line order, '#' comments, blank lines, extra spaces;
// unknown tags are skipped and counted. A malformed line is rejected with file:line and the
// reason. No input crashes it.
#pragma once

#include <string>

#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct ParseError {
  std::string file;
  int line = 0;          ///< 1-based; 0 when the problem is not tied to a line
  std::string reason;
  /// "file:line: reason"
  std::string str() const;
};

struct ReadStats {
  int unknown_tags_skipped = 0;
  int comment_or_blank_lines = 0;
};

/// Writes `scenario` under `dir` (created if missing). False with `*error` on an I/O failure.
bool writeScenarioDir(const Scenario& scenario, const std::string& dir, std::string* error);

/// Reads a scenario directory: every robot_<r>.g2o in it (r = 0, 1, ... consecutive), and
/// truth.txt / frames_init.txt when present.
bool readScenarioDir(const std::string& dir, Scenario* out, ParseError* error, ReadStats* stats = nullptr);

/// Parses the text of one robot file (what readScenarioDir does per file; the fuzz target's entry).
bool parseRobotFile(const std::string& text, const std::string& file_name, RobotData* out, ParseError* error,
                    ReadStats* stats = nullptr);

/// Parses truth.txt / frames_init.txt text into `truth` / `frames`.
bool parseTruthFile(const std::string& text, const std::string& file_name, ScenarioTruth* truth, ParseError* error,
                    ReadStats* stats = nullptr);
bool parseFramesFile(const std::string& text, const std::string& file_name, std::vector<FramePose>* frames,
                     ParseError* error, ReadStats* stats = nullptr);

}  // namespace ddfsam::sim
