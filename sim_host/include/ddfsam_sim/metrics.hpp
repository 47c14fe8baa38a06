// Map quality against ground truth.
#pragma once

#include <vector>

#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct MapError {
  double mean = 0;   ///< mean Euclidean landmark error, metres
  double rms = 0;
  double max = 0;
  int matched = 0;   ///< landmarks present in both
  bool ok = false;   ///< false if fewer than 2 landmarks match
};

/// Landmark error after the least-squares rigid alignment of the estimate onto the truth (the
/// gauge of a map is arbitrary, so only its shape is scored).
MapError landmarkErrorAligned(const std::vector<LandmarkTruth>& estimate, const std::vector<LandmarkTruth>& truth);

/// Landmark error with no alignment (both already in the same frame).
MapError landmarkError(const std::vector<LandmarkTruth>& estimate, const std::vector<LandmarkTruth>& truth);

}  // namespace ddfsam::sim
