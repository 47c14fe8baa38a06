// comms::Protocol over the in-test radio (comms_network.hpp): relay across robots that never
// meet, heavy loss, duplication and reordering, bounded slots with the documented eviction,
// validator rejection, stale requests, malformed input, determinism, config errors and exact
// requiredBytes.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <set>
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
  explicit Holder(const ProtocolConfig& c) : buffer(Protocol::requiredBytes(c)) {
    REQUIRE(protocol.init(c, buffer.data(), buffer.size()) == Status::kOk);
  }
};

ProtocolConfig withId(ProtocolConfig c, std::uint16_t id) {
  c.own_robot_id = id;
  return c;
}

// Everything poll() has to say right now.
std::vector<Bytes> drain(Protocol& p, std::uint64_t now) {
  std::vector<Bytes> out;
  Bytes buffer(p.config().mtu);
  for (int guard = 0; guard < 10000; ++guard) {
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

std::vector<std::uint16_t> everyone(std::size_t n) {
  std::vector<std::uint16_t> ids;
  for (std::size_t i = 0; i < n; ++i) ids.push_back(static_cast<std::uint16_t>(i + 1));
  return ids;
}

// The stats that a dropped message must not move.
bool sameExceptDropCounters(const ProtocolStats& a, const ProtocolStats& b) {
  return a.messages_sent == b.messages_sent && a.messages_ignored == b.messages_ignored &&
         a.requests_received == b.requests_received && a.requests_unservable == b.requests_unservable &&
         a.fragments_received == b.fragments_received && a.fragments_duplicate == b.fragments_duplicate &&
         a.fragments_mismatched == b.fragments_mismatched && a.fragments_unsolicited == b.fragments_unsolicited &&
         a.transfers_started == b.transfers_started && a.blobs_accepted == b.blobs_accepted;
}

}  // namespace

TEST_CASE("comms Protocol: a blob relays across a chain whose ends never meet", "[comms][protocol]") {
  // r - k - j: robots 1 and 3 share no link.
  Network net(3, testConfig(), RadioParams());
  net.chain();
  net.publish(0, 1);
  net.publish(2, 1);
  net.run(400000);
  CHECK(net.holdsLatest(0, {1, 2, 3}) == false);  // robot 2 never published
  CHECK(net.holdsLatest(0, {1, 3}));
  CHECK(net.holdsLatest(2, {1, 3}));
  CHECK(net.holdsLatest(1, {1, 3}));
  // New sequences replace old ones everywhere.
  net.publish(0, 2);
  net.publish(1, 1);
  net.publish(2, 5);
  net.run(400000);
  for (std::size_t i = 0; i < 3; ++i) CHECK(net.holdsLatest(i, {1, 2, 3}));
  net.checkAllExact();
  CHECK(net.at(1).stats().fragments_sent > 0);
  CHECK(net.at(0).stats().messages_dropped == 0);
  CHECK(net.at(0).stats().retries == 0);  // a lossless link needs none
  // Once everyone is up to date only the periodic announces remain: 10 rounds in 1 s, each
  // 2 messages for 3 slots at 2 entries per message.
  const std::uint64_t sent_before = net.at(1).stats().messages_sent;
  const std::uint32_t fragments_before = net.at(1).stats().fragments_sent;
  net.run(1000000);
  CHECK(net.at(1).stats().messages_sent - sent_before == 20);
  CHECK(net.at(1).stats().fragments_sent == fragments_before);
}

TEST_CASE("comms Protocol: 50% loss on every message, every robot still gets every reachable latest blob",
          "[comms][protocol]") {
  // A chain of 5 plus a 6th robot with no link: 1 - 2 - 3 - 4 - 5, 6 alone.
  RadioParams radio;
  radio.loss = 0.5;
  radio.seed = 7;
  std::uint32_t wrong = 0;  // complete blobs that differ from every original: must stay 0
  ProtocolConfig c = testConfig();
  c.validate_blob = [](void* context, std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                       Span<const std::uint8_t> blob) {
    const Bytes original = blobOf(robot, sequence);
    if (Bytes(blob.begin(), blob.end()) != original || timestamp != Network::timestampOf(robot, sequence))
      ++*static_cast<std::uint32_t*>(context);
    return true;
  };
  c.validate_context = &wrong;
  Network lossy(6, c, radio);
  for (std::size_t i = 0; i + 1 < 5; ++i) lossy.link(i, i + 1);
  for (std::size_t i = 0; i < 6; ++i) lossy.publish(i, 1);
  lossy.run(1500000);
  for (std::size_t i = 0; i < 6; ++i) lossy.publish(i, 2);  // the latest is what must arrive
  std::uint64_t all_done = 0;
  lossy.run(8000000, [&] {
    if (all_done == 0) {
      bool done = true;
      for (std::size_t i = 0; i < 5; ++i) done = done && lossy.holdsLatest(i, {1, 2, 3, 4, 5});
      if (done) all_done = lossy.now();
    }
  });
  INFO("everyone up to date at " << all_done << " us");
  CHECK(all_done > 0);
  for (std::size_t i = 0; i < 5; ++i) {
    CHECK(lossy.holdsLatest(i, {1, 2, 3, 4, 5}));
    CHECK(lossy.at(i).slots().find(6) == nullptr);  // unreachable
    CHECK(lossy.at(i).stats().messages_dropped == 0);
  }
  CHECK(lossy.at(5).slots().count() == 1);
  lossy.checkAllExact();
  CHECK(wrong == 0);
  std::uint32_t retries = 0, accepted = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    retries += lossy.at(i).stats().retries;
    accepted += lossy.at(i).stats().blobs_accepted;
  }
  CHECK(retries > 0);  // the loss was real and repaired
  CHECK(accepted >= 5 * 4);
}

