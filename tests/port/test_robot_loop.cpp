// RobotLoop (port/common/robot_loop.cpp) on the host: two or three Robots, each driven by its own
// RobotLoop on a fake ddfsam_port written here. The fake port is an in-memory broadcast radio
// with a fixed adjacency (a chain a - b - c: a and c never hear each other), seeded loss, optional
// loopback of a robot's own broadcasts, mangled copies (truncated, one byte corrupted, garbage),
// scripted or random send faults (AGAIN, ERROR, an unknown code) and scripted receive answers.
// Every hook call is checked against port.h while it happens (a hook called outside step(), a
// datagram over the mtu, send used after the link refused, a deferred datagram offered changed...)
// and every StepCounts against what the port itself saw in that step; a broken promise is
// recorded as a violation and reported at the end of the test case.
//
// The robots are fed a generated team scenario pose by pose and share every few poses, as a robot's
// main loop would. Their final neighbourhood maps are compared with the truth (a noise-free
// scenario: the exact answer is known, the tolerance is set by the float32 wire format) and with a
// direct fusion of the originators' own last blobs.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <deque>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "ddfsam/core/arena.hpp"
#include "ddfsam/port/port.h"
#include "ddfsam/port/robot_loop.hpp"
#include "ddfsam/robot.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/load_local_map.hpp"
#include "ddfsam_sim/pose_math.hpp"
#include "ddfsam_sim/random.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "test_support/team_robot_config.hpp"

using namespace ddfsam;

namespace {

using Bytes = std::vector<std::uint8_t>;

// The sim's seeded source (the same stream on every platform), with a bounded integer.
struct Dice {
  explicit Dice(std::uint64_t seed) : random(seed) {}
  double uniform() { return random.uniform(); }
  std::uint64_t next() { return random.next(); }
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(next() % n); }
  sim::Random random;
};

// --- the fake port ---------------------------------------------------------------------------------

constexpr int kUnknownCode = 42;  // a return code port.h does not define: a broken hook

struct InboxEntry {
  Bytes bytes;
  bool malformed = false;  // mangled on the way: the protocol must refuse it
};

// An answer the test scripts for the next receive call, instead of taking the inbox.
struct ScriptedReceive {
  int rc = DDFSAM_PORT_AGAIN;
  std::size_t size = 0;  // what *size is set to
};

// What the port saw during one RobotLoop::step(): what the StepCounts must say.
struct StepRecord {
  std::uint32_t now_calls = 0;
  std::uint32_t send_calls = 0;
  std::uint32_t receive_calls = 0;
  std::uint32_t sent = 0;
  std::size_t bytes_sent = 0;
  std::uint32_t received = 0;  // datagrams of 1..capacity bytes answered with OK
  std::size_t bytes_received = 0;
  std::uint32_t malformed = 0;  // ... of which mangled
  std::uint32_t truncated = 0;
  std::uint32_t link_errors = 0;  // ERROR (or an unknown code) from send or receive
  std::uint32_t logs = 0;
  int last_send_rc = DDFSAM_PORT_OK;
  bool send_closed = false;     // send answered AGAIN or failed: not to be called again this step
  bool receive_closed = false;  // receive answered AGAIN or failed: the drain is over
};

class FakeRadio;

// One robot's side of the fake port: the hooks' context.
struct Endpoint {
  FakeRadio* radio = nullptr;
  std::size_t index = 0;
  std::size_t mtu = 0;
  ddfsam_port port{};
  std::deque<InboxEntry> inbox;
  std::deque<ScriptedReceive> receive_script;
  std::deque<int> send_script;           // answers of the next send calls
  double p_send_again = 0;               // then random answers
  double p_send_error = 0;
  Dice faults{7};
  std::uint64_t copies = 0;   // datagrams the radio delivered to it
  std::uint64_t mangled = 0;  // ... and mangled ones
  // Over the whole run.
  std::uint64_t sent_ok = 0;
  std::uint64_t send_again = 0;
  std::uint64_t send_errors = 0;
  std::uint64_t received_ok = 0;
  std::uint64_t malformed_received = 0;
  std::uint64_t truncated = 0;
  std::uint64_t receive_errors = 0;
  std::size_t max_send_size = 0;
  std::uint32_t max_sent_in_a_step = 0;
  std::uint32_t max_received_in_a_step = 0;
  std::vector<int> log_levels;
  std::vector<std::string> violations;
  // The current step.
  bool in_step = false;
  StepRecord step;
  bool deferred = false;  // the last send answered AGAIN: the next offer must be these bytes
  Bytes deferred_bytes;

  void violation(const std::string& what) {
    if (violations.size() < 20) violations.push_back("robot " + std::to_string(index) + ": " + what);
  }
};

class FakeRadio {
 public:
  explicit FakeRadio(std::uint64_t seed) : rng_{seed} {}

  std::uint64_t now = 1000;  // microseconds
  double loss = 0;           // per datagram and receiver
  // Every mangle_every-th copy a robot receives is followed by a mangled one, of each kind in turn:
  // a truncated copy, a copy with one byte changed, random bytes, random bytes over the mtu (which
  // the port discards as TRUNCATED). 0: none.
  std::uint32_t mangle_every = 0;
  bool loopback = false;     // a robot hears its own broadcasts (as a loopback UDP socket does)
  std::uint64_t lost = 0;
  std::uint64_t mangled = 0;

  void add(Endpoint* endpoint) {
    endpoints_.push_back(endpoint);
    for (auto& row : links_) row.push_back(false);
    links_.emplace_back(endpoints_.size(), false);
  }
  void link(std::size_t a, std::size_t b) { links_[a][b] = links_[b][a] = true; }
  bool linked(std::size_t a, std::size_t b) const { return links_[a][b]; }

  void broadcast(std::size_t from, const std::uint8_t* bytes, std::size_t size) {
    for (std::size_t to = 0; to < endpoints_.size(); ++to) {
      if (to == from) {
        if (loopback) endpoints_[to]->inbox.push_back(InboxEntry{Bytes(bytes, bytes + size), false});
        continue;
      }
      if (!links_[from][to]) continue;
      if (rng_.uniform() < loss) {
        ++lost;
        continue;
      }
      Endpoint& receiver = *endpoints_[to];
      receiver.inbox.push_back(InboxEntry{Bytes(bytes, bytes + size), false});
      if (mangle_every != 0 && ++receiver.copies % mangle_every == 0 && size > 1) mangle(receiver, bytes, size);
    }
  }

