// Protocol: the announce / request / data exchange that fills a robot's SlotCache from its
// neighbours, as a pure state machine: bytes in (onMessage), bytes out (poll), time passed in.
// No I/O, no clock, no randomness: the same calls give the same bytes. docs/protocol.md.
//
// The Protocol owns its SlotCache (laid out in the same buffer; requiredBytes() includes it) and
// serves every slot it holds, not only its own, so blobs travel across robots that never meet.
// The radio is a broadcast medium and the protocol uses it: DATA goes to everyone, a server sends
// each wanted fragment of a blob once per round however many robots asked for it, and every
// robot that wants the blob takes the fragments it hears, asked for or not.
// Blobs are opaque: an optional validator decides whether a complete blob may enter the cache.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/comms/messages.hpp"
#include "ddfsam/comms/slot_cache.hpp"
#include "ddfsam/core/arena.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::comms {

/// Called once per complete blob before it enters the cache; false rejects it (never stored,
/// counted in blobs_rejected). Must be deterministic for the protocol to be.
using BlobValidator = bool (*)(void* context, std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                               Span<const std::uint8_t> blob);

struct ProtocolConfig {
  std::uint16_t own_robot_id = 0;     ///< any id but kBroadcastId
  /// Largest message poll() emits, bytes: kMinMtu (35, one DATA payload byte) .. kMaxMtu. The
  /// team should share one value: fragments are cut to the requester's mtu, and a server whose
  /// mtu is smaller than that refuses the request.
  std::uint32_t mtu = 256;
  std::uint32_t max_slots = 8;        ///< K >= 1, own slot included (SlotCache)
  /// Largest blob held, sent or received (1..kMaxBlobBytes, and at most 65535 fragments of
  /// mtu - 34 bytes). Blobs announced larger than this are never requested.
  std::uint32_t max_blob_bytes = 8192;
  std::uint32_t max_inbound = 2;      ///< blobs reassembled at once (each a max_blob_bytes buffer); 0: never request
  /// Blobs served at once (one entry per blob, whatever the number of requesters); 0: never serve
  std::uint32_t max_outbound = 4;
  std::uint64_t announce_interval_us = 1000000;  ///< period of the ANNOUNCE rounds (>= 1)
  std::uint64_t retry_timeout_us = 200000;       ///< no progress for this long: re-request (>= 1)
  /// Re-requests in a row without progress before a transfer is abandoned (a fragment that
  /// arrives resets the count; a later ANNOUNCE restarts an abandoned blob).
  std::uint32_t max_retries = 5;
  BlobValidator validate_blob = nullptr;  ///< null: every complete blob is accepted
  void* validate_context = nullptr;
};

/// Counters since init (they only grow). "Dropped" means malformed; "ignored" well-formed but
/// not for us.
struct ProtocolStats {
  std::uint32_t messages_sent = 0;      ///< messages poll() emitted (all types)
  std::uint64_t bytes_sent = 0;         ///< their bytes
  std::uint32_t messages_received = 0;  ///< onMessage() calls, whatever became of them
  std::uint64_t bytes_received = 0;     ///< their bytes
  std::uint32_t messages_dropped = 0;   ///< failed decodeMessage(): no state changed
  std::uint32_t messages_ignored = 0;   ///< carrying our own id as sender, or a REQUEST to another robot
                                        ///< (which may still postpone ours: requests_postponed)
  std::uint32_t announces_sent = 0;
  std::uint32_t requests_sent = 0;      ///< first requests and re-requests
  std::uint32_t fragments_sent = 0;     ///< DATA messages (broadcast)
  std::uint32_t requests_received = 0;  ///< REQUESTs to us that were queued for serving
  std::uint32_t requests_merged = 0;    ///< ... of which joined an entry already serving that blob
  std::uint32_t requests_unservable = 0;  ///< REQUESTs for a (robot, sequence, length) we do not hold
                                          ///< (any more), or cut finer than our mtu / tables allow
  std::uint32_t requests_busy = 0;      ///< REQUESTs dropped because the outbound table was full
  std::uint32_t requests_postponed = 0;  ///< our REQUESTs put off because we heard another robot ask the
                                        ///< same server for every fragment we miss (the answer is broadcast)
  std::uint32_t fragments_received = 0;   ///< fragments stored into a transfer for the first time (asked for or overheard)
  std::uint32_t fragments_duplicate = 0;  ///< fragments already held (harmless)
  std::uint32_t fragments_mismatched = 0;  ///< DATA whose robot and sequence match a transfer but whose
                                           ///< timestamp, length, fragment size or count do not
  std::uint32_t fragments_unsolicited = 0;  ///< DATA for no current transfer that could not start one
                                            ///< (a blob we hold or do not want, or no free entry)
  std::uint32_t transfers_started = 0;
  std::uint32_t transfers_overheard = 0;  ///< ... of which started by an overheard DATA, not an ANNOUNCE
  std::uint32_t transfers_deferred = 0;   ///< wanted blobs not requested because the inbound table was full
  std::uint32_t transfers_abandoned = 0;  ///< max_retries re-requests in a row without progress
  std::uint32_t retries = 0;              ///< re-request rounds (each sends one or more REQUESTs)
  std::uint32_t blobs_accepted = 0;       ///< complete, validated and stored
  std::uint32_t blobs_rejected = 0;       ///< complete but refused by the validator (never stored; the
                                          ///< last max_slots such (robot, sequence) are not fetched again)
  std::uint32_t blobs_refused = 0;        ///< complete and valid, but the cache no longer wanted it
};