TEST_CASE("comms Protocol: duplicated and reordered messages are harmless", "[comms][protocol]") {
  RadioParams radio;
  radio.loss = 0.1;
  radio.duplicate = 0.3;
  radio.max_delay_steps = 6;
  radio.seed = 99;
  Network net(4, testConfig(), radio);
  net.mesh();
  for (std::size_t i = 0; i < 4; ++i) net.publish(i, 3);
  net.run(3000000);
  std::uint32_t duplicates = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    CHECK(net.holdsLatest(i, everyone(4)));
    CHECK(net.at(i).stats().messages_dropped == 0);
    duplicates += net.at(i).stats().fragments_duplicate;
  }
  CHECK(duplicates > 0);
  net.checkAllExact();
}

TEST_CASE("comms Protocol: the same script twice puts the same bytes on the air", "[comms][protocol]") {
  const auto script = [](std::uint64_t seed) {
    RadioParams radio;
    radio.loss = 0.3;
    radio.duplicate = 0.1;
    radio.max_delay_steps = 3;
    radio.seed = seed;
    Network net(5, testConfig(), radio);
    net.chain();
    net.link(0, 4);
    for (std::size_t i = 0; i < 5; ++i) net.publish(i, 1);
    net.run(500000);
    net.publish(2, 2);
    net.run(1000000);
    return std::make_pair(net.hash(), net.emitted());
  };
  const auto a = script(5);
  const auto b = script(5);
  CHECK(a.first == b.first);
  CHECK(a.second == b.second);
  CHECK(a.second > 100);
  CHECK(script(6).first != a.first);  // the hash does see the traffic
}

