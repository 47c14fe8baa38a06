// libFuzzer target: arbitrary bytes into wire::decode (ddfsam/wire/blob.hpp) with a graph of
// capacity 64. Besides "no crash, no sanitizer report, never a read past the input", it checks
// what decode promises: a failure names its check and leaves the graph untouched; a success
// yields strictly increasing ids, finite values and a positive diagonal; and decoding is a fixed
// point of encoding: the decoded graph, re-encoded at the blob's precision, needs no deflation
// and decodes to the very same graph, bit for bit (for f32 and f16 even to the same bytes).
// Every input is tried twice: as it is, and with its payload length and checksum rewritten to
// match, so that mutations reach the payload checks behind the CRC. Built and run by
// tests/fuzz/run_fuzzers.sh, not by CMake.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/wire/blob.hpp"

using ddfsam::Arena;
using ddfsam::Scalar;
using ddfsam::Span;
using ddfsam::Status;
using ddfsam::condensed::CondensedGraph;
namespace wire = ddfsam::wire;

namespace {

constexpr std::uint32_t kCapacity = 64;

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_blob_decode: broken promise: %s\n", what);
    std::abort();
  }
}

struct OwnedGraph {
  OwnedGraph() : storage(CondensedGraph::requiredBytes(kCapacity)), arena(storage.data(), storage.size()) {
    check(graph.init(arena, kCapacity) == Status::kOk, "init");
  }
  std::vector<std::uint8_t> storage;
  Arena arena;
  CondensedGraph graph;
};

bool sameScalars(const Scalar* a, const Scalar* b, std::size_t n) {
  return n == 0 || std::memcmp(a, b, n * sizeof(Scalar)) == 0;
}

bool sameGraph(const CondensedGraph& a, const CondensedGraph& b) {
  const std::uint32_t n = a.numLandmarks();
  return n == b.numLandmarks() && a.robot_id == b.robot_id && a.sequence == b.sequence &&
         a.timestamp == b.timestamp && std::memcmp(a.ids(), b.ids(), n * sizeof(ddfsam::LandmarkId)) == 0 &&
         sameScalars(a.linearizationPoint(), b.linearizationPoint(), a.dim()) &&
         sameScalars(a.packedR(), b.packedR(), CondensedGraph::packedSize(n)) && sameScalars(a.d(), b.d(), a.dim());
}

bool finite(Scalar x) { return x - x == x - x; }

void checkDecoded(const CondensedGraph& g) {
  const std::uint32_t n = g.numLandmarks();
  check(n <= kCapacity, "count within capacity");
  for (std::uint32_t k = 1; k < n; ++k) check(g.ids()[k - 1] < g.ids()[k], "ids strictly increasing");
  for (std::uint32_t j = 0; j < g.dim(); ++j)
    check(finite(g.linearizationPoint()[j]) && finite(g.d()[j]), "finite point and d");
  for (std::size_t k = 0; k < CondensedGraph::packedSize(n); ++k) check(finite(g.packedR()[k]), "finite R");
  for (std::uint32_t i = 0; i < g.dim(); ++i) check(g.R(i, i) > 0, "positive diagonal");
}

OwnedGraph& target() {
  static OwnedGraph graph;
  return graph;
}
OwnedGraph& again() {
  static OwnedGraph graph;
  return graph;
}

void tryBlob(const std::uint8_t* data, std::size_t size) {
  OwnedGraph& out = target();
  const std::vector<std::uint8_t> before_storage = out.storage;
  const std::uint32_t before_n = out.graph.numLandmarks();
  const std::uint16_t before_robot = out.graph.robot_id;
  const std::uint32_t before_sequence = out.graph.sequence;
  const std::uint64_t before_timestamp = out.graph.timestamp;

  const Span<const std::uint8_t> in(data, size);
  wire::DecodeError why = wire::DecodeError::kNone;
  const Status status = wire::decode(in, &out.graph, &why);
  if (status != Status::kOk) {
    check(why != wire::DecodeError::kNone, "a failure names its check");
    check(out.storage == before_storage && out.graph.numLandmarks() == before_n &&
              out.graph.robot_id == before_robot && out.graph.sequence == before_sequence &&
              out.graph.timestamp == before_timestamp,
          "a failed decode leaves the graph unchanged");
    return;
  }
  check(why == wire::DecodeError::kNone, "success reports no error");
  checkDecoded(out.graph);

  wire::BlobHeader header;
  check(wire::peekHeader(in, &header) == Status::kOk, "a decodable blob has a readable header");
  check(header.total_bytes == size, "header size");
  std::vector<std::uint8_t> blob(wire::encodedSize(out.graph.numLandmarks(), header.precision));
  std::size_t written = 0;
  wire::EncodeInfo info;
  const Status encoded =
      wire::encode(out.graph, header.precision, Span<std::uint8_t>(blob.data(), blob.size()), &written, &info);
  check(encoded == Status::kOk, "a decoded graph re-encodes");
  check(written <= blob.size(), "written within encodedSize");
  check(info.deflation == 0, "a decoded graph needs no deflation");
  if (header.precision != wire::Precision::kQuant16)
    check(written == size && std::memcmp(blob.data(), data, size) == 0, "fixed-size codes re-encode to the same bytes");

  OwnedGraph& second = again();
  check(wire::decode(Span<const std::uint8_t>(blob.data(), written), &second.graph) == Status::kOk,
        "the re-encoded blob decodes");
  check(sameGraph(out.graph, second.graph), "decode(encode(decoded)) == decoded");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tryBlob(data, size);
  if (size >= wire::kHeaderBytes + wire::kChecksumBytes) {
    std::vector<std::uint8_t> sealed(data, data + size);
    const std::size_t payload = size - wire::kHeaderBytes - wire::kChecksumBytes;
    for (int k = 0; k < 4; ++k) sealed[24 + k] = static_cast<std::uint8_t>(payload >> (8 * k));
    const std::uint32_t crc = wire::crc32c(Span<const std::uint8_t>(sealed.data(), size - wire::kChecksumBytes));
    for (int k = 0; k < 4; ++k) sealed[size - 4 + k] = static_cast<std::uint8_t>(crc >> (8 * k));
    tryBlob(sealed.data(), sealed.size());
  }
  return 0;
}
