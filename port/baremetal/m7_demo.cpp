// ddfsam_m7_demo: a team of Robots on one Cortex-M7 (configuration (b): 4 robots, K = 4 slots,
// 32 landmarks in one shared area, each robot a 100-pose sliding window over a longer mission),
// entirely in static memory (no heap: the image links without malloc; no exceptions). Each robot
// gets exactly Robot::requiredBytes(config) bytes carved from one static pool; robot 0 is placed
// in two regions instead (persistent state from the pool, its scratch in a region of its own).
// The scenario is generated in the app: each robot drives three loops of a circle past the
// landmarks, with deterministic pseudo-noise on odometry and bearing-range measurements. Each
// robot feeds its data pose by pose, shares its condensed graph every kShareEvery poses, and runs
// a RobotLoop (port/) whose "radio" is an in-memory broadcast loop between the robots; the loops
// refresh the neighbourhood maps. Before the mission it checks the scenario against the
// capacities (distinct landmarks, measurements in any window and per pose) and prints them; at
// the end it prints (semihosting) each robot's map, its landmark error against the in-app truth,
// its buffer (persistent and scratch parts) and the scratch's live peak, the stack high-water
// mark and the clock, and exits 0 only if every map fused all K graphs, every share succeeded
// and the error is within bounds.
//
// Arguments (semihosting command line): [--robots 2|3|4] [--quiet]
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>

#include "baremetal_port.h"
#include "ddfsam/port/robot_loop.hpp"
#include "ddfsam/robot.hpp"

