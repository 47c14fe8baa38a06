// A deterministic simulated broadcast radio between the robots of the host harness, driven in
// simulated time (seconds). Host-only (std::vector, std::map), but the same seed, the same calls,
// give the same deliveries on every platform: loss decisions come from one ddfsam::sim::Random
// drawn in a fixed order, and every container whose order matters is ordered.
//
// The model:
// - Nodes 0..N-1 start alive at (0, 0) with an idle transmitter. The caller moves them with
//   setPosition() (true positions) and kills / revives them with setAlive().
// - Two nodes are linked while both are alive and their distance is <= range_m (boundary
//   included).
// - Each node has one half-duplex transmitter. send() puts a message of B bytes on the sender's
//   air from start = max(now, when the transmitter is next free) to end = start + B / bandwidth;
//   a message sent while the transmitter is busy queues behind the earlier ones. canSend(node,
//   now) is true while the transmitter is idle at `now` (free time <= now).
// - Broadcast: at the end of a transmission every other alive node within range of the sender
//   independently receives it with probability 1 - loss, at end + latency. The receivers and the
//   loss draws are decided when the transmission is resolved, which is the first deliverUntil(t)
//   with t >= end, with positions and liveness as last set before that call. Resolution visits
//   transmissions by (end, transmission number) and, within one, the candidate receivers (alive,
//   in range) in increasing id, drawing one uniform per candidate even when loss is 0 (so the
//   same seed couples runs at different loss rates: a copy lost at loss p is lost at any p' > p).
// - A dead node neither sends nor receives. setAlive(node, false) aborts the node's transmissions
//   not yet resolved (in progress or queued) and drops every copy still on its way to it; its
//   transmitter is idle again when it rejoins.
//
// Counters: bytes are counted when send() accepts a message (bytes_total once per transmission,
// the sender's bytes_sent), bytes_received when a copy is handed out by deliverUntil().
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "ddfsam_sim/random.hpp"

namespace ddfsam::sim {

/// The smallest mtu parseRadioParams accepts (a wire-format header and a little payload).
constexpr std::size_t kRadioMinMtu = 32;
/// The largest mtu parseRadioParams accepts.
constexpr std::size_t kRadioMaxMtu = 1u << 20;

/// Defaults: 30 m range, 2000 B/s, 256-byte mtu, no loss, 10 ms latency.
struct RadioParams {
  double range_m = 30.0;                 ///< > 0: link while distance <= range_m
  double bandwidth_bytes_per_s = 2000.0; ///< > 0: air time of B bytes is B / bandwidth
  std::size_t mtu = 256;                 ///< kRadioMinMtu..kRadioMaxMtu: larger messages are refused
  double loss = 0.0;                     ///< [0, 1): independent per receiver and message
  double latency_s = 0.01;               ///< >= 0: from the end of a transmission to its delivery
};

/// True if every field is in its documented range; otherwise false with a one-line reason.
bool validateRadioParams(const RadioParams& params, std::string* error);

/// Parses the CLI form `range=M,bw=BYTES_PER_S,mtu=BYTES,loss=P,latency=S`: any subset of the
/// keys (the empty string included), in any order, each at most once; the others keep the
/// defaults of RadioParams. Values are decimal numbers (mtu an integer); the result must pass
/// validateRadioParams. On failure returns false, leaves *out untouched and puts a one-line
/// message naming the problem in *error (if non-null).
bool parseRadioParams(const std::string& spec, RadioParams* out, std::string* error);

/// One delivered copy of a message.
struct Delivery {
  int receiver = 0;
  int sender = 0;
  double time = 0;                   ///< end of transmission + latency
  std::uint64_t transmission = 0;    ///< global transmission number (0, 1, ... in send() order)
  std::vector<std::uint8_t> bytes;
};

struct RadioNodeCounters {
  std::uint64_t messages_sent = 0;       ///< accepted by send()
  std::uint64_t bytes_sent = 0;          ///< bytes of those
  std::uint64_t messages_received = 0;   ///< copies handed out by deliverUntil()
  std::uint64_t bytes_received = 0;      ///< bytes of those
  std::uint64_t messages_lost = 0;       ///< copies to this node dropped by the loss draw
  std::uint64_t messages_dropped_dead = 0;  ///< copies to this node dropped because it died first
  std::uint64_t messages_aborted = 0;    ///< this node's transmissions cut off by its death
};

/// One linked pair at one recordLinks() call; a < b.
struct LinkRecord {
  double time = 0;
  int a = 0;
  int b = 0;
};

class Radio {
 public:
  /// `params` must pass validateRadioParams (checked by assert); nodes >= 0.
  Radio(int nodes, const RadioParams& params, std::uint64_t seed);