 private:
  void mangle(Endpoint& receiver, const std::uint8_t* bytes, std::size_t size) {
    const std::size_t mtu = receiver.mtu;
    Bytes m;
    const std::uint64_t kind = receiver.mangled++ % 4;
    if (kind == 0) {  // cut short
      m.assign(bytes, bytes + 1 + rng_.below(size - 1));
    } else if (kind == 1) {  // one byte changed: CRC-32C detects every error burst of up to 32 bits
      m.assign(bytes, bytes + size);
      m[rng_.below(size)] ^= static_cast<std::uint8_t>(1 + rng_.below(255));
    } else {  // noise (kind 3: over the mtu), half of it starting with the protocol byte
      m.resize(kind == 2 ? 1 + rng_.below(mtu) : mtu + 1 + rng_.below(64));
      for (std::uint8_t& b : m) b = static_cast<std::uint8_t>(rng_.next());
      if (rng_.uniform() < 0.5) m[0] = 0xC2;
    }
    receiver.inbox.push_back(InboxEntry{m, true});
    ++mangled;
  }


  Dice rng_;
  std::vector<Endpoint*> endpoints_;
  std::vector<std::vector<bool>> links_;
};

Endpoint* endpointOf(void* context) { return static_cast<Endpoint*>(context); }

std::uint64_t fakeNowUs(void* context) {
  Endpoint* ep = endpointOf(context);
  ++ep->step.now_calls;
  return ep->radio->now;
}

int fakeSend(void* context, const std::uint8_t* bytes, std::size_t size) {
  Endpoint* ep = endpointOf(context);
  StepRecord& s = ep->step;
  ++s.send_calls;
  if (!ep->in_step) ep->violation("send called outside RobotLoop::step()");
  if (s.send_closed) ep->violation("send called again in a step after the link refused or failed");
  if (bytes == nullptr || size == 0 || size > ep->mtu) {
    ep->violation("send of " + std::to_string(size) + " bytes (mtu " + std::to_string(ep->mtu) + ")");
    return DDFSAM_PORT_ERROR;
  }
  ep->max_send_size = std::max(ep->max_send_size, size);
  if (ep->deferred) {
    if (ep->deferred_bytes != Bytes(bytes, bytes + size))
      ep->violation("the datagram deferred by AGAIN was not the next one offered, unchanged");
    ep->deferred = false;
  }
  int rc = DDFSAM_PORT_OK;
  if (!ep->send_script.empty()) {
    rc = ep->send_script.front();
    ep->send_script.pop_front();
  } else {
    const double u = ep->faults.uniform();
    if (u < ep->p_send_again)
      rc = DDFSAM_PORT_AGAIN;
    else if (u < ep->p_send_again + ep->p_send_error)
      rc = DDFSAM_PORT_ERROR;
  }
  s.last_send_rc = rc;
  if (rc == DDFSAM_PORT_OK) {
    ++s.sent;
    s.bytes_sent += size;
    ++ep->sent_ok;
    ep->radio->broadcast(ep->index, bytes, size);
  } else if (rc == DDFSAM_PORT_AGAIN) {
    ++ep->send_again;
    ep->deferred = true;
    ep->deferred_bytes.assign(bytes, bytes + size);
    s.send_closed = true;
  } else {  // ERROR, or a code port.h does not define
    ++s.link_errors;
    ++ep->send_errors;
    s.send_closed = true;
  }
  return rc;
}

int fakeReceive(void* context, std::uint8_t* buffer, std::size_t capacity, std::size_t* size) {
  Endpoint* ep = endpointOf(context);
  StepRecord& s = ep->step;
  ++s.receive_calls;
  if (!ep->in_step) ep->violation("receive called outside RobotLoop::step()");
  if (s.receive_closed) ep->violation("receive called again in a step after AGAIN or a failure");
  if (buffer == nullptr || size == nullptr || capacity < ep->mtu) {
    ep->violation("receive with a buffer smaller than the mtu");
    return DDFSAM_PORT_ERROR;
  }
  if (!ep->receive_script.empty()) {
    const ScriptedReceive answer = ep->receive_script.front();
    ep->receive_script.pop_front();
    *size = answer.size;
    if (answer.rc == DDFSAM_PORT_OK) {
      // A broken port: OK with no datagram, or with more than the buffer holds. Nothing to count.
      if (answer.size >= 1 && answer.size <= capacity) ep->violation("bad test script: OK answers come from the inbox");
    } else if (answer.rc == DDFSAM_PORT_TRUNCATED) {
      ++s.truncated;
      ++ep->truncated;
    } else if (answer.rc == DDFSAM_PORT_AGAIN) {
      s.receive_closed = true;
    } else {
      ++s.link_errors;
      ++ep->receive_errors;
      s.receive_closed = true;
    }
    return answer.rc;
  }
  *size = 0;
  if (ep->inbox.empty()) {
    s.receive_closed = true;
    return DDFSAM_PORT_AGAIN;
  }
  const InboxEntry entry = ep->inbox.front();
  ep->inbox.pop_front();
  if (entry.bytes.size() > capacity) {  // discarded, as port.h says
    ++s.truncated;
    ++ep->truncated;
    return DDFSAM_PORT_TRUNCATED;
  }
  std::memcpy(buffer, entry.bytes.data(), entry.bytes.size());
  *size = entry.bytes.size();
  ++s.received;
  s.bytes_received += entry.bytes.size();
  ++ep->received_ok;
  if (entry.malformed) {
    ++s.malformed;
    ++ep->malformed_received;
  }
  return DDFSAM_PORT_OK;
}

void fakeLog(void* context, int level, const char* message) {
  Endpoint* ep = endpointOf(context);
  ++ep->step.logs;
  ep->log_levels.push_back(level);
  if (!ep->in_step) ep->violation("log called outside RobotLoop::step()");
  if (message == nullptr || message[0] == '\0') ep->violation("an empty log line");
}