class Protocol {
 public:
  /// Bytes init() needs for `config`, its SlotCache included (exact, at any buffer alignment);
  /// 0 for a config init() rejects.
  static std::size_t requiredBytes(const ProtocolConfig& config);

  /// Lays everything out in [buffer, buffer + bytes). kInvalidArgument for a config out of its
  /// documented domain (or a null buffer), kOutOfMemory if the buffer is too small.
  [[nodiscard]] Status init(const ProtocolConfig& config, void* buffer, std::size_t bytes);
  /// The same, taking requiredBytes(config) from `arena` (for a facade that lays out several modules).
  [[nodiscard]] Status init(Arena& arena, const ProtocolConfig& config);

  /// The own robot's latest blob. Stored if `sequence` is newer than the last one (kAlreadyExists
  /// otherwise); then announced on the next poll(). kInvalidArgument for an empty blob or one
  /// longer than max_blob_bytes. Sequences must keep increasing across reboots (peers keep the
  /// old ones and ignore anything not newer).
  [[nodiscard]] Status publishOwn(std::uint32_t sequence, std::uint64_t timestamp, Span<const std::uint8_t> blob,
                                  std::uint64_t now);

  /// One received message (the whole datagram). kOk once it was handled (even if it was not for
  /// us); kInvalidArgument for a malformed one, which is counted in messages_dropped and changes
  /// nothing else. kNotInitialized before init.
  [[nodiscard]] Status onMessage(Span<const std::uint8_t> bytes, std::uint64_t now);

  /// Writes the next due message into `out` (at most mtu bytes) and sets *written to its size, or
  /// to 0 when nothing is due before `now`. Call it while the radio can take more. Priority: an
  /// ANNOUNCE round, then REQUESTs, then DATA (round robin over the blobs being served). `out` must
  /// hold at least mtu bytes (kInvalidArgument otherwise, or for a null written).
  [[nodiscard]] Status poll(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written);

  /// Bytes the layout took at the buffer's actual address (<= requiredBytes(), which reserves
  /// worst-case alignment padding).
  std::size_t bytesUsed() const { return bytes_used_; }
  const SlotCache& slots() const { return cache_; }
  const ProtocolStats& stats() const { return stats_; }
  const ProtocolConfig& config() const { return config_; }
  /// Payload bytes of the fragments this robot requests: mtu - 34 (kDataFixedBytes).
  std::uint32_t fragmentBytes() const { return fragment_bytes_; }
  /// ANNOUNCE entries per message: (mtu - 11) / 18, at most 255.
  std::uint32_t announceEntriesPerMessage() const { return announce_per_message_; }
  /// Transfers in progress (for tests and logs).
  std::uint32_t inboundActive() const;
  std::uint32_t outboundActive() const;

