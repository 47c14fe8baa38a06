// The landmark table of the graphs held, and the frames' initial guess: the paper assumes frames
// come from elsewhere; here each robot's frame is the closed-form rigid alignment of its landmark
// estimates (its graph's linearization point) onto those already in the neighbourhood frame,
// robot by robot in order of overlap, starting from the own graph (the gauge).
#include "ddfsam/geometry/rigid_alignment.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"

namespace ddfsam::neighborhood {

namespace {
constexpr std::uint8_t kUnknown = 0;
constexpr std::uint8_t kInitialized = 1;
}  // namespace

// Merges the graphs' sorted id lists into one sorted table, and points every copy at its entry.
Status NeighborhoodMap::buildLandmarkTable() {
  const std::uint32_t m = config_.max_graph_landmarks;
  std::uint32_t* cursor = merge_cursor_;
  for (std::uint32_t g = 0; g < num_graphs_; ++g) cursor[g] = 0;
  table_size_ = 0;
  while (true) {
    bool any = false;
    LandmarkId next = 0;
    for (std::uint32_t g = 0; g < num_graphs_; ++g) {
      const std::uint32_t c = cursor[g];
      if (c == graphs_[g].numLandmarks()) continue;
      const LandmarkId id = graphs_[g].ids()[c];
      if (!any || id < next) next = id;
      any = true;
    }
    if (!any) break;
    if (table_size_ == max_landmarks_) return Status::kCapacityExceeded;
    const std::uint32_t entry = table_size_++;
    table_ids_[entry] = next;
    table_state_[entry] = kUnknown;
    for (std::uint32_t g = 0; g < num_graphs_; ++g) {
      const std::uint32_t c = cursor[g];
      if (c == graphs_[g].numLandmarks() || graphs_[g].ids()[c] != next) continue;
      copy_landmark_[g * m + c] = entry;
      ++cursor[g];
    }
  }
  return Status::kOk;
}

Status NeighborhoodMap::initializeFrames(const NeighborhoodParams& params) {
  const std::uint32_t m = config_.max_graph_landmarks;
  const int self = findGraph(config_.self_robot_id);
  DDF_ASSERT(self >= 0);
  std::uint8_t* decided = decided_;
  for (std::uint32_t g = 0; g < num_graphs_; ++g) {
    decided[g] = 0;
    frames_[g] = FrameInfo{};
    frames_[g].robot_id = graphs_[g].robot_id;
    frames_[g].status = Status::kDegenerate;
  }
  auto place = [&](std::uint32_t g) {
    const condensed::CondensedGraph& graph = graphs_[g];
    for (std::uint32_t k = 0; k < graph.numLandmarks(); ++k) {
      const std::uint32_t entry = copy_landmark_[g * m + k];
      if (table_state_[entry] != kUnknown) continue;
      const geometry::Point2 local(graph.linearizationPoint()[2 * k], graph.linearizationPoint()[2 * k + 1]);
      table_points_[entry] = frames_[g].frame.transformFrom(local);
      table_state_[entry] = kInitialized;
    }
    decided[g] = 1;
    frames_[g].status = Status::kOk;
  };
  frames_[self].state = FrameState::kGauge;
  frames_[self].frame = geometry::Pose2();
  frames_[self].shared_landmarks = graphs_[self].numLandmarks();
  place(static_cast<std::uint32_t>(self));

  while (true) {
    // The undecided robot sharing most landmarks with the neighbourhood so far (ties: lower id).
    int best = -1;
    std::uint32_t best_shared = 0;
    for (std::uint32_t g = 0; g < num_graphs_; ++g) {
      if (decided[g]) continue;
      std::uint32_t shared = 0;
      for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k)
        shared += table_state_[copy_landmark_[g * m + k]] == kInitialized ? 1 : 0;
      if (best < 0 || shared > best_shared ||
          (shared == best_shared && graphs_[g].robot_id < graphs_[best].robot_id)) {
        best = static_cast<int>(g);
        best_shared = shared;
      }
    }
    if (best < 0 || best_shared < params.min_shared_landmarks) {
      // Whoever is left shares too few landmarks: record how many, for the caller's report.
      for (std::uint32_t g = 0; g < num_graphs_; ++g) {
        if (decided[g]) continue;
        frames_[g].shared_landmarks = 0;
        for (std::uint32_t k = 0; k < graphs_[g].numLandmarks(); ++k)
          frames_[g].shared_landmarks += table_state_[copy_landmark_[g * m + k]] == kInitialized ? 1 : 0;
      }
      break;
    }
    const std::uint32_t g = static_cast<std::uint32_t>(best);
    const condensed::CondensedGraph& graph = graphs_[g];
    std::uint32_t n = 0;
    for (std::uint32_t k = 0; k < graph.numLandmarks(); ++k) {
      const std::uint32_t entry = copy_landmark_[g * m + k];
      if (table_state_[entry] != kInitialized) continue;
      align_a_[n] = geometry::Point2(graph.linearizationPoint()[2 * k], graph.linearizationPoint()[2 * k + 1]);
      align_b_[n] = table_points_[entry];
      ++n;
    }
    frames_[g].shared_landmarks = n;
    geometry::Pose2 frame;
    const Status aligned = geometry::alignRigid2(align_a_, align_b_, nullptr, n, &frame);
    if (aligned != Status::kOk) {
      // Coincident shared landmarks leave the rotation free: this robot cannot be anchored (yet
      // its landmarks may still anchor no one else, so it is simply left out).
      decided[g] = 1;
      frames_[g].status = Status::kDegenerate;
      continue;
    }
    const bool guessed = params.use_frame_guesses && has_guess_[g];
    frames_[g].frame = guessed ? guesses_[g] : frame;
    frames_[g].state = guessed ? FrameState::kGuessed : FrameState::kAligned;
    place(g);
  }
  return Status::kOk;
}

}  // namespace ddfsam::neighborhood
