// ddfsam_node: one robot of a scenario directory, run in real time (compressed: --step-ms per
// pose) on the POSIX port, sharing over UDP with the other ddfsam_node processes of the team.
// It feeds its own robot_<R>.g2o pose by pose, shares (optimize + condense + publish) every
// --share-every poses and at the end, and lets RobotLoop move the datagrams and refresh the
// neighbourhood map; after the mission it keeps serving its peers until its map fused
// --expect-graphs graphs and --linger-s more seconds passed (or --timeout-s), then prints a
// summary. The sim_host reader is used for the files only; everything else is the library and port/.
//
// Exit codes: 0 success (and, with --expect-graphs K, K graphs fused); 1 the map did not fuse K
// graphs or a solve failed; 2 bad input; 77 UDP not available here (socket/bind/self-test failed).
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ddfsam/port/robot_loop.hpp"
#include "ddfsam/robot.hpp"
#include "ddfsam_sim/scenario_io.hpp"
#include "posix_port.h"

namespace {

using namespace ddfsam;

struct Options {
  std::string scenario;
  int robot = -1;
  std::string address = "127.255.255.255";
  std::string interface_address;
  int port = 47474;
  double step_ms = 20;
  int share_every = 10;
  double announce_ms = 250;
  int mtu = 256;
  int expect_graphs = 0;
  double linger_s = 1.5;
  double timeout_s = 20;
  std::string map_out;
  bool verbose = false;
  bool selftest = false;
};

void usage(FILE* f) {
  std::fprintf(f,
               "usage: ddfsam_node --scenario DIR --robot R [options]\n"
               "       ddfsam_node --udp-selftest [--addr A --port P --iface I]\n"
               "  --addr A          broadcast or multicast IPv4 address (default 127.255.255.255)\n"
               "  --port P          UDP port shared by the team (default 47474)\n"
               "  --iface I         interface address of a multicast group (e.g. 127.0.0.1)\n"
               "  --step-ms X       real milliseconds per pose (default 20)\n"
               "  --share-every N   share every N poses and at the last (default 10)\n"
               "  --announce-ms X   protocol announce interval (default 250)\n"
               "  --mtu N           datagram size limit, the team's (default 256)\n"
               "  --expect-graphs K succeed only when K graphs are fused (default: any)\n"
               "  --linger-s X      keep serving X s after the map is complete (default 1.5)\n"
               "  --timeout-s X     give up X s after the mission (default 20)\n"
               "  --map-out FILE    write LANDMARK l x y lines (own frame)\n"
               "  --verbose         log each refresh\n"
               "exit: 0 ok, 1 not fused / solve failed, 2 bad input, 77 UDP unavailable\n");
}

bool parseArgs(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char** out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    const char* v = nullptr;
    char* end = nullptr;
    auto num = [&](double* d) {
      if (!value(&v)) return false;
      *d = std::strtod(v, &end);
      return end != v && *end == '\0' && std::isfinite(*d);
    };
    auto integer = [&](int* n) {
      double d = 0;
      if (!num(&d) || d != std::floor(d) || d < 0 || d > 1e9) return false;
      *n = static_cast<int>(d);
      return true;
    };
    bool ok = true;
    if (a == "--scenario") ok = value(&v) && (o->scenario = v, true);
    else if (a == "--robot") ok = integer(&o->robot);
    else if (a == "--addr") ok = value(&v) && (o->address = v, true);
    else if (a == "--iface") ok = value(&v) && (o->interface_address = v, true);
    else if (a == "--port") ok = integer(&o->port) && o->port > 0 && o->port < 65536;
    else if (a == "--step-ms") ok = num(&o->step_ms) && o->step_ms >= 0;
    else if (a == "--share-every") ok = integer(&o->share_every) && o->share_every >= 1;
    else if (a == "--announce-ms") ok = num(&o->announce_ms) && o->announce_ms > 0;
    else if (a == "--mtu") ok = integer(&o->mtu) && o->mtu >= 64 && o->mtu <= 1400;
    else if (a == "--expect-graphs") ok = integer(&o->expect_graphs);
    else if (a == "--linger-s") ok = num(&o->linger_s) && o->linger_s >= 0;
    else if (a == "--timeout-s") ok = num(&o->timeout_s) && o->timeout_s >= 0;
    else if (a == "--map-out") ok = value(&v) && (o->map_out = v, true);
    else if (a == "--verbose") o->verbose = true;
    else if (a == "--udp-selftest") o->selftest = true;
    else if (a == "--help" || a == "-h") {
      usage(stdout);
      std::exit(0);
    } else {
      std::fprintf(stderr, "ddfsam_node: unknown option '%s'\n", a.c_str());
      return false;
    }
    if (!ok) {
      std::fprintf(stderr, "ddfsam_node: bad or missing value for %s\n", a.c_str());
      return false;
    }
  }
  if (!o->selftest && (o->scenario.empty() || o->robot < 0)) {
    std::fprintf(stderr, "ddfsam_node: --scenario and --robot are required\n");
    return false;
  }
  return true;
}