// --- robots on the fake port -----------------------------------------------------------------------

struct Node {
  RobotConfig config;
  std::vector<unsigned char> memory;
  Robot robot;
  Endpoint ep;
  std::vector<std::uint8_t> loop_buffer;
  port::RobotLoopConfig loop_config;
  port::RobotLoop loop;
  std::size_t next_measurement = 0;  // feeding position in the scenario
  std::vector<std::uint64_t> refresh_times;
};

struct TeamOptions {
  std::uint32_t mtu = 128;
  bool with_log = true;
  port::RobotLoopConfig loop;
};

RobotConfig robotConfig(const sim::Scenario& scenario, std::size_t r, std::uint32_t mtu) {
  RobotConfig config = test::teamRobotConfig(scenario, r);
  config.max_slots = static_cast<std::uint32_t>(scenario.robots.size());
  config.protocol.mtu = mtu;
  config.protocol.announce_interval_us = 1000000;
  config.protocol.retry_timeout_us = 300000;
  config.protocol.max_retries = 8;
  return config;
}

port::RobotLoopConfig defaultLoopConfig() {
  port::RobotLoopConfig c;
  c.max_receives_per_step = 16;
  c.max_sends_per_step = 4;
  c.min_refresh_interval_us = 1000000;
  if (sizeof(Scalar) == 4) c.neighborhood.constraint_tolerance = Scalar(1e-4);  // as the M7 demo (float)
  return c;
}

class Team {
 public:
  Team(const sim::Scenario& scenario, std::uint64_t seed, const TeamOptions& options) : radio(seed), scenario_(scenario) {
    for (std::size_t r = 0; r < scenario.robots.size(); ++r) {
      auto node = std::make_unique<Node>();
      node->config = robotConfig(scenario, r, options.mtu);
      node->memory.resize(Robot::requiredBytes(node->config));
      REQUIRE(!node->memory.empty());
      REQUIRE(node->robot.init(node->config, node->memory.data(), node->memory.size()) == Status::kOk);
      Endpoint& ep = node->ep;
      ep.radio = &radio;
      ep.index = r;
      ep.mtu = options.mtu;
      ep.faults = Dice{seed * 31 + r};
      ep.port.context = &ep;
      ep.port.now_us = &fakeNowUs;
      ep.port.send = &fakeSend;
      ep.port.receive = &fakeReceive;
      ep.port.log = options.with_log ? &fakeLog : nullptr;
      radio.add(&ep);
      node->loop_config = options.loop;
      node->loop_buffer.resize(port::RobotLoop::bufferBytes(options.mtu));
      REQUIRE(node->loop.init(&node->robot, &ep.port, Span<std::uint8_t>(node->loop_buffer.data(), node->loop_buffer.size()),
                              node->loop_config) == Status::kOk);
      nodes.push_back(std::move(node));
    }
  }

  std::size_t size() const { return nodes.size(); }
  Node& operator[](std::size_t r) { return *nodes[r]; }

  void chain() {
    for (std::size_t r = 0; r + 1 < nodes.size(); ++r) radio.link(r, r + 1);
  }

