#include "methods.hpp"

#include <algorithm>
#include <cstdio>
#include <utility>
#include <vector>

#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"

namespace ddfsam::sim::cli {

namespace {

// Naive over the radio: every raw measurement flooded and relayed; each robot then solves what it
// holds. The method line shows robot 0's solve, the slowest robot's solve time and the mean error.
MethodOutcome runNaiveOverRadio(const Scenario& scenario, const RunOptions& options) {
  std::printf("[naive] over the radio: every measurement flooded to every robot ...\n");
  std::fflush(stdout);
  TeamRunOptions team = options.team;
  team.ddf.robust = options.robust;
  NaiveTeamResult run = runNaiveTeam(scenario, team);
  MethodOutcome o;
  o.name = "naive";
  o.status = run.status;
  o.radio = true;
  o.bytes_total = run.bytes_total;
  o.mission_seconds = run.mission_seconds;
  if (!run.message.empty()) std::fprintf(stderr, "[naive] %s\n", run.message.c_str());
  double error_sum = 0;
  int error_count = 0;
  for (const NaiveRobotOutcome& robot : run.robots) {
    o.total_ms = std::max(o.total_ms, robot.solve_ms);
    const MapError error = landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks);
    o.naive_robot_errors.push_back(error);
    if (error.ok) error_sum += error.mean, ++error_count;
    if (robot.status != Status::kOk)
      std::fprintf(stderr, "[naive] robot %d: %s %s\n", robot.id, statusName(robot.status), robot.message.c_str());
  }
  if (!run.robots.empty()) {
    o.landmarks = run.robots.front().landmarks;
    o.iterations = run.robots.front().iterations;
    o.final_cost = run.robots.front().final_cost;
  }
  if (error_count > 0) {
    o.error_aligned = o.naive_robot_errors.front();
    o.error_aligned.mean = error_sum / error_count;
  }
  o.naive_robots = std::move(run.robots);
  return o;
}

}  // namespace

MethodOutcome runNaive(const Scenario& scenario, const RunOptions& options) {
  std::size_t poses = 0;
  for (const RobotData& r : scenario.robots) poses += r.initial.size();
  std::printf("[naive] solving %zu robots, %zu poses in one graph ...\n", scenario.robots.size(), poses);
  std::fflush(stdout);
  if (options.radio) return runNaiveOverRadio(scenario, options);
  NaiveOptions naive_options;
  naive_options.robust = options.robust;
  const NaiveResult result = solveNaive(scenario, naive_options);
  MethodOutcome o;
  o.name = "naive";
  o.status = result.status;
  o.total_ms = result.total_ms;
  o.iterations = result.summary.iterations;
  o.final_cost = double(result.summary.final_cost);
  o.landmarks = result.landmarks;
  o.poses = result.poses;
  o.error_aligned = landmarkErrorAligned(result.landmarks, scenario.truth.landmarks);
  if (result.status != Status::kOk)
    std::fprintf(stderr, "[naive] failed: %s (%s)\n", statusName(result.status), result.message.c_str());
  return o;
}

// The team's DDF result as one method line: its map and cost are robot 0's (the naive solve's
// frame too), its time the slowest robot's own work (robots compute in parallel), its error the
// mean of every robot's map error. Every robot's side goes to metrics.json under ddf.robots[].
MethodOutcome runDdf(const Scenario& scenario, const RunOptions& options) {
  std::printf("[ddf] %zu robots: local SAM, condense, %s blobs to every robot, neighbourhood maps ...\n",
              scenario.robots.size(), wire::precisionName(options.precision));
  std::fflush(stdout);
  DdfOptions ddf_options;
  ddf_options.robust = options.robust;
  ddf_options.precision = options.precision;
  ddf_options.use_frames_init = options.ddf_frames_init;
  ddf_options.capacities = options.capacities;
  DdfResult result;
  MethodOutcome o;
  if (options.radio) {
    TeamRunOptions team = options.team;
    team.ddf = ddf_options;
    std::printf("[ddf] over the radio: range %g m, %g B/s, mtu %zu, loss %g, latency %g s; share every %d steps, K = %d\n",
                team.radio.range_m, team.radio.bandwidth_bytes_per_s, team.radio.mtu, team.radio.loss,
                team.radio.latency_s, team.share_every, team.slots > 0 ? team.slots : int(scenario.robots.size()));
    std::fflush(stdout);
    TeamRunResult run = runDdfTeam(scenario, team);
    if (!run.message.empty()) std::fprintf(stderr, "[ddf] %s\n", run.message.c_str());
    result.status = run.status;
    result.robots = std::move(run.robots);
    o.bytes_total = run.bytes_total;
    o.links = std::move(run.links);
    o.mission_seconds = run.mission_seconds;
    o.radio = true;
  } else {
    result = runDdfDirect(scenario, ddf_options);
  }
  o.name = "ddf";
  o.status = result.status;
  double error_sum = 0;
  int error_count = 0;
  for (DdfRobotOutcome& robot : result.robots) {
    const double robot_ms = robot.local_ms + robot.condense_ms + robot.encode_ms + robot.decode_ms + robot.neighborhood_ms;
    o.total_ms = std::max(o.total_ms, robot_ms);
    o.iterations = std::max(o.iterations, robot.neighborhood_iterations);
    const MapError error = landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks);
    if (error.ok) {
      error_sum += error.mean;
      ++error_count;
    }
    o.ddf_robot_errors.push_back(error);
    if (robot.status != Status::kOk) std::fprintf(stderr, "[ddf] %s\n", robot.message.c_str());
  }
  if (!result.robots.empty()) {
    const DdfRobotOutcome& first = result.robots.front();
    o.landmarks = first.landmarks;
    o.final_cost = first.neighborhood_cost;
    // Trajectories in robot 0's map: each fused robot's local poses through its frame there.
    for (std::size_t r = 0; r < result.robots.size(); ++r) {
      std::vector<PoseXYT> poses;
      for (const FramePose& frame : first.frames) {
        if (frame.robot != result.robots[r].id) continue;
        const geometry::Pose2 f(Scalar(frame.pose.x), Scalar(frame.pose.y), Scalar(frame.pose.theta));
        for (const PoseXYT& p : result.robots[r].local_poses) {
          const geometry::Pose2 world = f.compose(geometry::Pose2(Scalar(p.x), Scalar(p.y), Scalar(p.theta)));
          poses.push_back(PoseXYT{double(world.x()), double(world.y()), double(world.theta())});
        }
      }
      o.poses.push_back(poses);
    }
  }
  if (error_count > 0) {
    // The method's error: mean over robots of each robot's mean (rms and max: the worst robot).
    o.error_aligned.ok = true;
    o.error_aligned.mean = error_sum / error_count;
    for (const MapError& e : o.ddf_robot_errors) {
      if (!e.ok) continue;
      o.error_aligned.rms = std::max(o.error_aligned.rms, e.rms);
      o.error_aligned.max = std::max(o.error_aligned.max, e.max);
      o.error_aligned.matched = std::max(o.error_aligned.matched, e.matched);
    }
  }
  o.ddf_robots = std::move(result.robots);
  return o;
}

}  // namespace ddfsam::sim::cli