void sleepMicros(std::uint64_t us) { std::this_thread::sleep_for(std::chrono::microseconds(us)); }

// Sends one datagram to the team address and waits for it to come back: proves that this
// machine lets us broadcast (or multicast) to ourselves.
int udpSelftest(const Options& o) {
  ddfsam_posix posix;
  ddfsam_port port;
  ddfsam_posix_init(&posix, &port, "udp-selftest");
  if (ddfsam_posix_udp_open(&posix, o.address.c_str(), static_cast<std::uint16_t>(o.port),
                            o.interface_address.c_str()) != 0)
    return 77;
  const char probe[] = "ddfsam-udp-selftest";
  const std::uint64_t start = port.now_us(&posix);
  bool sent = false;
  while (port.now_us(&posix) - start < 1000000) {
    if (!sent) {
      const int rc = port.send(&posix, reinterpret_cast<const std::uint8_t*>(probe), sizeof probe);
      if (rc == DDFSAM_PORT_ERROR) {
        std::fprintf(stderr, "udp-selftest: send to %s:%d failed: %s\n", o.address.c_str(), o.port, std::strerror(errno));
        ddfsam_posix_udp_close(&posix);
        return 77;
      }
      sent = rc == DDFSAM_PORT_OK;
    }
    std::uint8_t buffer[64];
    std::size_t size = 0;
    if (port.receive(&posix, buffer, sizeof buffer, &size) == DDFSAM_PORT_OK && size == sizeof probe &&
        std::memcmp(buffer, probe, size) == 0) {
      std::printf("udp-selftest: ok (%s:%d)\n", o.address.c_str(), o.port);
      ddfsam_posix_udp_close(&posix);
      return 0;
    }
    sleepMicros(1000);
  }
  std::fprintf(stderr, "udp-selftest: no datagram came back from %s:%d within 1 s\n", o.address.c_str(), o.port);
  ddfsam_posix_udp_close(&posix);
  return 77;
}

// The robot's data in time order: odometry k -> k+1 and the measurements of each pose.
struct Feed {
  const sim::RobotData* data = nullptr;
  std::vector<const sim::Odometry*> next;
  std::size_t measurement = 0;
};

