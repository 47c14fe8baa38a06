// libFuzzer target: arbitrary bytes into comms::decodeMessage and into two Protocols' onMessage
// (ddfsam/comms/). The input is a sequence of records [u16 little-endian length][bytes], each one
// message; a record whose length runs past the end takes what is left. Besides "no crash, no
// sanitizer report, never a read past the input", it checks what the codec and the protocol
// promise: a failed decode leaves its output untouched and names its check; a decoded message
// re-encodes to the very same bytes; a message the decoder refuses is counted as dropped and
// changes nothing else; slots never exceed K and hold only blobs the validator saw; whatever
// arrives, poll() emits only messages that decode and fit the mtu. Each record is also tried
// with its CRC rewritten to match, so mutations reach the checks behind the checksum. Built and
// run by tests/fuzz/run_fuzzers.sh, not by CMake.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "ddfsam/comms/messages.hpp"
#include "ddfsam/comms/protocol.hpp"
#include "ddfsam/core/crc32c.hpp"

using ddfsam::Span;
using ddfsam::Status;
using namespace ddfsam::comms;

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_message_decode: broken promise: %s\n", what);
    std::abort();
  }
}

bool sameMessage(const Message& a, const Message& b) {
  return std::memcmp(&a, &b, sizeof(Message)) == 0;
}

// Re-encodes a decoded message; it must give back the input exactly.
void checkRoundTrip(const Message& m, Span<const std::uint8_t> in) {
  std::vector<std::uint8_t> out(in.size() + 16);
  std::size_t written = 0;
  Status st = Status::kInvalidArgument;
  switch (m.type) {
    case MessageType::kAnnounce: {
      std::vector<AnnounceEntry> entries;
      for (std::uint32_t i = 0; i < m.announce_count; ++i) entries.push_back(announceEntry(m, i));
      st = encodeAnnounce(m.sender, Span<const AnnounceEntry>(entries.data(), entries.size()),
                          Span<std::uint8_t>(out.data(), out.size()), &written);
      break;
    }
    case MessageType::kRequest:
      st = encodeRequest(m.sender, m.destination, m.request, Span<std::uint8_t>(out.data(), out.size()), &written);
      break;
    case MessageType::kData:
      st = encodeData(m.sender, m.destination, m.data, Span<std::uint8_t>(out.data(), out.size()), &written);
      break;
  }
  check(st == Status::kOk, "a decoded message re-encodes");
  check(written == in.size() && std::memcmp(out.data(), in.data(), written) == 0, "re-encoding gives the same bytes");
}

struct Validated {
  std::uint32_t calls = 0;
};

bool validator(void* context, std::uint16_t, std::uint32_t sequence, std::uint64_t, Span<const std::uint8_t> blob) {
  ++static_cast<Validated*>(context)->calls;
  return blob.size() > 0 && (sequence & 1u) == 0;  // accept even sequences only
}

// A robot that has something to serve (its own blob) and room to receive. Fresh per input, so
// that every input is judged on its own.
struct Robot {
  explicit Robot(std::uint16_t id) {
    ProtocolConfig c;
    c.own_robot_id = id;
    c.mtu = 64;
    c.max_slots = 3;
    c.max_blob_bytes = 300;
    c.max_inbound = 2;
    c.max_outbound = 2;
    c.announce_interval_us = 1000;
    c.retry_timeout_us = 500;
    c.max_retries = 2;
    c.validate_blob = validator;
    c.validate_context = &validated;
    storage.resize(Protocol::requiredBytes(c));
    check(protocol.init(c, storage.data(), storage.size()) == Status::kOk, "init");
    std::vector<std::uint8_t> blob(100);
    for (std::size_t k = 0; k < blob.size(); ++k) blob[k] = static_cast<std::uint8_t>(k * 7 + id);
    check(protocol.publishOwn(2, 1000, Span<const std::uint8_t>(blob.data(), blob.size()), 0) == Status::kOk,
          "publish");
  }
  std::vector<std::uint8_t> storage;
  Validated validated;
  Protocol protocol;
};

