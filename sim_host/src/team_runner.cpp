#include "ddfsam_sim/team_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <set>

#include "ddfsam/robot.hpp"
#include "ddfsam_sim/capacities.hpp"
#include "ddfsam_sim/load_local_map.hpp"

namespace ddfsam::sim {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::uint64_t micros(double seconds) { return static_cast<std::uint64_t>(std::llround(seconds * 1e6)); }

// One robot of the run: its Robot on its own buffer, and how to feed it step by step.
struct Member {
  std::vector<unsigned char> buffer;
  Robot robot;
  RobotConfig config;
  const RobotData* data = nullptr;
  std::vector<const Odometry*> next;  // next[k]: odometry k -> k + 1
  std::size_t measurement = 0;        // next measurement to feed
  int next_step = 0;                  // next step of its mission to feed
  bool alive = true;
  bool failed = false;                // its data could not be fed: out for good
  bool has_map = false;
  int last_refresh_step = -1000000;
  CapacityExceeded exceeded;          // what feed() ran into, when it returned kCapacityExceeded
};

// Feeds pose `k` (its odometry from k - 1 first) and the measurements taken there. On
// kCapacityExceeded, m.exceeded names the capacity.
Status feed(Member& m, int k) {
  if (k > 0) {
    const Odometry& o = *m.next[k - 1];
    Mat3 info;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) info(r, c) = static_cast<Scalar>(o.info[r][c]);
    const auto added = m.robot.addPose(geometry::Pose2(Scalar(o.delta.x), Scalar(o.delta.y), Scalar(o.delta.theta)), info);
    if (!added.ok()) {
      if (added.status() == Status::kCapacityExceeded) m.exceeded = poseCapacityExceeded(m.config.local, m.robot.localMap(), k);
      return added.status();
    }
  }
  const std::vector<BearingRangeMeasurement>& ms = m.data->measurements;
  std::uint32_t of_pose = 0;  // measurements added to pose k
  for (; m.measurement < ms.size() && ms[m.measurement].pose == k; ++m.measurement) {
    const BearingRangeMeasurement& b = ms[m.measurement];
    if (!(b.range > 0)) continue;  // says nothing (the other loaders skip it too)
    const Status st = m.robot.addBearingRange(static_cast<local::PoseIndex>(k), b.landmark, Scalar(b.bearing),
                                              Scalar(b.range), Scalar(b.sigma_bearing), Scalar(b.sigma_range));
    if (st == Status::kCapacityExceeded)
      m.exceeded = measurementCapacityExceeded(m.config.local, m.robot.localMap(), b.landmark, of_pose, k);
    if (st != Status::kOk) return st;
    ++of_pose;
  }
  return Status::kOk;
}

