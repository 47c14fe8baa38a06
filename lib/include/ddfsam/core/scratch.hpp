// Scratch: one memory region that modules whose work never overlaps take turns in. Inside a Robot,
// local optimization, condensing, marginalization and the neighbourhood solve run one at a time;
// each lays its working memory (linear system, ordering, solver workspace, ...) out afresh at the
// start of its phase, so a Robot costs its persistent state plus its largest phase, not the sum
// (docs/memory.md). What a phase leaves in the region is valid only until the next phase begins:
// epoch() tells a module whether its last phase's results (say, a factorization kept for
// covariance queries) are still there.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/arena.hpp"

namespace ddfsam {

class Scratch {
 public:
  Scratch() = default;
  Scratch(void* base, std::size_t bytes) : base_(base), bytes_(bytes) {}

  /// Starts a phase: an arena over the whole region. Whatever an earlier phase left is forfeit.
  Arena begin() {
    ++epoch_;
    return Arena(base_, bytes_);
  }
  /// Records what the phase that began at `epoch` held alive at its peak (its live high water).
  void recordPeak(std::size_t live_bytes) {
    if (live_bytes > high_water_) high_water_ = live_bytes;
  }

  /// Increases with every begin(): a phase's layout is intact while epoch() is the one it began at.
  std::uint32_t epoch() const { return epoch_; }
  std::size_t bytes() const { return bytes_; }
  bool valid() const { return base_ != nullptr; }
  /// The largest live peak any phase recorded.
  std::size_t highWater() const { return high_water_; }

 private:
  void* base_ = nullptr;
  std::size_t bytes_ = 0;
  std::uint32_t epoch_ = 0;
  std::size_t high_water_ = 0;
};

/// A module's record of its phases in a Scratch: what its layout takes besides the solver
/// workspace, the scratch epoch its last phase began at, and the largest live peaks reached.
class PhaseMeter {
 public:
  /// The phase's layout is `arena` (over the scratch), `workspace_capacity` of it the workspace.
  void begun(const Arena& arena, std::size_t workspace_capacity, std::uint32_t epoch) {
    layout_bytes_ = arena.used() - workspace_capacity;
    epoch_ = epoch;
  }
  /// The phase is over; the solver's live peak in it was `workspace_peak`.
  void ended(Scratch& scratch, std::size_t workspace_peak) {
    const std::size_t live = layout_bytes_ + workspace_peak;
    scratch.recordPeak(live);
    if (live > scratch_high_water_) scratch_high_water_ = live;
    if (workspace_peak > workspace_high_water_) workspace_high_water_ = workspace_peak;
  }
  std::uint32_t epoch() const { return epoch_; }
  std::size_t scratchHighWater() const { return scratch_high_water_; }
  std::size_t workspaceHighWater() const { return workspace_high_water_; }

 private:
  std::size_t layout_bytes_ = 0;
  std::uint32_t epoch_ = 0;
  std::size_t scratch_high_water_ = 0;
  std::size_t workspace_high_water_ = 0;
};

}  // namespace ddfsam
