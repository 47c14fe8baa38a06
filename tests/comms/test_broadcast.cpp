// comms::Protocol on a broadcast medium: a server merges the REQUESTs for one blob into one
// outbound entry and broadcasts each fragment once; receivers use every fragment of a blob they
// want, asked for or overheard; a robot that hears another ask the same server for what it misses
// puts its own REQUEST off. Byte budgets against the unicast cost (n requesters, n copies).
#include <catch2/catch.hpp>

#include <cstdint>
#include <vector>

#include "comms/comms_network.hpp"
#include "ddfsam/comms/messages.hpp"
#include "ddfsam/comms/protocol.hpp"

using comms_test::blobOf;
using comms_test::Bytes;
using comms_test::Network;
using comms_test::RadioParams;
using comms_test::span;
using comms_test::testConfig;
using ddfsam::Span;
using ddfsam::Status;
using namespace ddfsam::comms;

namespace {

struct Holder {
  std::vector<unsigned char> buffer;
  Protocol protocol;
  explicit Holder(std::uint16_t id, ProtocolConfig c = testConfig()) {
    c.own_robot_id = id;
    buffer.resize(Protocol::requiredBytes(c));
    REQUIRE(protocol.init(c, buffer.data(), buffer.size()) == Status::kOk);
  }
};

std::vector<Bytes> drain(Protocol& p, std::uint64_t now, std::size_t at_most = 100000) {
  std::vector<Bytes> out;
  Bytes buffer(p.config().mtu);
  while (out.size() < at_most) {
    std::size_t written = 0;
    REQUIRE(p.poll(now, Span<std::uint8_t>(buffer.data(), buffer.size()), &written) == Status::kOk);
    if (written == 0) break;
    out.emplace_back(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(written));
  }
  return out;
}

Message decoded(const Bytes& b) {
  Message m;
  REQUIRE(decodeMessage(span(b), &m) == Status::kOk);
  return m;
}

void deliver(Protocol& to, const std::vector<Bytes>& messages, std::uint64_t now) {
  for (const Bytes& m : messages) REQUIRE(to.onMessage(span(m), now) == Status::kOk);
}

Bytes request(std::uint16_t sender, std::uint16_t server, std::uint16_t robot, std::uint32_t sequence,
              std::uint32_t length, std::uint16_t first = 0, std::vector<std::uint8_t> bitmap = {}) {
  Request r;
  r.robot_id = robot;
  r.sequence = sequence;
  r.length = length;
  r.fragment_bytes = static_cast<std::uint16_t>(testConfig().mtu - kDataFixedBytes);
  r.first = first;
  r.bitmap = Span<const std::uint8_t>(bitmap.data(), bitmap.size());
  Bytes out(testConfig().mtu);
  std::size_t n = 0;
  REQUIRE(encodeRequest(sender, server, r, Span<std::uint8_t>(out.data(), out.size()), &n) == Status::kOk);
  out.resize(n);
  return out;
}

// DATA bytes of one copy of a blob of `length` bytes: its fragments at the test mtu.
std::uint64_t blobDataBytes(std::size_t length) {
  const std::uint32_t fragment = testConfig().mtu - kDataFixedBytes;
  return length + kDataFixedBytes * fragmentCount(static_cast<std::uint32_t>(length), fragment);
}

std::uint32_t wrongBlobs = 0;  // complete blobs offered to the validator that are not an original
const Network* validatedNet = nullptr;

bool exactOriginal(void*, std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                   Span<const std::uint8_t> blob) {
  if (validatedNet == nullptr || Bytes(blob.begin(), blob.end()) != validatedNet->original(robot, sequence) ||
      timestamp != Network::timestampOf(robot, sequence))
    ++wrongBlobs;
  return true;
}

}  // namespace