bool prepare(const Scenario& scenario, const TeamRunOptions& options, std::vector<std::unique_ptr<Member>>* members,
             std::string* error) {
  if (scenario.truth.poses.size() != scenario.robots.size()) {
    *error = "the radio needs true positions: the scenario has no truth poses for every robot";
    return false;
  }
  const Capacities& capacities = options.ddf.capacities;
  std::uint32_t team_landmarks = 1;
  std::set<int> all_landmarks;
  for (const RobotData& r : scenario.robots) {
    team_landmarks = std::max(team_landmarks, configFor(r, capacities).max_landmarks);
    for (const BearingRangeMeasurement& m : r.measurements) all_landmarks.insert(m.landmark);
  }
  // Planned landmark capacities leave the neighbourhood map to them too (0: the library's default,
  // slots x landmarks); otherwise it holds the scenario's landmarks.
  const bool planned_landmarks = capacities.landmarks > 0 || capacities.neighborhood_landmarks > 0;
  const int team = static_cast<int>(scenario.robots.size());
  for (std::size_t r = 0; r < scenario.robots.size(); ++r) {
    const RobotData& data = scenario.robots[r];
    if (scenario.truth.poses[r].size() < data.initial.size()) {
      *error = "robot " + std::to_string(data.id) + ": fewer truth poses than poses";
      return false;
    }
    auto m = std::make_unique<Member>();
    m->data = &data;
    m->next.assign(data.initial.size() > 0 ? data.initial.size() - 1 : 0, nullptr);
    for (const Odometry& o : data.odometry)
      if (o.from >= 0 && o.to == o.from + 1 && o.to < static_cast<int>(data.initial.size())) m->next[o.from] = &o;
    for (std::size_t k = 0; k < m->next.size(); ++k)
      if (m->next[k] == nullptr) {
        *error = "robot " + std::to_string(data.id) + ": no odometry from pose " + std::to_string(k);
        return false;
      }
    for (std::size_t i = 1; i < data.measurements.size(); ++i)
      if (data.measurements[i].pose < data.measurements[i - 1].pose) {
        *error = "robot " + std::to_string(data.id) + ": measurements are not sorted by pose";
        return false;
      }
    RobotConfig& config = m->config;
    config.robot_id = static_cast<std::uint16_t>(data.id);
    config.local = configFor(data, capacities);
    config.local.max_landmarks = team_landmarks;  // one capacity for the whole team
    config.team_max_landmarks = team_landmarks;
    config.max_slots = static_cast<std::uint32_t>(options.slots > 0 ? options.slots : team);
    config.neighborhood_max_landmarks =
        planned_landmarks ? capacities.neighborhood_landmarks : static_cast<std::uint32_t>(all_landmarks.size());
    config.precision = options.ddf.precision;
    config.protocol.mtu = static_cast<std::uint32_t>(options.radio.mtu);
    config.protocol.announce_interval_us = options.announce_interval_us;
    // A re-request waits for a few fragments' air time: a server broadcasts each fragment once for
    // all its requesters (docs/protocol.md), so silence that long means loss. Longer timeouts let
    // the next share supersede a transfer before its repairs finish (measured at 50% loss).
    const double fragment_air = double(options.radio.mtu) / options.radio.bandwidth_bytes_per_s;
    config.protocol.retry_timeout_us =
        std::max<std::uint64_t>(micros(4 * fragment_air + 2 * options.radio.latency_s), 100000);
    m->buffer.assign(Robot::requiredBytes(config), 0);
    if (m->buffer.empty() || m->robot.init(config, m->buffer.data(), m->buffer.size()) != Status::kOk) {
      *error = "robot " + std::to_string(data.id) + ": cannot configure a Robot for it (the library refuses its " +
               "capacities: max_poses " + std::to_string(config.local.max_poses) + ", max_landmarks " +
               std::to_string(config.local.max_landmarks) + ", max_measurements " +
               std::to_string(config.local.max_measurements) + ", slots " + std::to_string(config.max_slots) + ")";
      return false;
    }
    m->robot.localMap().setRobustKernel(options.ddf.robust);
    members->push_back(std::move(m));
  }
  for (const auto* events : {&options.kills, &options.rejoins})
    for (const KillEvent& event : *events) {
      bool found = false;
      for (const RobotData& r : scenario.robots) found = found || r.id == event.robot;
      if (!found) {
        *error = std::string(events == &options.kills ? "--kill " : "--rejoin ") + std::to_string(event.robot) + "@" +
                 std::to_string(event.step) + ": no such robot";
        return false;
      }
    }
  return true;
}

void refresh(Member& m, const TeamRunOptions& options, DdfRobotOutcome* out, int step) {
  const Clock::time_point start = Clock::now();
  const Status st = m.robot.refreshNeighborhood(options.ddf.neighborhood);
  out->neighborhood_ms = msSince(start);
  m.last_refresh_step = step;
  ++out->refreshes;
  const neighborhood::NeighborhoodMap& map = m.robot.neighborhoodMap();
  out->status = st;
  if (st == Status::kCapacityExceeded) {
    // The slots hold graphs within K and the team's landmarks (the protocol and the validator see
    // to that): what overflowed is the table of distinct landmarks. The robot goes on.
    const std::uint64_t capacity = m.config.neighborhood_max_landmarks != 0
                                       ? m.config.neighborhood_max_landmarks
                                       : std::uint64_t(m.config.max_slots) * m.config.team_max_landmarks;
    out->exceeded_capacity = "neighborhood_max_landmarks";
    out->message = "robot " + std::to_string(m.data->id) + ": capacity exceeded: neighborhood_max_landmarks = " +
                   std::to_string(capacity) + " (the " + std::to_string(m.robot.protocol().slots().count()) +
                   " graphs held at step " + std::to_string(step) + " have more distinct landmarks than that)";
    return;
  }
  if (st != Status::kOk && st != Status::kNotFound) {
    out->message = "robot " + std::to_string(m.data->id) + ": neighbourhood solve: " + statusName(st);
    return;
  }
  if (st != Status::kOk) return;  // no own graph yet
  m.has_map = true;
  out->message.clear();
  out->exceeded_capacity.clear();
  out->neighborhood_iterations = map.summary().iterations;
  out->neighborhood_cost = double(map.summary().final_cost);
  out->max_constraint_violation = double(map.summary().max_constraint_violation);
  out->graphs_fused = map.summary().graphs_fused;
  out->graphs_unanchored = map.summary().graphs_unanchored;
  out->landmarks.clear();
  for (std::uint32_t k = 0; k < map.numLandmarks(); ++k)
    out->landmarks.push_back(LandmarkTruth{map.landmarkId(k), double(map.landmarkAt(k).x), double(map.landmarkAt(k).y)});
  out->frames.clear();
  for (std::uint32_t g = 0; g < map.numGraphs(); ++g) {
    const neighborhood::FrameInfo info = map.frame(g);
    if (info.state == neighborhood::FrameState::kUnanchored) continue;
    out->frames.push_back(FramePose{info.robot_id, PoseXYT{double(info.frame.x()), double(info.frame.y()), double(info.frame.theta())}});
  }
}

