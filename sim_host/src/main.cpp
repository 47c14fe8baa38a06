// ddfsam_sim: the host harness's command line. Commands are in src/cli/.
#include <cstdio>
#include <cstring>

#include "cli/commands.hpp"

namespace {

void printUsage() {
  std::printf(
      "usage: ddfsam_sim [COMMAND] [options]   (every command takes --help)\n"
      "\n"
      "  (none)     generate the default team scenario, run every method, print a summary,\n"
      "             write everything under ./ddfsam_out/\n"
      "  generate   write a generated scenario directory        (generate --out DIR [params])\n"
      "  run        solve a scenario directory, write metrics   (run --scenario DIR --out DIR)\n"
      "  import     convert a real dataset to a scenario         (import mrclam|victoria ...)\n"
      "  local      one robot's local SAM on a generated circle (the library's core loop)\n"
      "  blob       condense a robot to the wire format, or inspect a blob (blob encode|inspect)\n"
      "  footprint  the memory one Robot needs for given capacities, region by region\n"
      "\n"
      "exit codes: 0 success, 1 solver failure (or a robot stopped by a capacity), 2 bad input\n");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ddfsam::sim::cli;
  if (argc < 2) return cmdDefault(argc, argv);
  const char* cmd = argv[1];
  if (!std::strcmp(cmd, "--help") || !std::strcmp(cmd, "-h") || !std::strcmp(cmd, "help")) {
    printUsage();
    return 0;
  }
  if (!std::strcmp(cmd, "generate")) return cmdGenerate(argc, argv);
  if (!std::strcmp(cmd, "run")) return cmdRun(argc, argv);
  if (!std::strcmp(cmd, "import")) return cmdImport(argc, argv);
  if (!std::strcmp(cmd, "local")) return cmdLocal(argc, argv);
  if (!std::strcmp(cmd, "blob")) return cmdBlob(argc, argv);
  if (!std::strcmp(cmd, "footprint")) return cmdFootprint(argc, argv);
  if (cmd[0] == '-') return cmdDefault(argc, argv);  // options of the default run
  std::fprintf(stderr, "ddfsam_sim: unknown command '%s' (try --help)\n", cmd);
  return 2;
}
