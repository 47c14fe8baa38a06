// Scenario directories (sim_host/include/ddfsam_sim/scenario_io.hpp): write/read round trip,
// determinism of the generator's files, files in GTSAM's style, and malformed input.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "ddfsam_sim/scenario.hpp"
#include "ddfsam_sim/scenario_io.hpp"

#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif

namespace fs = std::filesystem;
using namespace ddfsam::sim;

namespace {

/// A fresh directory under the system temp dir, removed with everything in it at scope exit.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    long pid = 0;
#if defined(__unix__) || defined(__APPLE__)
    pid = static_cast<long>(::getpid());
#endif
    const auto ticks = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() /
            ("ddfsam_scenario_io_" + std::to_string(pid) + "_" + std::to_string(ticks) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  std::string str(const std::string& sub = "") const { return sub.empty() ? path_.string() : (path_ / sub).string(); }

 private:
  fs::path path_;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void spit(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

bool same(double a, double b) {
  std::uint64_t x, y;
  std::memcpy(&x, &a, sizeof x);
  std::memcpy(&y, &b, sizeof y);
  return x == y;
}
bool same(const PoseXYT& a, const PoseXYT& b) { return same(a.x, b.x) && same(a.y, b.y) && same(a.theta, b.theta); }

void requireSame(const Scenario& a, const Scenario& b) {
  REQUIRE(a.robots.size() == b.robots.size());
  for (std::size_t r = 0; r < a.robots.size(); ++r) {
    INFO("robot " << r);
    const RobotData& x = a.robots[r];
    const RobotData& y = b.robots[r];
    CHECK(x.id == y.id);
    REQUIRE(x.initial.size() == y.initial.size());
    for (std::size_t i = 0; i < x.initial.size(); ++i) CHECK(same(x.initial[i], y.initial[i]));
    REQUIRE(x.odometry.size() == y.odometry.size());
    for (std::size_t k = 0; k < x.odometry.size(); ++k) {
      const Odometry& o = x.odometry[k];
      const Odometry& p = y.odometry[k];
      CHECK(o.from == p.from);
      CHECK(o.to == p.to);
      CHECK(same(o.delta, p.delta));
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) CHECK(same(o.info[i][j], p.info[i][j]));
    }
    REQUIRE(x.measurements.size() == y.measurements.size());
    for (std::size_t k = 0; k < x.measurements.size(); ++k) {
      const BearingRangeMeasurement& m = x.measurements[k];
      const BearingRangeMeasurement& n = y.measurements[k];
      CHECK(m.pose == n.pose);
      CHECK(m.landmark == n.landmark);
      CHECK(same(m.bearing, n.bearing));
      CHECK(same(m.range, n.range));
      CHECK(same(m.sigma_bearing, n.sigma_bearing));
      CHECK(same(m.sigma_range, n.sigma_range));
    }
  }
  REQUIRE(a.truth.frames.size() == b.truth.frames.size());
  for (std::size_t k = 0; k < a.truth.frames.size(); ++k) {
    CHECK(a.truth.frames[k].robot == b.truth.frames[k].robot);
    CHECK(same(a.truth.frames[k].pose, b.truth.frames[k].pose));
  }
  REQUIRE(a.truth.poses.size() == b.truth.poses.size());
  for (std::size_t r = 0; r < a.truth.poses.size(); ++r) {
    REQUIRE(a.truth.poses[r].size() == b.truth.poses[r].size());
    for (std::size_t i = 0; i < a.truth.poses[r].size(); ++i) CHECK(same(a.truth.poses[r][i], b.truth.poses[r][i]));
  }
  REQUIRE(a.truth.landmarks.size() == b.truth.landmarks.size());
  for (std::size_t k = 0; k < a.truth.landmarks.size(); ++k) {
    CHECK(a.truth.landmarks[k].id == b.truth.landmarks[k].id);
    CHECK(same(a.truth.landmarks[k].x, b.truth.landmarks[k].x));
    CHECK(same(a.truth.landmarks[k].y, b.truth.landmarks[k].y));
  }
  REQUIRE(a.frames_init.size() == b.frames_init.size());
  for (std::size_t k = 0; k < a.frames_init.size(); ++k) {
    CHECK(a.frames_init[k].robot == b.frames_init[k].robot);
    CHECK(same(a.frames_init[k].pose, b.frames_init[k].pose));
  }
}

TeamScenarioParams smallTeam(std::uint64_t seed) {
  TeamScenarioParams p;
  p.robots = 3;
  p.poses = 30;
  p.landmarks = 40;
  p.seed = seed;
  return p;
}

const char* const kFiles[] = {"robot_0.g2o", "robot_1.g2o", "robot_2.g2o", "truth.txt", "frames_init.txt"};

}  // namespace

TEST_CASE("scenario directory: write/read round trip is exact", "[sim][io]") {
  const Scenario written = generateTeamScenario(smallTeam(7));
  REQUIRE(written.robots.size() == 3);
  std::size_t measurements = 0;
  for (const RobotData& r : written.robots) measurements += r.measurements.size();
  REQUIRE(measurements > 0);  // otherwise BR lines would go untested

  TempDir tmp;
  const std::string dir = tmp.str("nested/scenario");  // the writer creates missing directories
  std::string error;
  REQUIRE(writeScenarioDir(written, dir, &error));
  CHECK(error.empty());
  for (const char* f : kFiles) CHECK(fs::is_regular_file(fs::path(dir) / f));

  Scenario read;
  ParseError perr;
  ReadStats stats;
  stats.unknown_tags_skipped = 99;  // set, not added to, by the read
  const bool ok = readScenarioDir(dir, &read, &perr, &stats);
  INFO(perr.str());
  REQUIRE(ok);
  CHECK(stats.unknown_tags_skipped == 0);
  CHECK(stats.comment_or_blank_lines == 0);
  requireSame(written, read);

  // Written items: vertices in order, then edges, then BR lines.
  const std::string robot0 = slurp(fs::path(dir) / "robot_0.g2o");
  CHECK(robot0.rfind("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 ", 0) == 0);
  CHECK(robot0.find("VERTEX_SE2") < robot0.find("EDGE_SE2"));
  CHECK(robot0.rfind("VERTEX_SE2") < robot0.find("EDGE_SE2"));
  CHECK(robot0.rfind("EDGE_SE2") < robot0.find("BR "));

  SECTION("a second write of a smaller scenario leaves no stale files") {
    Scenario smaller = written;
    smaller.robots.pop_back();
    smaller.truth = ScenarioTruth{};
    smaller.frames_init.clear();
    REQUIRE(writeScenarioDir(smaller, dir, &error));
    CHECK_FALSE(fs::exists(fs::path(dir) / "robot_2.g2o"));
    CHECK_FALSE(fs::exists(fs::path(dir) / "truth.txt"));
    CHECK_FALSE(fs::exists(fs::path(dir) / "frames_init.txt"));
    Scenario back;
    REQUIRE(readScenarioDir(dir, &back, &perr));
    requireSame(smaller, back);
  }
  SECTION("a scenario that would not read back is refused, and nothing is written") {
    Scenario bad = written;
    bad.robots[1].measurements[0].range = std::nan("");
    const std::string other = tmp.str("other");
    CHECK_FALSE(writeScenarioDir(bad, other, &error));
    CHECK(error.find("NaN or infinite value") != std::string::npos);
    CHECK_FALSE(fs::exists(other));
    CHECK_FALSE(writeScenarioDir(Scenario{}, other, &error));
    CHECK(error.find("no robots") != std::string::npos);
  }
}

TEST_CASE("scenario directory: the generator's files are deterministic", "[sim][io]") {
  TempDir tmp;
  std::string error;
  REQUIRE(writeScenarioDir(generateTeamScenario(smallTeam(3)), tmp.str("a"), &error));
  REQUIRE(writeScenarioDir(generateTeamScenario(smallTeam(3)), tmp.str("b"), &error));
  REQUIRE(writeScenarioDir(generateTeamScenario(smallTeam(4)), tmp.str("c"), &error));
  bool any_difference = false;
  for (const char* f : kFiles) {
    INFO(f);
    const std::string a = slurp(tmp.path() / "a" / f);
    REQUIRE(!a.empty());
    CHECK(a == slurp(tmp.path() / "b" / f));
    if (a != slurp(tmp.path() / "c" / f)) any_difference = true;
  }
  CHECK(any_difference);
}

TEST_CASE("scenario files: GTSAM-style text with comments, blanks, CRLF and unknown tags", "[sim][io]") {
  // What gtsam::writeG2o prints (default stream precision, VERTEX_XY for landmark estimates),
  // annotated by hand, out of order, with a CRLF line and BR lines of load2D.
  const std::string text =
      "# written by gtsam::writeG2o, then edited\n"
      "\n"
      "VERTEX_SE2 0 0 0 0\n"
      "VERTEX_SE2 2 1.99999 1.00001 3.14159   # trailing comment\n"
      "VERTEX_XY 5 1 2\n"
      "\tBR  2  5  -0.5  1.2  0.02 0.1\r\n"
      "VERTEX_SE2 1 0.999999 -0.0012 1.5708\n"
      "EDGE_SE2 1 2 1 0 1.5708 100 0 0 100 0 10000\n"
      "   \t  \n"
      "EDGE_SE2 0 1 1 0 1.5708 100 1 2 100 3 10000\n"
      "BR 0 7 0.25 3.5 0.02 0.1\n"
      "BR 2 6 1e-3 +4 2E-2 0.1";  // no final newline
  RobotData robot;
  robot.id = 42;
  ParseError error;
  ReadStats stats;
  const bool ok = parseRobotFile(text, "gtsam.g2o", &robot, &error, &stats);
  INFO(error.str());
  REQUIRE(ok);
  CHECK(robot.id == 42);
  CHECK(stats.unknown_tags_skipped == 1);
  CHECK(stats.comment_or_blank_lines == 3);
  REQUIRE(robot.initial.size() == 3);
  CHECK(robot.initial[1].x == 0.999999);
  CHECK(robot.initial[1].y == -0.0012);
  CHECK(robot.initial[2].theta == 3.14159);
  REQUIRE(robot.odometry.size() == 2);  // file order
  CHECK(robot.odometry[0].from == 1);
  CHECK(robot.odometry[0].to == 2);
  CHECK(robot.odometry[1].from == 0);
  const Odometry& o = robot.odometry[1];
  CHECK(o.delta.theta == 1.5708);
  CHECK(o.info[0][0] == 100);
  CHECK(o.info[0][1] == 1);
  CHECK(o.info[1][0] == 1);
  CHECK(o.info[0][2] == 2);
  CHECK(o.info[2][0] == 2);
  CHECK(o.info[1][2] == 3);
  CHECK(o.info[2][1] == 3);
  CHECK(o.info[2][2] == 10000);
  // Sorted by pose, stable: pose 0, then the two of pose 2 in file order.
  REQUIRE(robot.measurements.size() == 3);
  CHECK(robot.measurements[0].pose == 0);
  CHECK(robot.measurements[0].landmark == 7);
  CHECK(robot.measurements[1].pose == 2);
  CHECK(robot.measurements[1].landmark == 5);
  CHECK(robot.measurements[1].bearing == -0.5);
  CHECK(robot.measurements[1].sigma_range == 0.1);
  CHECK(robot.measurements[2].landmark == 6);
  CHECK(robot.measurements[2].range == 4);
  CHECK(robot.measurements[2].sigma_bearing == 0.02);
}

TEST_CASE("scenario files: no VERTEX_SE2 lines means dead reckoning along i -> i+1", "[sim][io]") {
  const std::string edges =
      "EDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n"
      "EDGE_SE2 0 1 2 0 1.5707963267948966 1 0 0 1 0 1\n"
      "EDGE_SE2 0 2 0 0 0 1 0 0 1 0 1\n";  // a loop closure, not used for dead reckoning
  RobotData robot;
  ParseError error;
  REQUIRE(parseRobotFile(edges + "BR 2 3 0 1 0.1 0.1\n", "dr.g2o", &robot, &error));
  REQUIRE(robot.initial.size() == 3);
  CHECK(robot.initial[0].x == 0);
  CHECK(robot.initial[1].x == 2);
  CHECK(robot.initial[1].theta == Approx(1.5707963267948966));
  CHECK(robot.initial[2].x == Approx(2));
  CHECK(robot.initial[2].y == Approx(1));
  CHECK(robot.odometry.size() == 3);

  SECTION("a gap in the chain is an error at the first line referring beyond it") {
    CHECK_FALSE(parseRobotFile("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nBR 0 1 0 1 0.1 0.1\nEDGE_SE2 2 3 1 0 0 1 0 0 1 0 1\n",
                               "gap.g2o", &robot, &error));
    CHECK(error.str().rfind("gap.g2o:3: ", 0) == 0);
    CHECK(error.reason.find("EDGE_SE2 from unknown pose 2") != std::string::npos);
    CHECK(error.reason.find("dead reckoning") != std::string::npos);
  }
  SECTION("a file without poses at all is an error") {
    CHECK_FALSE(parseRobotFile("# nothing\nBR 0 1 0 1 0.1 0.1\n", "empty.g2o", &robot, &error));
    CHECK(error.line == 0);
    CHECK(error.reason.find("no VERTEX_SE2 or EDGE_SE2") != std::string::npos);
    CHECK_FALSE(parseRobotFile("", "empty.g2o", &robot, &error));
  }
  SECTION("references are checked after the whole file is read") {
    REQUIRE(parseRobotFile("BR 1 4 0 1 0.1 0.1\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 0 0 0 0\n",
                           "late.g2o", &robot, &error));
    CHECK(robot.initial.size() == 2);
    CHECK(robot.initial[1].x == 1);  // the vertex, not dead reckoning
  }
}

namespace {

struct BadCase {
  const char* line;    ///< the bad line
  int line_number;     ///< where the error must point (0: not tied to a line)
  const char* reason;  ///< a substring of the reason
};

}  // namespace

TEST_CASE("scenario files: malformed robot file lines are rejected with file:line and a reason", "[sim][io]") {
  // Three good lines first (pose 0 and 1 exist); the bad line is line 4, then one more good line.
  const std::string head = "VERTEX_SE2 0 0 0 0\n# a comment\nVERTEX_SE2 1 1 0 0\n";
  const std::string tail = "\nBR 0 3 0.1 2 0.02 0.1\n";
  const BadCase cases[] = {
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1", 4, "EDGE_SE2 needs 11 numbers, got 9"},
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1 5", 4, "EDGE_SE2 needs 11 numbers, got 12"},
      {"VERTEX_SE2 2 1 2", 4, "VERTEX_SE2 needs 4 numbers, got 3"},
      {"VERTEX_SE2", 4, "VERTEX_SE2 needs 4 numbers, got 0"},
      {"BR 0 1 0.5 2 0.1", 4, "BR needs 6 numbers, got 5"},
      {"VERTEX_SE2 2 abc 0 0", 4, "not a number: 'abc'"},
      {"VERTEX_SE2 2 1.5abc 0 0", 4, "not a number: '1.5abc'"},
      {"VERTEX_SE2 2 0 0 0x\r", 4, "not a number: '0x'"},
      {"VERTEX_SE2 2 1,5 0 0", 4, "not a number: '1,5'"},
      {"VERTEX_SE2 2 nan 0 0", 4, "NaN or infinite value"},
      {"VERTEX_SE2 2 0 -inf 0", 4, "NaN or infinite value"},
      {"VERTEX_SE2 2 0 0 1e999", 4, "NaN or infinite value"},
      {"EDGE_SE2 0 1 1 0 NaN 1 0 0 1 0 1", 4, "NaN or infinite value"},
      {"BR 0 1 0.5 2 -0.1 0.1", 4, "non-positive sigma"},
      {"BR 0 1 0.5 2 0.1 0", 4, "non-positive sigma"},
      {"BR 0 1 0.5 nan 0.1 0.1", 4, "NaN or infinite value"},
      {"BR 17 1 0.5 2 0.1 0.1", 4, "BR from unknown pose 17"},
      {"EDGE_SE2 0 5 1 0 0 1 0 0 1 0 1", 4, "EDGE_SE2 to unknown pose 5"},
      {"EDGE_SE2 5 0 1 0 0 1 0 0 1 0 1", 4, "EDGE_SE2 from unknown pose 5"},
      {"EDGE_SE2 1 1 1 0 0 1 0 0 1 0 1", 4, "EDGE_SE2 from pose 1 to itself"},
      {"VERTEX_SE2 1 3 3 3", 4, "duplicate VERTEX_SE2 1 (first at line 3)"},
      {"VERTEX_SE2 7 0 0 0", 4, "VERTEX_SE2 2 is missing"},
      {"VERTEX_SE2 1e30 0 0 0", 4, "pose id 1e30 out of range 0..9999999"},
      {"VERTEX_SE2 99999999999 0 0 0", 4, "pose id 99999999999 out of range"},
      {"VERTEX_SE2 10000000 0 0 0", 4, "pose id 10000000 out of range"},
      {"VERTEX_SE2 123456789012345678901234567890 0 0 0", 4, "out of range"},
      {"BR 99999999999 1 0.5 2 0.1 0.1", 4, "pose id 99999999999 out of range"},
      {"EDGE_SE2 0 1e30 1 0 0 1 0 0 1 0 1", 4, "pose id 1e30 out of range"},
      {"VERTEX_SE2 -1 0 0 0", 4, "pose id -1 out of range"},
      {"VERTEX_SE2 2.5 0 0 0", 4, "pose id '2.5' is not a decimal integer"},
      {"VERTEX_SE2 two 0 0 0", 4, "pose id: not a number: 'two'"},
      {"VERTEX_SE2 0x1 0 0 0", 4, "pose id '0x1' is not a decimal integer"},
      {"VERTEX_SE2 2 0 0 0 # ok\nVERTEX_XY 3 1 2\nEDGE_SE2 0 2 1 0 0 1 0 0 1 0 1\nBR 3 1 0.5 2 0.1 0.1", 7,
       "BR from unknown pose 3"},
      {"BR 0 70000 0.5 2 0.1 0.1", 4, "landmark id 70000 out of range 0..65535"},
      {"BR 0 -3 0.5 2 0.1 0.1", 4, "landmark id -3 out of range"},
      {"EDGE_SE2 0 1 1 0 0 1 2 0 1 0 1", 4, "information matrix not positive definite"},
      {"EDGE_SE2 0 1 1 0 0 0 0 0 0 0 0", 4, "information matrix not positive definite"},
      {"EDGE_SE2 0 1 1 0 0 -1 0 0 1 0 1", 4, "information matrix not positive definite"},
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1 0 -1e-9", 4, "information matrix not positive definite"},
      {"EDGE_SE2 0 1 1 0 0 1e300 1e300 0 1e300 0 1", 4, "information matrix not positive definite"},
  };
  for (const BadCase& c : cases) {
    INFO("bad line: " << c.line);
    RobotData robot;
    robot.initial.resize(5);  // untouched on failure
    ParseError error;
    REQUIRE_FALSE(parseRobotFile(head + c.line + tail, "r.g2o", &robot, &error));
    CHECK(error.file == "r.g2o");
    CHECK(error.line == c.line_number);
    CHECK_THAT(error.reason, Catch::Contains(c.reason));
    CHECK_THAT(error.str(), Catch::StartsWith("r.g2o:" + std::to_string(c.line_number) + ": "));
    CHECK(robot.initial.size() == 5);
  }
  // And the same file with the bad line dropped is fine.
  RobotData robot;
  ParseError error;
  CHECK(parseRobotFile(head + tail, "r.g2o", &robot, &error));
}

TEST_CASE("scenario files: malformed truth.txt / frames_init.txt lines", "[sim][io]") {
  const std::vector<int> pose_counts = {3, 2};
  const std::string head = "FRAME 0 0 0 0\nFRAME 1 1 2 0.5\n";
  const BadCase cases[] = {
      {"FRAME 0 1 2", 3, "FRAME needs 4 numbers, got 3"},
      {"FRAME 1 0 0 0", 3, "duplicate FRAME 1"},
      {"FRAME 2 0 0 0", 3, "FRAME for unknown robot 2 (robots 0..1)"},
      {"FRAME x 0 0 0", 3, "robot id: not a number: 'x'"},
      {"POSE 5 0 0 0 0", 3, "POSE for unknown robot 5"},
      {"POSE 70000 0 0 0 0", 3, "robot id 70000 out of range 0..65535"},
      {"POSE 1 2 0 0 0", 3, "POSE for unknown pose 2 of robot 1"},
      {"POSE 1 99999999999 0 0 0", 3, "pose id 99999999999 out of range"},
      {"POSE 1 0 0 0", 3, "POSE needs 5 numbers, got 4"},
      {"POSE 1 0 0 0 inf", 3, "NaN or infinite value"},
      {"LANDMARK 70000 1 2", 3, "landmark id 70000 out of range 0..65535"},
      {"LANDMARK 4 1 2\nLANDMARK 4 2 2", 4, "duplicate LANDMARK 4 (first at line 3)"},
      {"LANDMARK 4 1 2abc", 3, "not a number: '2abc'"},
      {"POSE 0 0 0 0 0\nPOSE 0 1 0 0 0\nPOSE 0 1 0 0 0", 5, "duplicate POSE 0 1"},
      {"POSE 0 0 0 0 0\nPOSE 0 1 0 0 0", 0, "no POSE 0 2"},
  };
  for (const BadCase& c : cases) {
    INFO("bad line: " << c.line);
    ScenarioTruth truth;
    ParseError error;
    REQUIRE_FALSE(parseTruthFile(head + c.line + "\n", "truth.txt", pose_counts, &truth, &error));
    CHECK(error.line == c.line_number);
    CHECK_THAT(error.reason, Catch::Contains(c.reason));
    CHECK(truth.empty());
  }

  SECTION("a good truth file, out of order") {
    ScenarioTruth truth;
    ParseError error;
    ReadStats stats;
    const std::string text =
        "LANDMARK 9 1 2\r\nPOSE 1 1 5 6 0\nFRAME 1 3 4 0.1\nPOSE 1 0 3 4 0.1\nLANDMARK 2 -1 -2 # two\nVERTEX_XY 1 2 3\n";
    REQUIRE(parseTruthFile(text, "truth.txt", pose_counts, &truth, &error, &stats));
    CHECK(stats.unknown_tags_skipped == 1);
    REQUIRE(truth.frames.size() == 1);
    CHECK(truth.frames[0].robot == 1);
    REQUIRE(truth.poses.size() == 2);
    CHECK(truth.poses[0].empty());  // no POSE lines for robot 0
    REQUIRE(truth.poses[1].size() == 2);
    CHECK(truth.poses[1][1].x == 5);
    REQUIRE(truth.landmarks.size() == 2);
    CHECK(truth.landmarks[0].id == 2);  // sorted by id
    CHECK(truth.landmarks[1].id == 9);
    // Without the shape, POSE indices must still be gapless.
    REQUIRE(parseTruthFile(text, "truth.txt", &truth, &error));
    CHECK(truth.poses.size() == 2);
    CHECK_FALSE(parseTruthFile("POSE 0 0 0 0 0\nPOSE 0 5 0 0 0\n", "truth.txt", &truth, &error));
    CHECK_THAT(error.reason, Catch::Contains("no POSE 0 1"));
  }
  SECTION("frames_init.txt") {
    std::vector<FramePose> frames;
    ParseError error;
    REQUIRE(parseFramesFile("FRAME 2 1 1 0\nFRAME 0 0 0 0\nPOSE 0 0 0 0 0\n", "frames_init.txt", 3, &frames, &error));
    REQUIRE(frames.size() == 2);
    CHECK(frames[0].robot == 0);
    CHECK(frames[1].robot == 2);
    CHECK_FALSE(parseFramesFile("FRAME 0 0 0 0\nFRAME 3 1 1 0\n", "frames_init.txt", 3, &frames, &error));
    CHECK(error.str() == "frames_init.txt:2: FRAME for unknown robot 3 (robots 0..2)");
    CHECK(frames.size() == 2);
    CHECK(parseFramesFile("FRAME 3 1 1 0\n", "frames_init.txt", &frames, &error));
  }
}

TEST_CASE("scenario directory: robot files must be robot_0.g2o, robot_1.g2o, ...", "[sim][io]") {
  TempDir tmp;
  Scenario out;
  ParseError error;
  const std::string robot = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n";

  CHECK_FALSE(readScenarioDir(tmp.str("does_not_exist"), &out, &error));
  CHECK_THAT(error.reason, Catch::Contains("does_not_exist"));

  CHECK_FALSE(readScenarioDir(tmp.str(), &out, &error));
  CHECK_THAT(error.reason, Catch::Contains("no robot_0.g2o"));
  CHECK_THAT(error.reason, Catch::Contains(tmp.str()));

  spit(tmp.path() / "robot_1.g2o", robot);
  CHECK_FALSE(readScenarioDir(tmp.str(), &out, &error));
  CHECK_THAT(error.reason, Catch::Contains("no robot_0.g2o"));

  spit(tmp.path() / "robot_0.g2o", robot);
  spit(tmp.path() / "robot_3.g2o", robot);
  CHECK_FALSE(readScenarioDir(tmp.str(), &out, &error));
  CHECK_THAT(error.reason, Catch::Contains("robot_2.g2o is missing"));

  fs::remove(tmp.path() / "robot_3.g2o");
  ReadStats stats;
  spit(tmp.path() / "notes.txt", "not a robot file");
  REQUIRE(readScenarioDir(tmp.str(), &out, &error, &stats));
  REQUIRE(out.robots.size() == 2);
  CHECK(out.robots[1].id == 1);
  CHECK(out.truth.empty());
  CHECK(out.frames_init.empty());

  // Errors in a robot file name the file and the line.
  spit(tmp.path() / "robot_1.g2o", robot + "BR 0 1 2 3 0 0\n");
  CHECK_FALSE(readScenarioDir(tmp.str(), &out, &error));
  CHECK(error.file == (tmp.path() / "robot_1.g2o").string());
  CHECK(error.line == 4);
  CHECK_THAT(error.reason, Catch::Contains("non-positive sigma"));
  spit(tmp.path() / "robot_1.g2o", robot);

  // truth.txt is checked against the robots' pose counts.
  spit(tmp.path() / "truth.txt", "# truth\nPOSE 1 0 0 0 0\nPOSE 1 1 0 0 0\nPOSE 2 0 0 0 0\n");
  CHECK_FALSE(readScenarioDir(tmp.str(), &out, &error));
  CHECK(error.line == 4);
  CHECK_THAT(error.reason, Catch::Contains("POSE for unknown robot 2"));
  spit(tmp.path() / "truth.txt", "# truth\nPOSE 1 0 0 0 0\nPOSE 1 1 7 0 0\nLANDMARK 3 1 1\n");
  spit(tmp.path() / "frames_init.txt", "FRAME 1 2 0 0 # guess\n");
  REQUIRE(readScenarioDir(tmp.str(), &out, &error, &stats));
  CHECK(stats.comment_or_blank_lines == 1);
  REQUIRE(out.truth.poses.size() == 2);
  CHECK(out.truth.poses[1][1].x == 7);
  REQUIRE(out.frames_init.size() == 1);
  CHECK(out.frames_init[0].pose.x == 2);

  spit(tmp.path() / "robot_01.g2o", robot);
  CHECK_FALSE(readScenarioDir(tmp.str(), &out, &error));
  CHECK_THAT(error.reason, Catch::Contains("robot_01.g2o"));
}