namespace {

using namespace ddfsam;

// --- the scenario ------------------------------------------------------------------------------
constexpr int kMaxRobots = 4;
constexpr int kPoses = 180;           // per robot: three loops, so the 100-pose window slides 80 times
constexpr int kLoopPoses = 60;        // poses per loop of the circle
constexpr int kLandmarks = 32;        // a jittered 6 x 6 grid without its corners, ids 0..31
constexpr double kSpacing = 5.0;      // grid spacing, metres
constexpr double kRadius = 8.0;       // circle radius, metres
constexpr double kRing = 3.0;         // circle centres on a ring of this radius
constexpr double kMaxRange = 7.0;
constexpr double kSigmaOdoXy = 0.02, kSigmaOdoTheta = 0.005;
constexpr double kSigmaBearing = 0.01, kSigmaRange = 0.05;
constexpr double kTwoPi = 6.283185307179586;
// --- the capacities (configuration (b)) ----------------------------------------------------------
constexpr std::uint32_t kWindowPoses = 100;         // Config::max_poses, sliding window
constexpr std::uint32_t kMaxMeasurements = 800;     // in the window (the marginalized ones leave it)
constexpr std::uint32_t kMaxMeasurementsPerPose = 12;
// --- the run -----------------------------------------------------------------------------------
constexpr int kShareEvery = 10;        // poses between shares (and at the last pose)
constexpr int kTicksPerPose = 10;      // RobotLoop steps per pose (1 s of protocol time per pose)
constexpr int kDrainTicks = 400;       // at most 40 s more after the mission
constexpr std::uint32_t kMtu = 128;    // bytes per datagram
constexpr int kInboxSlots = 64;        // datagrams queued per robot on the in-memory radio
// Static memory. requiredBytes() runs the layout code on a counting arena at run time (it is not
// constexpr), so no static array can be declared of exactly its size: the pool and robot 0's
// scratch region are compile-time constants with margin, and main() checks at run time that the
// buffers fit and prints by how much. Sized for the largest team (4 robots; fewer take less): on
// the M7 the buffers take 157,127 + 3 x 425,845 = 1,434,662 B in float and 240,595 + 3 x 752,381
// = 2,497,738 B in double, robot 0's scratch 268,718 / 511,786 B; the constants leave 14-16 %
// more, for a library whose layout grows.
constexpr std::size_t kKiB = 1024;
constexpr std::size_t kPoolBytes = (sizeof(Scalar) == 4 ? 1600 : 2800) * kKiB;
// Robot 0's scratch (the placement init). On a real part this is the region to put in DTCM
// (tightly coupled, no wait states); this configuration's scratch is larger than the usual 64-128
// KB of DTCM (16 landmarks in a 50-pose window would need about 100 KB in float).
constexpr std::size_t kScratchRegionBytes = (sizeof(Scalar) == 4 ? 300 : 580) * kKiB;
// Pass/fail bounds on the landmark error against the truth, metres.
constexpr double kMaxMeanError = 0.15;
constexpr double kMaxError = 0.50;

// --- text output without stdio (newlib's printf of floats would pull in malloc) ----------------
class Line {
 public:
  Line& s(const char* text) {
    while (*text != '\0' && n_ < kCap) buf_[n_++] = *text++;
    return *this;
  }
  Line& u(std::uint64_t v) {
    char digits[24];
    int k = 0;
    do {
      digits[k++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    while (k > 0 && n_ < kCap) buf_[n_++] = digits[--k];
    return *this;
  }
  Line& i(std::int64_t v) {
    if (v < 0) {
      s("-");
      return u(static_cast<std::uint64_t>(-v));
    }
    return u(static_cast<std::uint64_t>(v));
  }
  Line& f(double v, int decimals) {
    if (!(v == v)) return s("nan");
    if (v < 0) {
      s("-");
      v = -v;
    }
    if (v > 1e15) return s("inf");
    std::uint64_t scale = 1;
    for (int d = 0; d < decimals; ++d) scale *= 10;
    const std::uint64_t fixed = static_cast<std::uint64_t>(v * double(scale) + 0.5);
    u(fixed / scale);
    if (decimals > 0) {
      s(".");
      std::uint64_t frac = fixed % scale;
      for (std::uint64_t p = scale / 10; p > 0; p /= 10) {
        const char c[2] = {static_cast<char>('0' + (frac / p) % 10), '\0'};
        s(c);
      }
    }
    return *this;
  }
  // Scientific notation with 2 decimals (for tiny violations).
  Line& e(double v) {
    if (v == 0) return s("0");
    if (!(v == v)) return s("nan");
    if (v < 0) {
      s("-");
      v = -v;
    }
    int exponent = 0;
    while (v >= 10) v /= 10, ++exponent;
    while (v < 1) v *= 10, --exponent;
    f(v, 2).s("e");
    return i(exponent);
  }
  void print() {
    buf_[n_ < kCap ? n_ : kCap] = '\0';
    ddfsam_bm_write0(buf_);
    ddfsam_bm_write0("\n");
    n_ = 0;
  }

 private:
  static constexpr int kCap = 320;
  char buf_[kCap + 1];
  int n_ = 0;
};

// --- deterministic pseudo-noise -----------------------------------------------------------------
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return state * 2685821657736338717ull;
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  // Irwin-Hall: a sum of 12 uniforms, mean 0, variance 1 (no log, no sqrt).
  double gauss() {
    double sum = 0;
    for (int k = 0; k < 12; ++k) sum += uniform();
    return sum - 6.0;
  }
};

double wrap(double a) {
  while (a >= kTwoPi / 2) a -= kTwoPi;
  while (a < -kTwoPi / 2) a += kTwoPi;
  return a;
}

struct TruePose {
  double x, y, theta;
};
struct TruePoint {
  double x, y;
};

TruePoint g_landmarks[kLandmarks];

void makeLandmarks() {
  Rng rng{0x5eed1a2dull};
  int k = 0;
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 6; ++col) {
      if ((row == 0 || row == 5) && (col == 0 || col == 5)) continue;
      const double x = -12.5 + kSpacing * col + 0.6 * (2 * rng.uniform() - 1);
      const double y = -12.5 + kSpacing * row + 0.6 * (2 * rng.uniform() - 1);
      g_landmarks[k++] = TruePoint{x, y};
    }
  }
}

TruePose truePose(int robot, int team, int k) {
  const double a = kTwoPi * robot / team;
  const double phase = a + kTwoPi / 2 + kTwoPi * k / kLoopPoses;
  return TruePose{kRing * std::cos(a) + kRadius * std::cos(phase), kRing * std::sin(a) + kRadius * std::sin(phase),
                  wrap(phase + kTwoPi / 4)};
}

// p seen from pose q (q^-1 p), for poses and points.
TruePose between(const TruePose& q, const TruePose& p) {
  const double c = std::cos(q.theta), s = std::sin(q.theta);
  const double dx = p.x - q.x, dy = p.y - q.y;
  return TruePose{c * dx + s * dy, -s * dx + c * dy, wrap(p.theta - q.theta)};
}
TruePoint seenFrom(const TruePose& q, const TruePoint& p) {
  const double c = std::cos(q.theta), s = std::sin(q.theta);
  const double dx = p.x - q.x, dy = p.y - q.y;
  return TruePoint{c * dx + s * dy, -s * dx + c * dy};
}