TEST_CASE("comms Protocol: with K smaller than the team, never more than K slots and the freshest kept",
          "[comms][protocol]") {
  ProtocolConfig c = testConfig();
  c.max_slots = 3;
  Network net(6, c, RadioParams());
  net.mesh();
  // Equal sequences: timestampOf() makes a larger id fresher.
  for (std::size_t i = 0; i < 6; ++i) net.publish(i, 1);
  net.run(1000000, [&] {
    for (std::size_t i = 0; i < 6; ++i) {
      REQUIRE(net.at(i).slots().count() <= 3);
      REQUIRE(net.at(i).slots().find(static_cast<std::uint16_t>(i + 1)) != nullptr);
    }
  });
  for (std::size_t i = 0; i < 6; ++i) {
    const std::uint16_t own = static_cast<std::uint16_t>(i + 1);
    std::set<std::uint16_t> expect = {own};
    for (std::uint16_t r = 6; expect.size() < 3; --r) expect.insert(r);
    std::set<std::uint16_t> held;
    for (std::uint32_t k = 0; k < net.at(i).slots().count(); ++k) held.insert(net.at(i).slots().slot(k).robot_id);
    INFO("robot " << own);
    CHECK(held == expect);
  }
  net.checkAllExact();
  // A fresher blob of an evicted robot displaces the oldest held one.
  net.publish(0, 2);  // robot 1, sequence 2: timestamp 2000001, the freshest of all
  net.run(500000);
  for (std::size_t i = 1; i < 6; ++i) {
    INFO("robot " << i + 1);
    CHECK(net.at(i).slots().find(1) != nullptr);
    CHECK(net.at(i).slots().count() == 3);
  }
}

TEST_CASE("comms Protocol: a blob the validator rejects is never stored and is counted", "[comms][protocol]") {
  ProtocolConfig c = testConfig();
  c.validate_blob = [](void*, std::uint16_t robot, std::uint32_t, std::uint64_t, Span<const std::uint8_t>) {
    return robot != 2;
  };
  Network net(3, c, RadioParams());
  net.mesh();
  for (std::size_t i = 0; i < 3; ++i) net.publish(i, 1);
  net.run(1000000);
  for (std::size_t i : {0, 2}) {
    CHECK(net.at(i).slots().find(2) == nullptr);
    CHECK(net.at(i).stats().blobs_rejected == 1);  // remembered: not fetched again every announce
    CHECK(net.at(i).slots().find(i == 0 ? 3 : 1) != nullptr);
  }
  // A new sequence is a new blob: fetched (and rejected) once more.
  net.publish(1, 2);
  net.run(500000);
  CHECK(net.at(0).stats().blobs_rejected == 2);
  CHECK(net.at(0).slots().find(2) == nullptr);
}