void recordSlots(const Robot& robot, DdfRobotOutcome* out) {
  const comms::SlotCache& slots = robot.protocol().slots();
  out->slots_held = slots.count();
  out->slots.clear();
  for (std::uint32_t i = 0; i < slots.count(); ++i)
    out->slots.push_back(DdfRobotOutcome::HeldSlot{slots.slot(i).robot_id, slots.slot(i).sequence, slots.slot(i).timestamp});
  if (const comms::Slot* own = slots.find(robot.id())) out->last_sequence = own->sequence;
}

std::uint64_t fnv1a(std::uint64_t hash, const std::uint8_t* bytes, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) hash = (hash ^ bytes[i]) * 1099511628211ull;
  return hash;
}

}  // namespace

bool parseKill(const std::string& text, KillEvent* out, std::string* error) {
  return parseRobotAtStep(text, "--kill", out, error);
}

bool hasEvent(const std::vector<KillEvent>& events, int robot, int step) {
  for (const KillEvent& e : events)
    if (e.robot == robot && e.step == step) return true;
  return false;
}

bool parseRobotAtStep(const std::string& text, const char* option, KillEvent* out, std::string* error) {
  const std::size_t at = text.find('@');
  auto integer = [](const std::string& s, int* v) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) return false;
    *v = std::stoi(s);
    return true;
  };
  KillEvent kill;
  if (at == std::string::npos || !integer(text.substr(0, at), &kill.robot) || !integer(text.substr(at + 1), &kill.step)) {
    if (error != nullptr) *error = std::string(option) + " expects ROBOT@STEP (two non-negative integers), got '" + text + "'";
    return false;
  }
  *out = kill;
  return true;
}

