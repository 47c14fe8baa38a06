// Real-data importers: MRCLAM (UTIAS multi-robot dataset folders) and Victoria Park (GTSAM's
// preprocessed text), converted to the Scenario model. Formats and pitfalls:
// ../shared/data/README.md.
#pragma once

#include <string>

#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

struct ImportStats {
  int robots = 0;
  int poses = 0;                 ///< over all robots
  int landmark_sightings = 0;    ///< bearing-range measurements kept
  int robot_sightings_skipped = 0;
  int unknown_barcodes_skipped = 0;
  int odometry_rows = 0;
};

/// MRCLAM dataset folder (Barcodes.dat, Landmark_Groundtruth.dat, RobotN_{Odometry,Measurement,
/// Groundtruth}.dat). Landmark observations only; a pose at each measurement time and at least one
/// per second; odometry integrated from the commanded velocities with an information matrix that
/// shrinks with the motion; truth from the ground-truth files (landmark truth alone without them);
/// frames_init from perturbed ground truth, or from aligning shared landmarks when there is none.
bool importMrclam(const std::string& src_dir, Scenario* out, std::string* error, ImportStats* stats = nullptr);

/// Victoria Park (ODOMETRY / LANDMARK lines) cut into `robots` consecutive pieces, each a robot in
/// its own frame (its first pose at its origin).
bool importVictoria(const std::string& file, int robots, Scenario* out, std::string* error,
                    ImportStats* stats = nullptr);

}  // namespace ddfsam::sim