TEST_CASE("comms broadcast: one server and 4 requesters all linked put one blob's worth of DATA on the air",
          "[comms][protocol][broadcast]") {
  Network net(5, testConfig(), RadioParams());
  net.mesh();
  net.publish(0, 1, 600);  // 20 fragments of 30 bytes: 1,280 DATA bytes a copy
  net.run(300000);
  for (std::size_t i = 1; i < 5; ++i) CHECK(net.holdsLatest(i, {1}));
  net.checkAllExact();
  const std::uint64_t one_copy = blobDataBytes(600);
  INFO("server DATA bytes " << net.dataBytes(0) << ", one copy " << one_copy << ", all robots "
                            << net.dataBytesTotal());
  CHECK(net.dataBytes(0) <= one_copy * 13 / 10);  // unicast: 4 copies, 5,120 bytes
  CHECK(net.dataBytes(0) >= one_copy);
  CHECK(net.dataBytesTotal() == net.dataBytes(0));  // nobody else had to serve
  const ProtocolStats& server = net.at(0).stats();
  CHECK(server.requests_received == 4);
  CHECK(server.requests_merged == 3);
  for (std::size_t i = 1; i < 5; ++i) {
    CHECK(net.at(i).stats().retries == 0);
    CHECK(net.at(i).stats().blobs_accepted == 1);
  }
}

TEST_CASE("comms broadcast: every robot re-sharing in a 5-robot mesh costs about one copy of each blob",
          "[comms][protocol][broadcast]") {
  // The team's common case: everyone publishes a new blob every round and wants everyone else's.
  // max_inbound 2 < 4 wanted blobs: the rest are deferred and picked up from overheard DATA.
  Network net(5, testConfig(), RadioParams());
  net.mesh();
  std::uint64_t copies = 0;
  for (std::uint32_t round = 1; round <= 3; ++round) {
    for (std::size_t i = 0; i < 5; ++i) {
      net.publish(i, round);
      copies += blobDataBytes(net.original(static_cast<std::uint16_t>(i + 1), round).size());
    }
    net.run(1000000);
    for (std::size_t i = 0; i < 5; ++i) CHECK(net.holdsLatest(i, {1, 2, 3, 4, 5}));
  }
  net.checkAllExact();
  std::uint32_t overheard = 0;
  for (std::size_t i = 0; i < 5; ++i) overheard += net.at(i).stats().transfers_overheard;
  INFO("DATA bytes on the air " << net.dataBytesTotal() << ", one copy of every blob " << copies);
  CHECK(net.dataBytesTotal() <= copies * 13 / 10);  // unicast: 4 copies of each
  CHECK(overheard > 0);
}

TEST_CASE("comms broadcast: 50% loss, 4 requesters: every blob completes exactly, for far less than 4 copies",
          "[comms][protocol][broadcast]") {
  RadioParams radio;
  radio.loss = 0.5;
  radio.seed = 11;
  ProtocolConfig c = testConfig();
  c.validate_blob = exactOriginal;
  Network net(5, c, radio);
  validatedNet = &net;
  wrongBlobs = 0;
  net.mesh();
  std::uint64_t copies = 0;
  for (std::uint32_t sequence = 1; sequence <= 4; ++sequence) {
    net.publish(0, sequence, 400 + 50 * sequence);  // 15 .. 20 fragments
    copies += blobDataBytes(400 + 50 * sequence);
    std::uint64_t done = 0;
    net.run(3000000, [&] {
      bool all = true;
      for (std::size_t i = 1; i < 5; ++i) all = all && net.holdsLatest(i, {1});
      if (all && done == 0) done = net.now();
    });
    INFO("sequence " << sequence);
    CHECK(done > 0);
  }
  for (std::size_t i = 1; i < 5; ++i) {
    CHECK(net.holdsLatest(i, {1}));
    CHECK(net.at(i).stats().messages_dropped == 0);
  }
  net.checkAllExact();
  validatedNet = nullptr;
  CHECK(wrongBlobs == 0);
  std::uint32_t retries = 0;
  for (std::size_t i = 1; i < 5; ++i) retries += net.at(i).stats().retries;
  CHECK(retries > 0);  // the loss was real and repaired
  // Unicast at 50% loss needs about 2 sends of each fragment per requester: 8 copies for 4.
  INFO("DATA bytes on the air " << net.dataBytesTotal() << ", one copy of every blob " << copies);
  CHECK(net.dataBytesTotal() <= copies * 4);
}

