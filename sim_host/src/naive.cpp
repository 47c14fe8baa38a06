#include "ddfsam_sim/naive.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>

#include "ddfsam/factors/noise.hpp"
#include "ddfsam/geometry/rigid_alignment.hpp"
#include "ddfsam/linear/ordering.hpp"
#include "ddfsam/linear/sparse_qr.hpp"
#include "ddfsam/nonlinear/factor_linearization.hpp"

namespace ddfsam::sim {

using geometry::Point2;
using geometry::Pose2;

namespace {

Pose2 toPose(const PoseXYT& p) { return Pose2(Scalar(p.x), Scalar(p.y), Scalar(p.theta)); }
PoseXYT fromPose(const Pose2& p) { return PoseXYT{double(p.x()), double(p.y()), double(p.theta())}; }

// Landmarks as each robot first sees them from its dead-reckoning estimate, in its own frame.
std::map<int, Point2> firstSightings(const RobotData& robot) {
  std::map<int, Point2> seen;
  for (const BearingRangeMeasurement& m : robot.measurements) {
    if (seen.count(m.landmark) || m.pose < 0 || m.pose >= static_cast<int>(robot.initial.size())) continue;
    factors::BearingRange br;
    if (factors::BearingRange::make(Scalar(m.bearing), Scalar(m.range), Scalar(m.sigma_bearing), Scalar(m.sigma_range),
                                    &br) != Status::kOk)
      continue;
    seen[m.landmark] = br.landmarkFrom(toPose(robot.initial[m.pose]));
  }
  return seen;
}

// The multi-robot graph as an optimizer Problem.
class NaiveProblem {
 public:
  struct Measurement {
    linear::VarIndex pose;
    linear::VarIndex landmark;
    factors::BearingRange factor;
  };
  struct Edge {
    linear::VarIndex from, to;
    factors::BetweenPose2 factor;
  };

  std::vector<std::uint8_t> dims;
  std::vector<Pose2> poses, candidate_poses;        // by pose variable
  std::vector<Point2> points, candidate_points;     // by landmark slot
  std::vector<linear::VarIndex> pose_var;           // pose slot -> variable
  std::vector<linear::VarIndex> point_var;          // landmark slot -> variable
  std::vector<int> var_slot;                        // variable -> slot
  std::vector<std::uint8_t> var_is_pose;
  factors::PriorPose2 anchor;
  std::vector<Edge> edges;
  std::vector<Measurement> measurements;
  factors::RobustKernel robust;
  const linear::LinearSystem* system = nullptr;

  Pose2& poseOf(linear::VarIndex v) { return poses[var_slot[v]]; }
  Point2& pointOf(linear::VarIndex v) { return points[var_slot[v]]; }

  Status linearize(linear::LinearSystem& sys) {
    sys.clearFactors();
    DDF_TRY(nonlinear::addPriorPose2(sys, pose_var[0], anchor, poses[0]));
    for (const Edge& e : edges) DDF_TRY(nonlinear::addBetweenPose2(sys, e.from, e.to, e.factor, poseOf(e.from), poseOf(e.to)));
    for (const Measurement& m : measurements)
      DDF_TRY(nonlinear::addBearingRange(sys, m.pose, m.landmark, m.factor, robust, poseOf(m.pose), pointOf(m.landmark)));
    return Status::kOk;
  }
  Scalar costOf(const std::vector<Pose2>& ps, const std::vector<Point2>& ls) const {
    Scalar total = Scalar(0.5) * anchor.evaluate(ps[0]).squaredNorm();
    for (const Edge& e : edges) total += Scalar(0.5) * e.factor.evaluate(ps[var_slot[e.from]], ps[var_slot[e.to]]).squaredNorm();
    for (const Measurement& m : measurements)
      total += nonlinear::bearingRangeCost(m.factor, robust, ps[var_slot[m.pose]], ls[var_slot[m.landmark]]);
    return total;
  }
  Scalar cost() const { return costOf(poses, points); }
  Status evaluateCandidate(const Scalar* delta, Scalar* out) {
    for (std::size_t v = 0; v < dims.size(); ++v) {
      const Scalar* d = delta + system->offset(static_cast<linear::VarIndex>(v));
      const int slot = var_slot[v];
      if (var_is_pose[v]) candidate_poses[slot] = poses[slot].retract(Vec3(d[0], d[1], d[2]));
      else candidate_points[slot] = Point2(points[slot].x + d[0], points[slot].y + d[1]);
    }
    *out = costOf(candidate_poses, candidate_points);
    return Status::kOk;
  }
  void acceptCandidate() {
    poses.swap(candidate_poses);
    points.swap(candidate_points);
  }
};

}  // namespace

std::vector<FramePose> initialFrames(const Scenario& scenario, bool use_frames_init, std::vector<int>* unplaced) {
  std::vector<FramePose> frames;
  const std::size_t n = scenario.robots.size();
  if (n == 0) return frames;
  std::vector<bool> placed(n, false);
  std::vector<Pose2> frame(n);
  placed[0] = true;
  if (use_frames_init) {
    for (std::size_t k = 1; k < n; ++k)
      for (const FramePose& f : scenario.frames_init)
        if (f.robot == scenario.robots[k].id) {
          frame[k] = toPose(f.pose);
          placed[k] = true;
        }
  }
  std::vector<std::map<int, Point2>> sightings(n);
  for (std::size_t k = 0; k < n; ++k) sightings[k] = firstSightings(scenario.robots[k]);
  // Landmarks placed so far, in robot 0's frame (first placement wins).
  std::map<int, Point2> world;
  auto addToWorld = [&](std::size_t k) {
    for (const auto& [id, p] : sightings[k])
      if (!world.count(id)) world[id] = frame[k].transformFrom(p);
  };
  for (std::size_t k = 0; k < n; ++k)
    if (placed[k]) addToWorld(k);
  while (true) {
    // The unplaced robot sharing the most landmarks with the world goes next.
    std::size_t best = n, best_shared = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (placed[k]) continue;
      std::size_t shared = 0;
      for (const auto& kv : sightings[k]) shared += world.count(kv.first);
      if (shared > best_shared) {
        best = k;
        best_shared = shared;
      }
    }
    if (best == n || best_shared < 2) break;
    std::vector<Point2> a, b;
    for (const auto& [id, p] : sightings[best])
      if (world.count(id)) {
        a.push_back(p);
        b.push_back(world[id]);
      }
    Pose2 t;
    if (geometry::alignRigid2(a.data(), b.data(), nullptr, a.size(), &t) != Status::kOk) break;
    frame[best] = t;
    placed[best] = true;
    addToWorld(best);
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (placed[k]) frames.push_back(FramePose{scenario.robots[k].id, fromPose(frame[k])});
    else if (unplaced != nullptr) unplaced->push_back(scenario.robots[k].id);
  }
  return frames;
}

