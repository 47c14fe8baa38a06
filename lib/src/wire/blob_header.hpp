// The 28-byte blob header (docs/wire-format.md, "Header"): written by encode(), parsed and checked
// by decode() and peekHeader(). The payload lengths it is checked against live here too, so
// encodedSize() and the decoder can never disagree about them. Private to lib/src/wire.
#pragma once

#include <cstddef>

#include "byte_io.hpp"
#include "ddfsam/condensed/condensed_graph.hpp"
#include "ddfsam/wire/blob.hpp"

namespace ddfsam::wire::detail {

bool validPrecision(Precision p);

// The header of `graph` at `precision`, with a payload length of 0 (patched once it is known).
void writeHeader(ByteWriter& w, const condensed::CondensedGraph& graph, Precision precision);
void patchPayloadLength(ByteWriter& w, std::uint32_t payload_bytes);

// Checks magic, version, flags, precision and the payload length against the count (checks 2-7
// of docs/wire-format.md, "Decoding"), then fills *h. `in` may be longer than the header.
DecodeError parseHeader(Span<const std::uint8_t> in, BlobHeader* h);

}  // namespace ddfsam::wire::detail
