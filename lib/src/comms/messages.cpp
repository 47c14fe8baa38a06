#include "ddfsam/comms/messages.hpp"

#include <cstring>

#include "ddfsam/core/crc32c.hpp"
#include "le_bytes.hpp"

namespace ddfsam::comms {
namespace {

using detail::getU16;
using detail::getU32;
using detail::getU64;
using detail::putU16;
using detail::putU32;
using detail::putU64;

// Offsets (docs/protocol.md). Header: version, type, sender, destination.
constexpr std::size_t kOffType = 1;
constexpr std::size_t kOffSender = 2;
constexpr std::size_t kOffDestination = 4;
constexpr std::size_t kOffBody = 6;

// Fields both REQUEST and DATA describe: a blob cut into fragments of one size.
bool validFragmenting(std::uint32_t length, std::uint32_t fragment_bytes) {
  return length >= 1 && length <= kMaxBlobBytes && fragment_bytes >= 1 &&
         fragmentCount(length, fragment_bytes) <= kMaxFragments;
}

// A REQUEST's bitmap must name at least one fragment and none past the last.
bool validRequest(const Request& r) {
  if (r.robot_id == kBroadcastId || !validFragmenting(r.length, r.fragment_bytes)) return false;
  const std::uint32_t count = fragmentCount(r.length, r.fragment_bytes);
  if (r.first >= count) return false;
  if (r.bitmap.empty()) return true;
  if (r.bitmap.size() > (count - r.first + 7) / 8) return false;
  bool any = false;
  for (std::size_t k = 0; k < r.bitmap.size(); ++k)
    for (int b = 0; b < 8; ++b) {
      if (((r.bitmap.data()[k] >> b) & 1u) == 0) continue;
      if (r.first + 8 * k + static_cast<std::uint32_t>(b) >= count) return false;
      any = true;
    }
  return any;
}

bool validData(const Data& d) {
  return d.robot_id != kBroadcastId && validFragmenting(d.length, d.fragment_bytes) &&
         d.count == fragmentCount(d.length, d.fragment_bytes) && d.index < d.count &&
         d.payload.size() == fragmentPayloadBytes(d.length, d.fragment_bytes, d.index);
}

void putHeader(std::uint8_t* p, MessageType type, std::uint16_t sender, std::uint16_t destination) {
  p[0] = kProtocolByte;
  p[kOffType] = static_cast<std::uint8_t>(type);
  putU16(p + kOffSender, sender);
  putU16(p + kOffDestination, destination);
}

void seal(std::uint8_t* p, std::size_t size) {
  const std::size_t body = size - kMessageChecksumBytes;
  putU32(p + body, crc32c(Span<const std::uint8_t>(p, body)));
}

Status prepare(Span<std::uint8_t> out, std::size_t size, std::size_t* written) {
  if (written == nullptr) return Status::kInvalidArgument;
  *written = 0;
  if (out.data() == nullptr || out.size() < size) return Status::kOutOfMemory;
  return Status::kOk;
}

MessageError check(Span<const std::uint8_t> in, Message* m) {
  const std::uint8_t* p = in.data();
  const std::size_t size = in.size();
  if (p == nullptr || size < kMessageHeaderBytes + kMessageChecksumBytes) return MessageError::kTruncated;
  if (p[0] != kProtocolByte) return MessageError::kBadVersion;
  const std::size_t body_end = size - kMessageChecksumBytes;
  if (crc32c(Span<const std::uint8_t>(p, body_end)) != getU32(p + body_end)) return MessageError::kBadChecksum;
  const std::uint8_t type = p[kOffType];
  if (type < 1 || type > 3) return MessageError::kBadType;
  m->type = static_cast<MessageType>(type);
  m->sender = getU16(p + kOffSender);
  m->destination = getU16(p + kOffDestination);
  const std::uint8_t* b = p + kOffBody;
  switch (m->type) {
    case MessageType::kAnnounce: {
      if (size < kAnnounceFixedBytes) return MessageError::kBadLength;
      m->announce_count = b[0];
      if (size != kAnnounceFixedBytes + kAnnounceEntryBytes * m->announce_count) return MessageError::kBadLength;
      if (m->sender == kBroadcastId || m->destination != kBroadcastId) return MessageError::kBadAddress;
      if (m->announce_count == 0) return MessageError::kBadField;
      m->announce_entries = Span<const std::uint8_t>(b + 1, kAnnounceEntryBytes * m->announce_count);
      for (std::uint32_t i = 0; i < m->announce_count; ++i) {
        const AnnounceEntry e = announceEntry(*m, i);
        if (e.robot_id == kBroadcastId || e.length == 0 || e.length > kMaxBlobBytes) return MessageError::kBadField;
      }
      return MessageError::kNone;
    }
    case MessageType::kRequest: {
      if (size < kRequestFixedBytes) return MessageError::kBadLength;
      Request& r = m->request;
      const std::size_t bitmap_bytes = b[14];
      if (size != kRequestFixedBytes + bitmap_bytes) return MessageError::kBadLength;
      if (m->sender == kBroadcastId || m->destination == kBroadcastId) return MessageError::kBadAddress;
      r.robot_id = getU16(b);
      r.sequence = getU32(b + 2);
      r.length = getU32(b + 6);
      r.fragment_bytes = getU16(b + 10);
      r.first = getU16(b + 12);
      r.bitmap = Span<const std::uint8_t>(b + 15, bitmap_bytes);
      return validRequest(r) ? MessageError::kNone : MessageError::kBadField;
    }
    case MessageType::kData: {
      if (size < kDataFixedBytes) return MessageError::kBadLength;
      if (m->sender == kBroadcastId) return MessageError::kBadAddress;  // any destination: DATA is for all
      Data& d = m->data;
      d.robot_id = getU16(b);
      d.sequence = getU32(b + 2);
      d.timestamp = getU64(b + 6);
      d.length = getU32(b + 14);
      d.fragment_bytes = getU16(b + 18);
      d.index = getU16(b + 20);
      d.count = getU16(b + 22);
      d.payload = Span<const std::uint8_t>(b + 24, size - kDataFixedBytes);
      return validData(d) ? MessageError::kNone : MessageError::kBadField;
    }
  }
  return MessageError::kBadType;
}

}  // namespace

const char* messageErrorName(MessageError error) {
  switch (error) {
    case MessageError::kNone: return "none";
    case MessageError::kTruncated: return "truncated";
    case MessageError::kBadVersion: return "bad_version";
    case MessageError::kBadChecksum: return "bad_checksum";
    case MessageError::kBadType: return "bad_type";
    case MessageError::kBadLength: return "bad_length";
    case MessageError::kBadAddress: return "bad_address";
    case MessageError::kBadField: return "bad_field";
  }
  return "unknown_message_error";
}

std::uint32_t fragmentCount(std::uint32_t length, std::uint32_t fragment_bytes) {
  if (length == 0 || fragment_bytes == 0) return 0;
  return length / fragment_bytes + (length % fragment_bytes != 0 ? 1u : 0u);
}

std::uint32_t fragmentPayloadBytes(std::uint32_t length, std::uint32_t fragment_bytes, std::uint32_t index) {
  const std::uint32_t count = fragmentCount(length, fragment_bytes);
  if (index >= count) return 0;
  return index + 1 < count ? fragment_bytes : length - fragment_bytes * (count - 1);
}

Status decodeMessage(Span<const std::uint8_t> bytes, Message* out, MessageError* why) {
  if (why != nullptr) *why = MessageError::kNone;
  if (out == nullptr) return Status::kInvalidArgument;
  Message m;  // filled aside, copied only when every check passed
  const MessageError error = check(bytes, &m);
  if (why != nullptr) *why = error;
  if (error != MessageError::kNone) return Status::kInvalidArgument;
  *out = m;
  return Status::kOk;
}

AnnounceEntry announceEntry(const Message& message, std::uint32_t i) {
  AnnounceEntry e;
  if (i >= message.announce_count) return e;
  const std::uint8_t* p = message.announce_entries.data() + kAnnounceEntryBytes * i;
  e.robot_id = getU16(p);
  e.sequence = getU32(p + 2);
  e.timestamp = getU64(p + 6);
  e.length = getU32(p + 14);
  return e;
}

Status encodeAnnounce(std::uint16_t sender, Span<const AnnounceEntry> entries, Span<std::uint8_t> out,
                      std::size_t* written) {
  if (written != nullptr) *written = 0;
  if (sender == kBroadcastId || entries.empty() || entries.size() > kMaxAnnounceEntries) return Status::kInvalidArgument;
  for (const AnnounceEntry& e : entries)
    if (e.robot_id == kBroadcastId || e.length == 0 || e.length > kMaxBlobBytes) return Status::kInvalidArgument;
  const std::size_t size = kAnnounceFixedBytes + kAnnounceEntryBytes * entries.size();
  DDF_TRY(prepare(out, size, written));
  std::uint8_t* p = out.data();
  putHeader(p, MessageType::kAnnounce, sender, kBroadcastId);
  p[kOffBody] = static_cast<std::uint8_t>(entries.size());
  std::uint8_t* e = p + kOffBody + 1;
  for (const AnnounceEntry& entry : entries) {
    putU16(e, entry.robot_id);
    putU32(e + 2, entry.sequence);
    putU64(e + 6, entry.timestamp);
    putU32(e + 14, entry.length);
    e += kAnnounceEntryBytes;
  }
  seal(p, size);
  *written = size;
  return Status::kOk;
}

Status encodeRequest(std::uint16_t sender, std::uint16_t destination, const Request& request,
                     Span<std::uint8_t> out, std::size_t* written) {
  if (written != nullptr) *written = 0;
  if (sender == kBroadcastId || destination == kBroadcastId || request.bitmap.size() > 255 || !validRequest(request))
    return Status::kInvalidArgument;
  const std::size_t size = kRequestFixedBytes + request.bitmap.size();
  DDF_TRY(prepare(out, size, written));
  std::uint8_t* p = out.data();
  putHeader(p, MessageType::kRequest, sender, destination);
  std::uint8_t* b = p + kOffBody;
  putU16(b, request.robot_id);
  putU32(b + 2, request.sequence);
  putU32(b + 6, request.length);
  putU16(b + 10, request.fragment_bytes);
  putU16(b + 12, request.first);
  b[14] = static_cast<std::uint8_t>(request.bitmap.size());
  if (!request.bitmap.empty()) std::memcpy(b + 15, request.bitmap.data(), request.bitmap.size());
  seal(p, size);
  *written = size;
  return Status::kOk;
}

Status encodeData(std::uint16_t sender, std::uint16_t destination, const Data& data, Span<std::uint8_t> out,
                  std::size_t* written) {
  if (written != nullptr) *written = 0;
  if (sender == kBroadcastId || !validData(data)) return Status::kInvalidArgument;
  const std::size_t size = kDataFixedBytes + data.payload.size();
  DDF_TRY(prepare(out, size, written));
  std::uint8_t* p = out.data();
  putHeader(p, MessageType::kData, sender, destination);
  std::uint8_t* b = p + kOffBody;
  putU16(b, data.robot_id);
  putU32(b + 2, data.sequence);
  putU64(b + 6, data.timestamp);
  putU32(b + 14, data.length);
  putU16(b + 18, data.fragment_bytes);
  putU16(b + 20, data.index);
  putU16(b + 22, data.count);
  std::memcpy(b + 24, data.payload.data(), data.payload.size());
  seal(p, size);
  *written = size;
  return Status::kOk;
}

}  // namespace ddfsam::comms
