// A tiny in-test radio for comms::Protocol: N robots (ids 1..N) on a fixed adjacency, time in
// 1 ms steps. Every message a robot emits is heard by each neighbour independently (a broadcast
// medium: addressed messages reach the others too, who overhear them), optionally lost, duplicated
// or delayed by a few steps (which reorders), all from one seeded splitmix generator, so a run
// is a deterministic function of its parameters. It also hashes every emitted byte and counts the
// DATA each robot puts on the air.
#pragma once

#include <catch2/catch.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "ddfsam/comms/protocol.hpp"

namespace comms_test {

using Bytes = std::vector<std::uint8_t>;

struct SplitMix {
  std::uint64_t state;
  explicit SplitMix(std::uint64_t seed) : state(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
};

/// The blob robot `robot` publishes as `sequence`: deterministic bytes of a size that varies.
inline Bytes blobOf(std::uint16_t robot, std::uint32_t sequence, std::size_t size = 0) {
  SplitMix g(0x1000u * robot + sequence);
  if (size == 0) size = 150 + g.next() % 400;
  Bytes b(size);
  for (auto& v : b) v = static_cast<std::uint8_t>(g.next());
  return b;
}

inline ddfsam::Span<const std::uint8_t> span(const Bytes& b) { return ddfsam::Span<const std::uint8_t>(b.data(), b.size()); }

struct RadioParams {
  double loss = 0;           ///< per message and receiver
  double duplicate = 0;      ///< chance a delivered message is delivered twice
  std::uint32_t max_delay_steps = 0;  ///< each delivery is delayed 0..max steps (reorders)
  std::uint64_t seed = 1;
  std::uint32_t polls_per_step = 4;   ///< radio capacity: messages per robot per ms
  std::uint64_t step_us = 1000;
};

inline std::uint64_t fnv1a(std::uint64_t h, const Bytes& b) {
  for (std::uint8_t v : b) h = (h ^ v) * 0x100000001B3ull;
  return h;
}

class Network {
 public:
  Network(std::size_t n, const ddfsam::comms::ProtocolConfig& base, const RadioParams& radio)
      : radio_(radio), rng_(radio.seed), links_(n, std::vector<bool>(n, false)), data_bytes_(n, 0), data_sent_(n, 0) {
    for (std::size_t i = 0; i < n; ++i) {
      auto node = std::make_unique<Node>();
      ddfsam::comms::ProtocolConfig c = base;
      c.own_robot_id = static_cast<std::uint16_t>(i + 1);
      node->buffer.resize(ddfsam::comms::Protocol::requiredBytes(c));
      REQUIRE(node->protocol.init(c, node->buffer.data(), node->buffer.size()) == ddfsam::Status::kOk);
      nodes_.push_back(std::move(node));
    }
  }
  void link(std::size_t a, std::size_t b) { links_[a][b] = links_[b][a] = true; }
  void chain() {
    for (std::size_t i = 0; i + 1 < nodes_.size(); ++i) link(i, i + 1);
  }
  void mesh() {
    for (std::size_t i = 0; i < nodes_.size(); ++i)
      for (std::size_t j = i + 1; j < nodes_.size(); ++j) link(i, j);
  }
  ddfsam::comms::Protocol& at(std::size_t i) { return nodes_[i]->protocol; }
  std::size_t size() const { return nodes_.size(); }
  std::uint64_t now() const { return now_; }

  /// Publishes robot (i + 1)'s blob `sequence` now (of `size` bytes, or blobOf()'s size) and
  /// remembers it as that robot's latest.
  void publish(std::size_t i, std::uint32_t sequence, std::size_t size = 0) {
    const std::uint16_t robot = static_cast<std::uint16_t>(i + 1);
    const Bytes blob = blobOf(robot, sequence, size);
    REQUIRE(at(i).publishOwn(sequence, timestampOf(robot, sequence), span(blob), now_) == ddfsam::Status::kOk);
    latest_[robot] = sequence;
    sizes_[{robot, sequence}] = size;  // 0: blobOf() picks it (and draws differently)
  }
  /// The blob robot `robot` published as `sequence` (empty if it did not).
  Bytes original(std::uint16_t robot, std::uint32_t sequence) const {
    const auto it = sizes_.find({robot, sequence});
    return it == sizes_.end() ? Bytes() : blobOf(robot, sequence, it->second);
  }
  static std::uint64_t timestampOf(std::uint16_t robot, std::uint32_t sequence) {
    return 1000000ull * sequence + robot;
  }
  const std::map<std::uint16_t, std::uint32_t>& latest() const { return latest_; }