 private:
  struct Inbound {
    bool active = false;
    bool request_due = false;  // poll() owes this transfer REQUEST(s)
    bool request_all = false;  // ... and the next is the first: "all from 0" (if nothing arrived yet)
    bool postponed = false;    // a REQUEST was put off since the last progress (at most once)
    bool owed = false;         // ... and it never went out: it is due when the timeout passes
    bool resumable = false;    // inactive, abandoned: its fragments are kept for a restart of that blob
    std::uint16_t robot = 0;
    std::uint16_t peer = 0;    // where REQUESTs go: the announcer, or the sender of an overheard DATA
    std::uint32_t sequence = 0;
    std::uint64_t timestamp = 0;
    std::uint32_t length = 0;
    std::uint32_t count = 0;      // fragments of fragment_bytes_
    std::uint32_t received = 0;
    std::uint32_t retries = 0;    // in a row without progress
    std::uint32_t cursor = 0;     // re-request: next fragment index to cover
    std::uint64_t last_activity = 0;
    std::uint8_t* bytes = nullptr;
    std::uint8_t* have = nullptr;  // received-fragment bitmap
  };
  struct Rejected {  // a (robot, sequence) the validator refused: not fetched again
    bool used = false;
    std::uint16_t robot = 0;
    std::uint32_t sequence = 0;
  };
  struct Outbound {  // one blob being served, to every robot that asked for it
    bool active = false;
    std::uint16_t robot = 0;
    std::uint32_t sequence = 0;
    std::uint32_t length = 0;
    std::uint32_t fragment_bytes = 0;
    std::uint32_t count = 0;
    std::uint32_t pending = 0;  // bits set in `want`
    std::uint32_t cursor = 0;   // next index to look at: a carousel, increasing and wrapping around
    std::uint8_t* want = nullptr;  // the union of every requester's wants not yet sent
  };

  Status layOut(Arena& arena, const ProtocolConfig& config);
  bool wanted(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp, std::uint32_t length) const;
  Inbound* transferOf(std::uint16_t robot);
  Inbound* freeInbound(std::uint16_t robot, std::uint32_t sequence);
  void startTransfer(Inbound& t, std::uint16_t robot, std::uint16_t peer, std::uint32_t sequence,
                     std::uint64_t timestamp, std::uint32_t length, bool request, std::uint64_t now);
  void considerAnnounced(const AnnounceEntry& entry, std::uint16_t peer, std::uint64_t now);
  void serveRequest(const Request& request);
  void overheardRequest(std::uint16_t server, const Request& request, std::uint64_t now);
  void acceptFragment(std::uint16_t sender, const Data& data, std::uint64_t now);
  void complete(Inbound& transfer, std::uint64_t now);
  void checkTimeouts(std::uint64_t now);
  bool emitAnnounce(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written);
  bool emitRequest(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written);
  bool emitData(Span<std::uint8_t> out, std::size_t* written);
  void sent(std::size_t bytes);

  ProtocolConfig config_;
  SlotCache cache_;
  ProtocolStats stats_;
  Inbound* inbound_ = nullptr;
  Outbound* outbound_ = nullptr;
  AnnounceEntry* announce_scratch_ = nullptr;  // one message's entries
  Rejected* rejected_ = nullptr;  // max_slots of them, replaced round robin
  std::uint32_t rejected_next_ = 0;
  std::uint32_t fragment_bytes_ = 0;
  std::uint32_t max_fragments_ = 0;  // of any transfer: fragmentCount(max_blob_bytes, fragment_bytes_)
  std::uint32_t bitmap_bytes_ = 0;
  std::uint32_t announce_per_message_ = 0;
  std::uint32_t request_window_bytes_ = 0;  // bitmap bytes a REQUEST may carry
  // ANNOUNCE rounds: one round lists every slot, in as many messages as needed.
  bool announce_pending_ = false;  // a slot changed: start a round on the next poll
  bool announce_in_round_ = false;
  std::uint32_t announce_cursor_ = 0;
  std::uint64_t next_announce_ = 0;
  std::uint32_t request_rr_ = 0;  // round robin over inbound transfers
  std::uint32_t data_rr_ = 0;     // ... and over outbound ones
  std::size_t bytes_used_ = 0;
  bool initialized_ = false;
};

}  // namespace ddfsam::comms