  int nodes() const { return static_cast<int>(nodes_.size()); }
  const RadioParams& params() const { return params_; }

  /// Air time of a message of `bytes` bytes: bytes / bandwidth.
  double airtime(std::size_t bytes) const;

  // --- the world, as the caller sets it. Out-of-range node ids are ignored (false).
  bool setPosition(int node, double x, double y);
  bool setAlive(int node, bool alive);
  bool alive(int node) const;

  // --- sending
  /// True if `node` is alive and its transmitter is idle at `now`.
  bool canSend(int node, double now) const;
  /// When the node's transmitter is next idle (-infinity if it never sent since (re)joining).
  double transmitterFreeAt(int node) const;
  /// Schedules a broadcast of bytes[0..n). False (nothing scheduled, nothing counted) if the node
  /// is out of range or dead, n is 0 or above mtu, bytes is null, or now is not finite.
  bool send(int node, const std::uint8_t* bytes, std::size_t n, double now);

  // --- receiving
  /// Resolves every transmission ended at or before `now`, then hands out (and forgets) every
  /// copy due at or before `now`, ordered by time, then transmission number, then receiver.
  std::vector<Delivery> deliverUntil(double now);
  std::size_t pendingTransmissions() const { return transmissions_.size(); }
  std::size_t pendingDeliveries() const { return deliveries_.size(); }

  // --- links
  /// Both alive, a != b, and within range_m at their last positions.
  bool linked(int a, int b) const;
  /// When enabled, recordLinks(now) appends (now, a, b) for every linked pair, a < b, in
  /// increasing (a, b). Disabled by default; recordLinks is then a no-op.
  void setLinkLogEnabled(bool enabled) { link_log_enabled_ = enabled; }
  void recordLinks(double now);
  const std::vector<LinkRecord>& linkLog() const { return link_log_; }
  void clearLinkLog() { link_log_.clear(); }

  // --- counters
  std::uint64_t bytesTotal() const { return bytes_total_; }     ///< once per accepted transmission
  std::uint64_t transmissions() const { return next_transmission_; }
  const RadioNodeCounters& counters(int node) const;             ///< node must be in range

 private:
  struct Node {
    double x = 0;
    double y = 0;
    bool alive = true;
    double tx_free = -std::numeric_limits<double>::infinity();
    RadioNodeCounters counters;
  };
  struct Transmission {
    int sender = 0;
    std::vector<std::uint8_t> bytes;
  };
  using TransmissionKey = std::pair<double, std::uint64_t>;              // end, number
  using DeliveryKey = std::tuple<double, std::uint64_t, int>;            // time, number, receiver

  bool valid(int node) const { return node >= 0 && node < nodes(); }
  bool inRange(const Node& a, const Node& b) const;
  void resolve(const TransmissionKey& key, const Transmission& tx);

  RadioParams params_;
  Random random_;
  std::vector<Node> nodes_;
  std::map<TransmissionKey, Transmission> transmissions_;
  std::map<DeliveryKey, Delivery> deliveries_;
  std::uint64_t next_transmission_ = 0;
  std::uint64_t bytes_total_ = 0;
  bool link_log_enabled_ = false;
  std::vector<LinkRecord> link_log_;
};

}  // namespace ddfsam::sim