bool inRange(const TruePose& pose, int landmark) {
  const TruePoint p = seenFrom(pose, g_landmarks[landmark]);
  return p.x * p.x + p.y * p.y <= kMaxRange * kMaxRange;
}

// What robot r's mission asks of the capacities, from the same geometry feed() uses.
struct MissionLoad {
  std::uint32_t distinct = 0;          // landmarks of the whole mission (never marginalized)
  std::uint32_t window_distinct = 0;   // most distinct landmarks in any kWindowPoses poses
  std::uint32_t window_measurements = 0;  // most measurements in any kWindowPoses poses
  std::uint32_t per_pose = 0;          // most measurements of one pose
  std::uint32_t total = 0;             // measurements of the mission
  std::uint32_t seen_mask = 0;         // bit l: landmark l seen
};

MissionLoad missionLoad(int r, int team) {
  MissionLoad load;
  std::uint32_t masks[kPoses];
  std::uint16_t counts[kPoses];
  for (int k = 0; k < kPoses; ++k) {
    masks[k] = 0;
    counts[k] = 0;
    const TruePose pose = truePose(r, team, k);
    for (int l = 0; l < kLandmarks; ++l) {
      if (!inRange(pose, l)) continue;
      masks[k] |= 1u << l;
      ++counts[k];
    }
    load.total += counts[k];
    load.seen_mask |= masks[k];
    if (counts[k] > load.per_pose) load.per_pose = counts[k];
  }
  const int window = kPoses < int(kWindowPoses) ? kPoses : int(kWindowPoses);
  for (int first = 0; first + window <= kPoses; ++first) {
    std::uint32_t mask = 0, sum = 0;
    for (int k = first; k < first + window; ++k) mask |= masks[k], sum += counts[k];
    const auto distinct = static_cast<std::uint32_t>(__builtin_popcount(mask));
    if (distinct > load.window_distinct) load.window_distinct = distinct;
    if (sum > load.window_measurements) load.window_measurements = sum;
  }
  load.distinct = static_cast<std::uint32_t>(__builtin_popcount(load.seen_mask));
  return load;
}

// --- the in-memory radio: a broadcast loop between the robots ----------------------------------
struct Inbox {
  std::uint8_t data[kInboxSlots][kMtu];
  std::uint16_t size[kInboxSlots];
  std::uint32_t head = 0;
  std::uint32_t count = 0;
  std::uint32_t overflowed = 0;
};
Inbox g_inbox[kMaxRobots];
int g_team = kMaxRobots;
int g_endpoint[kMaxRobots];  // the hooks' context: the robot's index

int radioSend(void* context, const std::uint8_t* bytes, std::size_t size) {
  const int self = *static_cast<const int*>(context);
  if (size == 0 || size > kMtu) return DDFSAM_PORT_ERROR;
  for (int r = 0; r < g_team && r < kMaxRobots; ++r) {
    if (r == self) continue;
    Inbox& box = g_inbox[r];
    if (box.count == kInboxSlots) {  // that receiver misses it, like a lost frame
      ++box.overflowed;
      continue;
    }
    const std::uint32_t slot = (box.head + box.count) % kInboxSlots;
    std::memcpy(box.data[slot], bytes, size);
    box.size[slot] = static_cast<std::uint16_t>(size);
    ++box.count;
  }
  return DDFSAM_PORT_OK;
}

int radioReceive(void* context, std::uint8_t* buffer, std::size_t capacity, std::size_t* size) {
  Inbox& box = g_inbox[*static_cast<const int*>(context)];
  *size = 0;
  if (box.count == 0) return DDFSAM_PORT_AGAIN;
  const std::uint32_t slot = box.head;
  box.head = (box.head + 1) % kInboxSlots;
  --box.count;
  if (box.size[slot] > capacity) return DDFSAM_PORT_TRUNCATED;
  std::memcpy(buffer, box.data[slot], box.size[slot]);
  *size = box.size[slot];
  return DDFSAM_PORT_OK;
}

// --- the robots, in static storage (placement new: no static constructors or destructors) ------
alignas(16) std::uint8_t g_pool[kPoolBytes];
alignas(16) std::uint8_t g_scratch_region[kScratchRegionBytes];  // robot 0's scratch
alignas(Robot) std::uint8_t g_robot_storage[kMaxRobots][sizeof(Robot)];
alignas(port::RobotLoop) std::uint8_t g_loop_storage[kMaxRobots][sizeof(port::RobotLoop)];
std::uint8_t g_loop_buffers[kMaxRobots][2 * kMtu];
ddfsam_port g_ports[kMaxRobots];
Rng g_noise[kMaxRobots];

