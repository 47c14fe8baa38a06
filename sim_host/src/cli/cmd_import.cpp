// `ddfsam_sim import`: real datasets to scenario directories.
#include <cstdio>
#include <cstring>
#include <string>

#include "args.hpp"
#include "commands.hpp"
#include "ddfsam_sim/importers.hpp"
#include "ddfsam_sim/scenario_io.hpp"

namespace ddfsam::sim::cli {

namespace {

void printHelp() {
  std::printf(
      "usage: ddfsam_sim import mrclam SRC_DIR --out DIR\n"
      "       ddfsam_sim import victoria FILE --robots N --out DIR\n"
      "  mrclam: an MRCLAM dataset folder (Barcodes.dat, RobotN_*.dat); landmark sightings only,\n"
      "          a pose per measurement time and at least one per second, truth when present.\n"
      "  victoria: Victoria Park (GTSAM's text) cut into N consecutive robots, each in its own frame.\n");
}

int report(bool ok, const std::string& error, const Scenario& scenario, const ImportStats& stats, const std::string& out) {
  if (!ok) {
    std::fprintf(stderr, "ddfsam_sim import: %s\n", error.c_str());
    return 2;
  }
  std::string write_error;
  if (!writeScenarioDir(scenario, out, &write_error)) {
    std::fprintf(stderr, "ddfsam_sim import: %s\n", write_error.c_str());
    return 2;
  }
  std::printf("imported %d robots, %d poses, %d landmark sightings (skipped %d robot sightings, %d unknown barcodes) -> %s\n",
              stats.robots, stats.poses, stats.landmark_sightings, stats.robot_sightings_skipped,
              stats.unknown_barcodes_skipped, out.c_str());
  return 0;
}

}  // namespace

int cmdImport(int argc, char** argv) {
  Args args(argc, argv, 2);
  args.option("out");
  args.option("robots");
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim import: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    printHelp();
    return 0;
  }
  const auto& pos = args.positionals();
  if (pos.size() != 2 || !args.has("out")) {
    std::fprintf(stderr, "ddfsam_sim import: needs a format, a source and --out DIR (try --help)\n");
    return 2;
  }
  Scenario scenario;
  ImportStats stats;
  std::string error;
  if (pos[0] == "mrclam") {
    if (args.has("robots")) {
      std::fprintf(stderr, "ddfsam_sim import mrclam: --robots is for victoria\n");
      return 2;
    }
    const bool ok = importMrclam(pos[1], &scenario, &error, &stats);
    return report(ok, error, scenario, stats, args.str("out", ""));
  }
  if (pos[0] == "victoria") {
    long long robots = 0;
    if (!args.has("robots") || !args.integer("robots", 1, 1000, &robots)) {
      std::fprintf(stderr, "ddfsam_sim import victoria: %s\n", args.error().empty() ? "needs --robots N" : args.error().c_str());
      return 2;
    }
    const bool ok = importVictoria(pos[1], static_cast<int>(robots), &scenario, &error, &stats);
    return report(ok, error, scenario, stats, args.str("out", ""));
  }
  std::fprintf(stderr, "ddfsam_sim import: unknown format '%s' (mrclam or victoria)\n", pos[0].c_str());
  return 2;
}

}  // namespace ddfsam::sim::cli
