// A CondensedGraph with its own heap storage, for host code (the library's own objects take
// caller buffers; on the host a std::vector is that buffer, and it keeps its address on move).
#pragma once

#include <cstdint>
#include <vector>

#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::sim {

struct GraphStorage {
  std::vector<unsigned char> buffer;
  condensed::CondensedGraph graph;
  Status init(std::uint32_t capacity) {
    buffer.assign(condensed::CondensedGraph::requiredBytes(capacity), 0);
    Arena arena(buffer.data(), buffer.size());
    return graph.init(arena, capacity);
  }
};

}  // namespace ddfsam::sim
