#include "ddfsam_sim/naive_flood.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "ddfsam/core/crc32c.hpp"
#include "ddfsam_sim/pose_math.hpp"

namespace ddfsam::sim {

namespace {

constexpr std::uint32_t kMaxIndex = static_cast<std::uint32_t>(std::numeric_limits<int>::max());
constexpr std::size_t kSummaryOverhead = kNaiveFloodHeaderBytes + 1 + kNaiveFloodCrcBytes;  // 9
constexpr std::size_t kMaxRecordsPerMessage = 0xFFFF;

// --- little-endian, byte by byte
void put8(std::vector<std::uint8_t>* out, std::uint8_t v) { out->push_back(v); }
void put16(std::vector<std::uint8_t>* out, std::uint16_t v) {
  out->push_back(static_cast<std::uint8_t>(v));
  out->push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void putFloat(std::vector<std::uint8_t>* out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  put32(out, u);
}
void set16(std::vector<std::uint8_t>* out, std::size_t at, std::uint16_t v) {
  (*out)[at] = static_cast<std::uint8_t>(v);
  (*out)[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
std::uint16_t get16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
float getFloat(const std::uint8_t* p) {
  const std::uint32_t u = get32(p);
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

std::uint32_t crcOf(const std::uint8_t* bytes, std::size_t n) {
  return crc32c(Span<const std::uint8_t>(bytes, n));
}

bool finite(float f) { return std::isfinite(f); }

// The value rules, shared by the encoders (on the float32-rounded values) and the decoder.
bool odometryValuesOk(std::uint32_t from, std::uint32_t to, const float* v /* 9 */) {
  if (from > kMaxIndex || to > kMaxIndex || from == to) return false;
  for (int i = 0; i < 9; ++i)
    if (!finite(v[i])) return false;
  return true;
}
bool measurementValuesOk(std::uint32_t pose, const float* v /* bearing, range, sb, sr */) {
  if (pose > kMaxIndex) return false;
  for (int i = 0; i < 4; ++i)
    if (!finite(v[i])) return false;
  return v[1] >= 0.0f && v[2] > 0.0f && v[3] > 0.0f;
}

// One record at p (at most `left` bytes). Returns its size, or 0 with *error set.
std::size_t readRecord(const std::uint8_t* p, std::size_t left, NaiveFloodRecord* rec, NaiveFloodError* error) {
  if (left < 1) {
    *error = NaiveFloodError::kBadLength;
    return 0;
  }
  if (p[0] == kNaiveFloodOdometryTag) {
    if (left < kNaiveFloodOdometryBytes) {
      *error = NaiveFloodError::kBadLength;
      return 0;
    }
    const std::uint32_t from = get32(p + 1), to = get32(p + 5);
    float v[9];
    for (int i = 0; i < 9; ++i) v[i] = getFloat(p + 9 + 4 * i);
    if (!odometryValuesOk(from, to, v)) {
      *error = NaiveFloodError::kBadField;
      return 0;
    }
    if (rec != nullptr) {
      rec->tag = kNaiveFloodOdometryTag;
      Odometry& o = rec->odometry;
      o.from = static_cast<int>(from);
      o.to = static_cast<int>(to);
      o.delta = PoseXYT{v[0], v[1], v[2]};
      o.info[0][0] = v[3];
      o.info[0][1] = o.info[1][0] = v[4];
      o.info[0][2] = o.info[2][0] = v[5];
      o.info[1][1] = v[6];
      o.info[1][2] = o.info[2][1] = v[7];
      o.info[2][2] = v[8];
    }
    return kNaiveFloodOdometryBytes;
  }
  if (p[0] == kNaiveFloodMeasurementTag) {
    if (left < kNaiveFloodMeasurementBytes) {
      *error = NaiveFloodError::kBadLength;
      return 0;
    }
    const std::uint32_t pose = get32(p + 1);
    const std::uint16_t landmark = get16(p + 5);
    float v[4];
    for (int i = 0; i < 4; ++i) v[i] = getFloat(p + 7 + 4 * i);
    if (!measurementValuesOk(pose, v)) {
      *error = NaiveFloodError::kBadField;
      return 0;
    }
    if (rec != nullptr) {
      rec->tag = kNaiveFloodMeasurementTag;
      BearingRangeMeasurement& m = rec->measurement;
      m.pose = static_cast<int>(pose);
      m.landmark = landmark;
      m.bearing = v[0];
      m.range = v[1];
      m.sigma_bearing = v[2];
      m.sigma_range = v[3];
    }
    return kNaiveFloodMeasurementBytes;
  }
  *error = NaiveFloodError::kBadField;
  return 0;
}

// The decoder, with the byte offset of every record for the node (which stores the bytes).
NaiveFloodError decodeImpl(const std::uint8_t* bytes, std::size_t n, NaiveFloodMessage* out,
                           std::vector<std::size_t>* offsets) {
  if (bytes == nullptr || n < kNaiveFloodHeaderBytes + kNaiveFloodCrcBytes) return NaiveFloodError::kTruncated;
  if (bytes[0] != kNaiveFloodVersion) return NaiveFloodError::kBadVersion;
  if (crcOf(bytes, n - kNaiveFloodCrcBytes) != get32(bytes + n - kNaiveFloodCrcBytes)) return NaiveFloodError::kBadChecksum;
  const std::uint8_t type = bytes[1];
  if (type != kNaiveFloodSummary && type != kNaiveFloodRecords) return NaiveFloodError::kBadType;
  const std::uint16_t sender = get16(bytes + 2);
  const std::size_t body_end = n - kNaiveFloodCrcBytes;
  NaiveFloodMessage msg;
  msg.type = type;
  msg.sender = sender;
  if (type == kNaiveFloodSummary) {
    if (n < kSummaryOverhead) return NaiveFloodError::kBadLength;
    const std::size_t count = bytes[4];
    if (count == 0 || n != kSummaryOverhead + kNaiveFloodSummaryEntryBytes * count) return NaiveFloodError::kBadLength;
    if (sender == kNaiveFloodNoRobot) return NaiveFloodError::kBadField;
    for (std::size_t k = 0; k < count; ++k) {
      const std::uint8_t* e = bytes + 5 + kNaiveFloodSummaryEntryBytes * k;
      NaiveFloodSummaryEntry entry{get16(e), get32(e + 2)};
      if (entry.origin == kNaiveFloodNoRobot) return NaiveFloodError::kBadField;
      if (!msg.summary.empty() && entry.origin <= msg.summary.back().origin) return NaiveFloodError::kBadField;
      msg.summary.push_back(entry);
    }
  } else {
    constexpr std::size_t kFixed = kNaiveFloodHeaderBytes + 8;  // origin, first, count
    if (n < kFixed + kNaiveFloodCrcBytes) return NaiveFloodError::kBadLength;
    msg.origin = get16(bytes + 4);
    msg.first = get32(bytes + 6);
    const std::size_t count = get16(bytes + 10);
    if (count == 0) return NaiveFloodError::kBadLength;
    std::vector<std::size_t> at;
    std::size_t p = kFixed;
    for (std::size_t k = 0; k < count; ++k) {
      if (p >= body_end) return NaiveFloodError::kBadLength;
      NaiveFloodRecord rec;
      NaiveFloodError error = NaiveFloodError::kOk;
      const std::size_t size = readRecord(bytes + p, body_end - p, out != nullptr ? &rec : nullptr, &error);
      if (size == 0) return error;
      at.push_back(p);
      if (out != nullptr) msg.records.push_back(rec);
      p += size;
    }
    if (p != body_end) return NaiveFloodError::kBadLength;
    if (sender == kNaiveFloodNoRobot || msg.origin == kNaiveFloodNoRobot) return NaiveFloodError::kBadField;
    if (static_cast<std::uint64_t>(msg.first) + count - 1 > 0xFFFFFFFEull) return NaiveFloodError::kBadField;
    if (offsets != nullptr) *offsets = at;
  }
  if (out != nullptr) *out = msg;
  return NaiveFloodError::kOk;
}

}  // namespace

bool validateNaiveFloodConfig(const NaiveFloodConfig& config, std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  std::vector<int> ids = config.robot_ids;
  if (ids.empty()) {
    if (config.robots < 1 || config.robots > kNaiveFloodNoRobot) return fail("robots must be 1..65535 when robot_ids is empty");
    for (int r = 0; r < config.robots; ++r) ids.push_back(r);
  }
  std::set<int> seen;
  for (int id : ids) {
    if (id < 0 || id >= kNaiveFloodNoRobot) return fail("robot id " + std::to_string(id) + " is not in 0..65534");
    if (!seen.insert(id).second) return fail("robot id " + std::to_string(id) + " is listed twice");
  }
  if (!seen.count(config.self)) return fail("self " + std::to_string(config.self) + " is not one of the team");
  if (config.mtu < kNaiveFloodMinMtu) return fail("mtu must be at least " + std::to_string(kNaiveFloodMinMtu));
  if (!(config.summary_interval_s > 0) || !std::isfinite(config.summary_interval_s))
    return fail("summary_interval_s must be a finite number > 0");
  if (!(config.neighbour_timeout_s >= 0) || !std::isfinite(config.neighbour_timeout_s))
    return fail("neighbour_timeout_s must be a finite number >= 0");
  if (!(config.recent_holdoff_s >= 0) || !std::isfinite(config.recent_holdoff_s))
    return fail("recent_holdoff_s must be a finite number >= 0");
  return true;
}

const char* naiveFloodErrorName(NaiveFloodError error) {
  switch (error) {
    case NaiveFloodError::kOk: return "ok";
    case NaiveFloodError::kTruncated: return "truncated";
    case NaiveFloodError::kBadVersion: return "bad_version";
    case NaiveFloodError::kBadChecksum: return "bad_checksum";
    case NaiveFloodError::kBadType: return "bad_type";
    case NaiveFloodError::kBadLength: return "bad_length";
    case NaiveFloodError::kBadField: return "bad_field";
  }
  return "unknown";
}

NaiveFloodError decodeNaiveFloodMessage(const std::uint8_t* bytes, std::size_t n, NaiveFloodMessage* out) {
  return decodeImpl(bytes, n, out, nullptr);
}

bool encodeNaiveFloodOdometry(const Odometry& o, std::vector<std::uint8_t>* out) {
  if (out == nullptr || o.from < 0 || o.to < 0) return false;
  const std::uint32_t from = static_cast<std::uint32_t>(o.from), to = static_cast<std::uint32_t>(o.to);
  const float v[9] = {static_cast<float>(o.delta.x),    static_cast<float>(o.delta.y),    static_cast<float>(o.delta.theta),
                      static_cast<float>(o.info[0][0]), static_cast<float>(o.info[0][1]), static_cast<float>(o.info[0][2]),
                      static_cast<float>(o.info[1][1]), static_cast<float>(o.info[1][2]), static_cast<float>(o.info[2][2])};
  if (!odometryValuesOk(from, to, v)) return false;
  put8(out, kNaiveFloodOdometryTag);
  put32(out, from);
  put32(out, to);
  for (float f : v) putFloat(out, f);
  return true;
}

bool encodeNaiveFloodMeasurement(const BearingRangeMeasurement& m, std::vector<std::uint8_t>* out) {
  if (out == nullptr || m.pose < 0) return false;
  const std::uint32_t pose = static_cast<std::uint32_t>(m.pose);
  const float v[4] = {static_cast<float>(m.bearing), static_cast<float>(m.range), static_cast<float>(m.sigma_bearing),
                      static_cast<float>(m.sigma_range)};
  if (!measurementValuesOk(pose, v)) return false;
  put8(out, kNaiveFloodMeasurementTag);
  put32(out, pose);
  put16(out, m.landmark);
  for (float f : v) putFloat(out, f);
  return true;
}

// --- the node

NaiveFloodNode::NaiveFloodNode(const NaiveFloodConfig& config) {
  std::string error;
  valid_ = validateNaiveFloodConfig(config, &error);
  assert(valid_ && "invalid NaiveFloodConfig");
  if (!valid_) return;
  self_ = config.self;
  if (config.robot_ids.empty()) {
    for (int r = 0; r < config.robots; ++r) team_.push_back(r);
  } else {
    team_ = config.robot_ids;
    std::sort(team_.begin(), team_.end());
  }
  mtu_ = config.mtu;
  summary_interval_s_ = config.summary_interval_s;
  neighbour_timeout_s_ = config.neighbour_timeout_s;
  recent_holdoff_s_ = config.recent_holdoff_s;
  for (int id : team_) origins_[id];
}

NaiveFloodNode::Origin* NaiveFloodNode::find(int origin) {
  auto it = origins_.find(origin);
  return it == origins_.end() ? nullptr : &it->second;
}
const NaiveFloodNode::Origin* NaiveFloodNode::find(int origin) const {
  auto it = origins_.find(origin);
  return it == origins_.end() ? nullptr : &it->second;
}

bool NaiveFloodNode::appendOwn(const std::vector<std::uint8_t>& record) {
  Origin* o = find(self_);
  if (o->log.size() >= kMaxIndex) return false;
  o->log.offsets.push_back(static_cast<std::uint32_t>(o->log.bytes.size()));
  o->log.bytes.insert(o->log.bytes.end(), record.begin(), record.end());
  return true;
}

bool NaiveFloodNode::appendOwnOdometry(const Odometry& odometry) {
  std::vector<std::uint8_t> record;
  return valid_ && encodeNaiveFloodOdometry(odometry, &record) && appendOwn(record);
}

bool NaiveFloodNode::appendOwnMeasurement(const BearingRangeMeasurement& measurement) {
  std::vector<std::uint8_t> record;
  return valid_ && encodeNaiveFloodMeasurement(measurement, &record) && appendOwn(record);
}

void NaiveFloodNode::owe(Origin* o, std::uint32_t from) {
  if (from >= o->log.size()) return;
  if (!o->owed || from < o->owed_from) o->owed_from = from;
  o->owed = true;
}

void NaiveFloodNode::remember(Origin* o, std::uint32_t first, std::uint32_t end) {
  if (recent_holdoff_s_ <= 0) return;
  std::vector<Broadcast>& r = o->recent;
  r.erase(std::remove_if(r.begin(), r.end(), [&](const Broadcast& b) { return now_ - b.time >= recent_holdoff_s_; }), r.end());
  r.push_back(Broadcast{now_, first, end});
}

// A peer's count, moved past the ranges broadcast within the holdoff that start at or before it.
std::uint32_t NaiveFloodNode::pastRecent(Origin* o, std::uint32_t count) {
  bool moved = true;
  while (moved) {
    moved = false;
    for (const Broadcast& b : o->recent)
      if (now_ - b.time < recent_holdoff_s_ && b.first <= count && count < b.end) {
        count = b.end;
        moved = true;
      }
  }
  return count;
}

void NaiveFloodNode::finish(std::vector<std::uint8_t>* out) {
  put32(out, crcOf(out->data(), out->size()));
  ++stats_.messages_sent;
  stats_.bytes_sent += out->size();
}

void NaiveFloodNode::writeSummary(std::vector<std::uint8_t>* out) {
  const std::size_t per = std::min<std::size_t>(255, (mtu_ - kSummaryOverhead) / kNaiveFloodSummaryEntryBytes);
  const std::size_t count = std::min(per, team_.size() - summary_next_);
  out->clear();
  put8(out, kNaiveFloodVersion);
  put8(out, kNaiveFloodSummary);
  put16(out, static_cast<std::uint16_t>(self_));
  put8(out, static_cast<std::uint8_t>(count));
  for (std::size_t k = 0; k < count; ++k) {
    const int id = team_[summary_next_ + k];
    put16(out, static_cast<std::uint16_t>(id));
    put32(out, static_cast<std::uint32_t>(find(id)->log.size()));
  }
  summary_next_ += count;
  if (summary_next_ >= team_.size()) summary_in_round_ = false;
  finish(out);
  ++stats_.summaries_sent;
}

bool NaiveFloodNode::writeRecords(std::vector<std::uint8_t>* out) {
  // Round robin: the first owed origin after the one served last, in team order.
  const std::size_t n = team_.size();
  std::size_t start = 0;
  if (records_last_origin_ >= 0)
    start = static_cast<std::size_t>(std::upper_bound(team_.begin(), team_.end(), records_last_origin_) - team_.begin());
  for (std::size_t step = 0; step < n; ++step) {
    const int id = team_[(start + step) % n];
    Origin* o = find(id);
    if (!o->owed) continue;
    const Log& log = o->log;
    out->clear();
    put8(out, kNaiveFloodVersion);
    put8(out, kNaiveFloodRecords);
    put16(out, static_cast<std::uint16_t>(self_));
    put16(out, static_cast<std::uint16_t>(id));
    put32(out, o->owed_from);
    const std::size_t count_at = out->size();
    put16(out, 0);
    std::size_t count = 0;
    std::size_t i = o->owed_from;
    while (i < log.size() && count < kMaxRecordsPerMessage) {
      const std::size_t size = log.recordSize(i);
      if (out->size() + size + kNaiveFloodCrcBytes > mtu_) break;
      const std::uint8_t* p = log.bytes.data() + log.offsets[i];
      out->insert(out->end(), p, p + size);
      ++count;
      ++i;
    }
    assert(count > 0);  // mtu >= kNaiveFloodMinMtu carries the largest record
    set16(out, count_at, static_cast<std::uint16_t>(count));
    remember(o, o->owed_from, static_cast<std::uint32_t>(i));
    o->owed_from = static_cast<std::uint32_t>(i);
    if (i >= log.size()) o->owed = false;
    records_last_origin_ = id;
    finish(out);
    ++stats_.records_messages_sent;
    stats_.records_sent += count;
    return true;
  }
  return false;
}

bool NaiveFloodNode::poll(double now, std::vector<std::uint8_t>* out) {
  if (!valid_ || out == nullptr) return false;
  if (now > now_) now_ = now;
  // Own records not yet pushed go out at once while a peer is around to hear them.
  Origin* own = find(self_);
  if (own_pushed_ < own->log.size()) {
    if (heard_ever_ && now_ - heard_last_ <= neighbour_timeout_s_) owe(own, static_cast<std::uint32_t>(own_pushed_));
    own_pushed_ = own->log.size();
  }
  if (!summary_in_round_ && (!summary_ever_ || now_ - summary_started_ >= summary_interval_s_)) {
    summary_in_round_ = true;
    summary_ever_ = true;
    summary_started_ = now_;
    summary_next_ = 0;
  }
  if (summary_in_round_) {
    writeSummary(out);
    return true;
  }
  return writeRecords(out);
}

void NaiveFloodNode::onMessage(const std::uint8_t* bytes, std::size_t n, double now) {
  ++stats_.messages_received;
  stats_.bytes_received += n;
  NaiveFloodMessage msg;
  std::vector<std::size_t> offsets;
  const NaiveFloodError error = valid_ ? decodeImpl(bytes, n, &msg, &offsets) : NaiveFloodError::kBadField;
  if (error != NaiveFloodError::kOk) {
    ++stats_.messages_dropped;
    stats_.last_drop = error;
    return;
  }
  if (now > now_) now_ = now;
  if (msg.sender == self_ || find(msg.sender) == nullptr) {
    ++stats_.messages_ignored;
    return;
  }
  heard_ever_ = true;
  heard_last_ = now_;
  if (msg.type == kNaiveFloodSummary) {
    // The peer lacks what we hold beyond its count: owe it from the smallest count heard.
    for (const NaiveFloodSummaryEntry& e : msg.summary) {
      Origin* o = find(e.origin);
      if (o != nullptr && e.held < o->log.size()) owe(o, pastRecent(o, e.held));
    }
    return;
  }
  Origin* o = find(msg.origin);
  if (o == nullptr || msg.origin == self_) {  // nobody can extend our own log
    ++stats_.messages_ignored;
    return;
  }
  const std::size_t count = msg.records.size();
  stats_.records_received += count;
  const std::size_t held = o->log.size();
  if (msg.first > held) {
    ++stats_.records_messages_gap;
    return;
  }
  const std::size_t skip = held - msg.first;
  stats_.records_duplicate += std::min(skip, count);
  for (std::size_t k = skip; k < count; ++k) {
    const std::size_t begin = offsets[k];
    const std::size_t end = k + 1 < count ? offsets[k + 1] : n - kNaiveFloodCrcBytes;
    o->log.offsets.push_back(static_cast<std::uint32_t>(o->log.bytes.size()));
    o->log.bytes.insert(o->log.bytes.end(), bytes + begin, bytes + end);
    ++stats_.records_appended;
  }
  // Someone else just broadcast the start of the range we owe: skip what it covered.
  const std::uint64_t covered_end = static_cast<std::uint64_t>(msg.first) + count;
  remember(o, msg.first, static_cast<std::uint32_t>(covered_end));
  if (o->owed && o->owed_from >= msg.first && o->owed_from < covered_end) {
    o->owed_from = static_cast<std::uint32_t>(covered_end);
    if (o->owed_from >= o->log.size()) o->owed = false;
  }
}

// --- introspection

std::size_t NaiveFloodNode::recordsHeld(int origin) const {
  const Origin* o = find(origin);
  return o == nullptr ? 0 : o->log.size();
}

std::size_t NaiveFloodNode::bytesHeld(int origin) const {
  const Origin* o = find(origin);
  return o == nullptr ? 0 : o->log.bytes.size();
}

std::vector<std::uint8_t> NaiveFloodNode::recordBytes(int origin, std::size_t index) const {
  const Origin* o = find(origin);
  if (o == nullptr || index >= o->log.size()) return {};
  const std::uint8_t* p = o->log.bytes.data() + o->log.offsets[index];
  return std::vector<std::uint8_t>(p, p + o->log.recordSize(index));
}

bool NaiveFloodNode::owes(int origin) const {
  const Origin* o = find(origin);
  return o != nullptr && o->owed;
}

RobotData NaiveFloodNode::knownRobot(int origin) const {
  RobotData robot;
  robot.id = origin;
  const Origin* o = find(origin);
  if (o == nullptr || o->log.size() == 0) return robot;
  std::vector<NaiveFloodRecord> records;
  for (std::size_t i = 0; i < o->log.size(); ++i) {
    NaiveFloodRecord rec;
    NaiveFloodError error = NaiveFloodError::kOk;
    const std::size_t size = readRecord(o->log.bytes.data() + o->log.offsets[i], o->log.recordSize(i), &rec, &error);
    assert(size != 0);  // only validated records are ever stored
    (void)size;
    records.push_back(rec);
  }
  // The odometry chain 0-1-2-...: the first record joining k and k + 1 (either direction).
  std::map<int, const Odometry*> step;
  for (const NaiveFloodRecord& r : records) {
    if (r.tag != kNaiveFloodOdometryTag) continue;
    const Odometry& od = r.odometry;
    if (od.to == od.from + 1 || od.from == od.to + 1) step.emplace(std::min(od.from, od.to), &od);
  }
  PoseXYT x{0, 0, 0};
  robot.initial.push_back(x);
  for (int k = 0; step.count(k); ++k) {
    const Odometry& od = *step[k];
    x = compose(x, od.from == k ? od.delta : inverse(od.delta));
    robot.initial.push_back(x);
  }
  const int poses = static_cast<int>(robot.initial.size());
  for (const NaiveFloodRecord& r : records) {
    if (r.tag == kNaiveFloodOdometryTag) {
      if (r.odometry.from < poses && r.odometry.to < poses) robot.odometry.push_back(r.odometry);
    } else if (r.measurement.pose < poses) {
      robot.measurements.push_back(r.measurement);
    }
  }
  return robot;
}

Scenario NaiveFloodNode::knownScenario(const Scenario& shape) const {
  Scenario out;
  out.truth = shape.truth;
  out.frames_init = shape.frames_init;
  for (const RobotData& r : shape.robots) out.robots.push_back(knownRobot(r.id));
  return out;
}

}  // namespace ddfsam::sim