struct Cycles {
  std::uint64_t total = 0;
  std::uint64_t max = 0;
  std::uint32_t count = 0;
  void add(std::uint64_t c) {
    total += c;
    if (c > max) max = c;
    ++count;
  }
};

Status feed(Robot& robot, int r, int k) {
  Rng& rng = g_noise[r];
  const TruePose pose = truePose(r, g_team, k);
  if (k > 0) {
    const TruePose d = between(truePose(r, g_team, k - 1), pose);
    Mat3 info = Mat3::Zero();
    info(0, 0) = info(1, 1) = Scalar(1.0 / (kSigmaOdoXy * kSigmaOdoXy));
    info(2, 2) = Scalar(1.0 / (kSigmaOdoTheta * kSigmaOdoTheta));
    const geometry::Pose2 odometry(Scalar(d.x + kSigmaOdoXy * rng.gauss()), Scalar(d.y + kSigmaOdoXy * rng.gauss()),
                                   Scalar(d.theta + kSigmaOdoTheta * rng.gauss()));
    const Result<local::PoseIndex> added = robot.addPose(odometry, info);
    if (!added.ok()) return added.status();
  }
  for (int l = 0; l < kLandmarks; ++l) {
    if (!inRange(pose, l)) continue;
    const TruePoint p = seenFrom(pose, g_landmarks[l]);
    const double bearing = wrap(std::atan2(p.y, p.x) + kSigmaBearing * rng.gauss());
    const double range = std::sqrt(p.x * p.x + p.y * p.y) + kSigmaRange * rng.gauss();
    DDF_TRY(robot.addBearingRange(static_cast<local::PoseIndex>(k), static_cast<LandmarkId>(l), Scalar(bearing),
                                  Scalar(range), Scalar(kSigmaBearing), Scalar(kSigmaRange)));
  }
  return Status::kOk;
}

RobotConfig robotConfig(int r, int team) {
  RobotConfig config;
  config.robot_id = static_cast<std::uint16_t>(r);
  config.local.max_poses = kWindowPoses;
  config.local.sliding_window = true;
  config.local.max_landmarks = kLandmarks;
  config.local.max_measurements = kMaxMeasurements;
  config.local.max_measurements_per_pose = kMaxMeasurementsPerPose;
  // solver_workspace_bytes and neighborhood_workspace_bytes stay 0: the guaranteed bounds.
  config.max_slots = static_cast<std::uint32_t>(team);
  config.team_max_landmarks = kLandmarks;
  config.neighborhood_max_landmarks = kLandmarks;  // the team shares one area
  config.protocol.mtu = kMtu;
  config.protocol.announce_interval_us = 2000000;
  config.protocol.retry_timeout_us = 300000;
  return config;
}

// Mean distance between the estimate and the truth after the rigid motion that fits them best
// (least squares): what is left of the error once the gauge (where the first pose landed) is out.
double alignedMeanError(const TruePoint* estimate, const TruePoint* truth, int n) {
  if (n < 2) return 0;
  double ex = 0, ey = 0, tx = 0, ty = 0;
  for (int k = 0; k < n; ++k) ex += estimate[k].x, ey += estimate[k].y, tx += truth[k].x, ty += truth[k].y;
  ex /= n, ey /= n, tx /= n, ty /= n;
  double dot = 0, cross = 0;
  for (int k = 0; k < n; ++k) {
    const double ax = estimate[k].x - ex, ay = estimate[k].y - ey, bx = truth[k].x - tx, by = truth[k].y - ty;
    dot += ax * bx + ay * by;
    cross += ax * by - ay * bx;
  }
  const double angle = std::atan2(cross, dot), c = std::cos(angle), s = std::sin(angle);
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    const double ax = estimate[k].x - ex, ay = estimate[k].y - ey;
    const double dx = c * ax - s * ay - (truth[k].x - tx), dy = s * ax + c * ay - (truth[k].y - ty);
    sum += std::sqrt(dx * dx + dy * dy);
  }
  return sum / n;
}

const char* terminationName(nonlinear::LmTermination t) {
  switch (t) {
    case nonlinear::LmTermination::kNone: return "none";
    case nonlinear::LmTermination::kCostTolerance: return "cost tolerance";
    case nonlinear::LmTermination::kStepTolerance: return "step tolerance";
    case nonlinear::LmTermination::kMaxIterations: return "max iterations";
    case nonlinear::LmTermination::kLambdaLimit: return "lambda limit";
    case nonlinear::LmTermination::kLinearSolveFailed: return "linear solve failed";
  }
  return "?";
}