  /// One time step: every robot polls up to polls_per_step messages, then due deliveries happen.
  /// `each` (if given) runs after every step.
  void step() {
    Bytes out(at(0).config().mtu);
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      for (std::uint32_t p = 0; p < radio_.polls_per_step; ++p) {
        std::size_t written = 0;
        REQUIRE(at(i).poll(now_, ddfsam::Span<std::uint8_t>(out.data(), out.size()), &written) == ddfsam::Status::kOk);
        if (written == 0) break;
        REQUIRE(written <= at(i).config().mtu);
        const Bytes message(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(written));
        hash_ = fnv1a(hash_, message);
        ++emitted_;
        if (message[1] == static_cast<std::uint8_t>(ddfsam::comms::MessageType::kData)) {
          data_bytes_[i] += message.size();
          ++data_sent_[i];
        }
        for (std::size_t j = 0; j < nodes_.size(); ++j) {
          if (!links_[i][j]) continue;
          if (radio_.loss > 0 && rng_.uniform() < radio_.loss) continue;
          const int copies = radio_.duplicate > 0 && rng_.uniform() < radio_.duplicate ? 2 : 1;
          for (int c = 0; c < copies; ++c) {
            const std::uint64_t delay = radio_.max_delay_steps == 0 ? 0 : rng_.next() % (radio_.max_delay_steps + 1);
            in_flight_.push_back({now_ + delay * radio_.step_us, j, message});
          }
        }
      }
    }
    std::vector<Flight> later;
    for (Flight& f : in_flight_) {
      if (f.due > now_) {
        later.push_back(std::move(f));
        continue;
      }
      // Well-formed messages are never "dropped"; whatever they say is handled.
      REQUIRE(at(f.to).onMessage(span(f.bytes), now_) == ddfsam::Status::kOk);
    }
    in_flight_ = std::move(later);
    now_ += radio_.step_us;
  }
  template <typename Each>
  void run(std::uint64_t duration_us, Each each) {
    const std::uint64_t end = now_ + duration_us;
    while (now_ < end) {
      step();
      each();
    }
  }
  void run(std::uint64_t duration_us) {
    run(duration_us, [] {});
  }

  /// True if robot i holds, byte for byte, the latest blob of every robot in `robots`.
  bool holdsLatest(std::size_t i, const std::vector<std::uint16_t>& robots) {
    for (std::uint16_t r : robots) {
      const ddfsam::comms::Slot* s = at(i).slots().find(r);
      const auto it = latest_.find(r);
      if (s == nullptr || it == latest_.end() || s->sequence != it->second) return false;
      if (Bytes(s->blob().begin(), s->blob().end()) != original(r, it->second)) return false;
    }
    return true;
  }
  /// Every held slot is an exact original (some sequence some robot really published).
  void checkAllExact() {
    for (std::size_t i = 0; i < nodes_.size(); ++i)
      for (std::uint32_t k = 0; k < at(i).slots().count(); ++k) {
        const ddfsam::comms::Slot& s = at(i).slots().slot(k);
        INFO("robot " << i + 1 << " slot of robot " << s.robot_id << " sequence " << s.sequence);
        REQUIRE(Bytes(s.blob().begin(), s.blob().end()) == original(s.robot_id, s.sequence));
        REQUIRE(s.timestamp == timestampOf(s.robot_id, s.sequence));
      }
  }
  std::uint64_t hash() const { return hash_; }
  std::uint64_t emitted() const { return emitted_; }
  /// DATA messages robot i emitted, and their bytes.
  std::uint64_t dataSent(std::size_t i) const { return data_sent_[i]; }
  std::uint64_t dataBytes(std::size_t i) const { return data_bytes_[i]; }
  std::uint64_t dataBytesTotal() const {
    std::uint64_t sum = 0;
    for (std::uint64_t b : data_bytes_) sum += b;
    return sum;
  }

 private:
  struct Node {
    std::vector<unsigned char> buffer;
    ddfsam::comms::Protocol protocol;
  };
  struct Flight {
    std::uint64_t due;
    std::size_t to;
    Bytes bytes;
  };
  RadioParams radio_;
  SplitMix rng_;
  std::vector<std::vector<bool>> links_;
  std::vector<std::unique_ptr<Node>> nodes_;
  std::vector<Flight> in_flight_;
  std::vector<std::uint64_t> data_bytes_;
  std::vector<std::uint64_t> data_sent_;
  std::map<std::uint16_t, std::uint32_t> latest_;
  std::map<std::pair<std::uint16_t, std::uint32_t>, std::size_t> sizes_;
  std::uint64_t now_ = 0;
  std::uint64_t hash_ = 0xCBF29CE484222325ull;
  std::uint64_t emitted_ = 0;
};

/// A config for tests: a small radio (mtu 64: 30-byte fragments, 2 announce entries per message).
inline ddfsam::comms::ProtocolConfig testConfig() {
  ddfsam::comms::ProtocolConfig c;
  c.mtu = 64;
  c.max_slots = 8;
  c.max_blob_bytes = 600;
  c.max_inbound = 2;
  c.max_outbound = 3;
  c.announce_interval_us = 100000;
  c.retry_timeout_us = 20000;
  c.max_retries = 4;
  return c;
}

}  // namespace comms_test