Status feedPose(Robot& robot, Feed& f, int k) {
  if (k > 0) {
    const sim::Odometry& o = *f.next[k - 1];
    Mat3 info;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) info(r, c) = static_cast<Scalar>(o.info[r][c]);
    const auto added = robot.addPose(geometry::Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info);
    if (!added.ok()) return added.status();
  }
  const auto& ms = f.data->measurements;
  for (; f.measurement < ms.size() && ms[f.measurement].pose == k; ++f.measurement) {
    const sim::BearingRangeMeasurement& b = ms[f.measurement];
    if (!(b.range > 0)) continue;
    DDF_TRY(robot.addBearingRange(static_cast<local::PoseIndex>(k), b.landmark, Scalar(b.bearing), Scalar(b.range),
                                  Scalar(b.sigma_bearing), Scalar(b.sigma_range)));
  }
  return Status::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parseArgs(argc, argv, &o)) {
    usage(stderr);
    return 2;
  }
  if (o.selftest) return udpSelftest(o);

  sim::Scenario scenario;
  sim::ParseError perr;
  if (!sim::readScenarioDir(o.scenario, &scenario, &perr)) {
    std::fprintf(stderr, "ddfsam_node: %s\n", perr.str().c_str());
    return 2;
  }
  if (o.robot >= static_cast<int>(scenario.robots.size())) {
    std::fprintf(stderr, "ddfsam_node: robot %d: the scenario has %zu robots\n", o.robot, scenario.robots.size());
    return 2;
  }
  const sim::RobotData& data = scenario.robots[o.robot];
  Feed feed;
  feed.data = &data;
  feed.next.assign(data.initial.size() > 0 ? data.initial.size() - 1 : 0, nullptr);
  for (const sim::Odometry& od : data.odometry)
    if (od.from >= 0 && od.to == od.from + 1 && od.to < static_cast<int>(data.initial.size())) feed.next[od.from] = &od;
  for (std::size_t k = 0; k < feed.next.size(); ++k)
    if (feed.next[k] == nullptr) {
      std::fprintf(stderr, "ddfsam_node: robot %d: no odometry from pose %zu\n", o.robot, k);
      return 2;
    }

  // Capacities as the host team runner sizes them: one landmark capacity for the whole team.
  std::uint32_t team_landmarks = 1;
  std::set<int> all_landmarks;
  for (const sim::RobotData& r : scenario.robots) {
    std::set<int> own;
    for (const sim::BearingRangeMeasurement& m : r.measurements) {
      own.insert(m.landmark);
      all_landmarks.insert(m.landmark);
    }
    if (own.size() > team_landmarks) team_landmarks = static_cast<std::uint32_t>(own.size());
  }
  RobotConfig config;
  config.robot_id = static_cast<std::uint16_t>(data.id);
  config.local.max_poses = static_cast<std::uint32_t>(data.initial.size() > 0 ? data.initial.size() : 1);
  config.local.max_landmarks = team_landmarks;
  config.local.max_measurements = static_cast<std::uint32_t>(data.measurements.size() > 0 ? data.measurements.size() : 1);
  config.team_max_landmarks = team_landmarks;
  config.max_slots = static_cast<std::uint32_t>(scenario.robots.size());
  config.neighborhood_max_landmarks = static_cast<std::uint32_t>(all_landmarks.size());
  config.protocol.mtu = static_cast<std::uint32_t>(o.mtu);
  config.protocol.announce_interval_us = static_cast<std::uint64_t>(o.announce_ms * 1000);
  config.protocol.retry_timeout_us = 100000;
  config.protocol.max_retries = 20;
  const std::size_t robot_bytes = Robot::requiredBytes(config);
  if (robot_bytes == 0) {
    std::fprintf(stderr, "ddfsam_node: robot %d: no Robot configuration fits this scenario\n", o.robot);
    return 2;
  }
  std::vector<unsigned char> buffer(robot_bytes);
  Robot robot;
  if (robot.init(config, buffer.data(), buffer.size()) != Status::kOk) {
    std::fprintf(stderr, "ddfsam_node: robot %d: Robot::init failed\n", o.robot);
    return 2;
  }

  const std::string tag = "node " + std::to_string(data.id);
  ddfsam_posix posix;
  ddfsam_port port;
  ddfsam_posix_init(&posix, &port, tag.c_str());
  if (o.verbose) posix.log_level = DDFSAM_LOG_DEBUG;
  port::routeAsserts(&port);
  if (ddfsam_posix_udp_open(&posix, o.address.c_str(), static_cast<std::uint16_t>(o.port),
                            o.interface_address.c_str()) != 0) {
    std::fprintf(stderr, "%s: UDP unavailable\n", tag.c_str());
    return 77;
  }
  std::vector<std::uint8_t> loop_buffer(port::RobotLoop::bufferBytes(config.protocol.mtu));
  port::RobotLoopConfig loop_config;
  loop_config.min_refresh_interval_us = 100000;
  port::RobotLoop loop;
  if (loop.init(&robot, &port, Span<std::uint8_t>(loop_buffer.data(), loop_buffer.size()), loop_config) != Status::kOk) {
    std::fprintf(stderr, "%s: RobotLoop::init failed\n", tag.c_str());
    return 2;
  }

  auto fused = [&]() -> std::uint32_t {
    return loop.totals().last_refresh_status == Status::kOk ? robot.neighborhoodMap().summary().graphs_fused : 0;
  };
  auto runUntil = [&](std::uint64_t until) {
    for (;;) {
      const std::uint64_t now = port.now_us(port.context);
      const port::StepCounts c = loop.step(now);
      if (c.refreshed && o.verbose) {
        char line[160];
        std::snprintf(line, sizeof line, "refresh: %s, %u graphs fused, %u landmarks", statusName(c.refresh_status),
                      robot.neighborhoodMap().summary().graphs_fused, robot.neighborhoodMap().numLandmarks());
        port.log(port.context, DDFSAM_LOG_DEBUG, line);
      }
      if (now >= until) return;
      if (c.received == 0 && c.sent == 0) sleepMicros(500);
    }
  };

  const std::uint64_t t0 = port.now_us(port.context);
  const std::uint64_t step_us = static_cast<std::uint64_t>(o.step_ms * 1000);
  const int poses = static_cast<int>(data.initial.size());
  int shares = 0;
  for (int k = 0; k < poses; ++k) {
    const Status fed = feedPose(robot, feed, k);
    if (fed != Status::kOk) {
      std::fprintf(stderr, "%s: pose %d: %s\n", tag.c_str(), k, statusName(fed));
      return 1;
    }
    if ((k + 1) % o.share_every == 0 || k == poses - 1) {
      const Status st = robot.share(port.now_us(port.context));
      if (st == Status::kOk) ++shares;
      else if (o.verbose) std::fprintf(stderr, "%s: share at pose %d: %s\n", tag.c_str(), k, statusName(st));
    }
    runUntil(t0 + static_cast<std::uint64_t>(k + 1) * step_us);
  }
  const std::uint64_t mission_end = port.now_us(port.context);
  const std::uint64_t deadline = mission_end + static_cast<std::uint64_t>(o.timeout_s * 1e6);
  const std::uint64_t linger = static_cast<std::uint64_t>(o.linger_s * 1e6);
  std::uint64_t complete_at = 0;
  for (;;) {
    const std::uint64_t now = port.now_us(port.context);
    if (now >= deadline) break;
    const bool complete = o.expect_graphs > 0 ? fused() >= static_cast<std::uint32_t>(o.expect_graphs)
                                              : loop.totals().last_refresh_status == Status::kOk;
    if (complete && complete_at == 0) complete_at = now;
    if (!complete) complete_at = 0;
    if (complete_at != 0 && now - complete_at >= linger) break;
    runUntil(now + 20000);
  }
  if (robot.neighborhoodStale()) (void)loop.refreshNow(port.now_us(port.context));
  const double elapsed = double(port.now_us(port.context) - t0) * 1e-6;

  // Summary, and the error against the truth when the scenario has one (robot frames known).
  const neighborhood::NeighborhoodMap& map = robot.neighborhoodMap();
  const neighborhood::NeighborhoodSummary& s = map.summary();
  const Status final_status = loop.totals().last_refresh_status;
  double error_sum = 0;
  int error_n = 0;
  const sim::FramePose* own_frame = nullptr;
  for (const sim::FramePose& f : scenario.truth.frames)
    if (f.robot == o.robot) own_frame = &f;
  if (own_frame != nullptr && final_status == Status::kOk) {
    const geometry::Pose2 frame(Scalar(own_frame->pose.x), Scalar(own_frame->pose.y), Scalar(own_frame->pose.theta));
    for (const sim::LandmarkTruth& l : scenario.truth.landmarks) {
      const auto est = map.landmark(l.id);
      if (!est.ok()) continue;
      const geometry::Point2 t = frame.transformTo(geometry::Point2{Scalar(l.x), Scalar(l.y)});
      error_sum += std::hypot(double(est.value().x - t.x), double(est.value().y - t.y));
      ++error_n;
    }
  }
  const comms::ProtocolStats& ps = robot.protocol().stats();
  std::printf("node %d: status %s graphs_fused %u/%u unanchored %u landmarks %u iterations %u "
              "max_constraint_violation %.3g",
              data.id, statusName(final_status), s.graphs_fused, robot.protocol().slots().count(), s.graphs_unanchored,
              map.numLandmarks(), s.iterations, double(s.max_constraint_violation));
  if (error_n > 0) std::printf(" landmark_error_own_frame %.4f", error_sum / error_n);
  std::printf("\nnode %d: shares %d refreshes %u sent %llu msgs %llu B, received %llu msgs %llu B "
              "(malformed %u, ignored %u: own echoes or for others), blob %zu B, robot buffer %zu B, %.2f s\n",
              data.id, shares, loop.totals().refreshes, (unsigned long long)loop.totals().sent,
              (unsigned long long)loop.totals().bytes_sent, (unsigned long long)loop.totals().received,
              (unsigned long long)loop.totals().bytes_received, ps.messages_dropped, ps.messages_ignored,
              robot.ownBlobBytes(), robot.bytesUsed(), elapsed);
  if (!o.map_out.empty()) {
    FILE* f = std::fopen(o.map_out.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "%s: cannot write %s\n", tag.c_str(), o.map_out.c_str());
      return 2;
    }
    for (std::uint32_t k = 0; k < map.numLandmarks(); ++k)
      std::fprintf(f, "LANDMARK %u %.17g %.17g\n", map.landmarkId(k), double(map.landmarkAt(k).x),
                   double(map.landmarkAt(k).y));
    std::fclose(f);
  }
  ddfsam_posix_udp_close(&posix);
  if (final_status != Status::kOk) return 1;
  if (o.expect_graphs > 0 && s.graphs_fused < static_cast<std::uint32_t>(o.expect_graphs)) return 1;
  return 0;
}
