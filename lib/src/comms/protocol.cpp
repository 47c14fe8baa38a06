#include "ddfsam/comms/protocol.hpp"

#include <cstring>

#include "ddfsam/core/assert.hpp"

namespace ddfsam::comms {
namespace {

bool testBit(const std::uint8_t* bits, std::uint32_t i) { return ((bits[i >> 3] >> (i & 7u)) & 1u) != 0; }
void setBit(std::uint8_t* bits, std::uint32_t i) { bits[i >> 3] = static_cast<std::uint8_t>(bits[i >> 3] | (1u << (i & 7u))); }
void clearBit(std::uint8_t* bits, std::uint32_t i) {
  bits[i >> 3] = static_cast<std::uint8_t>(bits[i >> 3] & ~(1u << (i & 7u)));
}

// Time never runs backwards for the protocol: an earlier `now` counts as no time passed.
std::uint64_t elapsed(std::uint64_t since, std::uint64_t now) { return now > since ? now - since : 0; }

SlotCacheConfig cacheConfig(const ProtocolConfig& config) {
  SlotCacheConfig c;
  c.own_robot_id = config.own_robot_id;
  c.max_slots = config.max_slots;
  c.max_blob_bytes = config.max_blob_bytes;
  return c;
}

// Derived sizes; valid only for a config that passed validConfig().
std::uint32_t fragmentBytesFor(const ProtocolConfig& config) {
  return static_cast<std::uint32_t>(config.mtu - kDataFixedBytes);
}
std::uint32_t bitmapBytesFor(const ProtocolConfig& config) {
  return (fragmentCount(config.max_blob_bytes, fragmentBytesFor(config)) + 7) / 8;
}

bool validConfig(const ProtocolConfig& c) {
  if (c.own_robot_id == kBroadcastId || c.mtu < kMinMtu || c.mtu > kMaxMtu || c.max_slots == 0 ||
      c.max_blob_bytes == 0 || c.max_blob_bytes > kMaxBlobBytes || c.announce_interval_us == 0 ||
      c.retry_timeout_us == 0)
    return false;
  return fragmentCount(c.max_blob_bytes, fragmentBytesFor(c)) <= kMaxFragments;
}

}  // namespace

Status Protocol::layOut(Arena& arena, const ProtocolConfig& config) {
  DDF_TRY(cache_.init(arena, cacheConfig(config)));
  const std::uint32_t bitmap = bitmapBytesFor(config);
  inbound_ = arena.allocate<Inbound>(config.max_inbound);
  for (std::uint32_t i = 0; i < config.max_inbound; ++i) {
    std::uint8_t* bytes = arena.allocate<std::uint8_t>(config.max_blob_bytes);
    std::uint8_t* have = arena.allocate<std::uint8_t>(bitmap);
    if (inbound_ != nullptr) {
      inbound_[i].bytes = bytes;
      inbound_[i].have = have;
    }
  }
  outbound_ = arena.allocate<Outbound>(config.max_outbound);
  for (std::uint32_t i = 0; i < config.max_outbound; ++i) {
    std::uint8_t* want = arena.allocate<std::uint8_t>(bitmap);
    if (outbound_ != nullptr) outbound_[i].want = want;
  }
  std::uint32_t per_message = static_cast<std::uint32_t>((config.mtu - kAnnounceFixedBytes) / kAnnounceEntryBytes);
  if (per_message > kMaxAnnounceEntries) per_message = kMaxAnnounceEntries;
  announce_scratch_ = arena.allocate<AnnounceEntry>(per_message < config.max_slots ? per_message : config.max_slots);
  rejected_ = arena.allocate<Rejected>(config.max_slots);
  if (!arena.counting() && arena.failed()) return Status::kOutOfMemory;
  return Status::kOk;
}

std::size_t Protocol::requiredBytes(const ProtocolConfig& config) {
  if (!validConfig(config)) return 0;
  Arena counter;
  Protocol probe;
  (void)probe.layOut(counter, config);
  return counter.used();
}

Status Protocol::init(const ProtocolConfig& config, void* buffer, std::size_t bytes) {
  initialized_ = false;
  if (buffer == nullptr) return Status::kInvalidArgument;
  Arena arena(buffer, bytes);
  return init(arena, config);
}

Status Protocol::init(Arena& arena, const ProtocolConfig& config) {
  initialized_ = false;
  if (!validConfig(config)) return Status::kInvalidArgument;
  const std::size_t start = arena.used();
  DDF_TRY(layOut(arena, config));
  bytes_used_ = arena.used() - start;
  config_ = config;
  stats_ = ProtocolStats();
  fragment_bytes_ = fragmentBytesFor(config);
  max_fragments_ = fragmentCount(config.max_blob_bytes, fragment_bytes_);
  bitmap_bytes_ = bitmapBytesFor(config);
  announce_per_message_ = static_cast<std::uint32_t>((config.mtu - kAnnounceFixedBytes) / kAnnounceEntryBytes);
  if (announce_per_message_ > kMaxAnnounceEntries) announce_per_message_ = kMaxAnnounceEntries;
  const std::size_t window = config.mtu - kRequestFixedBytes;
  request_window_bytes_ = static_cast<std::uint32_t>(window < 255 ? window : 255);
  for (std::uint32_t i = 0; i < config.max_inbound; ++i) inbound_[i].active = inbound_[i].resumable = false;
  for (std::uint32_t i = 0; i < config.max_outbound; ++i) outbound_[i].active = false;
  for (std::uint32_t i = 0; i < config.max_slots; ++i) rejected_[i].used = false;
  rejected_next_ = 0;
  announce_pending_ = false;
  announce_in_round_ = false;
  announce_cursor_ = 0;
  next_announce_ = 0;  // the first poll with something to say announces it
  request_rr_ = 0;
  data_rr_ = 0;
  initialized_ = true;
  return Status::kOk;
}

std::uint32_t Protocol::inboundActive() const {
  std::uint32_t n = 0;
  for (std::uint32_t i = 0; initialized_ && i < config_.max_inbound; ++i) n += inbound_[i].active ? 1u : 0u;
  return n;
}

std::uint32_t Protocol::outboundActive() const {
  std::uint32_t n = 0;
  for (std::uint32_t i = 0; initialized_ && i < config_.max_outbound; ++i) n += outbound_[i].active ? 1u : 0u;
  return n;
}

Status Protocol::publishOwn(std::uint32_t sequence, std::uint64_t timestamp, Span<const std::uint8_t> blob,
                            std::uint64_t now) {
  if (!initialized_) return Status::kNotInitialized;
  DDF_TRY(cache_.setOwn(sequence, timestamp, blob, now));
  announce_pending_ = true;
  return Status::kOk;
}

// ------------------------------------------------------------------------------------------------
// Input

Status Protocol::onMessage(Span<const std::uint8_t> bytes, std::uint64_t now) {
  if (!initialized_) return Status::kNotInitialized;
  ++stats_.messages_received;
  stats_.bytes_received += bytes.size();
  Message m;
  if (decodeMessage(bytes, &m) != Status::kOk) {
    ++stats_.messages_dropped;
    return Status::kInvalidArgument;
  }
  if (m.sender == config_.own_robot_id) {
    ++stats_.messages_ignored;
    return Status::kOk;
  }
  switch (m.type) {
    case MessageType::kAnnounce:
      for (std::uint32_t i = 0; i < m.announce_count; ++i) considerAnnounced(announceEntry(m, i), m.sender, now);
      break;
    case MessageType::kRequest:
      if (m.destination == config_.own_robot_id) {
        serveRequest(m.request);
      } else {  // for another server (or a broadcast REQUEST, which the decoder refuses): not ours to serve
        ++stats_.messages_ignored;
        overheardRequest(m.destination, m.request, now);
      }
      break;
    case MessageType::kData: acceptFragment(m.sender, m.data, now); break;  // whoever it was addressed to
  }
  return Status::kOk;
}

bool Protocol::wanted(std::uint16_t robot, std::uint32_t sequence, std::uint64_t timestamp,
                      std::uint32_t length) const {
  // Our own blob only ever comes from publishOwn(); anything else is never requested either.
  if (robot == config_.own_robot_id || length > config_.max_blob_bytes) return false;
  if (cache_.wouldAccept(robot, sequence, timestamp) != Status::kOk) return false;
  for (std::uint32_t i = 0; i < config_.max_slots; ++i)
    if (rejected_[i].used && rejected_[i].robot == robot && rejected_[i].sequence == sequence) return false;
  return true;
}

// At most one transfer per robot is active: a newer sequence takes over its entry.
Protocol::Inbound* Protocol::transferOf(std::uint16_t robot) {
  for (std::uint32_t i = 0; i < config_.max_inbound; ++i)
    if (inbound_[i].active && inbound_[i].robot == robot) return &inbound_[i];
  return nullptr;
}

// A free entry for (robot, sequence): the one an abandoned transfer of that very blob left (its
// fragments are still there), else one no abandoned transfer holds, else any free one.
Protocol::Inbound* Protocol::freeInbound(std::uint16_t robot, std::uint32_t sequence) {
  Inbound* best = nullptr;
  int best_rank = 3;
  for (std::uint32_t i = 0; i < config_.max_inbound; ++i) {
    Inbound& t = inbound_[i];
    if (t.active) continue;
    const int rank = !t.resumable ? 1 : (t.robot == robot && t.sequence == sequence ? 0 : 2);
    if (rank < best_rank) {
      best = &t;
      best_rank = rank;
    }
  }
  return best;
}

void Protocol::startTransfer(Inbound& t, std::uint16_t robot, std::uint16_t peer, std::uint32_t sequence,
                             std::uint64_t timestamp, std::uint32_t length, bool request, std::uint64_t now) {
  // The fragments an abandoned transfer of the same blob got stay (its peer went quiet; they are
  // the same bytes whoever sends them, and the validator sees the whole blob anyway).
  const bool resume = t.resumable && t.robot == robot && t.sequence == sequence && t.timestamp == timestamp &&
                      t.length == length;
  t.resumable = false;
  t.active = true;
  t.request_due = request;
  t.request_all = request;
  t.postponed = false;
  t.owed = false;
  t.robot = robot;
  t.peer = peer;
  t.sequence = sequence;
  t.timestamp = timestamp;
  t.length = length;
  t.count = fragmentCount(length, fragment_bytes_);
  t.retries = 0;
  t.cursor = 0;
  t.last_activity = now;
  if (!resume) {
    t.received = 0;
    std::memset(t.have, 0, (t.count + 7) / 8);
  }
  ++stats_.transfers_started;
}

void Protocol::considerAnnounced(const AnnounceEntry& e, std::uint16_t peer, std::uint64_t now) {
  if (!wanted(e.robot_id, e.sequence, e.timestamp, e.length)) return;
  Inbound* slot = transferOf(e.robot_id);
  if (slot != nullptr) {
    if (slot->sequence > e.sequence) return;  // already fetching something newer
    if (slot->sequence == e.sequence) {
      // Covered. A transfer that has stalled turns to the latest announcer (its first server
      // may have moved away); the fragments are cut the same whoever serves them.
      if (slot->retries > 0 && slot->timestamp == e.timestamp && slot->length == e.length) slot->peer = peer;
      return;
    }
    // An older sequence: this one supersedes it.
  } else {
    slot = freeInbound(e.robot_id, e.sequence);
  }
  if (slot == nullptr) {
    ++stats_.transfers_deferred;  // the announce repeats (and its DATA may be overheard): we ask then
    return;
  }
  startTransfer(*slot, e.robot_id, peer, e.sequence, e.timestamp, e.length, true, now);
}

void Protocol::serveRequest(const Request& r) {
  const Slot* held = cache_.find(r.robot_id);
  const std::uint32_t count = fragmentCount(r.length, r.fragment_bytes);
  if (held == nullptr || held->sequence != r.sequence || held->length() != r.length ||
      kDataFixedBytes + r.fragment_bytes > config_.mtu || count > max_fragments_) {
    ++stats_.requests_unservable;
    return;
  }
  // One entry per blob (and fragment size), whoever asks: every requester's wants are merged
  // into it, and each fragment goes out once, broadcast, for all of them.
  Outbound* o = nullptr;
  for (std::uint32_t i = 0; i < config_.max_outbound; ++i) {
    Outbound& t = outbound_[i];
    if (!t.active || t.robot != r.robot_id) continue;
    if (t.sequence != r.sequence) {
      t.active = false;  // an older sequence the slot no longer holds: nothing stale is sent
    } else if (t.fragment_bytes == r.fragment_bytes && o == nullptr) {
      o = &t;  // (the length agrees: both match the held slot)
    }
  }
  if (o != nullptr) {
    ++stats_.requests_merged;
  } else {
    for (std::uint32_t i = 0; i < config_.max_outbound && o == nullptr; ++i)
      if (!outbound_[i].active) o = &outbound_[i];
    if (o == nullptr) {
      ++stats_.requests_busy;  // the requester retries after its timeout
      return;
    }
    o->active = true;
    o->robot = r.robot_id;
    o->sequence = r.sequence;
    o->length = r.length;
    o->fragment_bytes = r.fragment_bytes;
    o->count = count;
    o->pending = 0;
    o->cursor = 0;
    std::memset(o->want, 0, (count + 7) / 8);
  }
  ++stats_.requests_received;
  const auto want = [o](std::uint32_t i) {
    if (!testBit(o->want, i)) {
      setBit(o->want, i);
      ++o->pending;
    }
  };
  if (r.bitmap.empty()) {
    for (std::uint32_t i = r.first; i < count; ++i) want(i);
  } else {
    for (std::uint32_t i = 0; i < 8 * r.bitmap.size(); ++i)
      if (testBit(r.bitmap.data(), i)) want(r.first + i);  // decodeMessage() bounded these by count
  }
  // The cursor stays: the sweep goes on where it was and wraps around to what was asked below it,
  // so robots already listening get the rest first and nothing wanted is sent twice in a round.
}

namespace {
// Whether REQUEST r names fragment f.
bool names(const Request& r, std::uint32_t f) {
  if (f < r.first) return false;
  if (r.bitmap.empty()) return true;
  const std::uint32_t k = f - r.first;
  return k < 8 * r.bitmap.size() && testBit(r.bitmap.data(), k);
}
}  // namespace

void Protocol::overheardRequest(std::uint16_t server, const Request& r, std::uint64_t now) {
  // Another robot asks `server` for a blob we are fetching from that server too: its answer is
  // broadcast, so our own REQUEST (or re-request) can wait one timeout if theirs names every
  // fragment we miss. At most once between two fragments of progress, so a REQUEST that is
  // never answered (or a peer that keeps asking) delays us by one timeout, not for ever.
  Inbound* t = transferOf(r.robot_id);
  if (t == nullptr || t->postponed || t->peer != server || t->sequence != r.sequence || t->length != r.length ||
      r.fragment_bytes != fragment_bytes_)
    return;
  for (std::uint32_t f = 0; f < t->count; ++f)
    if (!testBit(t->have, f) && !names(r, f)) return;
  t->postponed = true;
  t->owed = t->request_due;
  t->request_due = false;
  t->last_activity = now;
  ++stats_.requests_postponed;
}

void Protocol::acceptFragment(std::uint16_t sender, const Data& d, std::uint64_t now) {
  Inbound* t = transferOf(d.robot_id);
  if (t == nullptr || t->sequence != d.sequence) {
    // DATA of a blob we are not fetching. If we want it, it starts a transfer, passively (no
    // REQUEST until the fragments stop coming; then the sender is asked for what is missing), in
    // a free entry or in place of the transfer of an older sequence of that robot. Only fragments
    // cut to our size fit our tables.
    Inbound* slot = t == nullptr ? freeInbound(d.robot_id, d.sequence) : (t->sequence < d.sequence ? t : nullptr);
    if (slot == nullptr || d.fragment_bytes != fragment_bytes_ ||
        !wanted(d.robot_id, d.sequence, d.timestamp, d.length)) {
      ++stats_.fragments_unsolicited;
      return;
    }
    startTransfer(*slot, d.robot_id, sender, d.sequence, d.timestamp, d.length, false, now);
    ++stats_.transfers_overheard;
    t = slot;
  }
  if (d.timestamp != t->timestamp || d.length != t->length || d.fragment_bytes != fragment_bytes_ ||
      d.count != t->count) {
    ++stats_.fragments_mismatched;
    return;
  }
  if (testBit(t->have, d.index)) {
    ++stats_.fragments_duplicate;
    return;
  }
  // decodeMessage() checked index < count and the payload size for this index.
  std::memcpy(t->bytes + static_cast<std::size_t>(d.index) * fragment_bytes_, d.payload.data(), d.payload.size());
  setBit(t->have, d.index);
  ++t->received;
  ++stats_.fragments_received;
  t->retries = 0;
  t->postponed = false;
  t->owed = false;  // the retry timer asks for whatever is still missing when the fragments stop
  t->last_activity = now;
  if (t->received == t->count) complete(*t, now);
}

void Protocol::complete(Inbound& t, std::uint64_t now) {
  t.active = false;
  const Span<const std::uint8_t> blob(t.bytes, t.length);
  if (config_.validate_blob != nullptr &&
      !config_.validate_blob(config_.validate_context, t.robot, t.sequence, t.timestamp, blob)) {
    ++stats_.blobs_rejected;
    Rejected& r = rejected_[rejected_next_];
    rejected_next_ = (rejected_next_ + 1) % config_.max_slots;
    r.used = true;
    r.robot = t.robot;
    r.sequence = t.sequence;
    return;
  }
  if (cache_.offer(t.robot, t.sequence, t.timestamp, blob, now) != Status::kOk) {
    ++stats_.blobs_refused;
    return;
  }
  ++stats_.blobs_accepted;
  announce_pending_ = true;  // tell the neighbours at once: this is how blobs travel on
}

// ------------------------------------------------------------------------------------------------
// Output

void Protocol::checkTimeouts(std::uint64_t now) {
  for (std::uint32_t i = 0; i < config_.max_inbound; ++i) {
    Inbound& t = inbound_[i];
    if (!t.active || t.request_due || elapsed(t.last_activity, now) < config_.retry_timeout_us) continue;
    if (t.owed) {  // a REQUEST put off for another robot's: its answer did not come, ours goes now
      t.owed = false;
      t.request_due = true;
      t.cursor = 0;
      t.request_all = t.received == 0;
      continue;
    }
    if (t.retries >= config_.max_retries) {
      t.active = false;
      t.resumable = true;  // its fragments wait for a restart of the same blob
      ++stats_.transfers_abandoned;
      continue;
    }
    ++t.retries;
    ++stats_.retries;
    t.request_due = true;
    t.cursor = 0;
    // A transfer that never got a fragment asks for everything again (its first REQUEST may
    // have been lost); otherwise only for what is missing.
    t.request_all = t.received == 0;
  }
}

void Protocol::sent(std::size_t bytes) {
  ++stats_.messages_sent;
  stats_.bytes_sent += bytes;
}

bool Protocol::emitAnnounce(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written) {
  // A change during a round waits for its end (restarting could starve the slots listed last).
  if (!announce_in_round_ && (announce_pending_ || now >= next_announce_)) {
    announce_pending_ = false;
    announce_in_round_ = true;
    announce_cursor_ = 0;
    next_announce_ = now + config_.announce_interval_us;
  }
  if (!announce_in_round_) return false;
  const std::uint32_t held = cache_.count();
  std::uint32_t n = 0;
  while (announce_cursor_ < held && n < announce_per_message_ && n < config_.max_slots) {
    const Slot& s = cache_.slot(announce_cursor_++);
    AnnounceEntry& e = announce_scratch_[n++];
    e.robot_id = s.robot_id;
    e.sequence = s.sequence;
    e.timestamp = s.timestamp;
    e.length = s.length();
  }
  if (announce_cursor_ >= held) announce_in_round_ = false;
  if (n == 0) return false;  // nothing held: nothing to say
  const Status st = encodeAnnounce(config_.own_robot_id, Span<const AnnounceEntry>(announce_scratch_, n), out, written);
  DDF_ASSERT(st == Status::kOk);  // sizes follow from the config checked at init
  if (st != Status::kOk) return false;
  ++stats_.announces_sent;
  return true;
}

bool Protocol::emitRequest(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written) {
  for (std::uint32_t k = 0; k < config_.max_inbound; ++k) {
    const std::uint32_t i = (request_rr_ + k) % config_.max_inbound;
    Inbound& t = inbound_[i];
    if (!t.active || !t.request_due) continue;
    Request r;
    r.robot_id = t.robot;
    r.sequence = t.sequence;
    r.length = t.length;
    r.fragment_bytes = static_cast<std::uint16_t>(fragment_bytes_);
    std::uint8_t bitmap[255];
    if (t.request_all && t.received == 0) {
      r.first = 0;
      t.request_all = false;
      t.request_due = false;
    } else {
      t.request_all = false;  // fragments overheard meanwhile: ask only for the missing ones
      std::uint32_t first = t.cursor;
      while (first < t.count && testBit(t.have, first)) ++first;
      if (first >= t.count) {  // nothing (more) missing
        t.request_due = false;
        continue;
      }
      // The window [first, first + 8 * window) up to its last missing fragment.
      std::uint32_t end = first + 8 * request_window_bytes_;
      if (end > t.count) end = t.count;
      std::uint32_t last = first;
      std::memset(bitmap, 0, sizeof bitmap);
      for (std::uint32_t f = first; f < end; ++f)
        if (!testBit(t.have, f)) {
          setBit(bitmap, f - first);
          last = f;
        }
      r.first = static_cast<std::uint16_t>(first);
      r.bitmap = Span<const std::uint8_t>(bitmap, (last - first) / 8 + 1);
      t.cursor = end;
      std::uint32_t more = end;
      while (more < t.count && testBit(t.have, more)) ++more;
      if (more >= t.count) t.request_due = false;
    }
    const Status st = encodeRequest(config_.own_robot_id, t.peer, r, out, written);
    DDF_ASSERT(st == Status::kOk);
    if (st != Status::kOk) return false;
    t.last_activity = now;
    request_rr_ = (i + 1) % config_.max_inbound;
    ++stats_.requests_sent;
    return true;
  }
  return false;
}

bool Protocol::emitData(Span<std::uint8_t> out, std::size_t* written) {
  for (std::uint32_t k = 0; k < config_.max_outbound; ++k) {
    const std::uint32_t i = (data_rr_ + k) % config_.max_outbound;
    Outbound& o = outbound_[i];
    if (!o.active) continue;
    const Slot* held = cache_.find(o.robot);
    if (held == nullptr || held->sequence != o.sequence) {  // replaced since the request: serve nothing stale
      o.active = false;
      continue;
    }
    // The next wanted fragment at or after the cursor, wrapping around.
    std::uint32_t f = o.cursor < o.count ? o.cursor : 0;
    std::uint32_t looked = 0;
    while (looked < o.count && !testBit(o.want, f)) {
      ++looked;
      f = f + 1 < o.count ? f + 1 : 0;
    }
    DDF_ASSERT(looked < o.count);  // pending > 0 whenever active
    if (looked >= o.count) {
      o.active = false;
      continue;
    }
    Data d;
    d.robot_id = o.robot;
    d.sequence = o.sequence;
    d.timestamp = held->timestamp;
    d.length = o.length;
    d.fragment_bytes = static_cast<std::uint16_t>(o.fragment_bytes);
    d.index = static_cast<std::uint16_t>(f);
    d.count = static_cast<std::uint16_t>(o.count);
    d.payload = held->blob().subspan(static_cast<std::size_t>(f) * o.fragment_bytes,
                                     fragmentPayloadBytes(o.length, o.fragment_bytes, f));
    const Status st = encodeData(config_.own_robot_id, kBroadcastId, d, out, written);
    DDF_ASSERT(st == Status::kOk);
    if (st != Status::kOk) return false;
    clearBit(o.want, f);
    o.cursor = f + 1;
    if (--o.pending == 0) o.active = false;
    data_rr_ = (i + 1) % config_.max_outbound;
    ++stats_.fragments_sent;
    return true;
  }
  return false;
}

Status Protocol::poll(std::uint64_t now, Span<std::uint8_t> out, std::size_t* written) {
  if (written == nullptr) return Status::kInvalidArgument;
  *written = 0;
  if (!initialized_) return Status::kNotInitialized;
  if (out.data() == nullptr || out.size() < config_.mtu) return Status::kInvalidArgument;
  checkTimeouts(now);
  const Span<std::uint8_t> room(out.data(), config_.mtu);
  if (emitAnnounce(now, room, written) || emitRequest(now, room, written) || emitData(room, written)) sent(*written);
  return Status::kOk;
}

}  // namespace ddfsam::comms