  // Pose k of robot r's scenario into its Robot, as its sensors would deliver it.
  void feed(std::size_t r, int k) {
    const sim::RobotData& data = scenario_.robots[r];
    Node& node = *nodes[r];
    if (k > 0) {
      const sim::Odometry& o = data.odometry[static_cast<std::size_t>(k - 1)];
      REQUIRE(o.from == k - 1);
      REQUIRE(o.to == k);
      Mat3 info;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) info(i, j) = static_cast<Scalar>(o.info[i][j]);
      const Result<local::PoseIndex> added =
          node.robot.addPose(geometry::Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info);
      REQUIRE(added.ok());
      REQUIRE(added.value() == static_cast<local::PoseIndex>(k));
    }
    for (; node.next_measurement < data.measurements.size() && data.measurements[node.next_measurement].pose == k;
         ++node.next_measurement) {
      const sim::BearingRangeMeasurement& m = data.measurements[node.next_measurement];
      REQUIRE(node.robot.addBearingRange(static_cast<local::PoseIndex>(k), m.landmark, Scalar(m.bearing),
                                         Scalar(m.range), Scalar(m.sigma_bearing), Scalar(m.sigma_range)) == Status::kOk);
    }
  }
  void feedAll(std::size_t r) {
    for (int k = 0; k < static_cast<int>(scenario_.robots[r].initial.size()); ++k) feed(r, k);
  }

  // One RobotLoop::step() of robot r (at the port's clock, or at `now` when given), with every
  // StepCounts field checked against what the fake port saw in that step.
  port::StepCounts step(std::size_t r, bool port_clock = true) {
    Node& node = *nodes[r];
    Endpoint& ep = node.ep;
    ep.step = StepRecord{};
    const bool pending_before = node.loop.sendPending();
    const std::uint32_t refreshes_before = node.loop.totals().refreshes;
    ep.in_step = true;
    const port::StepCounts c = port_clock ? node.loop.step() : node.loop.step(radio.now);
    ep.in_step = false;
    const StepRecord& s = ep.step;
    std::ostringstream bad;
    if (s.now_calls != (port_clock ? 1u : 0u)) bad << " now_us called " << s.now_calls << " times;";
    if (c.received != s.received) bad << " received " << c.received << " vs port " << s.received << ";";
    if (c.bytes_received != s.bytes_received) bad << " bytes_received " << c.bytes_received << " vs " << s.bytes_received << ";";
    if (c.rejected != s.malformed) bad << " rejected " << c.rejected << " vs malformed " << s.malformed << ";";
    if (c.truncated != s.truncated) bad << " truncated " << c.truncated << " vs " << s.truncated << ";";
    if (c.sent != s.sent) bad << " sent " << c.sent << " vs port " << s.sent << ";";
    if (c.bytes_sent != s.bytes_sent) bad << " bytes_sent " << c.bytes_sent << " vs " << s.bytes_sent << ";";
    if (c.link_errors != s.link_errors) bad << " link_errors " << c.link_errors << " vs " << s.link_errors << ";";
    if (c.tick_status != Status::kOk) bad << " tick " << statusName(c.tick_status) << ";";
    // The deferred flag and sendPending(): a datagram waits exactly when the last offer got AGAIN.
    const bool waiting = s.send_calls > 0 ? s.last_send_rc == DDFSAM_PORT_AGAIN : pending_before;
    if ((c.send_deferred == 1) != (s.send_calls > 0 && s.last_send_rc == DDFSAM_PORT_AGAIN)) bad << " send_deferred;";
    if (node.loop.sendPending() != waiting) bad << " sendPending " << node.loop.sendPending() << ";";
    if (pending_before && s.send_calls == 0) bad << " a deferred datagram was not offered;";
    // Budgets, and the drain: receive is called until AGAIN, a failure or the budget.
    if (s.sent > node.loop_config.max_sends_per_step) bad << " " << s.sent << " sends over the budget;";
    if (s.receive_calls > node.loop_config.max_receives_per_step) bad << " " << s.receive_calls << " receives over the budget;";
    if (!s.receive_closed && s.receive_calls != node.loop_config.max_receives_per_step) bad << " stopped draining early;";
    // A log line (if any) per link error, at WARN or worse.
    if (s.logs > s.link_errors) bad << " " << s.logs << " log lines for " << s.link_errors << " link errors;";
    if (node.ep.port.log != nullptr && s.link_errors > 0 && s.logs == 0) bad << " a link error was not logged;";
    // A refresh is reported, counted and respects the interval.
    if (c.refreshed != (node.loop.totals().refreshes == refreshes_before + 1)) bad << " refresh count;";
    if (c.refreshed) {
      const std::uint64_t now = radio.now;
      if (!node.refresh_times.empty() && now - node.refresh_times.back() < node.loop_config.min_refresh_interval_us)
        bad << " refreshed " << (now - node.refresh_times.back()) << " us after the last one;";
      if (node.robot.ownBlobBytes() == 0) bad << " refreshed before the first share;";
      if (node.loop.totals().last_refresh_status != c.refresh_status) bad << " last_refresh_status;";
      node.refresh_times.push_back(now);
    }
    if (!bad.str().empty()) ep.violation("step at t=" + std::to_string(radio.now) + ":" + bad.str());
    ep.max_sent_in_a_step = std::max(ep.max_sent_in_a_step, s.sent);
    ep.max_received_in_a_step = std::max(ep.max_received_in_a_step, s.received);
    return c;
  }

  void stepAll(std::uint64_t step_us) {
    for (std::size_t r = 0; r < nodes.size(); ++r) step(r);
    radio.now += step_us;
  }

  std::uint32_t ownSequence(std::size_t r) const {
    const comms::Slot* own = nodes[r]->robot.protocol().slots().find(nodes[r]->robot.id());
    return own != nullptr ? own->sequence : 0;
  }

  // Every robot holds every robot's latest blob and its loop has refreshed the map since.
  bool settled() const {
    for (std::size_t r = 0; r < nodes.size(); ++r) {
      const Node& node = *nodes[r];
      if (node.robot.neighborhoodStale()) return false;
      for (std::size_t s = 0; s < nodes.size(); ++s) {
        const comms::Slot* slot = node.robot.protocol().slots().find(nodes[s]->robot.id());
        if (slot == nullptr || ownSequence(s) == 0 || slot->sequence != ownSequence(s)) return false;
      }
    }
    return true;
  }

  // Steps every loop until settled(); false if it takes longer than `max_rounds`.
  bool settle(std::uint64_t step_us, int max_rounds) {
    for (int round = 0; round < max_rounds; ++round) {
      if (settled()) return true;
      stepAll(step_us);
    }
    return settled();
  }

  void checkNoViolations() {
    for (const auto& node : nodes) {
      std::string all;
      for (const std::string& v : node->ep.violations) all += "\n  " + v;
      INFO("robot " << node->ep.index << " (first 20 violations):" << all);
      CHECK(node->ep.violations.empty());
    }
  }

  FakeRadio radio;
  std::vector<std::unique_ptr<Node>> nodes;

 private:
  const sim::Scenario& scenario_;
};

// The neighbourhood map robot `self` should have: the originators' own last blobs, fused directly.
struct DirectMap {
  std::vector<unsigned char> memory;
  neighborhood::NeighborhoodMap map;
  Status status = Status::kNotInitialized;
};

std::unique_ptr<DirectMap> fuseDirectly(Team& team, std::size_t self, const neighborhood::NeighborhoodParams& params) {
  auto out = std::make_unique<DirectMap>();
  const std::uint32_t team_landmarks = team[self].config.team_max_landmarks;
  neighborhood::NeighborhoodConfig config;  // what the Robot derives from its RobotConfig
  config.self_robot_id = team[self].robot.id();
  config.max_graphs = team[self].config.max_slots;
  config.max_graph_landmarks = team_landmarks;
  out->memory.resize(neighborhood::NeighborhoodMap::requiredBytes(config));
  REQUIRE(out->map.init(config, out->memory.data(), out->memory.size()) == Status::kOk);
  std::vector<unsigned char> graph_memory(condensed::CondensedGraph::requiredBytes(team_landmarks) + 64);
  Arena arena(graph_memory.data(), graph_memory.size());
  condensed::CondensedGraph graph;
  REQUIRE(graph.init(arena, team_landmarks) == Status::kOk);
  for (std::size_t s = 0; s < team.size(); ++s) {  // by robot id, as the robot's slots are kept
    const Robot& origin = team[s].robot;
    const comms::Slot* own = origin.protocol().slots().find(origin.id());
    REQUIRE(own != nullptr);
    REQUIRE(wire::decode(own->blob(), &graph) == Status::kOk);
    REQUIRE(out->map.addGraph(graph) == Status::kOk);
  }
  out->status = out->map.solve(params);
  return out;
}

// A team scenario small enough for a Debug + ASan build; noise-free unless asked.
sim::Scenario smallTeam(int robots, int poses, bool noise, std::uint64_t seed) {
  sim::TeamScenarioParams p;
  p.robots = robots;
  p.poses = poses;
  p.landmarks = 40;
  p.field_half_size = 22;
  p.add_noise = noise;
  p.seed = seed;
  return sim::generateTeamScenario(p);
}

