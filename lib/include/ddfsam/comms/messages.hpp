// The three radio messages of the comms protocol (ANNOUNCE, REQUEST, DATA) as bytes: encoders that
// write into a caller span, and one decoder that validates every field before it reports anything.
// Little-endian whatever the host, CRC-32C trailer; the layout is in docs/protocol.md.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/comms/limits.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::comms {

/// First byte of every message: high nibble 0xC ("comms"), low nibble the protocol version (2).
/// Version 2 has the byte layout of version 1; it broadcasts DATA, which a version-1 decoder
/// refuses (bad_address), hence the new number: the two versions do not talk to each other.
constexpr std::uint8_t kProtocolByte = 0xC2;

enum class MessageType : std::uint8_t {
  kAnnounce = 1,  ///< broadcast: (robot, sequence, timestamp, length) of slots the sender holds
  kRequest = 2,   ///< to one peer: fragments of one (robot, sequence) wanted
  kData = 3,      ///< broadcast (or to one robot): one fragment of one blob, for whoever wants it
};

/// Every message: 6 header bytes, a body, the 4-byte CRC-32C of everything before it.
constexpr std::size_t kMessageHeaderBytes = 6;
constexpr std::size_t kMessageChecksumBytes = 4;
constexpr std::size_t kAnnounceEntryBytes = 18;
/// Message sizes: ANNOUNCE 11 + 18 n, REQUEST 25 + bitmap bytes, DATA 34 + payload bytes.
constexpr std::size_t kAnnounceFixedBytes = kMessageHeaderBytes + 1 + kMessageChecksumBytes;
constexpr std::size_t kRequestFixedBytes = kMessageHeaderBytes + 15 + kMessageChecksumBytes;
constexpr std::size_t kDataFixedBytes = kMessageHeaderBytes + 24 + kMessageChecksumBytes;
constexpr std::uint32_t kMaxAnnounceEntries = 255;
constexpr std::uint32_t kMaxFragments = 0xFFFF;
/// The smallest MTU that carries a DATA message with one payload byte (every other message with
/// one entry or one bitmap byte is smaller).
constexpr std::size_t kMinMtu = kDataFixedBytes + 1;
constexpr std::size_t kMaxMtu = 0xFFFF;

/// One line of an ANNOUNCE: a slot the sender holds.
struct AnnounceEntry {
  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp = 0;
  std::uint32_t length = 0;  ///< blob bytes
};

/// REQUEST: fragments [first, count) of (robot, sequence) when the bitmap is empty ("all from
/// first"), otherwise fragment first + 8 k + b for every set bit b of bitmap byte k.
struct Request {
  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;
  std::uint32_t length = 0;          ///< the blob length the requester expects (from the ANNOUNCE)
  std::uint16_t fragment_bytes = 0;  ///< payload of every fragment but the last; chosen by the requester
  std::uint16_t first = 0;
  Span<const std::uint8_t> bitmap;   ///< 0..255 bytes
};

/// DATA: fragment `index` of `count`, carrying blob bytes [index * fragment_bytes, + payload).
struct Data {
  std::uint16_t robot_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp = 0;
  std::uint32_t length = 0;
  std::uint16_t fragment_bytes = 0;
  std::uint16_t index = 0;
  std::uint16_t count = 0;
  Span<const std::uint8_t> payload;
};

/// A decoded message. Spans point into the decoded bytes; only the member of `type` is set.
struct Message {
  MessageType type = MessageType::kAnnounce;
  std::uint16_t sender = 0;
  std::uint16_t destination = 0;
  std::uint32_t announce_count = 0;
  Span<const std::uint8_t> announce_entries;  ///< announce_count x 18 bytes; read with announceEntry()
  Request request;
  Data data;
};

/// The first check a message failed, in the order decodeMessage() runs them.
enum class MessageError : std::uint8_t {
  kNone = 0,
  kTruncated,    ///< shorter than header + checksum
  kBadVersion,   ///< first byte is not kProtocolByte
  kBadChecksum,
  kBadType,
  kBadLength,    ///< size disagrees with the type's layout (or its count / bitmap length)
  kBadAddress,   ///< sender is the broadcast id; ANNOUNCE not broadcast, or REQUEST broadcast
  kBadField,     ///< a field out of range (see docs/protocol.md, "Validation")
};

/// Short, stable name ("bad_checksum", ...).
const char* messageErrorName(MessageError error);

/// Fragments of a blob of `length` bytes cut into `fragment_bytes` pieces (0 if either is 0).
std::uint32_t fragmentCount(std::uint32_t length, std::uint32_t fragment_bytes);
/// Payload bytes of fragment `index` (every fragment is full but the last).
std::uint32_t fragmentPayloadBytes(std::uint32_t length, std::uint32_t fragment_bytes, std::uint32_t index);

/// Validates `bytes` as one whole message (its exact size) and fills *out. On failure *out is
/// unchanged, *why (if given) names the first failed check and the status is kInvalidArgument
/// (kInvalidArgument also for a null out).
[[nodiscard]] Status decodeMessage(Span<const std::uint8_t> bytes, Message* out, MessageError* why = nullptr);
/// Entry i < message.announce_count of a decoded ANNOUNCE.
AnnounceEntry announceEntry(const Message& message, std::uint32_t i);

/// Encoders: write one message into `out`, set *written to its size (0 on failure). Each checks
/// the fields the decoder checks (kInvalidArgument) and the room (kOutOfMemory), so every
/// message they produce decodes.
[[nodiscard]] Status encodeAnnounce(std::uint16_t sender, Span<const AnnounceEntry> entries, Span<std::uint8_t> out,
                                    std::size_t* written);
[[nodiscard]] Status encodeRequest(std::uint16_t sender, std::uint16_t destination, const Request& request,
                                   Span<std::uint8_t> out, std::size_t* written);
/// DATA: `destination` is kBroadcastId as the Protocol sends it (a robot id is legal too; any
/// robot that wants the blob uses the fragment whatever its destination).
[[nodiscard]] Status encodeData(std::uint16_t sender, std::uint16_t destination, const Data& data,
                                Span<std::uint8_t> out, std::size_t* written);

}  // namespace ddfsam::comms