NaiveResult solveNaive(const Scenario& scenario, const NaiveOptions& options) {
  NaiveResult result;
  const auto start = std::chrono::steady_clock::now();
  if (scenario.robots.empty() || scenario.robots[0].initial.empty()) {
    result.status = Status::kInvalidArgument;
    result.message = "scenario has no robots or robot 0 has no poses";
    return result;
  }
  std::vector<int> unplaced;
  result.frames_used = initialFrames(scenario, options.use_frames_init, &unplaced);
  if (!unplaced.empty()) {
    result.status = Status::kDegenerate;
    result.message = "robot " + std::to_string(unplaced[0]) + " shares fewer than 2 landmarks and has no frames_init guess";
    return result;
  }
  NaiveProblem problem;
  problem.robust = options.robust;
  problem.anchor.measured = Pose2();
  (void)factors::sqrtInformationFromSigmas(Vec3(Scalar(1e-3), Scalar(1e-3), Scalar(1e-3)), &problem.anchor.sqrt_information);
  // Poses: variables in robot order.
  std::vector<std::size_t> first_pose(scenario.robots.size());
  for (std::size_t k = 0; k < scenario.robots.size(); ++k) {
    const RobotData& robot = scenario.robots[k];
    const Pose2 frame = toPose(result.frames_used[k].pose);
    first_pose[k] = problem.poses.size();
    for (const PoseXYT& x : robot.initial) {
      problem.pose_var.push_back(static_cast<linear::VarIndex>(problem.dims.size()));
      problem.var_slot.push_back(static_cast<int>(problem.poses.size()));
      problem.var_is_pose.push_back(1);
      problem.dims.push_back(3);
      problem.poses.push_back(frame.compose(toPose(x)));
    }
  }
  auto fail = [&](Status st, const std::string& why) {
    result.status = st;
    result.message = why;
    return result;
  };
  std::map<int, linear::VarIndex> landmark_var;
  for (std::size_t k = 0; k < scenario.robots.size(); ++k) {
    const RobotData& robot = scenario.robots[k];
    const int np = static_cast<int>(robot.initial.size());
    for (const Odometry& o : robot.odometry) {
      if (o.from < 0 || o.from >= np || o.to < 0 || o.to >= np)
        return fail(Status::kNotFound, "robot " + std::to_string(robot.id) + ": odometry to an unknown pose");
      NaiveProblem::Edge e;
      e.from = problem.pose_var[first_pose[k] + o.from];
      e.to = problem.pose_var[first_pose[k] + o.to];
      e.factor.measured = toPose(o.delta);
      Mat3 info;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) info(r, c) = Scalar(o.info[r][c]);
      const Status st = factors::sqrtInformation3(info, &e.factor.sqrt_information);
      if (st != Status::kOk) return fail(st, "robot " + std::to_string(robot.id) + ": odometry information not positive definite");
      problem.edges.push_back(e);
    }
    for (const BearingRangeMeasurement& m : robot.measurements) {
      if (m.pose < 0 || m.pose >= np) return fail(Status::kNotFound, "robot " + std::to_string(robot.id) + ": measurement from an unknown pose");
      NaiveProblem::Measurement meas;
      const Status st = factors::BearingRange::make(Scalar(m.bearing), Scalar(m.range), Scalar(m.sigma_bearing),
                                                    Scalar(m.sigma_range), &meas.factor);
      if (st != Status::kOk || !(m.range > 0)) continue;  // nothing to learn from a zero range
      meas.pose = problem.pose_var[first_pose[k] + m.pose];
      auto it = landmark_var.find(m.landmark);
      if (it == landmark_var.end()) {
        const linear::VarIndex v = static_cast<linear::VarIndex>(problem.dims.size());
        it = landmark_var.emplace(m.landmark, v).first;
        problem.point_var.push_back(v);
        problem.var_slot.push_back(static_cast<int>(problem.points.size()));
        problem.var_is_pose.push_back(0);
        problem.dims.push_back(2);
        problem.points.push_back(meas.factor.landmarkFrom(problem.poseOf(meas.pose)));
      }
      meas.landmark = it->second;
      problem.measurements.push_back(meas);
    }
  }
  problem.candidate_poses = problem.poses;
  problem.candidate_points = problem.points;

  // Buffers sized from the problem.
  const std::uint32_t nv = static_cast<std::uint32_t>(problem.dims.size());
  linear::LinearSystemCapacity cap;
  cap.max_variables = nv;
  cap.max_factors = static_cast<std::uint32_t>(1 + problem.edges.size() + problem.measurements.size());
  cap.max_keys = 1 + 2 * static_cast<std::uint32_t>(problem.edges.size() + problem.measurements.size());
  cap.max_scalars = 12 + 21 * problem.edges.size() + 12 * problem.measurements.size();
  std::uint32_t total_dim = 0;
  for (std::uint8_t d : problem.dims) total_dim += d;
  std::vector<unsigned char> fixed(linear::LinearSystem::requiredBytes(cap) + 2 * sizeof(std::uint32_t) * nv +
                                   linear::MinimumDegree::requiredBytes(cap) +
                                   nonlinear::LmWorkspace::requiredBytes(total_dim) + 1024);
  Arena arena(fixed.data(), fixed.size());
  linear::LinearSystem system;
  linear::Ordering ordering;
  linear::MinimumDegree md;
  nonlinear::LmWorkspace ws;
  Status st = system.init(arena, cap);
  if (st == Status::kOk) st = ordering.init(arena, nv);
  if (st == Status::kOk) st = md.init(arena, cap);
  if (st == Status::kOk) st = ws.init(arena, total_dim);
  if (st == Status::kOk) st = system.setVariables(Span<const std::uint8_t>(problem.dims.data(), nv));
  problem.system = &system;
  if (st == Status::kOk) st = problem.linearize(system);
  if (st == Status::kOk) st = md.compute(system, {}, &ordering);
  if (st != Status::kOk) return fail(st, "building the naive problem failed");
  // The solver's workspace depends on fill; start generous and grow on kOutOfMemory.
  std::size_t workspace = std::size_t(16) << 20;
  bool linearized = true;  // by the ordering step above
  while (true) {
    linear::SparseQrCapacity qr_cap;
    qr_cap.max_variables = nv;
    qr_cap.max_factors = cap.max_factors;
    qr_cap.workspace_bytes = workspace;
    // Uninitialized on purpose: the solver never reads what it has not written, and zero-filling
    // (and faulting in) megabytes of workspace on every solve would cost more than ordering.
    const std::size_t qr_bytes = linear::SparseQr::requiredBytes(qr_cap);
    std::unique_ptr<unsigned char[]> qr_buffer(new unsigned char[qr_bytes]);
    Arena qr_arena(qr_buffer.get(), qr_bytes);
    linear::SparseQr solver;
    st = solver.init(qr_arena, qr_cap);
    if (st != Status::kOk) return fail(st, "solver init failed");
    const auto saved_poses = problem.poses;
    const auto saved_points = problem.points;
    result.summary = nonlinear::optimizeLm(problem, options.lm, system, ordering, solver, ws, linearized);
    linearized = false;  // a retry after kOutOfMemory starts from the restored estimate
    result.solver_high_water_bytes = solver.workspaceHighWater();
    if (result.summary.status != Status::kOutOfMemory || workspace > (std::size_t(1) << 31)) break;
    problem.poses = saved_poses;
    problem.points = saved_points;
    workspace *= 4;
  }
  result.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  result.status = result.summary.status;
  if (result.status != Status::kOk) result.message = std::string("optimizer: ") + statusName(result.status);
  result.variables = nv;
  result.factors = cap.max_factors;
  result.rows = 3 + 3 * problem.edges.size() + 2 * problem.measurements.size();
  for (std::size_t k = 0; k < scenario.robots.size(); ++k) {
    std::vector<PoseXYT> ps;
    for (std::size_t i = 0; i < scenario.robots[k].initial.size(); ++i) ps.push_back(fromPose(problem.poses[first_pose[k] + i]));
    result.poses.push_back(ps);
  }
  for (const auto& [id, v] : landmark_var) {
    const Point2& p = problem.pointOf(v);
    result.landmarks.push_back(LandmarkTruth{static_cast<std::uint16_t>(id), double(p.x), double(p.y)});
  }
  return result;
}

}  // namespace ddfsam::sim