TeamRunResult runDdfTeam(const Scenario& scenario, const TeamRunOptions& options) {
  TeamRunResult result;
  result.air_hash = 1469598103934665603ull;
  std::string error;
  if (options.share_every < 1 || options.ticks_per_step < 1 || !(options.step_seconds > 0) ||
      !(options.drain_seconds >= 0) || !validateRadioParams(options.radio, &error)) {
    result.status = Status::kInvalidArgument;
    result.message = error.empty() ? "bad team run options" : error;
    return result;
  }
  std::vector<std::unique_ptr<Member>> members;
  if (!prepare(scenario, options, &members, &result.message)) {
    result.status = Status::kInvalidArgument;
    return result;
  }
  const int n = static_cast<int>(members.size());
  result.robots.resize(members.size());
  int mission_steps = 0;
  for (int r = 0; r < n; ++r) {
    result.robots[r].id = members[r]->data->id;
    result.robots[r].buffer_bytes = members[r]->buffer.size();
    result.configs.push_back(members[r]->config);
    mission_steps = std::max(mission_steps, static_cast<int>(members[r]->data->initial.size()));
  }
  const int total_steps = mission_steps + static_cast<int>(std::ceil(options.drain_seconds / options.step_seconds));
  Radio radio(n, options.radio, options.seed);
  radio.setLinkLogEnabled(true);
  std::vector<std::uint8_t> out(options.radio.mtu);
  const double tick = options.step_seconds / options.ticks_per_step;

  auto deliver = [&](double now) {
    for (const Delivery& d : radio.deliverUntil(now)) {
      Member& m = *members[d.receiver];
      if (m.alive) (void)m.robot.onMessage(Span<const std::uint8_t>(d.bytes.data(), d.bytes.size()), micros(now));
    }
  };

  for (int step = 0; step < total_steps; ++step) {
    const double t = step * options.step_seconds;
    for (int r = 0; r < n; ++r) {
      Member& m = *members[r];
      if (m.alive && hasEvent(options.kills, m.data->id, step)) {
        deliver(t);  // what was due before the death still arrives
        radio.setAlive(r, false);
        m.alive = false;
        result.robots[r].killed_at_step = step;
        recordSlots(m.robot, &result.robots[r]);
      } else if (!m.alive && !m.failed && hasEvent(options.rejoins, m.data->id, step)) {
        radio.setAlive(r, true);
        m.alive = true;
        result.robots[r].rejoined_at_step = step;
      }
    }
    for (int r = 0; r < n; ++r) {
      Member& m = *members[r];
      DdfRobotOutcome& o = result.robots[r];
      const int poses = static_cast<int>(m.data->initial.size());
      if (!m.alive || step >= poses) continue;
      // Every step up to this one: one normally, the logged backlog after a rejoin.
      Status fed = Status::kOk;
      for (; fed == Status::kOk && m.next_step <= step; ++m.next_step) fed = feed(m, m.next_step);
      if (fed != Status::kOk) {
        o.status = fed;
        if (fed == Status::kCapacityExceeded) {
          o.exceeded_capacity = m.exceeded.capacity;
          o.message = "robot " + std::to_string(m.data->id) + ": " + m.exceeded.message;
        } else {
          o.message = "robot " + std::to_string(m.data->id) + ": step " + std::to_string(m.next_step - 1) + ": " +
                      statusName(fed);
        }
        m.alive = false;  // it cannot go on: off the air for good
        m.failed = true;
        radio.setAlive(r, false);
        continue;
      }
      if ((step + 1) % options.share_every != 0 && step != poses - 1) continue;
      Clock::time_point start = Clock::now();
      const Status optimized = m.robot.optimizeLocal();
      o.local_ms = msSince(start);
      o.local_iterations = m.robot.lastLocalSummary().iterations;
      if (optimized != Status::kOk) continue;  // keep the previous blob; try again next time
      start = Clock::now();
      if (m.robot.publish(micros(t)) == Status::kOk) {
        o.condense_ms = msSince(start);
        o.blob_bytes = m.robot.ownBlobBytes();
        ++o.shares;
      }
    }
    for (int r = 0; r < n; ++r) {
      const std::vector<PoseXYT>& truth = scenario.truth.poses[r];
      const PoseXYT& p = truth[std::min<std::size_t>(static_cast<std::size_t>(step), truth.size() - 1)];
      radio.setPosition(r, p.x, p.y);
    }
    radio.recordLinks(t);
    for (int k = 0; k < options.ticks_per_step; ++k) {
      const double now = t + k * tick;
      deliver(now);
      for (int r = 0; r < n; ++r) {
        Member& m = *members[r];
        // Keep the transmitter busy until the next tick: messages queue behind each other.
        while (m.alive && radio.transmitterFreeAt(r) < now + tick) {
          std::size_t written = 0;
          if (m.robot.tick(micros(now), Span<std::uint8_t>(out.data(), out.size()), &written) != Status::kOk || written == 0)
            break;
          if (radio.send(r, out.data(), written, now)) result.air_hash = fnv1a(result.air_hash, out.data(), written);
        }
      }
    }
    // A changed neighbourhood is re-solved, at most once per share period (and at the end).
    for (int r = 0; r < n; ++r) {
      Member& m = *members[r];
      if (m.alive && m.robot.neighborhoodStale() && step - m.last_refresh_step >= options.share_every)
        refresh(m, options, &result.robots[r], step);
    }
  }
  result.mission_seconds = total_steps * options.step_seconds;
  for (int r = 0; r < n; ++r) {
    Member& m = *members[r];
    DdfRobotOutcome& o = result.robots[r];
    if (m.alive && m.robot.neighborhoodStale()) refresh(m, options, &o, total_steps);
    if (m.alive) recordSlots(m.robot, &o);
    const RadioNodeCounters& counters = radio.counters(r);
    o.bytes_sent = counters.bytes_sent;
    o.bytes_received = counters.bytes_received;
    o.messages_lost = counters.messages_lost;
    o.messages_dropped = m.robot.protocol().stats().messages_dropped;
    o.scratch_high_water = m.robot.scratchHighWater();
    // A sliding window holds its last poses only: firstPose() onwards.
    const local::LocalMap& map = m.robot.localMap();
    for (local::PoseIndex k = map.firstPose(); k < map.nextPoseIndex(); ++k) {
      const geometry::Pose2 p = map.pose(k).value();
      o.local_poses.push_back(PoseXYT{double(p.x()), double(p.y()), double(p.theta())});
    }
    if (!m.has_map && !m.alive && !m.failed) {
      // A scheduled death before the first share: nothing failed, there is just no map to show.
      o.status = Status::kOk;
      o.message = "robot " + std::to_string(m.data->id) + ": died before it had a neighbourhood map";
    } else if (!m.has_map && o.status == Status::kOk) {
      o.status = Status::kNotFound;
      o.message = "robot " + std::to_string(m.data->id) + ": never had a neighbourhood map (no blob of its own)";
    }
    if (o.status != Status::kOk && result.status == Status::kOk) result.status = o.status;
  }
  result.bytes_total = radio.bytesTotal();
  result.links = radio.linkLog();
  return result;
}

}  // namespace ddfsam::sim