std::set<int> landmarksSeen(const sim::Scenario& scenario) {
  std::set<int> ids;
  for (const sim::RobotData& robot : scenario.robots)
    for (const sim::BearingRangeMeasurement& m : robot.measurements) ids.insert(m.landmark);
  return ids;
}

// Tolerances. Noise-free data: the local and neighbourhood solutions are the truth up to the wire
// format, which carries every landmark's linearization point in float32 (an ulp is 1.9e-6 m at
// 16-32 m; the q16 code of R|d moves the estimate by ~2^-15 of a landmark's sigma, far less), and
// the solvers' stopping rules. Measured: worst landmark 1.1e-6 m (double), 5.0e-6 m (float build).
// 1e-4 m leaves 20x to spare in float and is still 1000x below the 0.1 m range noise; a wrong
// frame or a landmark fused from the wrong graph errs by metres.
constexpr double kTruthTolerance = 1e-4;          // metres
constexpr double kTruthAngleTolerance = 1e-5;     // radians (1e-4 m over ~10 m lever arms)
// The same graphs fused in the same order by the same solver: equal to rounding (measured: bitwise).
constexpr double kSameInputTolerance = 1e-9;

void checkMapAgainstTruth(Team& team, std::size_t r, const sim::Scenario& scenario) {
  const neighborhood::NeighborhoodMap& map = team[r].robot.neighborhoodMap();
  const sim::PoseXYT frame_r = scenario.truth.frames[r].pose;  // robot r's map frame in robot 0's frame
  std::set<int> ids;
  double worst = 0;
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    const int id = map.landmarkId(k);
    ids.insert(id);
    REQUIRE(id < static_cast<int>(scenario.truth.landmarks.size()));
    const sim::LandmarkTruth& truth = scenario.truth.landmarks[static_cast<std::size_t>(id)];
    REQUIRE(truth.id == id);
    double x = 0, y = 0;
    sim::pointInFrame(frame_r, truth.x, truth.y, &x, &y);
    const geometry::Point2 p = map.landmarkAt(k);
    worst = std::max(worst, std::hypot(double(p.x) - x, double(p.y) - y));
  }
  INFO("worst landmark error " << worst << " m");
  CHECK(worst < kTruthTolerance);
  CHECK(ids == landmarksSeen(scenario));  // every landmark any robot saw, and nothing else
  for (std::size_t s = 0; s < team.size(); ++s) {
    const Result<geometry::Pose2> frame = map.frameOf(team[s].robot.id());
    REQUIRE(frame.ok());
    const sim::PoseXYT expected = sim::between(frame_r, scenario.truth.frames[s].pose);
    INFO("frame of robot " << s << " in robot " << r << "'s map");
    CHECK(std::fabs(double(frame.value().x()) - expected.x) < kTruthTolerance);
    CHECK(std::fabs(double(frame.value().y()) - expected.y) < kTruthTolerance);
    CHECK(std::fabs(sim::wrapAngle(double(frame.value().theta()) - expected.theta)) < kTruthAngleTolerance);
  }
}

void checkMapAgainstDirectFusion(Team& team, std::size_t r) {
  const neighborhood::NeighborhoodMap& map = team[r].robot.neighborhoodMap();
  const std::unique_ptr<DirectMap> direct = fuseDirectly(team, r, team[r].loop_config.neighborhood);
  REQUIRE(direct->status == Status::kOk);
  REQUIRE(map.numLandmarks() == direct->map.numLandmarks());
  double worst = 0;
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k) {
    REQUIRE(map.landmarkId(k) == direct->map.landmarkId(k));
    worst = std::max(worst, std::hypot(double(map.landmarkAt(k).x - direct->map.landmarkAt(k).x),
                                       double(map.landmarkAt(k).y - direct->map.landmarkAt(k).y)));
  }
  INFO("worst difference to the direct fusion " << worst << " m");
  CHECK(worst <= kSameInputTolerance);
}

// Every robot holds every originator's latest blob, byte for byte.
void checkSlotsHoldLatestBlobs(Team& team) {
  for (std::size_t r = 0; r < team.size(); ++r) {
    const comms::SlotCache& slots = team[r].robot.protocol().slots();
    CHECK(slots.count() == team.size());
    for (std::size_t s = 0; s < team.size(); ++s) {
      INFO("robot " << r << " holding robot " << s << "'s blob");
      const comms::Slot* held = slots.find(team[s].robot.id());
      const comms::Slot* own = team[s].robot.protocol().slots().find(team[s].robot.id());
      REQUIRE(held != nullptr);
      REQUIRE(own != nullptr);
      CHECK(held->sequence == own->sequence);
      CHECK(held->timestamp == own->timestamp);
      REQUIRE(held->length() == own->length());
      CHECK(std::memcmp(held->blob().data(), own->blob().data(), own->length()) == 0);
    }
  }
}

}  // namespace

