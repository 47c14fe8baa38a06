// `ddfsam_sim blob`: condensed graphs as the bytes robots exchange.
//   blob encode --scenario DIR --robot R --out FILE [--precision f32|f16|q16] [--robust ...]
//   blob inspect FILE
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/local/local_map.hpp"
#include "ddfsam/wire/blob.hpp"
#include "ddfsam_sim/load_local_map.hpp"
#include "ddfsam_sim/scenario_io.hpp"
#include "options.hpp"

namespace ddfsam::sim::cli {

namespace {

// A radio blob is kilobytes; refusing larger files bounds what inspect allocates.
constexpr std::size_t kMaxBlobFileBytes = std::size_t(4) << 20;

void printHelp() {
  std::printf(
      "usage: ddfsam_sim blob encode --scenario DIR --robot R --out FILE [--precision f32|f16|q16]\n"
      "                             [--robust huber:K|cauchy:K|none]\n"
      "       ddfsam_sim blob inspect FILE\n"
      "  encode: optimizes robot R's local map, condenses it (every pose eliminated) and writes the\n"
      "          blob (default precision q16; docs/wire-format.md).\n"
      "  inspect: prints the header fields, landmark count and sizes; exit 0 for a valid blob, 2 with\n"
      "           one line naming what is wrong otherwise.\n");
}

int encodeBlob(Args& args) {
  std::string error;
  wire::Precision precision = wire::kDefaultPrecision;
  long long robot_index = 0;
  factors::RobustKernel robust;
  if (!args.has("scenario") || !args.has("robot") || !args.has("out") || args.positionals().size() != 1) {
    std::fprintf(stderr, "ddfsam_sim blob encode: needs --scenario DIR --robot R --out FILE (try --help)\n");
    return 2;
  }
  if (!args.integer("robot", 0, 65535, &robot_index)) {
    std::fprintf(stderr, "ddfsam_sim blob encode: %s\n", args.error().c_str());
    return 2;
  }
  if (!parsePrecision(args.str("precision", "q16"), &precision)) {
    std::fprintf(stderr, "ddfsam_sim blob encode: --precision expects f32, f16 or q16, got '%s'\n",
                 args.str("precision", "").c_str());
    return 2;
  }
  if (!parseRobust(args.str("robust", "none"), &robust, &error)) {
    std::fprintf(stderr, "ddfsam_sim blob encode: %s\n", error.c_str());
    return 2;
  }
  Scenario scenario;
  ParseError parse_error;
  if (!readScenarioDir(args.str("scenario", ""), &scenario, &parse_error)) {
    std::fprintf(stderr, "ddfsam_sim blob encode: %s\n", parse_error.str().c_str());
    return 2;
  }
  if (robot_index >= static_cast<long long>(scenario.robots.size())) {
    std::fprintf(stderr, "ddfsam_sim blob encode: --robot %lld: the scenario has %zu robots\n", robot_index,
                 scenario.robots.size());
    return 2;
  }
  const RobotData& robot = scenario.robots[static_cast<std::size_t>(robot_index)];
  const Config config = configFor(robot);
  std::vector<unsigned char> buffer(local::LocalMap::requiredBytes(config));
  local::LocalMap map;
  Status st = map.init(config, buffer.data(), buffer.size());
  if (st == Status::kOk) st = loadRobotIntoLocalMap(robot, map, &error);
  if (st != Status::kOk) {
    std::fprintf(stderr, "ddfsam_sim blob encode: %s\n", error.empty() ? statusName(st) : error.c_str());
    return 2;
  }
  map.setRobustKernel(robust);
  std::printf("[local] robot %d: %u poses, %u landmarks, %u measurements ...\n", robot.id, map.numPoses(),
              map.numLandmarks(), map.numMeasurements());
  const nonlinear::LmSummary summary = map.optimize();
  if (summary.status != Status::kOk) {
    std::fprintf(stderr, "ddfsam_sim blob encode: local optimization failed: %s\n", statusName(summary.status));
    return 1;
  }
  std::vector<unsigned char> graph_buffer(condensed::CondensedGraph::requiredBytes(map.numLandmarks()));
  Arena arena(graph_buffer.data(), graph_buffer.size());
  condensed::CondensedGraph graph;
  st = graph.init(arena, map.numLandmarks());
  if (st == Status::kOk) st = map.condense(static_cast<std::uint16_t>(robot.id), 0, &graph);
  if (st != Status::kOk) {
    std::fprintf(stderr, "ddfsam_sim blob encode: condense failed: %s\n", statusName(st));
    return 1;
  }
  std::vector<std::uint8_t> bytes(wire::encodedSize(graph.numLandmarks(), precision));
  std::size_t written = 0;
  wire::EncodeInfo info;
  st = wire::encode(graph, precision, Span<std::uint8_t>(bytes.data(), bytes.size()), &written, &info);
  if (st != Status::kOk) {
    std::fprintf(stderr, "ddfsam_sim blob encode: encode failed: %s\n", statusName(st));
    return 1;
  }
  const std::string out = args.str("out", "");
  std::ofstream file(out, std::ios::binary);
  file.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(written));
  if (!file) {
    std::fprintf(stderr, "ddfsam_sim blob encode: cannot write %s\n", out.c_str());
    return 2;
  }
  const std::size_t dense = 4 * (graph.dim() * (graph.dim() + 1) / 2 + graph.dim());
  std::printf("wrote %s: robot %d, sequence %u, %u landmarks, %s, %zu bytes (%.1f%% of dense float32 [R|d], %zu), "
              "deflation %.3g\n",
              out.c_str(), robot.id, graph.sequence, graph.numLandmarks(), wire::precisionName(precision), written,
              100.0 * double(written) / double(dense), dense, double(info.deflation));
  return 0;
}

int inspectBlob(const std::vector<std::string>& pos) {
  if (pos.size() != 2) {
    std::fprintf(stderr, "ddfsam_sim blob inspect: needs exactly one FILE (try --help)\n");
    return 2;
  }
  const std::string& path = pos[1];
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    std::fprintf(stderr, "%s: cannot open\n", path.c_str());
    return 2;
  }
  std::vector<std::uint8_t> bytes;
  char c;
  while (file.get(c)) {
    if (bytes.size() == kMaxBlobFileBytes) {
      std::fprintf(stderr, "%s: larger than %zu bytes: not a blob\n", path.c_str(), kMaxBlobFileBytes);
      return 2;
    }
    bytes.push_back(static_cast<std::uint8_t>(c));
  }
  const Span<const std::uint8_t> in(bytes.data(), bytes.size());
  wire::BlobHeader header;
  wire::DecodeError why = wire::DecodeError::kNone;
  if (wire::peekHeader(in, &header, &why) != Status::kOk) {
    std::fprintf(stderr, "%s: invalid blob: %s\n", path.c_str(), wire::decodeErrorName(why));
    return 2;
  }
  std::vector<unsigned char> graph_buffer(condensed::CondensedGraph::requiredBytes(header.num_landmarks));
  Arena arena(graph_buffer.data(), graph_buffer.size());
  condensed::CondensedGraph graph;
  if (graph.init(arena, header.num_landmarks) != Status::kOk || wire::decode(in, &graph, &why) != Status::kOk) {
    std::fprintf(stderr, "%s: invalid blob: %s\n", path.c_str(), wire::decodeErrorName(why));
    return 2;
  }
  const std::size_t dim = graph.dim();
  const std::size_t dense = 4 * (dim * (dim + 1) / 2 + dim);
  std::printf("%s: valid ddfsam blob\n", path.c_str());
  std::printf("  version      %u\n  precision    %s\n  robot id     %u\n  sequence     %u\n  timestamp    %llu\n",
              header.version, wire::precisionName(header.precision), header.robot_id, header.sequence,
              static_cast<unsigned long long>(header.timestamp));
  std::printf("  landmarks    %u (ids %u..%u)\n", graph.numLandmarks(), graph.numLandmarks() ? graph.ids()[0] : 0,
              graph.numLandmarks() ? graph.ids()[graph.numLandmarks() - 1] : 0);
  std::printf("  bytes        %zu total = %zu header + %u payload + %zu checksum\n", bytes.size(), wire::kHeaderBytes,
              header.payload_bytes, wire::kChecksumBytes);
  std::printf("  vs dense f32 %.1f%% of %zu bytes for [R|d]\n", 100.0 * double(bytes.size()) / double(dense), dense);
  return 0;
}

}  // namespace

int cmdBlob(int argc, char** argv) {
  Args args(argc, argv, 2);
  args.option("scenario");
  args.option("robot");
  args.option("out");
  args.option("precision");
  args.option("robust");
  if (!args.parse()) {
    std::fprintf(stderr, "ddfsam_sim blob: %s\n", args.error().c_str());
    return 2;
  }
  if (args.helpRequested()) {
    printHelp();
    return 0;
  }
  const auto& pos = args.positionals();
  if (!pos.empty() && pos[0] == "encode") return encodeBlob(args);
  if (!pos.empty() && pos[0] == "inspect") return inspectBlob(pos);
  std::fprintf(stderr, "ddfsam_sim blob: expects encode or inspect (try --help)\n");
  return 2;
}

}  // namespace ddfsam::sim::cli
