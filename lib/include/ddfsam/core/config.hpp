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
  /// Bytes of the sparse solver's workspace (factors, conditionals, scratch). 0 selects a bound
  /// that holds any elimination order of the largest problem the other capacities allow (dense
  /// fill); measure the high-water mark on your data and set it lower on a small target.
  std::size_t solver_workspace_bytes = 0;
};

}  // namespace ddfsam
