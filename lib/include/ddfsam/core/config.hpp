// Config: the capacities that size every buffer of the library, set once before init.
// Nothing grows after init; exceeding a capacity returns kCapacityExceeded.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ddfsam {

/// Global landmark id, shared by the whole team (data association is known).
using LandmarkId = std::uint16_t;

struct Config {
  /// Poses one robot keeps in its local map (pose 0 included).
  std::uint32_t max_poses = 256;
  /// Distinct landmarks one robot keeps in its local map.
  std::uint32_t max_landmarks = 64;
  /// Bearing-range measurements one robot keeps in its local map.
  std::uint32_t max_measurements = 2048;
  /// Bearing-range measurements one pose may have (0: no limit beyond max_measurements). Only
  /// tightens the memory bound (a burst of measurements on one pose needs a taller dense block);
  /// addBearingRange beyond it returns kCapacityExceeded.
  std::uint32_t max_measurements_per_pose = 0;
  /// Bytes of the sparse solver's workspace (conditionals, pending factors, the dense block being
  /// eliminated). 0 (the default) selects the bound of docs/memory.md: enough for every mission
  /// within the other capacities, because a solve whose minimum-degree ordering would need more
  /// falls back to an ordering whose need that bound covers by construction. A smaller figure
  /// gives up that guarantee (a solve may then fail with kOutOfMemory).
  std::size_t solver_workspace_bytes = 0;
  /// Always eliminate in the fallback ordering (poses in order, then the landmarks), whose memory
  /// the default workspace bound covers, instead of minimum degree: the same solution, usually
  /// slower; for tests of the bound and for ports that want every solve's memory fixed.
  bool bounded_ordering = false;
  /// Window mode of the local map. false (batch, the default): addPose on a map that holds
  /// max_poses poses returns kCapacityExceeded. true (sliding window): addPose first marginalizes
  /// the oldest pose into a dense Gaussian prior on the next pose and the landmarks it touches,
  /// so the map keeps accepting data with flat memory and per-update cost; the linearization
  /// point of what was marginalized is frozen (docs/design.md, "Bounded local window"). Needs
  /// max_poses >= 2; landmarks are never marginalized, so max_landmarks bounds the mission's.
  bool sliding_window = false;
  /// Sliding window only: landmarks the marginal prior may cover. It is dense, about
  /// sizeof(Scalar) * (3 + 2 L)^2 bytes in the map and again in the linear system. 0 means
  /// max_landmarks. A marginalization that would exceed it fails with kCapacityExceeded (addPose
  /// then changes nothing).
  std::uint32_t max_prior_landmarks = 0;
  /// Sliding window only: a new landmark that would exceed max_landmarks first retires the
  /// landmark observed longest ago among those no measurement in the window references any more
  /// (its information leaves the map: it is marginalized out of the prior, exactly, so the other
  /// estimates do not change; docs/memory.md says what the team loses). With none to retire, or
  /// false, the new landmark is kCapacityExceeded. Batch maps never retire.
  bool retire_landmarks = true;
};

}  // namespace ddfsam