void feed(Robot& robot, Span<const std::uint8_t> bytes, std::uint64_t now) {
  Protocol& p = robot.protocol;
  const ProtocolStats before = p.stats();
  const std::uint32_t version = p.slots().version();
  const std::uint32_t validated = robot.validated.calls;
  Message m;
  const bool valid = decodeMessage(bytes, &m) == Status::kOk;
  const Status st = p.onMessage(bytes, now);
  check(st == (valid ? Status::kOk : Status::kInvalidArgument), "onMessage agrees with decodeMessage");
  if (!valid) {
    check(p.stats().messages_dropped == before.messages_dropped + 1, "a malformed message is counted");
    check(p.slots().version() == version && robot.validated.calls == validated &&
              p.stats().transfers_started == before.transfers_started &&
              p.stats().requests_received == before.requests_received &&
              p.stats().fragments_received == before.fragments_received,
          "a malformed message changes nothing");
  }
  check(p.slots().count() <= 3, "at most K slots");
  check(p.slots().find(p.config().own_robot_id) != nullptr, "the own slot stays");
  check(p.stats().blobs_accepted + p.stats().blobs_rejected + p.stats().blobs_refused == robot.validated.calls,
        "every complete blob went through the validator");
  for (std::uint32_t i = 0; i < p.slots().count(); ++i) {
    const Slot& s = p.slots().slot(i);
    check(s.robot_id == p.config().own_robot_id || (s.sequence & 1u) == 0, "only validated blobs are stored");
  }
}

void pollAll(Robot& robot, std::uint64_t now) {
  std::vector<std::uint8_t> out(robot.protocol.config().mtu);
  for (int k = 0; k < 64; ++k) {
    std::size_t written = 0;
    check(robot.protocol.poll(now, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kOk, "poll");
    if (written == 0) return;
    check(written <= out.size(), "a message fits the mtu");
    Message m;
    check(decodeMessage(Span<const std::uint8_t>(out.data(), written), &m) == Status::kOk,
          "every emitted message decodes");
  }
}

void tryMessage(Robot& a, Robot& b, const std::uint8_t* data, std::size_t size, std::uint64_t now) {
  const Span<const std::uint8_t> in(data, size);
  Message m;
  std::memset(static_cast<void*>(&m), 0xA5, sizeof m);
  Message before;
  std::memcpy(static_cast<void*>(&before), static_cast<const void*>(&m), sizeof m);  // padding included
  MessageError why = MessageError::kNone;
  if (decodeMessage(in, &m, &why) == Status::kOk) {
    check(why == MessageError::kNone, "success reports no error");
    checkRoundTrip(m, in);
  } else {
    check(why != MessageError::kNone, "a failure names its check");
    check(sameMessage(m, before), "a failed decode leaves the output unchanged");
  }
  feed(a, in, now);
  feed(b, in, now);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Robot a(1), b(2);
  std::uint64_t now = 0;
  std::size_t pos = 0;
  while (pos < size) {
    std::size_t n = 0;
    if (size - pos >= 2) {
      n = data[pos] | (static_cast<std::size_t>(data[pos + 1]) << 8);
      pos += 2;
    } else {
      pos = size;
      break;
    }
    if (n > size - pos) n = size - pos;
    const std::uint8_t* record = data + pos;
    pos += n;
    tryMessage(a, b, record, n, now);
    if (n >= kMessageHeaderBytes + kMessageChecksumBytes) {
      std::vector<std::uint8_t> sealed(record, record + n);
      const std::uint32_t crc = ddfsam::crc32c(Span<const std::uint8_t>(sealed.data(), n - 4));
      for (int k = 0; k < 4; ++k) sealed[n - 4 + k] = static_cast<std::uint8_t>(crc >> (8 * k));
      tryMessage(a, b, sealed.data(), n, now);
    }
    now += 300;  // time passes between records: timeouts, retries and announce rounds happen
    pollAll(a, now);
    pollAll(b, now);
  }
  return 0;
}
