// The naive baseline over the radio: the same stepping as team_runner.cpp, with NaiveFloodNode in
// place of the Robot, then one naive solve per robot of what it received.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/naive_flood.hpp"
#include "ddfsam_sim/team_runner.hpp"

namespace ddfsam::sim {

namespace {

std::uint64_t fnv1a(std::uint64_t hash, const std::vector<std::uint8_t>& bytes) {
  for (std::uint8_t b : bytes) hash = (hash ^ b) * 1099511628211ull;
  return hash;
}

}  // namespace

NaiveTeamResult runNaiveTeam(const Scenario& scenario, const TeamRunOptions& options, bool solve_every_robot) {
  NaiveTeamResult result;
  result.air_hash = 1469598103934665603ull;
  std::string error;
  if (options.ticks_per_step < 1 || !(options.step_seconds > 0) || !(options.drain_seconds >= 0) ||
      !validateRadioParams(options.radio, &error)) {
    result.status = Status::kInvalidArgument;
    result.message = error.empty() ? "bad team run options" : error;
    return result;
  }
  if (scenario.truth.poses.size() != scenario.robots.size()) {
    result.status = Status::kInvalidArgument;
    result.message = "the radio needs true positions: the scenario has no truth poses for every robot";
    return result;
  }
  const int n = static_cast<int>(scenario.robots.size());
  std::vector<int> ids;
  for (const RobotData& r : scenario.robots) ids.push_back(r.id);
  std::vector<NaiveFloodNode> nodes;
  std::vector<std::vector<const Odometry*>> next(n);
  std::vector<std::size_t> cursor(n, 0);
  std::vector<int> next_step(n, 0);
  std::vector<bool> alive(n, true);
  std::size_t records_total = 0;
  int mission_steps = 0;
  for (int r = 0; r < n; ++r) {
    NaiveFloodConfig config;
    config.self = ids[r];
    config.robot_ids = ids;
    config.mtu = options.radio.mtu;
    config.summary_interval_s = double(options.announce_interval_us) * 1e-6;
    if (!validateNaiveFloodConfig(config, &error)) {
      result.status = Status::kInvalidArgument;
      result.message = error;
      return result;
    }
    nodes.emplace_back(config);
    const RobotData& data = scenario.robots[r];
    next[r].assign(data.initial.empty() ? 0 : data.initial.size() - 1, nullptr);
    for (const Odometry& o : data.odometry)
      if (o.from >= 0 && o.to == o.from + 1 && o.to < static_cast<int>(data.initial.size())) next[r][o.from] = &o;
    records_total += next[r].size() + data.measurements.size();
    mission_steps = std::max(mission_steps, static_cast<int>(data.initial.size()));
  }
  result.robots.resize(n);
  for (int r = 0; r < n; ++r) result.robots[r].id = ids[r], result.robots[r].records_total = records_total;

  const int total_steps = mission_steps + static_cast<int>(std::ceil(options.drain_seconds / options.step_seconds));
  Radio radio(n, options.radio, options.seed);
  const double tick = options.step_seconds / options.ticks_per_step;
  auto deliver = [&](double now) {
    for (const Delivery& d : radio.deliverUntil(now))
      if (alive[d.receiver]) nodes[d.receiver].onMessage(d.bytes.data(), d.bytes.size(), now);
  };
  std::vector<std::uint8_t> message;
  for (int step = 0; step < total_steps; ++step) {
    const double t = step * options.step_seconds;
    for (int r = 0; r < n; ++r) {
      if (alive[r] && hasEvent(options.kills, ids[r], step)) {
        deliver(t);
        radio.setAlive(r, false);
        alive[r] = false;
        result.robots[r].killed_at_step = step;
      } else if (!alive[r] && hasEvent(options.rejoins, ids[r], step)) {
        radio.setAlive(r, true);
        alive[r] = true;
        result.robots[r].rejoined_at_step = step;
      }
    }
    for (int r = 0; r < n; ++r) {
      const RobotData& data = scenario.robots[r];
      if (!alive[r]) continue;
      // Every step up to this one: one normally, the logged backlog after a rejoin.
      for (; next_step[r] <= step && next_step[r] < static_cast<int>(data.initial.size()); ++next_step[r]) {
        const int k = next_step[r];
        if (k > 0 && next[r][k - 1] != nullptr) nodes[r].appendOwnOdometry(*next[r][k - 1]);
        for (; cursor[r] < data.measurements.size() && data.measurements[cursor[r]].pose == k; ++cursor[r])
          nodes[r].appendOwnMeasurement(data.measurements[cursor[r]]);
      }
    }
    for (int r = 0; r < n; ++r) {
      const std::vector<PoseXYT>& truth = scenario.truth.poses[r];
      const PoseXYT& p = truth[std::min<std::size_t>(static_cast<std::size_t>(step), truth.size() - 1)];
      radio.setPosition(r, p.x, p.y);
    }
    for (int k = 0; k < options.ticks_per_step; ++k) {
      const double now = t + k * tick;
      deliver(now);
      for (int r = 0; r < n; ++r)
        while (alive[r] && radio.transmitterFreeAt(r) < now + tick && nodes[r].poll(now, &message))
          if (radio.send(r, message.data(), message.size(), now)) result.air_hash = fnv1a(result.air_hash, message);
    }
  }
  result.mission_seconds = total_steps * options.step_seconds;
  result.bytes_total = radio.bytesTotal();
  for (int r = 0; r < n; ++r) {
    NaiveRobotOutcome& o = result.robots[r];
    const RadioNodeCounters& counters = radio.counters(r);
    o.bytes_sent = counters.bytes_sent;
    o.bytes_received = counters.bytes_received;
    o.messages_lost = counters.messages_lost;
    o.messages_dropped = nodes[r].stats().messages_dropped;
    for (int origin : ids) o.records_held += nodes[r].recordsHeld(origin);
    if (!solve_every_robot && r > 0) continue;
    const Scenario known = nodes[r].knownScenario(scenario);
    const auto start = std::chrono::steady_clock::now();
    NaiveOptions naive_options;
    naive_options.robust = options.ddf.robust;
    const NaiveResult solved = solveNaive(known, naive_options);
    o.solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    o.iterations = solved.summary.iterations;
    o.final_cost = double(solved.summary.final_cost);
    o.status = solved.status;
    o.message = solved.message;
    o.landmarks = solved.landmarks;
    if (o.status != Status::kOk && result.status == Status::kOk) result.status = o.status;
  }
  return result;
}

}  // namespace ddfsam::sim