TEST_CASE("comms Protocol: re-requests only what is missing, then gives up after max_retries", "[comms][protocol]") {
  ProtocolConfig c = testConfig();
  Holder a(withId(c, 1));
  Holder b(withId(c, 2));
  const Bytes blob = blobOf(1, 1, 300);  // 10 fragments of 30 bytes
  REQUIRE(a.protocol.publishOwn(1, 77, span(blob), 0) == Status::kOk);
  std::uint64_t t = 0;
  const std::vector<Bytes> announce = drain(a.protocol, t);
  REQUIRE(announce.size() == 1);
  CHECK(decoded(announce[0]).type == MessageType::kAnnounce);
  REQUIRE(b.protocol.onMessage(span(announce[0]), t) == Status::kOk);
  std::vector<Bytes> request = drain(b.protocol, t);
  REQUIRE(request.size() == 1);
  const Message r = decoded(request[0]);
  REQUIRE(r.type == MessageType::kRequest);
  CHECK(r.destination == 1);
  CHECK(r.request.first == 0);
  CHECK(r.request.bitmap.empty());  // "all"
  CHECK(r.request.fragment_bytes == b.protocol.fragmentBytes());
  REQUIRE(a.protocol.onMessage(span(request[0]), t) == Status::kOk);
  const std::vector<Bytes> data = drain(a.protocol, t);
  REQUIRE(data.size() == 10);
  // Deliver all but fragments 2, 3 and 9.
  for (std::size_t k = 0; k < data.size(); ++k) {
    const Message d = decoded(data[k]);
    REQUIRE(d.type == MessageType::kData);
    CHECK(d.data.index == k);
    if (k != 2 && k != 3 && k != 9) REQUIRE(b.protocol.onMessage(span(data[k]), t) == Status::kOk);
  }
  CHECK(b.protocol.stats().fragments_received == 7);
  t += c.retry_timeout_us - 1;
  CHECK(drain(b.protocol, t).empty());  // not yet
  t += 1;
  request = drain(b.protocol, t);
  REQUIRE(request.size() == 1);
  const Message rr = decoded(request[0]);
  CHECK(rr.request.first == 2);
  REQUIRE(rr.request.bitmap.size() == 1);
  CHECK(rr.request.bitmap[0] == 0x83);  // 2 + {0, 1, 7} = 2, 3, 9
  CHECK(b.protocol.stats().retries == 1);
  REQUIRE(a.protocol.onMessage(span(request[0]), t) == Status::kOk);
  const std::vector<Bytes> resent = drain(a.protocol, t);
  REQUIRE(resent.size() == 3);
  // A duplicate, then the rest: the blob completes byte for byte.
  REQUIRE(b.protocol.onMessage(span(data[0]), t) == Status::kOk);
  CHECK(b.protocol.stats().fragments_duplicate == 1);
  for (const Bytes& m : resent) REQUIRE(b.protocol.onMessage(span(m), t) == Status::kOk);
  const Slot* s = b.protocol.slots().find(1);
  REQUIRE(s != nullptr);
  CHECK(Bytes(s->blob().begin(), s->blob().end()) == blob);
  CHECK(s->timestamp == 77);
  CHECK(b.protocol.inboundActive() == 0);

  SECTION("a silent peer: max_retries re-requests, then abandonment; a later announce restarts") {
    const Bytes next = blobOf(1, 2, 300);
    REQUIRE(a.protocol.publishOwn(2, 78, span(next), t) == Status::kOk);
    const std::vector<Bytes> ann = drain(a.protocol, t);
    REQUIRE(ann.size() == 1);
    REQUIRE(b.protocol.onMessage(span(ann[0]), t) == Status::kOk);
    const std::uint32_t sent_before = b.protocol.stats().requests_sent;
    std::uint32_t requests = 0;
    for (std::uint64_t end = t + 20 * c.retry_timeout_us; t < end; t += 1000)
      for (const Bytes& m : drain(b.protocol, t)) requests += decoded(m).type == MessageType::kRequest ? 1 : 0;
    CHECK(requests == 1 + c.max_retries);
    CHECK(b.protocol.stats().requests_sent - sent_before == 1 + c.max_retries);
    CHECK(b.protocol.stats().transfers_abandoned == 1);
    CHECK(b.protocol.inboundActive() == 0);
    REQUIRE(b.protocol.onMessage(span(ann[0]), t) == Status::kOk);
    CHECK(b.protocol.inboundActive() == 1);
  }
}