TEST_CASE("RobotLoops in a chain relay every condensed graph over a lossy fake radio and fuse the truth",
          "[port][robot_loop]") {
  const sim::Scenario scenario = smallTeam(3, 30, /*noise=*/false, 11);
  TeamOptions options;
  options.loop = defaultLoopConfig();
  Team team(scenario, 5, options);
  team.chain();  // a - b - c: a and c never hear each other, b relays
  REQUIRE(!team.radio.linked(0, 2));
  team.radio.loss = 0.2;
  team.radio.loopback = true;

  // The mission: one pose per 0.5 s (5 loop steps of 100 ms), a share every 10 poses and at the end.
  const int poses = static_cast<int>(scenario.robots[0].initial.size());
  for (int k = 0; k < poses; ++k) {
    for (std::size_t r = 0; r < team.size(); ++r) {
      team.feed(r, k);
      if ((k + 1) % 10 == 0 || k == poses - 1) REQUIRE(team[r].robot.share(team.radio.now) == Status::kOk);
    }
    for (int t = 0; t < 5; ++t) team.stepAll(100000);
  }
  REQUIRE(team.settle(100000, 3000));
  team.checkNoViolations();

  CHECK(team.radio.lost > 0);  // the radio did lose datagrams (the protocol re-requested them)
  checkSlotsHoldLatestBlobs(team);
  for (std::size_t r = 0; r < team.size(); ++r) {
    INFO("robot " << r);
    Node& node = team[r];
    CHECK(team.ownSequence(r) >= 3);  // 30 poses, a share every 10: the blobs were replaced on the way
    const port::LoopTotals& totals = node.loop.totals();
    CHECK(totals.last_refresh_status == Status::kOk);
    CHECK(totals.refreshes == node.refresh_times.size());
    CHECK(totals.rejected == 0);     // loss and loopback only: nothing malformed
    CHECK(totals.link_errors == 0);
    CHECK(totals.truncated == 0);
    CHECK(totals.sent == node.ep.sent_ok);
    CHECK(totals.received == node.ep.received_ok);
    CHECK(node.ep.max_send_size <= options.mtu);
    CHECK(node.ep.max_send_size == options.mtu);  // blobs are cut into full-mtu DATA
    CHECK(node.robot.protocol().stats().messages_ignored > 0);  // its own broadcasts came back
    CHECK(node.robot.protocol().stats().messages_dropped == 0);
    const neighborhood::NeighborhoodSummary& summary = node.robot.neighborhoodMap().summary();
    CHECK(summary.status == Status::kOk);
    CHECK(summary.graphs_fused == team.size());
    CHECK(summary.graphs_unanchored == 0);
    checkMapAgainstTruth(team, r, scenario);
    checkMapAgainstDirectFusion(team, r);
  }
}

TEST_CASE("RobotLoop over a busy and failing link: deferred datagrams go out unchanged, failures are counted",
          "[port][robot_loop]") {
  const sim::Scenario scenario = smallTeam(2, 20, /*noise=*/true, 12);
  TeamOptions options;
  options.loop = defaultLoopConfig();
  Team team(scenario, 6, options);
  team.chain();
  // Robot a: a scripted start (two refusals in a row, a failure, a code port.h does not define),
  // then a link that is busy 30 % and failing 10 % of the time. Robot b the same, without a log hook.
  team[0].ep.send_script = {DDFSAM_PORT_AGAIN, DDFSAM_PORT_AGAIN, DDFSAM_PORT_OK, DDFSAM_PORT_ERROR,
                            kUnknownCode,      DDFSAM_PORT_AGAIN, DDFSAM_PORT_ERROR};
  for (std::size_t r = 0; r < team.size(); ++r) {
    team[r].ep.p_send_again = 0.3;
    team[r].ep.p_send_error = 0.1;
  }
  team[1].ep.port.log = nullptr;
  for (std::size_t r = 0; r < team.size(); ++r) {
    team.feedAll(r);
    REQUIRE(team[r].robot.share(team.radio.now) == Status::kOk);
  }
  // The first step: the announce is refused (AGAIN): kept, and nothing else is offered.
  const port::StepCounts first = team.step(0);
  CHECK(first.sent == 0);
  CHECK(first.send_deferred == 1);
  CHECK(team[0].loop.sendPending());
  CHECK(team[0].ep.step.send_calls == 1);
  REQUIRE(team.settle(100000, 3000));
  team.checkNoViolations();

  for (std::size_t r = 0; r < team.size(); ++r) {
    INFO("robot " << r);
    const Node& node = team[r];
    CHECK(node.ep.send_again > 0);
    CHECK(node.ep.send_errors > 0);
    CHECK(node.loop.totals().link_errors == node.ep.send_errors + node.ep.receive_errors);
    CHECK(node.loop.totals().sent == node.ep.sent_ok);
    CHECK(node.robot.neighborhoodMap().summary().graphs_fused == team.size());
  }
  // Robot a logged each failure at WARN or worse (robot b has no log hook and did not crash).
  CHECK(team[0].ep.log_levels.size() == team[0].loop.totals().link_errors);
  for (int level : team[0].ep.log_levels) CHECK(level <= DDFSAM_LOG_WARN);
  checkSlotsHoldLatestBlobs(team);
  for (std::size_t r = 0; r < team.size(); ++r) checkMapAgainstDirectFusion(team, r);
}

TEST_CASE("RobotLoop survives bad received input: garbage, truncated or corrupted messages and odd receive answers",
          "[port][robot_loop]") {
  const sim::Scenario scenario = smallTeam(2, 20, /*noise=*/false, 13);
  TeamOptions options;
  options.loop = defaultLoopConfig();
  Team team(scenario, 7, options);
  team.chain();
  for (std::size_t r = 0; r < team.size(); ++r) {
    team.feedAll(r);
    REQUIRE(team[r].robot.share(team.radio.now) == Status::kOk);
  }
  Node& a = team[0];
  // Robot b announces; robot a gets it behind a scripted TRUNCATED: the loop goes on past it.
  team.step(1);
  REQUIRE(a.ep.inbox.size() >= 1);
  a.ep.receive_script = {{DDFSAM_PORT_TRUNCATED, 0}};
  port::StepCounts c = team.step(0);
  CHECK(c.truncated == 1);
  CHECK(c.received >= 1);
  // A receive failure ends the drain for this step; what waits is taken on the next one.
  team.step(1);
  team.radio.now += 1000000;  // past b's announce interval: something is queued for a
  team.step(1);
  const std::size_t waiting = a.ep.inbox.size();
  REQUIRE(waiting >= 1);
  a.ep.receive_script = {{DDFSAM_PORT_ERROR, 0}};
  c = team.step(0);
  CHECK(c.link_errors == 1);
  CHECK(c.received == 0);
  CHECK(a.ep.inbox.size() == waiting);
  // Broken answers: OK with no bytes, OK with more bytes than the buffer, a code port.h does not
  // define (a link error), and AGAIN although datagrams wait (the loop believes the port).
  a.ep.receive_script = {{DDFSAM_PORT_OK, 0}, {DDFSAM_PORT_OK, options.mtu + 1}, {kUnknownCode, 0}};
  const std::uint32_t messages_before = a.robot.protocol().stats().messages_received;
  c = team.step(0);
  CHECK(c.received == 0);
  CHECK(c.rejected == 0);
  CHECK(c.link_errors == 1);
  CHECK(a.robot.protocol().stats().messages_received == messages_before);  // nothing reached the robot
  a.ep.receive_script = {{DDFSAM_PORT_AGAIN, 0}};
  c = team.step(0);
  CHECK(c.received == 0);
  CHECK(a.ep.inbox.size() == waiting);
  // Then a radio that loses and mangles, until both maps are whole.
  team.radio.loss = 0.1;
  team.radio.mangle_every = 3;
  REQUIRE(team.settle(100000, 3000));
  team.checkNoViolations();

  CHECK(team.radio.mangled > 0);
  for (std::size_t r = 0; r < team.size(); ++r) {
    INFO("robot " << r);
    const Node& node = team[r];
    CHECK(node.ep.mangled >= 4);  // every kind of mangling reached it
    CHECK(node.ep.malformed_received > 0);
    CHECK(node.ep.truncated > 0);
    // Every mangled datagram handed on was refused, and only those: the protocol's own count agrees.
    CHECK(node.loop.totals().rejected == node.ep.malformed_received);
    CHECK(node.robot.protocol().stats().messages_dropped == node.ep.malformed_received);
    CHECK(node.loop.totals().truncated == node.ep.truncated);
    CHECK(node.robot.protocol().stats().blobs_rejected == 0);
  }
  checkSlotsHoldLatestBlobs(team);
  for (std::size_t r = 0; r < team.size(); ++r) {
    checkMapAgainstTruth(team, r, scenario);
    checkMapAgainstDirectFusion(team, r);
  }
}