double percent(std::size_t part, std::size_t whole) { return whole > 0 ? 100.0 * double(part) / double(whole) : 0; }

bool argIs(const char* a, const char* b) { return std::strcmp(a, b) == 0; }

}  // namespace

int main(int argc, char** argv) {
  bool quiet = false;
  for (int a = 1; a < argc; ++a) {
    if (argIs(argv[a], "--robots") && a + 1 < argc) {
      g_team = argv[++a][0] - '0';
    } else if (argIs(argv[a], "--quiet")) {
      quiet = true;
    } else {
      Line().s("usage: ddfsam_m7_demo [--robots 2|3|4] [--quiet]").print();
      return 2;
    }
  }
  if (g_team < 2 || g_team > kMaxRobots) {
    Line().s("--robots must be 2, 3 or 4").print();
    return 2;
  }
  ddfsam_port base;
  ddfsam_bm_port_init(&base);
  port::routeAsserts(&base);
  makeLandmarks();
  Line().s("ddfsam_m7_demo: ").i(g_team).s(" robots (K = ").i(g_team).s(" slots) x ").i(kPoses).s(" poses in a ")
      .u(kWindowPoses).s("-pose sliding window, ").i(kLandmarks).s(" landmarks, scalar ")
      .s(sizeof(Scalar) == 4 ? "float" : "double").s(", clock ")
      .s(ddfsam_bm_clock_source() == DDFSAM_BM_CLOCK_DWT ? "DWT CYCCNT" : "SysTick (no DWT)").print();

  // The scenario against the capacities: a mission beyond them would fail with kCapacityExceeded.
  bool fits = true;
  std::uint32_t team_mask = 0;
  for (int r = 0; r < g_team; ++r) {
    const MissionLoad load = missionLoad(r, g_team);
    team_mask |= load.seen_mask;
    const bool ok = load.distinct <= kLandmarks && load.window_measurements <= kMaxMeasurements &&
                    load.per_pose <= kMaxMeasurementsPerPose;
    fits = fits && ok;
    Line().s("robot ").i(r).s(" mission: ").u(load.total).s(" measurements; landmarks ").u(load.distinct)
        .s(" (max_landmarks ").i(kLandmarks).s(", any window ").u(load.window_distinct).s("); in any ")
        .u(kWindowPoses).s("-pose window at most ").u(load.window_measurements).s(" measurements (max_measurements ")
        .u(kMaxMeasurements).s("), per pose at most ").u(load.per_pose).s(" (max_measurements_per_pose ")
        .u(kMaxMeasurementsPerPose).s(")").s(ok ? "" : ": EXCEEDS A CAPACITY").print();
  }
  const auto team_landmarks = static_cast<std::uint32_t>(__builtin_popcount(team_mask));
  Line().s("team: ").u(team_landmarks).s(" distinct landmarks (neighborhood_max_landmarks ").i(kLandmarks).s(")").print();
  if (!fits || team_landmarks > kLandmarks) return 1;

  // Memory: every robot's buffer is exactly requiredBytes, carved from the pool one after the
  // other (requiredBytes holds at any alignment); robot 0 takes only its persistent part from the
  // pool and its scratch from g_scratch_region (the placement init).
  RobotFootprint footprint;
  if (Robot::footprint(robotConfig(0, g_team), &footprint) != Status::kOk) {
    Line().s("configuration refused").print();
    return 1;
  }
  {
    RobotConfig unbounded = robotConfig(0, g_team);
    unbounded.local.max_measurements_per_pose = 0;
    const std::size_t without = Robot::requiredBytes(unbounded);
    Line().s("memory: requiredBytes ").u(footprint.total).s(" B per robot = persistent ").u(footprint.persistent)
        .s(" + scratch ").u(footprint.scratch).s(" (local ").u(footprint.local_scratch).s(", neighbourhood ")
        .u(footprint.neighborhood_scratch).s("); max_measurements_per_pose ").u(kMaxMeasurementsPerPose).s(": ")
        .u(without).s(" B with 0 (").i(std::int64_t(footprint.total) - std::int64_t(without)).s(" B)").print();
  }
  std::size_t pool_need = 0;
  std::size_t offsets[kMaxRobots];
  for (int r = 0; r < g_team; ++r) {
    const RobotConfig config = robotConfig(r, g_team);
    offsets[r] = pool_need;
    pool_need += r == 0 ? Robot::persistentBytes(config) : Robot::requiredBytes(config);
  }
  const std::size_t scratch0 = Robot::scratchBytes(robotConfig(0, g_team));
  Line().s("memory: pool ").u(kPoolBytes).s(" B, the buffers take ").u(pool_need).s(" B (")
      .i(std::int64_t(kPoolBytes) - std::int64_t(pool_need)).s(" B spare); robot 0's scratch region ")
      .u(kScratchRegionBytes).s(" B, its scratch takes ").u(scratch0).s(" B (")
      .i(std::int64_t(kScratchRegionBytes) - std::int64_t(scratch0)).s(" B spare)").print();
  if (pool_need > kPoolBytes || scratch0 > kScratchRegionBytes) {
    Line().s("the static memory is too small for this configuration").print();
    return 1;
  }

  Robot* robots[kMaxRobots];
  port::RobotLoop* loops[kMaxRobots];
  port::RobotLoopConfig loop_config;
  loop_config.max_sends_per_step = 8;
  loop_config.min_refresh_interval_us = 3000000;
  if (sizeof(Scalar) == 4) {
    loop_config.neighborhood.constraint_tolerance = Scalar(1e-4);
  }
  for (int r = 0; r < g_team; ++r) {
    const RobotConfig config = robotConfig(r, g_team);
    robots[r] = new (g_robot_storage[r]) Robot();
    const Status init =
        r == 0 ? robots[r]->init(config, g_pool + offsets[r], Robot::persistentBytes(config), g_scratch_region,
                                 Robot::scratchBytes(config))
               : robots[r]->init(config, g_pool + offsets[r], Robot::requiredBytes(config));
    if (init != Status::kOk) {
      Line().s("robot ").i(r).s(": init failed: ").s(statusName(init)).print();
      return 1;
    }
    g_noise[r] = Rng{0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(r + 1)};
    g_endpoint[r] = r;
    g_ports[r] = base;
    g_ports[r].context = &g_endpoint[r];
    g_ports[r].send = radioSend;
    g_ports[r].receive = radioReceive;
    loops[r] = new (g_loop_storage[r]) port::RobotLoop();
    if (loops[r]->init(robots[r], &g_ports[r], Span<std::uint8_t>(g_loop_buffers[r], sizeof g_loop_buffers[r]),
                       loop_config) != Status::kOk) {
      Line().s("robot ").i(r).s(": loop init failed").print();
      return 1;
    }
  }

  // The mission: poses of 1 s, kTicksPerPose loop steps each; then drain until every map is whole.
  // Any kOutOfMemory is a bug in the library's guarantee (requiredBytes covers every mission
  // within the capacities): it is reported as such.
  Cycles share_cycles, refresh_cycles, step_cycles;
  const std::uint64_t run_start = ddfsam_bm_cycles();
  std::uint64_t now = 0;
  int shares_failed = 0, out_of_memory = 0;
  auto stepAll = [&](std::uint64_t t) {
    for (int r = 0; r < g_team; ++r) {
      const std::uint64_t c0 = ddfsam_bm_cycles();
      const port::StepCounts c = loops[r]->step(t);
      const std::uint64_t c1 = ddfsam_bm_cycles() - c0;
      if (c.refreshed) {
        refresh_cycles.add(c1);
        if (c.refresh_status == Status::kOutOfMemory) {
          ++out_of_memory;
          Line().s("  BUG: robot ").i(r).s(" refresh at t=").f(double(t) * 1e-6, 1).s(" s: out_of_memory").print();
        }
        if (!quiet) {
          const neighborhood::NeighborhoodSummary& s = robots[r]->neighborhoodMap().summary();
          Line().s("  t=").f(double(t) * 1e-6, 1).s(" s robot ").i(r).s(" refresh: ").s(statusName(c.refresh_status))
              .s(", ").u(s.graphs_fused).s(" graphs fused, ").u(robots[r]->neighborhoodMap().numLandmarks())
              .s(" landmarks, ").u(s.iterations).s(" iterations").print();
        }
      } else {
        step_cycles.add(c1);
      }
    }
  };
  for (int k = 0; k < kPoses; ++k) {
    now = static_cast<std::uint64_t>(k) * 1000000u;
    for (int r = 0; r < g_team; ++r) {
      const Status fed = feed(*robots[r], r, k);
      if (fed != Status::kOk) {
        Line().s(fed == Status::kOutOfMemory ? "BUG: " : "").s("robot ").i(r).s(" pose ").i(k).s(": ")
            .s(statusName(fed)).print();
        return 1;
      }
      if ((k + 1) % kShareEvery == 0 || k == kPoses - 1) {
        const std::uint64_t c0 = ddfsam_bm_cycles();
        const Status st = robots[r]->share(now);
        share_cycles.add(ddfsam_bm_cycles() - c0);
        if (st != Status::kOk) {
          ++shares_failed;
          if (st == Status::kOutOfMemory) ++out_of_memory;
          Line().s(st == Status::kOutOfMemory ? "  BUG: " : "  ").s("robot ").i(r).s(" share at pose ").i(k).s(": ")
              .s(statusName(st)).print();
        }
      }
    }
    for (int t = 0; t < kTicksPerPose; ++t) stepAll(now + static_cast<std::uint64_t>(t) * (1000000u / kTicksPerPose));
  }
  int drain = 0;
  auto complete = [&]() {
    for (int r = 0; r < g_team; ++r) {
      if (robots[r]->neighborhoodStale() || loops[r]->totals().last_refresh_status != Status::kOk ||
          robots[r]->neighborhoodMap().summary().graphs_fused != static_cast<std::uint32_t>(g_team))
        return false;
    }
    return true;
  };
  now = static_cast<std::uint64_t>(kPoses) * 1000000u;
  for (; drain < kDrainTicks && !complete(); ++drain) {
    stepAll(now);
    now += 1000000u / kTicksPerPose;
  }
  for (int r = 0; r < g_team; ++r) {
    if (robots[r]->neighborhoodStale()) {
      const std::uint64_t c0 = ddfsam_bm_cycles();
      (void)loops[r]->refreshNow(now);
      refresh_cycles.add(ddfsam_bm_cycles() - c0);
    }
  }
  const std::uint64_t run_cycles = ddfsam_bm_cycles() - run_start;

  // Results, robot by robot, against the in-app truth (each map is in its robot's first-pose frame).
  bool ok = shares_failed == 0 && out_of_memory == 0;
  double worst_violation = 0, worst_mean = 0, worst_error = 0;
  std::uint32_t min_fused = 1000, iterations_total = 0;
  for (int r = 0; r < g_team; ++r) {
    const Robot& robot = *robots[r];
    const RobotConfig config = robotConfig(r, g_team);
    const neighborhood::NeighborhoodMap& map = robot.neighborhoodMap();
    const neighborhood::NeighborhoodSummary& s = map.summary();
    const TruePose origin = truePose(r, g_team, 0);
    double sum = 0, max_error = 0;
    TruePoint estimate[kLandmarks], truth[kLandmarks];
    const int n = map.numLandmarks() < std::uint32_t(kLandmarks) ? int(map.numLandmarks()) : kLandmarks;
    for (int k = 0; k < n; ++k) {
      const TruePoint t = seenFrom(origin, g_landmarks[map.landmarkId(k)]);
      estimate[k] = TruePoint{double(map.landmarkAt(k).x), double(map.landmarkAt(k).y)};
      truth[k] = t;
      const double dx = estimate[k].x - t.x, dy = estimate[k].y - t.y;
      const double err = std::sqrt(dx * dx + dy * dy);
      sum += err;
      if (err > max_error) max_error = err;
    }
    const double mean = n > 0 ? sum / n : 1e9;
    const Status st = loops[r]->totals().last_refresh_status;
    const double violation = double(s.max_constraint_violation);
    if (st != Status::kOk || s.graphs_fused != static_cast<std::uint32_t>(g_team)) ok = false;
    if (violation > worst_violation) worst_violation = violation;
    if (mean > worst_mean) worst_mean = mean;
    if (max_error > worst_error) worst_error = max_error;
    if (s.graphs_fused < min_fused) min_fused = s.graphs_fused;
    iterations_total += s.iterations;
    const std::size_t scratch = Robot::scratchBytes(config);
    const comms::ProtocolStats& ps = robot.protocol().stats();
    const local::LocalMap& local = robot.localMap();
    Line().s("robot ").i(r).s(": map ").s(statusName(st)).s(", ").u(s.graphs_fused).s("/").i(g_team)
        .s(" graphs fused, ").u(map.numLandmarks()).s(" landmarks, ").u(s.iterations).s(" iterations (")
        .u(s.linear_solves).s(" solves, ").u(s.rejected_steps).s(" rejected, ").s(terminationName(s.termination))
        .s("), violation ")
        .e(violation).s(" m, error mean ").f(mean, 4).s(" max ").f(max_error, 4).s(" m (rigidly aligned: mean ")
        .f(alignedMeanError(estimate, truth, n), 4).s(" m)").print();
    Line().s("  buffer ").u(Robot::requiredBytes(config)).s(" B = persistent ").u(Robot::persistentBytes(config))
        .s(" + scratch ").u(scratch).s(r == 0 ? " (placed: persistent at pool+" : " (one buffer at pool+")
        .u(offsets[r]).s(r == 0 ? ", scratch in its own region)" : ")").s("; scratch live peak ")
        .u(robot.scratchHighWater()).s(" B = ").f(percent(robot.scratchHighWater(), scratch), 1)
        .s(" % (local ").u(local.scratchHighWater()).s(", neighbourhood ").u(map.scratchHighWater())
        .s("); solves on the fallback ordering: local ").u(local.chainFallbacks()).s(", neighbourhood ")
        .u(map.orderingFallbacks()).print();
    Line().s("  local: window poses ").u(local.firstPose()).s("..").u(local.nextPoseIndex() - 1).s(" (")
        .u(local.numPoses()).s("), ").u(local.numLandmarks()).s(" landmarks, ").u(local.numMeasurements())
        .s(" measurements, blob ").u(robot.ownBlobBytes()).s(" B; radio: sent ").u(loops[r]->totals().sent)
        .s(" msgs ").u(loops[r]->totals().bytes_sent).s(" B, received ").u(loops[r]->totals().received).s(" msgs, ")
        .u(ps.blobs_accepted).s(" blobs accepted, inbox overflows ").u(g_inbox[r].overflowed).print();
  }
  if (worst_mean > kMaxMeanError || worst_error > kMaxError) ok = false;
  const std::size_t stack = ddfsam_bm_stack_high_water();
  const bool dwt = ddfsam_bm_clock_source() == DDFSAM_BM_CLOCK_DWT;
  const char* unit = dwt ? " cycles" : " SysTick ticks";
  Line().s("team: ").u(static_cast<std::uint64_t>(kPoses) * kTicksPerPose + static_cast<std::uint64_t>(drain))
      .s(" loop rounds (").i(drain).s(" after the mission), ").u(share_cycles.count).s(" shares (")
      .i(shares_failed).s(" failed), ").u(refresh_cycles.count).s(" refreshes, ").u(iterations_total)
      .s(" neighbourhood iterations, out_of_memory ").i(out_of_memory).print();
  Line().s("team: min graphs fused ").u(min_fused).s("/").i(g_team).s(", max constraint violation ").e(worst_violation)
      .s(" m, landmark error worst mean ").f(worst_mean, 4).s(" m (bound ").f(kMaxMeanError, 2).s("), worst ")
      .f(worst_error, 4).s(" m (bound ").f(kMaxError, 2).s(")").print();
  Line().s("memory: pool ").u(sizeof g_pool).s(" B + scratch region ").u(sizeof g_scratch_region)
      .s(" B, sizeof(Robot) ").u(sizeof(Robot)).s(" B, inboxes ").u(sizeof(g_inbox)).s(" B, stack high-water ")
      .u(stack).s(" of ").u(ddfsam_bm_stack_size()).s(" B").print();
  Line().s("time: run ").u(run_cycles).s(unit).s("; share max ").u(share_cycles.max).s(" mean ")
      .u(share_cycles.count ? share_cycles.total / share_cycles.count : 0).s("; refresh max ").u(refresh_cycles.max)
      .s(" mean ").u(refresh_cycles.count ? refresh_cycles.total / refresh_cycles.count : 0).s("; other steps mean ")
      .u(step_cycles.count ? step_cycles.total / step_cycles.count : 0).s(unit).print();
  if (!dwt)
    Line().s("time: SysTick at ").u(ddfsam_bm_core_hz).s(" Hz of QEMU virtual time; with -icount shift=0 one tick = ")
        .u(1000000000u / ddfsam_bm_core_hz).s(" instructions").print();
  Line().s(ok ? "PASS" : "FAIL").s(": ").i(g_team).s(" robots, every map fused ").i(g_team).s(" graphs: ")
      .s(min_fused == static_cast<std::uint32_t>(g_team) ? "yes" : "no").print();
  return ok ? 0 : 1;
}