TEST_CASE("comms broadcast: fragments a robot overhears complete a blob it never asked for", "[comms][protocol][broadcast]") {
  Holder a(1), b(2), c(3);
  const Bytes blob = blobOf(1, 1, 300);  // 10 fragments of 30 bytes
  REQUIRE(a.protocol.publishOwn(1, 77, span(blob), 0) == Status::kOk);
  std::uint64_t t = 0;
  deliver(b.protocol, drain(a.protocol, t), t);  // the ANNOUNCE reaches b only
  const std::vector<Bytes> asked = drain(b.protocol, t);
  REQUIRE(asked.size() == 1);
  deliver(a.protocol, asked, t);
  deliver(c.protocol, asked, t);  // c overhears b's REQUEST to a: not for c, changes nothing
  CHECK(c.protocol.stats().messages_ignored == 1);
  CHECK(c.protocol.inboundActive() == 0);
  const std::vector<Bytes> data = drain(a.protocol, t);
  REQUIRE(data.size() == 10);
  for (const Bytes& m : data) CHECK(decoded(m).destination == kBroadcastId);
  deliver(b.protocol, data, t);
  REQUIRE(b.protocol.slots().find(1) != nullptr);

  SECTION("every fragment heard: complete without a single REQUEST") {
    deliver(c.protocol, data, t);
    const Slot* s = c.protocol.slots().find(1);
    REQUIRE(s != nullptr);
    CHECK(Bytes(s->blob().begin(), s->blob().end()) == blob);
    CHECK(s->timestamp == 77);
    CHECK(c.protocol.stats().requests_sent == 0);
    CHECK(c.protocol.stats().transfers_overheard == 1);
    CHECK(c.protocol.stats().fragments_received == 10);
    // Late copies (and a robot that holds the blob) are harmless.
    deliver(c.protocol, data, t);
    CHECK(c.protocol.stats().fragments_unsolicited == 10);
    CHECK(c.protocol.stats().blobs_accepted == 1);
  }
  SECTION("some fragments missed: after the timeout, the DATA's sender is asked for those only") {
    for (std::size_t k = 0; k < data.size(); ++k)
      if (k != 0 && k != 4) REQUIRE(c.protocol.onMessage(span(data[k]), t) == Status::kOk);
    CHECK(c.protocol.inboundActive() == 1);
    CHECK(drain(c.protocol, t + testConfig().retry_timeout_us - 1).empty());  // passive: no REQUEST yet
    t += testConfig().retry_timeout_us;
    const std::vector<Bytes> repair = drain(c.protocol, t);
    REQUIRE(repair.size() == 1);
    const Message r = decoded(repair[0]);
    REQUIRE(r.type == MessageType::kRequest);
    CHECK(r.destination == 1);
    CHECK(r.request.first == 0);
    REQUIRE(r.request.bitmap.size() == 1);
    CHECK(r.request.bitmap[0] == 0x11);  // fragments 0 and 4
    deliver(a.protocol, repair, t);
    const std::vector<Bytes> resent = drain(a.protocol, t);
    REQUIRE(resent.size() == 2);
    deliver(c.protocol, resent, t);
    const Slot* s = c.protocol.slots().find(1);
    REQUIRE(s != nullptr);
    CHECK(Bytes(s->blob().begin(), s->blob().end()) == blob);
    CHECK(c.protocol.stats().requests_sent == 1);
  }
  SECTION("a robot with no free inbound entry, or cut to another fragment size, does not start one") {
    ProtocolConfig small = testConfig();
    small.max_inbound = 0;
    Holder full(4, small);
    deliver(full.protocol, data, t);
    CHECK(full.protocol.inboundActive() == 0);
    CHECK(full.protocol.stats().fragments_unsolicited == 10);
    ProtocolConfig other_mtu = testConfig();
    other_mtu.mtu = 100;
    Holder other(5, other_mtu);
    deliver(other.protocol, data, t);
    CHECK(other.protocol.inboundActive() == 0);
    CHECK(other.protocol.stats().fragments_unsolicited == 10);
  }
}