TEST_CASE("RobotLoop budgets, clock use and refresh policy follow robot_loop.hpp", "[port][robot_loop]") {
  const sim::Scenario scenario = smallTeam(2, 20, /*noise=*/false, 14);
  TeamOptions options;
  options.loop = defaultLoopConfig();
  options.loop.max_sends_per_step = 2;
  options.loop.max_receives_per_step = 3;
  options.loop.min_refresh_interval_us = 2000000;
  Team team(scenario, 8, options);
  team.chain();
  Node& a = team[0];
  Node& b = team[1];

  // No refresh before the first share: there is no own graph to fix the gauge.
  for (int i = 0; i < 3; ++i) team.stepAll(100000);
  CHECK(a.loop.totals().refreshes == 0);
  CHECK(a.loop.totals().last_refresh_status == Status::kNotInitialized);
  CHECK(a.robot.neighborhoodStale());

  // step(now) runs on the caller's clock: no now_us call (Team::step checks the count either way).
  team.feedAll(0);
  team.feedAll(1);
  REQUIRE(a.robot.share(team.radio.now) == Status::kOk);
  REQUIRE(b.robot.share(team.radio.now) == Status::kOk);
  port::StepCounts c = team.step(0, /*port_clock=*/false);
  CHECK(c.refreshed);  // stale, shared, never refreshed: at once
  CHECK(c.refresh_status == Status::kOk);
  CHECK(a.robot.neighborhoodMap().summary().graphs_fused == 1);  // only its own graph so far

  // A receive budget of 3: ten queued datagrams take four steps (3 + 3 + 3 + 1).
  while (!a.ep.inbox.empty()) team.step(0);
  for (int i = 0; i < 10; ++i) a.ep.inbox.push_back(InboxEntry{Bytes{0xC2, 0x01, static_cast<std::uint8_t>(i)}, true});
  std::vector<std::uint32_t> per_step;
  for (int i = 0; i < 4; ++i) per_step.push_back(team.step(0).received);
  CHECK(per_step == std::vector<std::uint32_t>{3, 3, 3, 1});
  CHECK(a.loop.totals().rejected == 10);

  REQUIRE(team.settle(100000, 3000));
  team.checkNoViolations();
  // The send budget of 2 was reached (b served a's requests fragment by fragment) and never passed.
  CHECK(std::max(a.ep.max_sent_in_a_step, b.ep.max_sent_in_a_step) == 2);
  // Refreshes at least min_refresh_interval_us apart (checked at every step), the last one current.
  for (Node* node : {&a, &b}) {
    CHECK(!node->robot.neighborhoodStale());
    CHECK(node->robot.neighborhoodMap().summary().graphs_fused == 2);
    CHECK(node->loop.totals().refreshes == node->refresh_times.size());
  }
  // Quiet again: a stale-free map is not refreshed, however many steps go by.
  const std::uint32_t refreshes = a.loop.totals().refreshes;
  for (int i = 0; i < 30; ++i) team.stepAll(100000);
  CHECK(a.loop.totals().refreshes == refreshes);
  CHECK(a.loop.totals().steps > 30);
}

TEST_CASE("RobotLoop with refresh_when_stale off, no radio hooks, and refreshNow", "[port][robot_loop]") {
  const sim::Scenario scenario = smallTeam(2, 20, /*noise=*/false, 15);
  TeamOptions options;
  options.loop = defaultLoopConfig();
  options.loop.refresh_when_stale = false;
  Team team(scenario, 9, options);
  team.chain();
  for (std::size_t r = 0; r < team.size(); ++r) {
    team.feedAll(r);
    REQUIRE(team[r].robot.share(team.radio.now) == Status::kOk);
  }
  for (int i = 0; i < 200 && team[0].robot.protocol().slots().count() < 2; ++i) team.stepAll(100000);
  REQUIRE(team[0].robot.protocol().slots().count() == 2);
  CHECK(team[0].loop.totals().refreshes == 0);  // stale, but the application refreshes
  CHECK(team[0].robot.neighborhoodStale());
  CHECK(team[0].loop.refreshNow(team.radio.now) == Status::kOk);
  CHECK(team[0].loop.totals().refreshes == 1);
  CHECK(team[0].loop.totals().last_refresh_status == Status::kOk);
  CHECK(!team[0].robot.neighborhoodStale());
  CHECK(team[0].robot.neighborhoodMap().summary().graphs_fused == 2);
  team.checkNoViolations();

  // A port with no radio (send and receive null): steps do nothing but keep the map fresh.
  Node& b = team[1];
  ddfsam_port silent{};
  silent.context = &b.ep;
  silent.now_us = &fakeNowUs;
  port::RobotLoopConfig config = defaultLoopConfig();
  std::vector<std::uint8_t> buffer(port::RobotLoop::bufferBytes(options.mtu));
  port::RobotLoop loop;
  REQUIRE(loop.init(&b.robot, &silent, Span<std::uint8_t>(buffer.data(), buffer.size()), config) == Status::kOk);
  REQUIRE(b.robot.neighborhoodStale());  // its own loop never refreshes (refresh_when_stale off)
  team.radio.now += 3000000;  // past b's announce interval: an ANNOUNCE is due
  const std::uint32_t polled_before = b.robot.protocol().stats().messages_sent;
  b.ep.step = StepRecord{};
  const port::StepCounts c = loop.step();
  CHECK(b.ep.step.now_calls == 1);
  CHECK(c.received == 0);
  CHECK(c.sent == 0);
  CHECK(c.link_errors == 0);
  CHECK(c.tick_status == Status::kOk);
  CHECK(c.refreshed);
  CHECK(c.refresh_status == Status::kOk);
  CHECK(!b.robot.neighborhoodStale());
  CHECK(!loop.step().refreshed);
  CHECK(b.ep.step.now_calls == 2);
  // No radio: the protocol was not polled either (a message taken from tick() would be lost).
  CHECK(b.robot.protocol().stats().messages_sent == polled_before);
  CHECK(team.step(1).sent >= 1);  // ... and the due ANNOUNCE is still there for b's radio loop
}

