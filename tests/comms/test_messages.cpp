// comms messages: the byte layout of docs/protocol.md checked against hand-written bytes, round
// trips, and every single-byte corruption and truncation of each message type rejected.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "ddfsam/comms/messages.hpp"
#include "ddfsam/core/crc32c.hpp"

using ddfsam::Span;
using ddfsam::Status;
using namespace ddfsam::comms;

namespace {

using Bytes = std::vector<std::uint8_t>;

void le(Bytes& b, std::uint64_t v, int n) {
  for (int k = 0; k < n; ++k) b.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}

// The independent reference: a message built field by field from the documented table.
Bytes sealed(Bytes b) {
  le(b, ddfsam::crc32c(Span<const std::uint8_t>(b.data(), b.size())), 4);
  return b;
}

Bytes encodeA(std::uint16_t sender, const std::vector<AnnounceEntry>& entries) {
  Bytes out(4096);
  std::size_t written = 0;
  REQUIRE(encodeAnnounce(sender, Span<const AnnounceEntry>(entries.data(), entries.size()),
                         Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kOk);
  out.resize(written);
  return out;
}

Bytes encodeR(std::uint16_t sender, std::uint16_t dest, const Request& r) {
  Bytes out(4096);
  std::size_t written = 0;
  REQUIRE(encodeRequest(sender, dest, r, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kOk);
  out.resize(written);
  return out;
}

Bytes encodeD(std::uint16_t sender, std::uint16_t dest, const Data& d) {
  Bytes out(4096);
  std::size_t written = 0;
  REQUIRE(encodeData(sender, dest, d, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kOk);
  out.resize(written);
  return out;
}

MessageError why(const Bytes& b) {
  Message m;
  MessageError e = MessageError::kNone;
  const Status st = decodeMessage(Span<const std::uint8_t>(b.data(), b.size()), &m, &e);
  CHECK((st == Status::kOk) == (e == MessageError::kNone));
  return e;
}

// A DATA for tests: fragment `index` of a `length`-byte blob cut into `fb`-byte pieces.
struct DataBuilder {
  std::vector<std::uint8_t> payload;
  Data data;
  DataBuilder(std::uint32_t length, std::uint16_t fb, std::uint16_t index) {
    data.robot_id = 7;
    data.sequence = 0x01020304u;
    data.timestamp = 0x1122334455667788ull;
    data.length = length;
    data.fragment_bytes = fb;
    data.index = index;
    data.count = static_cast<std::uint16_t>(fragmentCount(length, fb));
    payload.resize(fragmentPayloadBytes(length, fb, index));
    for (std::size_t k = 0; k < payload.size(); ++k) payload[k] = static_cast<std::uint8_t>(0xA0 + k);
    data.payload = Span<const std::uint8_t>(payload.data(), payload.size());
  }
};

}  // namespace

TEST_CASE("comms messages: the documented byte layout", "[comms][messages]") {
  SECTION("ANNOUNCE") {
    std::vector<AnnounceEntry> entries(2);
    entries[0] = {3, 0x0A0B0C0Du, 0x0102030405060708ull, 1000};
    entries[1] = {9, 1, 2, 77};
    Bytes expect = {0xC2, 0x01, 0x05, 0x00, 0xFF, 0xFF, 0x02};
    le(expect, 3, 2), le(expect, 0x0A0B0C0Du, 4), le(expect, 0x0102030405060708ull, 8), le(expect, 1000, 4);
    le(expect, 9, 2), le(expect, 1, 4), le(expect, 2, 8), le(expect, 77, 4);
    expect = sealed(expect);
    CHECK(expect.size() == kAnnounceFixedBytes + 2 * kAnnounceEntryBytes);
    CHECK(encodeA(5, entries) == expect);
    Message m;
    REQUIRE(decodeMessage(Span<const std::uint8_t>(expect.data(), expect.size()), &m) == Status::kOk);
    CHECK(m.type == MessageType::kAnnounce);
    CHECK(m.sender == 5);
    CHECK(m.destination == kBroadcastId);
    REQUIRE(m.announce_count == 2);
    for (std::uint32_t i = 0; i < 2; ++i) {
      const AnnounceEntry e = announceEntry(m, i);
      CHECK(e.robot_id == entries[i].robot_id);
      CHECK(e.sequence == entries[i].sequence);
      CHECK(e.timestamp == entries[i].timestamp);
      CHECK(e.length == entries[i].length);
    }
  }
  SECTION("REQUEST") {
    const std::uint8_t bitmap[2] = {0x05, 0x02};  // 1 + {0, 2, 9}: fragment 10 is past the end
    Request r;
    r.robot_id = 4;
    r.sequence = 0x11223344u;
    r.length = 300;
    r.fragment_bytes = 30;  // 10 fragments
    r.first = 1;
    const std::uint8_t ok_bitmap[2] = {0x05, 0x01};  // fragments 1 + {0, 2, 8} = 1, 3, 9
    r.bitmap = Span<const std::uint8_t>(ok_bitmap, 2);
    Bytes expect = {0xC2, 0x02, 0x08, 0x00, 0x04, 0x00};
    le(expect, 4, 2), le(expect, 0x11223344u, 4), le(expect, 300, 4), le(expect, 30, 2), le(expect, 1, 2);
    expect.push_back(2), expect.push_back(0x05), expect.push_back(0x01);
    expect = sealed(expect);
    CHECK(expect.size() == kRequestFixedBytes + 2);
    CHECK(encodeR(8, 4, r) == expect);
    Message m;
    REQUIRE(decodeMessage(Span<const std::uint8_t>(expect.data(), expect.size()), &m) == Status::kOk);
    CHECK(m.type == MessageType::kRequest);
    CHECK(m.request.robot_id == 4);
    CHECK(m.request.sequence == 0x11223344u);
    CHECK(m.request.length == 300);
    CHECK(m.request.fragment_bytes == 30);
    CHECK(m.request.first == 1);
    CHECK(m.request.bitmap.size() == 2);
    // A bit past the last fragment is out of range.
    r.bitmap = Span<const std::uint8_t>(bitmap, 2);
    std::size_t written = 1;
    Bytes out(100);
    CHECK(encodeRequest(8, 4, r, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kInvalidArgument);
    CHECK(written == 0);
  }
  SECTION("DATA") {
    DataBuilder b(65, 30, 2);  // last of 3 fragments: 5 bytes
    CHECK(b.payload.size() == 5);
    Bytes expect = {0xC2, 0x03, 0x07, 0x00, 0xFF, 0xFF};  // broadcast, as the protocol sends DATA
    le(expect, 7, 2), le(expect, 0x01020304u, 4), le(expect, 0x1122334455667788ull, 8), le(expect, 65, 4);
    le(expect, 30, 2), le(expect, 2, 2), le(expect, 3, 2);
    expect.insert(expect.end(), b.payload.begin(), b.payload.end());
    expect = sealed(expect);
    CHECK(expect.size() == kDataFixedBytes + 5);
    CHECK(encodeD(7, kBroadcastId, b.data) == expect);
    Message m;
    REQUIRE(decodeMessage(Span<const std::uint8_t>(expect.data(), expect.size()), &m) == Status::kOk);
    CHECK(m.type == MessageType::kData);
    CHECK(m.sender == 7);
    CHECK(m.destination == kBroadcastId);
    CHECK(m.data.index == 2);
    CHECK(m.data.count == 3);
    CHECK(Bytes(m.data.payload.begin(), m.data.payload.end()) == b.payload);
    // Addressed to one robot it is the same but for the destination.
    Bytes addressed = Bytes(expect.begin(), expect.end() - 4);
    addressed[4] = 0x02, addressed[5] = 0x00;
    addressed = sealed(addressed);
    CHECK(encodeD(7, 2, b.data) == addressed);
    REQUIRE(decodeMessage(Span<const std::uint8_t>(addressed.data(), addressed.size()), &m) == Status::kOk);
    CHECK(m.destination == 2);
  }
  CHECK(kMinMtu == 35);
  CHECK(fragmentCount(60, 30) == 2);
  CHECK(fragmentCount(61, 30) == 3);
  CHECK(fragmentPayloadBytes(61, 30, 2) == 1);
  CHECK(fragmentPayloadBytes(61, 30, 3) == 0);
}

TEST_CASE("comms messages: out-of-range fields are refused by encoder and decoder", "[comms][messages]") {
  // Each reference message is rebuilt with one field made invalid and sealed with a correct CRC,
  // so the decoder must find the field itself.
  const auto header = [](std::uint8_t type, std::uint16_t sender, std::uint16_t dest) {
    Bytes b = {kProtocolByte, type};
    le(b, sender, 2), le(b, dest, 2);
    return b;
  };
  const auto announce = [&](std::uint16_t sender, std::uint16_t dest, std::uint8_t n, std::uint16_t robot,
                            std::uint32_t length) {
    Bytes b = header(1, sender, dest);
    b.push_back(n);
    for (int i = 0; i < n; ++i) le(b, robot, 2), le(b, 1, 4), le(b, 1, 8), le(b, length, 4);
    return sealed(b);
  };
  CHECK(why(announce(1, kBroadcastId, 1, 2, 10)) == MessageError::kNone);
  CHECK(why(announce(1, 2, 1, 2, 10)) == MessageError::kBadAddress);
  CHECK(why(announce(kBroadcastId, kBroadcastId, 1, 2, 10)) == MessageError::kBadAddress);
  CHECK(why(announce(1, kBroadcastId, 0, 2, 10)) == MessageError::kBadField);
  CHECK(why(announce(1, kBroadcastId, 1, kBroadcastId, 10)) == MessageError::kBadField);
  CHECK(why(announce(1, kBroadcastId, 1, 2, 0)) == MessageError::kBadField);
  CHECK(why(announce(1, kBroadcastId, 1, 2, kMaxBlobBytes + 1)) == MessageError::kBadField);
  {
    Bytes b = header(1, 1, kBroadcastId);
    b.push_back(2);  // says 2 entries, carries 1
    le(b, 2, 2), le(b, 1, 4), le(b, 1, 8), le(b, 10, 4);
    CHECK(why(sealed(b)) == MessageError::kBadLength);
  }
  const auto request = [&](std::uint16_t dest, std::uint32_t length, std::uint16_t fb, std::uint16_t first,
                           const Bytes& bitmap) {
    Bytes b = header(2, 1, dest);
    le(b, 2, 2), le(b, 1, 4), le(b, length, 4), le(b, fb, 2), le(b, first, 2);
    b.push_back(static_cast<std::uint8_t>(bitmap.size()));
    b.insert(b.end(), bitmap.begin(), bitmap.end());
    return sealed(b);
  };
  CHECK(why(request(2, 100, 10, 0, {})) == MessageError::kNone);
  CHECK(why(request(2, 100, 10, 2, {0x80})) == MessageError::kNone);       // fragment 9, the last
  CHECK(why(request(2, 100, 10, 3, {0x80})) == MessageError::kBadField);   // fragment 10: past the end
  CHECK(why(request(2, 100, 10, 10, {})) == MessageError::kBadField);      // first past the end
  CHECK(why(request(2, 100, 10, 0, {0x00})) == MessageError::kBadField);   // asks for nothing
  CHECK(why(request(2, 100, 10, 0, {1, 0})) == MessageError::kNone);
  CHECK(why(request(2, 100, 10, 0, {1, 0, 0})) == MessageError::kBadField);  // bitmap longer than the fragments
  CHECK(why(request(2, 100, 0, 0, {})) == MessageError::kBadField);
  CHECK(why(request(2, 0, 10, 0, {})) == MessageError::kBadField);
  CHECK(why(request(2, 70000, 1, 0, {})) == MessageError::kBadField);      // 70000 fragments
  CHECK(why(request(kBroadcastId, 100, 10, 0, {})) == MessageError::kBadAddress);
  const auto data = [&](std::uint16_t dest, std::uint32_t length, std::uint16_t fb, std::uint16_t index,
                        std::uint16_t count, std::size_t payload, std::uint16_t sender = 1) {
    Bytes b = header(3, sender, dest);
    le(b, 2, 2), le(b, 1, 4), le(b, 5, 8), le(b, length, 4), le(b, fb, 2), le(b, index, 2), le(b, count, 2);
    b.insert(b.end(), payload, 0x55);
    return sealed(b);
  };
  CHECK(why(data(2, 25, 10, 2, 3, 5)) == MessageError::kNone);
  CHECK(why(data(2, 25, 10, 1, 3, 10)) == MessageError::kNone);
  CHECK(why(data(2, 25, 10, 1, 3, 5)) == MessageError::kBadField);  // a middle fragment is full
  CHECK(why(data(2, 25, 10, 2, 3, 6)) == MessageError::kBadField);
  CHECK(why(data(2, 25, 10, 3, 3, 5)) == MessageError::kBadField);  // index past the count
  CHECK(why(data(2, 25, 10, 2, 4, 5)) == MessageError::kBadField);  // count disagrees with length
  CHECK(why(data(2, 25, 0, 0, 1, 25)) == MessageError::kBadField);
  CHECK(why(data(kBroadcastId, 25, 10, 2, 3, 5)) == MessageError::kNone);  // DATA is broadcast
  CHECK(why(data(kBroadcastId, 25, 10, 2, 3, 5, kBroadcastId)) == MessageError::kBadAddress);
  CHECK(why(data(2, 25, 10, 2, 3, 5, kBroadcastId)) == MessageError::kBadAddress);
  {
    Bytes b = header(4, 1, 2);
    le(b, 0, 8);
    CHECK(why(sealed(b)) == MessageError::kBadType);
    b = header(0, 1, 2);
    CHECK(why(sealed(b)) == MessageError::kBadType);
  }
  {
    Bytes b = header(3, 1, 2);  // DATA shorter than its fixed part
    le(b, 0, 8);
    CHECK(why(sealed(b)) == MessageError::kBadLength);
  }
  CHECK(why(Bytes{}) == MessageError::kTruncated);
  CHECK(why(Bytes(9, 0xC2)) == MessageError::kTruncated);
  CHECK(kProtocolByte == 0xC2);
  for (const std::uint8_t other : {0xC1, 0xC3, 0x00}) {  // version 1 (unicast DATA), a future one, garbage
    Bytes b = announce(1, kBroadcastId, 1, 2, 10);
    b[0] = other;
    CHECK(why(sealed(Bytes(b.begin(), b.end() - 4))) == MessageError::kBadVersion);
  }
  // Encoders refuse what the decoder would.
  Bytes out(200);
  std::size_t written = 0;
  const std::vector<AnnounceEntry> bad = {{kBroadcastId, 1, 1, 1}};
  CHECK(encodeAnnounce(1, Span<const AnnounceEntry>(bad.data(), 1), Span<std::uint8_t>(out.data(), out.size()),
                       &written) == Status::kInvalidArgument);
  CHECK(encodeAnnounce(1, Span<const AnnounceEntry>(), Span<std::uint8_t>(out.data(), out.size()), &written) ==
        Status::kInvalidArgument);
  const std::vector<AnnounceEntry> good = {{2, 1, 1, 1}};
  CHECK(encodeAnnounce(1, Span<const AnnounceEntry>(good.data(), 1), Span<std::uint8_t>(out.data(), 28), &written) ==
        Status::kOutOfMemory);
  CHECK(written == 0);
  CHECK(encodeAnnounce(1, Span<const AnnounceEntry>(good.data(), 1), Span<std::uint8_t>(out.data(), 29), &written) ==
        Status::kOk);
  CHECK(written == 29);
  DataBuilder d(25, 10, 1);
  CHECK(encodeData(kBroadcastId, kBroadcastId, d.data, Span<std::uint8_t>(out.data(), out.size()), &written) ==
        Status::kInvalidArgument);
  CHECK(encodeData(1, kBroadcastId, d.data, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kOk);
  d.data.count = 2;
  CHECK(encodeData(1, 2, d.data, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kInvalidArgument);
  Message m;
  CHECK(decodeMessage(Span<const std::uint8_t>(out.data(), 29), nullptr) == Status::kInvalidArgument);
  CHECK(decodeMessage(Span<const std::uint8_t>(nullptr, 0), &m) == Status::kInvalidArgument);
  CHECK(std::string(messageErrorName(MessageError::kBadChecksum)) == "bad_checksum");
}

TEST_CASE("comms messages: every single-byte corruption and every truncation is rejected", "[comms][messages]") {
  std::vector<Bytes> messages;
  messages.push_back(encodeA(3, {{1, 2, 3, 40}, {3, 9, 10, 11}}));
  Request r;
  r.robot_id = 1;
  r.sequence = 2;
  r.length = 40;
  r.fragment_bytes = 4;
  const std::uint8_t bitmap[2] = {0xF1, 0x03};
  r.bitmap = Span<const std::uint8_t>(bitmap, 2);
  messages.push_back(encodeR(3, 1, r));
  r.bitmap = Span<const std::uint8_t>();
  r.first = 5;
  messages.push_back(encodeR(3, 1, r));
  messages.push_back(encodeD(3, 1, DataBuilder(40, 16, 1).data));
  messages.push_back(encodeD(3, 1, DataBuilder(40, 16, 2).data));
  messages.push_back(encodeD(3, kBroadcastId, DataBuilder(40, 16, 0).data));
  for (const Bytes& original : messages) {
    REQUIRE(why(original) == MessageError::kNone);
    for (std::size_t i = 0; i < original.size(); ++i)
      for (int x = 1; x < 256; ++x) {
        Bytes corrupt = original;
        corrupt[i] = static_cast<std::uint8_t>(corrupt[i] ^ x);
        Message m;
        if (decodeMessage(Span<const std::uint8_t>(corrupt.data(), corrupt.size()), &m) == Status::kOk)
          FAIL("byte " << i << " xor " << x << " of a type " << int(original[1]) << " message decoded");
      }
    for (std::size_t n = 0; n < original.size(); ++n)
      CHECK(why(Bytes(original.begin(), original.begin() + static_cast<std::ptrdiff_t>(n))) != MessageError::kNone);
    Bytes longer = original;
    longer.push_back(0);
    CHECK(why(longer) != MessageError::kNone);
  }
}