TEST_CASE("comms broadcast: requests for one blob share one entry; each wanted fragment goes out once a round",
          "[comms][protocol][broadcast]") {
  Holder a(1);
  const Bytes blob = blobOf(1, 1, 300);  // 10 fragments
  REQUIRE(a.protocol.publishOwn(1, 5, span(blob), 0) == Status::kOk);
  (void)drain(a.protocol, 0);  // the announce
  REQUIRE(a.protocol.onMessage(span(request(2, 1, 1, 1, 300)), 1) == Status::kOk);
  std::vector<Bytes> sent = drain(a.protocol, 1, 4);  // fragments 0..3 go out
  REQUIRE(sent.size() == 4);
  // Robot 3 asks for everything, robot 4 for fragments 2 and 6: merged into the same entry.
  REQUIRE(a.protocol.onMessage(span(request(3, 1, 1, 1, 300)), 2) == Status::kOk);
  REQUIRE(a.protocol.onMessage(span(request(4, 1, 1, 1, 300, 2, {0x11})), 2) == Status::kOk);
  CHECK(a.protocol.outboundActive() == 1);
  CHECK(a.protocol.stats().requests_merged == 2);
  const std::vector<Bytes> rest = drain(a.protocol, 2);
  sent.insert(sent.end(), rest.begin(), rest.end());
  // The sweep goes on from where it was and wraps around: 4..9, then 0..3 for robot 3.
  std::vector<std::uint16_t> order;
  for (const Bytes& m : sent) {
    const Message d = decoded(m);
    REQUIRE(d.type == MessageType::kData);
    CHECK(d.destination == kBroadcastId);
    order.push_back(d.data.index);
  }
  CHECK(order == std::vector<std::uint16_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 1, 2, 3});
  CHECK(a.protocol.outboundActive() == 0);
  CHECK(a.protocol.stats().fragments_sent == 14);  // unicast: 10 + 10 + 2
}

TEST_CASE("comms broadcast: a robot that hears another ask the same server for what it misses waits",
          "[comms][protocol][broadcast]") {
  Holder a(1), b(2), c(3);
  const Bytes blob = blobOf(1, 1, 300);
  REQUIRE(a.protocol.publishOwn(1, 5, span(blob), 0) == Status::kOk);
  std::uint64_t t = 0;
  const std::vector<Bytes> announce = drain(a.protocol, t);
  deliver(b.protocol, announce, t);
  deliver(c.protocol, announce, t);
  // Requests that do not cover c's wants, or go to another server, change nothing.
  REQUIRE(c.protocol.onMessage(span(request(4, 1, 1, 1, 300, 0, {0x01})), t) == Status::kOk);
  REQUIRE(c.protocol.onMessage(span(request(4, 9, 1, 1, 300)), t) == Status::kOk);
  CHECK(c.protocol.stats().requests_postponed == 0);
  const std::vector<Bytes> asked = drain(b.protocol, t);
  REQUIRE(asked.size() == 1);
  deliver(c.protocol, asked, t);
  CHECK(c.protocol.stats().requests_postponed == 1);
  CHECK(drain(c.protocol, t).empty());  // c's own REQUEST is put off

  SECTION("the answer comes: c completes without asking") {
    deliver(a.protocol, asked, t);
    const std::vector<Bytes> data = drain(a.protocol, t);
    REQUIRE(data.size() == 10);
    deliver(b.protocol, data, t);
    deliver(c.protocol, data, t);
    for (Holder* h : {&b, &c}) {
      const Slot* s = h->protocol.slots().find(1);
      REQUIRE(s != nullptr);
      CHECK(Bytes(s->blob().begin(), s->blob().end()) == blob);
    }
    CHECK(c.protocol.stats().requests_sent == 0);
    CHECK(a.protocol.stats().fragments_sent == 10);
  }
  SECTION("no answer: c asks itself one timeout later, and is not put off twice") {
    CHECK(drain(c.protocol, t + testConfig().retry_timeout_us - 1).empty());
    t += testConfig().retry_timeout_us;
    const std::vector<Bytes> own = drain(c.protocol, t);
    REQUIRE(own.size() == 1);
    const Message r = decoded(own[0]);
    REQUIRE(r.type == MessageType::kRequest);
    CHECK(r.destination == 1);
    CHECK(r.request.bitmap.empty());  // still "all"
    CHECK(c.protocol.stats().retries == 0);  // putting off is not a retry
    deliver(c.protocol, asked, t);  // b asks again: c has already waited once without progress
    CHECK(c.protocol.stats().requests_postponed == 1);
    t += testConfig().retry_timeout_us;
    const std::vector<Bytes> retry = drain(c.protocol, t);
    REQUIRE(retry.size() == 1);
    CHECK(c.protocol.stats().retries == 1);
  }
}