TEST_CASE("RobotLoop init refuses bad arguments and an uninitialized loop or Robot does nothing", "[port][robot_loop]") {
  const sim::Scenario scenario = smallTeam(2, 10, /*noise=*/false, 16);
  TeamOptions options;
  options.loop = defaultLoopConfig();
  Team team(scenario, 10, options);
  Node& a = team[0];
  std::vector<std::uint8_t> buffer(port::RobotLoop::bufferBytes(options.mtu));
  const Span<std::uint8_t> span(buffer.data(), buffer.size());
  port::RobotLoop loop;
  CHECK(loop.init(nullptr, &a.ep.port, span) == Status::kInvalidArgument);
  CHECK(loop.init(&a.robot, nullptr, span) == Status::kInvalidArgument);
  ddfsam_port no_clock = a.ep.port;
  no_clock.now_us = nullptr;
  CHECK(loop.init(&a.robot, &no_clock, span) == Status::kInvalidArgument);
  CHECK(loop.init(&a.robot, &a.ep.port, Span<std::uint8_t>(buffer.data(), buffer.size() - 1)) == Status::kInvalidArgument);
  CHECK(loop.init(&a.robot, &a.ep.port, Span<std::uint8_t>(nullptr, buffer.size())) == Status::kInvalidArgument);
  // A Robot that was never initialized has no protocol (and no mtu) to run.
  // (The buffer is large enough for any mtu, so that only the Robot is wrong.)
  Robot uninitialized;
  std::vector<std::uint8_t> large(port::RobotLoop::bufferBytes(comms::kMaxMtu));
  CHECK(loop.init(&uninitialized, &a.ep.port, Span<std::uint8_t>(large.data(), large.size())) == Status::kInvalidArgument);

  // After a failed init the loop calls no hook and says so.
  a.ep.step = StepRecord{};
  a.ep.in_step = true;
  const port::StepCounts c = loop.step(team.radio.now);
  a.ep.in_step = false;
  CHECK(c.tick_status == Status::kNotInitialized);
  CHECK(a.ep.step.send_calls + a.ep.step.receive_calls + a.ep.step.now_calls == 0);
  CHECK(loop.refreshNow(team.radio.now) == Status::kNotInitialized);
  CHECK(loop.totals().steps == 0);

  // A good init after the failures works, and a second init starts from scratch.
  REQUIRE(loop.init(&a.robot, &a.ep.port, span) == Status::kOk);
  a.ep.in_step = true;
  (void)loop.step(team.radio.now);
  a.ep.in_step = false;
  CHECK(loop.totals().steps == 1);
  REQUIRE(loop.init(&a.robot, &a.ep.port, span) == Status::kOk);
  CHECK(loop.totals().steps == 0);
  CHECK(!loop.sendPending());
}

namespace {

struct AssertSeen {
  int count = 0;
  void* context = nullptr;
  std::string expression, file;
  int line = 0;
};
AssertSeen g_seen;
std::jmp_buf g_jump;

// assert_failed must not return: this one records the call and jumps back into the test.
void jumpingAssert(void* context, const char* expression, const char* file, int line) {
  ++g_seen.count;
  g_seen.context = context;
  g_seen.expression = expression;
  g_seen.file = file;
  g_seen.line = line;
  std::longjmp(g_jump, 1);
}

}  // namespace

TEST_CASE("routeAsserts sends DDF_ASSERT failures to the port's assert_failed hook", "[port][robot_loop]") {
  int token = 0;
  ddfsam_port p{};
  p.context = &token;
  p.assert_failed = &jumpingAssert;
  const AssertHandler original = setAssertHandler(nullptr);  // nullptr installs the library default
  const AssertHandler library_default = setAssertHandler(original);

  const AssertHandler before = port::routeAsserts(&p);
  CHECK(before == original);
  g_seen = AssertSeen{};
  volatile bool jumped = false;
  if (setjmp(g_jump) == 0) {
    assertFailed("robot != nullptr", "robot_loop_test.cpp", 77);
  } else {
    jumped = true;
  }
  CHECK(jumped);
  CHECK(g_seen.count == 1);
  CHECK(g_seen.context == &token);
  CHECK(g_seen.expression == "robot != nullptr");
  CHECK(g_seen.file == "robot_loop_test.cpp");
  CHECK(g_seen.line == 77);

  // A port without the hook (or none) puts the library default back.
  ddfsam_port no_hook{};
  const AssertHandler routed = port::routeAsserts(&no_hook);  // the trampoline routeAsserts(&p) installed
  CHECK(routed != nullptr);
  CHECK(routed != original);
  CHECK(routed != library_default);
  CHECK(port::routeAsserts(nullptr) == library_default);
  setAssertHandler(original);
}