TEST_CASE("comms Protocol: stale, unservable and excess requests serve nothing", "[comms][protocol]") {
  ProtocolConfig c = testConfig();
  c.max_outbound = 1;
  Holder a(withId(c, 1));
  const Bytes blob = blobOf(1, 1, 100);
  REQUIRE(a.protocol.publishOwn(1, 5, span(blob), 0) == Status::kOk);
  (void)drain(a.protocol, 0);  // the announce
  Request r;
  r.robot_id = 1;
  r.sequence = 1;
  r.length = 100;
  r.fragment_bytes = static_cast<std::uint16_t>(a.protocol.fragmentBytes());
  Bytes msg(64);
  std::size_t n = 0;
  REQUIRE(encodeRequest(2, 1, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  const Bytes from2(msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(n));
  REQUIRE(encodeRequest(3, 1, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  const Bytes from3(msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(n));
  // The same blob cut finer (a robot with a smaller mtu) is another entry.
  r.fragment_bytes = static_cast<std::uint16_t>(a.protocol.fragmentBytes() - 1);
  REQUIRE(encodeRequest(4, 1, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  const Bytes finer(msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(n));
  r.fragment_bytes = static_cast<std::uint16_t>(a.protocol.fragmentBytes());
  REQUIRE(a.protocol.onMessage(span(from2), 1) == Status::kOk);
  REQUIRE(a.protocol.onMessage(span(from3), 1) == Status::kOk);
  CHECK(a.protocol.stats().requests_received == 2);
  CHECK(a.protocol.stats().requests_merged == 1);  // robots 2 and 3 share one entry
  CHECK(a.protocol.outboundActive() == 1);
  REQUIRE(a.protocol.onMessage(span(finer), 1) == Status::kOk);
  CHECK(a.protocol.stats().requests_busy == 1);  // the table holds one
  // The slot changes before anything was served: nothing goes out for sequence 1.
  const Bytes newer = blobOf(1, 2, 100);
  REQUIRE(a.protocol.publishOwn(2, 6, span(newer), 2) == Status::kOk);
  for (const Bytes& m : drain(a.protocol, 2)) CHECK(decoded(m).type == MessageType::kAnnounce);
  CHECK(a.protocol.stats().fragments_sent == 0);
  CHECK(a.protocol.outboundActive() == 0);
  // Requests for what we do not hold, or cut finer than our tables allow.
  REQUIRE(a.protocol.onMessage(span(from2), 3) == Status::kOk);  // sequence 1 is gone
  CHECK(a.protocol.stats().requests_unservable == 1);
  r.sequence = 2;
  r.robot_id = 9;
  REQUIRE(encodeRequest(2, 1, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  REQUIRE(a.protocol.onMessage(Span<const std::uint8_t>(msg.data(), n), 3) == Status::kOk);
  CHECK(a.protocol.stats().requests_unservable == 2);
  r.robot_id = 1;
  r.fragment_bytes = static_cast<std::uint16_t>(a.protocol.fragmentBytes() + 1);  // DATA over our mtu
  REQUIRE(encodeRequest(2, 1, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  REQUIRE(a.protocol.onMessage(Span<const std::uint8_t>(msg.data(), n), 3) == Status::kOk);
  CHECK(a.protocol.stats().requests_unservable == 3);
  // Messages for someone else, or from ourselves, are ignored.
  REQUIRE(encodeRequest(2, 7, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  REQUIRE(a.protocol.onMessage(Span<const std::uint8_t>(msg.data(), n), 3) == Status::kOk);
  REQUIRE(encodeRequest(1, 1, r, Span<std::uint8_t>(msg.data(), msg.size()), &n) == Status::kOk);
  REQUIRE(a.protocol.onMessage(Span<const std::uint8_t>(msg.data(), n), 3) == Status::kOk);
  CHECK(a.protocol.stats().messages_ignored == 2);
  CHECK(a.protocol.stats().requests_unservable == 3);
  CHECK(drain(a.protocol, 4).empty());
}

TEST_CASE("comms Protocol: every corruption and truncation of every message type is dropped, counted, and changes nothing",
          "[comms][protocol]") {
  // Two identical pairs run the same exchange; one receiving robot of each pair also gets every
  // corrupted copy of what it hears. Both must go on to emit exactly the same bytes.
  ProtocolConfig c = testConfig();
  Holder a1(withId(c, 1)), a2(withId(c, 1)), b1(withId(c, 2)), b2(withId(c, 2));
  const Bytes blob = blobOf(1, 1, 100);  // 4 fragments
  REQUIRE(a1.protocol.publishOwn(1, 5, span(blob), 0) == Status::kOk);
  REQUIRE(a2.protocol.publishOwn(1, 5, span(blob), 0) == Status::kOk);
  std::uint32_t dropped = 0;
  const auto feedGarbage = [&](Protocol& p, const Bytes& original) {
    const ProtocolStats before = p.stats();
    const std::uint32_t version = p.slots().version();
    const std::uint32_t in = p.inboundActive(), out = p.outboundActive();
    for (std::size_t i = 0; i < original.size(); ++i)
      for (int x = 1; x < 256; ++x) {
        Bytes bad = original;
        bad[i] = static_cast<std::uint8_t>(bad[i] ^ x);
        REQUIRE(p.onMessage(span(bad), 1) == Status::kInvalidArgument);
        ++dropped;
      }
    for (std::size_t n = 0; n < original.size(); ++n) {
      REQUIRE(p.onMessage(Span<const std::uint8_t>(original.data(), n), 1) == Status::kInvalidArgument);
      ++dropped;
    }
    CHECK(p.stats().messages_dropped - before.messages_dropped ==
          255 * original.size() + original.size());
    CHECK(sameExceptDropCounters(before, p.stats()));
    CHECK(p.slots().version() == version);
    CHECK(p.inboundActive() == in);
    CHECK(p.outboundActive() == out);
  };
  const auto step = [&](Protocol& from1, Protocol& from2, Protocol& to1, Protocol& to2, std::uint64_t t) {
    const std::vector<Bytes> m1 = drain(from1, t), m2 = drain(from2, t);
    REQUIRE(m1 == m2);
    for (const Bytes& m : m1) {
      feedGarbage(to1, m);
      REQUIRE(to1.onMessage(span(m), t) == Status::kOk);
      REQUIRE(to2.onMessage(span(m), t) == Status::kOk);
    }
    return m1.size();
  };
  CHECK(step(a1.protocol, a2.protocol, b1.protocol, b2.protocol, 1) == 1);  // ANNOUNCE
  CHECK(step(b1.protocol, b2.protocol, a1.protocol, a2.protocol, 2) == 1);  // REQUEST
  CHECK(step(a1.protocol, a2.protocol, b1.protocol, b2.protocol, 3) == 4);  // DATA x 4
  CHECK(dropped > 0);
  REQUIRE(b1.protocol.slots().find(1) != nullptr);
  CHECK(Bytes(b1.protocol.slots().find(1)->blob().begin(), b1.protocol.slots().find(1)->blob().end()) == blob);
  for (std::uint64_t t = 4; t < 400000; t += 5000) {
    REQUIRE(drain(a1.protocol, t) == drain(a2.protocol, t));
    REQUIRE(drain(b1.protocol, t) == drain(b2.protocol, t));
  }
  CHECK(b1.protocol.stats().blobs_accepted == b2.protocol.stats().blobs_accepted);
}

TEST_CASE("comms Protocol: argument and capacity errors give their Status", "[comms][protocol]") {
  const ProtocolConfig good = testConfig();
  std::vector<unsigned char> buffer(Protocol::requiredBytes(good));
  Protocol p;
  const auto initWith = [&](const ProtocolConfig& c) {
    std::vector<unsigned char> b(Protocol::requiredBytes(c) + 1);
    return p.init(c, b.data(), b.size());
  };
  ProtocolConfig c = good;
  c.mtu = kMinMtu - 1;
  CHECK(initWith(c) == Status::kInvalidArgument);
  CHECK(Protocol::requiredBytes(c) == 0);
  c.mtu = kMinMtu;
  c.max_blob_bytes = 600;
  CHECK(initWith(c) == Status::kOk);
  CHECK(p.fragmentBytes() == 1);
  CHECK(p.announceEntriesPerMessage() == 1);
  c.max_blob_bytes = kMaxFragments + 1;  // 65536 one-byte fragments
  CHECK(initWith(c) == Status::kInvalidArgument);
  c = good;
  c.mtu = kMaxMtu + 1;
  CHECK(initWith(c) == Status::kInvalidArgument);
  c = good;
  c.max_slots = 0;
  CHECK(initWith(c) == Status::kInvalidArgument);
  c = good;
  c.max_blob_bytes = 0;
  CHECK(initWith(c) == Status::kInvalidArgument);
  c = good;
  c.own_robot_id = kBroadcastId;
  CHECK(initWith(c) == Status::kInvalidArgument);
  c = good;
  c.announce_interval_us = 0;
  CHECK(initWith(c) == Status::kInvalidArgument);
  c = good;
  c.retry_timeout_us = 0;
  CHECK(initWith(c) == Status::kInvalidArgument);
  CHECK(p.init(good, nullptr, 100) == Status::kInvalidArgument);
  CHECK(p.init(good, buffer.data(), buffer.size() / 2) == Status::kOutOfMemory);
  // Not initialized after a failed init.
  std::size_t written = 7;
  Bytes out(good.mtu);
  CHECK(p.poll(0, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kNotInitialized);
  CHECK(written == 0);
  CHECK(p.onMessage(span(out), 0) == Status::kNotInitialized);
  const Bytes blob = blobOf(1, 1, 600);
  CHECK(p.publishOwn(1, 1, span(blob), 0) == Status::kNotInitialized);

  REQUIRE(p.init(good, buffer.data(), buffer.size()) == Status::kOk);
  CHECK(p.poll(0, Span<std::uint8_t>(out.data(), out.size()), &written) == Status::kOk);
  CHECK(written == 0);  // nothing held, nothing to say
  CHECK(p.poll(0, Span<std::uint8_t>(out.data(), good.mtu - 1), &written) == Status::kInvalidArgument);
  CHECK(p.poll(0, Span<std::uint8_t>(out.data(), out.size()), nullptr) == Status::kInvalidArgument);
  const Bytes too_big = blobOf(1, 1, 601);
  CHECK(p.publishOwn(1, 1, span(too_big), 0) == Status::kInvalidArgument);
  CHECK(p.publishOwn(1, 1, Span<const std::uint8_t>(), 0) == Status::kInvalidArgument);
  CHECK(p.publishOwn(3, 1, span(blob), 0) == Status::kOk);
  CHECK(p.publishOwn(3, 2, span(blob), 0) == Status::kAlreadyExists);
  CHECK(p.publishOwn(2, 2, span(blob), 0) == Status::kAlreadyExists);
  CHECK(p.slots().find(good.own_robot_id)->sequence == 3);
  // Announced blobs larger than our slots are never requested.
  const std::vector<AnnounceEntry> big = {{9, 1, 1, good.max_blob_bytes + 1}};
  REQUIRE(encodeAnnounce(5, Span<const AnnounceEntry>(big.data(), 1), Span<std::uint8_t>(out.data(), out.size()),
                         &written) == Status::kOk);
  CHECK(p.onMessage(Span<const std::uint8_t>(out.data(), written), 0) == Status::kOk);
  CHECK(p.inboundActive() == 0);
}

TEST_CASE("comms Protocol: requiredBytes is exact at any buffer alignment", "[comms][protocol]") {
  std::vector<ProtocolConfig> configs(3, testConfig());
  configs[0].mtu = kMinMtu;
  configs[0].max_slots = 1;
  configs[0].max_blob_bytes = 1;
  configs[0].max_inbound = 0;
  configs[0].max_outbound = 0;
  configs[1].max_slots = 3;
  configs[1].max_inbound = 1;
  configs[2].mtu = 1500;
  configs[2].max_blob_bytes = 9000;
  configs[2].max_slots = 5;
  for (std::size_t k = 0; k < configs.size(); ++k) {
    ProtocolConfig c = configs[k];
    const std::size_t required = Protocol::requiredBytes(c);
    REQUIRE(required > 0);
    for (const std::size_t misalign : {0, 1, 7, 13}) {
      INFO("config " << k << ", misaligned by " << misalign << ", requiredBytes " << required);
      // The buffer ends where the allocation ends: ASan sees any write past it.
      std::vector<unsigned char> storage(required + misalign);
      unsigned char* buffer = storage.data() + misalign;
      Protocol p;
      REQUIRE(p.init(c, buffer, required) == Status::kOk);
      CHECK(p.bytesUsed() <= required);
      // Use every table: a full-size own blob, every inbound and outbound transfer busy. An
      // outbound entry serves one blob whoever asks, so the other entries need other blobs: full-
      // size ones of other robots, overheard fragment by fragment (timestamp 0: the oldest).
      const Bytes blob = blobOf(1, 1, c.max_blob_bytes);
      REQUIRE(p.publishOwn(1, 1, span(blob), 0) == Status::kOk);
      Bytes out(c.mtu);
      std::size_t n = 0;
      std::vector<std::uint16_t> served = {c.own_robot_id};
      for (std::uint16_t other = 40; served.size() < c.max_outbound && served.size() < c.max_slots && c.max_inbound > 0;
           ++other) {
        const Bytes theirs = blobOf(other, 1, c.max_blob_bytes);
        Data d;
        d.robot_id = other;
        d.sequence = 1;
        d.timestamp = 0;
        d.length = c.max_blob_bytes;
        d.fragment_bytes = static_cast<std::uint16_t>(p.fragmentBytes());
        d.count = static_cast<std::uint16_t>(fragmentCount(d.length, d.fragment_bytes));
        for (std::uint16_t f = 0; f < d.count; ++f) {
          d.index = f;
          d.payload = span(theirs).subspan(std::size_t{f} * d.fragment_bytes,
                                           fragmentPayloadBytes(d.length, d.fragment_bytes, f));
          REQUIRE(encodeData(other, kBroadcastId, d, Span<std::uint8_t>(out.data(), out.size()), &n) == Status::kOk);
          REQUIRE(p.onMessage(Span<const std::uint8_t>(out.data(), n), 0) == Status::kOk);
        }
        REQUIRE(p.slots().find(other) != nullptr);
        served.push_back(other);
      }
      for (std::uint32_t r = 0; r < c.max_outbound; ++r) {
        Request q;
        q.robot_id = served[r % served.size()];
        q.sequence = 1;
        q.length = c.max_blob_bytes;
        q.fragment_bytes = static_cast<std::uint16_t>(p.fragmentBytes());
        REQUIRE(encodeRequest(static_cast<std::uint16_t>(10 + r), c.own_robot_id, q,
                              Span<std::uint8_t>(out.data(), out.size()), &n) == Status::kOk);
        REQUIRE(p.onMessage(Span<const std::uint8_t>(out.data(), n), 0) == Status::kOk);
      }
      CHECK(p.outboundActive() == std::min<std::uint32_t>(c.max_outbound, static_cast<std::uint32_t>(served.size())));
      for (std::uint32_t r = 0; r < c.max_inbound; ++r) {
        const std::vector<AnnounceEntry> e = {{static_cast<std::uint16_t>(20 + r), 1, 1, c.max_blob_bytes}};
        REQUIRE(encodeAnnounce(30, Span<const AnnounceEntry>(e.data(), 1), Span<std::uint8_t>(out.data(), out.size()),
                               &n) == Status::kOk);
        REQUIRE(p.onMessage(Span<const std::uint8_t>(out.data(), n), 0) == Status::kOk);
      }
      CHECK(p.inboundActive() == std::min<std::uint32_t>(c.max_inbound, c.max_slots - 1));
      (void)drain(p, 0);
      // One byte less than what the layout took at this address does not hold it.
      Protocol smaller;
      CHECK(smaller.init(c, buffer, p.bytesUsed() - 1) == Status::kOutOfMemory);
    }
  }
}