TEST_CASE("comms broadcast: an abandoned transfer keeps its fragments for a restart of the same blob",
          "[comms][protocol][broadcast]") {
  ProtocolConfig config = testConfig();
  Holder a(1), b(2, config);
  const Bytes blob = blobOf(1, 1, 300);  // 10 fragments
  REQUIRE(a.protocol.publishOwn(1, 5, span(blob), 0) == Status::kOk);
  std::uint64_t t = 0;
  const std::vector<Bytes> announce = drain(a.protocol, t);
  deliver(b.protocol, announce, t);
  deliver(a.protocol, drain(b.protocol, t), t);
  const std::vector<Bytes> data = drain(a.protocol, t);
  REQUIRE(data.size() == 10);
  for (std::size_t k = 0; k < 7; ++k) REQUIRE(b.protocol.onMessage(span(data[k]), t) == Status::kOk);
  // a goes quiet: b re-requests max_retries times, then gives up.
  for (std::uint64_t end = t + 20 * config.retry_timeout_us; t < end; t += 1000) (void)drain(b.protocol, t);
  CHECK(b.protocol.stats().transfers_abandoned == 1);
  CHECK(b.protocol.inboundActive() == 0);
  // Another blob in between takes the other free entry, not the abandoned one.
  const std::vector<AnnounceEntry> other = {{7, 1, 1, 100}};
  Bytes out(config.mtu);
  std::size_t n = 0;
  REQUIRE(encodeAnnounce(7, Span<const AnnounceEntry>(other.data(), 1), Span<std::uint8_t>(out.data(), out.size()),
                         &n) == Status::kOk);
  REQUIRE(b.protocol.onMessage(Span<const std::uint8_t>(out.data(), n), t) == Status::kOk);
  (void)drain(b.protocol, t);
  // a is back: its announce restarts the transfer, which asks only for the 3 missing fragments.
  deliver(b.protocol, announce, t);
  const std::vector<Bytes> ask = drain(b.protocol, t);
  REQUIRE(ask.size() == 1);
  const Message r = decoded(ask[0]);
  CHECK(r.destination == 1);
  CHECK(r.request.first == 7);
  REQUIRE(r.request.bitmap.size() == 1);
  CHECK(r.request.bitmap[0] == 0x07);
  deliver(a.protocol, ask, t);
  std::vector<Bytes> rest;
  for (const Bytes& m : drain(a.protocol, t))  // (and a's periodic announce)
    if (decoded(m).type == MessageType::kData) rest.push_back(m);
  REQUIRE(rest.size() == 3);
  deliver(b.protocol, rest, t);
  const Slot* s = b.protocol.slots().find(1);
  REQUIRE(s != nullptr);
  CHECK(Bytes(s->blob().begin(), s->blob().end()) == blob);
  CHECK(b.protocol.stats().fragments_received == 10);
}

TEST_CASE("comms broadcast: the same script twice puts the same bytes on the air", "[comms][protocol][broadcast]") {
  const auto script = [](std::uint64_t seed) {
    RadioParams radio;
    radio.loss = 0.3;
    radio.duplicate = 0.1;
    radio.max_delay_steps = 3;
    radio.seed = seed;
    Network net(5, testConfig(), radio);
    net.mesh();
    for (std::size_t i = 0; i < 5; ++i) net.publish(i, 1);
    net.run(500000);
    net.publish(0, 2);
    net.publish(3, 2);
    net.run(1000000);
    for (std::size_t i = 0; i < 5; ++i) CHECK(net.holdsLatest(i, {1, 2, 3, 4, 5}));
    std::uint32_t overheard = 0, postponed = 0;
    for (std::size_t i = 0; i < 5; ++i) {
      overheard += net.at(i).stats().transfers_overheard;
      postponed += net.at(i).stats().requests_postponed;
    }
    return std::vector<std::uint64_t>{net.hash(), net.emitted(), net.dataBytesTotal(), overheard, postponed};
  };
  const auto a = script(21);
  CHECK(a == script(21));
  CHECK(a[1] > 100);
  CHECK(script(22)[0] != a[0]);
}
