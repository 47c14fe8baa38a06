// The naive baseline's network side: every robot floods every raw measurement to every other
// robot, relaying what it holds, so that each can solve the full multi-robot graph (solveNaive).
// One NaiveFloodNode per robot, driven like the DDF protocol (pull model: the host calls poll()
// while its transmitter is idle and hands every received datagram to onMessage()), so that the
// two methods can run over the same simulated radio and their bytes compare.
//
// Data: per origin robot an append-only log of records 0..n-1 (odometry or bearing-range), in the
// order the origin produced them, held as their encoded bytes (float32 values), so every robot
// that holds a prefix holds exactly the same bytes. Messages: SUMMARY (per origin, records held)
// and RECORDS (origin, first index, records). Layout, rules and costs: docs/naive-flood.md.
//
// Host-only (std::vector, std::map), deterministic: no clock, no randomness, ordered containers;
// the same calls with the same arguments give the same bytes out.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ddfsam_sim/scenario.hpp"

namespace ddfsam::sim {

// --- wire constants (docs/naive-flood.md)
constexpr std::uint8_t kNaiveFloodVersion = 0xA1;  ///< high nibble 0xA: naive flood; low: version 1
constexpr std::uint8_t kNaiveFloodSummary = 1;
constexpr std::uint8_t kNaiveFloodRecords = 2;
constexpr std::uint8_t kNaiveFloodOdometryTag = 1;
constexpr std::uint8_t kNaiveFloodMeasurementTag = 2;
constexpr std::size_t kNaiveFloodHeaderBytes = 4;         ///< version, type, sender u16
constexpr std::size_t kNaiveFloodCrcBytes = 4;
constexpr std::size_t kNaiveFloodSummaryEntryBytes = 6;   ///< origin u16, held u32
constexpr std::size_t kNaiveFloodRecordsOverhead = 16;    ///< header, origin, first, count, crc
constexpr std::size_t kNaiveFloodOdometryBytes = 45;      ///< tag, from, to u32, 9 x f32
constexpr std::size_t kNaiveFloodMeasurementBytes = 23;   ///< tag, pose u32, landmark u16, 4 x f32
/// The smallest mtu a node accepts: one RECORDS message must carry one odometry record.
constexpr std::size_t kNaiveFloodMinMtu = kNaiveFloodRecordsOverhead + kNaiveFloodOdometryBytes;  // 61
constexpr std::uint16_t kNaiveFloodNoRobot = 0xFFFF;  ///< never a robot id

struct NaiveFloodConfig {
  int self = 0;                     ///< this robot's id, 0..0xFFFE, one of the team
  int robots = 0;                   ///< team ids 0..robots-1, used when robot_ids is empty
  std::vector<int> robot_ids;       ///< the team's ids (self included, any order, no duplicates)
  std::size_t mtu = 256;            ///< largest message poll() writes; >= kNaiveFloodMinMtu
  double summary_interval_s = 1.0;  ///< > 0: a SUMMARY round starts this often
  /// >= 0: own new records are broadcast at once (pushed) while some peer was heard within this
  /// long; a robot that hears nobody keeps them until a peer's SUMMARY shows it lacks them.
  double neighbour_timeout_s = 3.0;
  /// >= 0: a SUMMARY that lacks records of origin o which were broadcast (by us, or overheard from
  /// another node) less than this long ago does not make us send them again: the summary was
  /// probably written while they were on the air. If the copy was really lost, the peer's next
  /// summary asks again. Keep it below summary_interval_s; 0 disables the rule.
  double recent_holdoff_s = 0.5;
};

/// True if the config is usable; otherwise false with a one-line reason.
bool validateNaiveFloodConfig(const NaiveFloodConfig& config, std::string* error);

// --- decoding (exposed for tests and tools; the node uses the same code)
enum class NaiveFloodError { kOk, kTruncated, kBadVersion, kBadChecksum, kBadType, kBadLength, kBadField };
const char* naiveFloodErrorName(NaiveFloodError error);

struct NaiveFloodSummaryEntry {
  std::uint16_t origin = 0;
  std::uint32_t held = 0;
};

struct NaiveFloodRecord {
  std::uint8_t tag = 0;                  ///< kNaiveFloodOdometryTag or kNaiveFloodMeasurementTag
  Odometry odometry{};                   ///< when tag is odometry (info rebuilt symmetric)
  BearingRangeMeasurement measurement;   ///< when tag is measurement
};

struct NaiveFloodMessage {
  std::uint8_t type = 0;
  std::uint16_t sender = 0;
  std::vector<NaiveFloodSummaryEntry> summary;  ///< SUMMARY
  std::uint16_t origin = 0;                     ///< RECORDS
  std::uint32_t first = 0;                      ///< RECORDS
  std::vector<NaiveFloodRecord> records;        ///< RECORDS, decoded (float32 values widened)
};

/// Checks bytes[0..n) against the layout (in the order of docs/naive-flood.md) and, only when
/// every check passes, fills *out (if non-null).
NaiveFloodError decodeNaiveFloodMessage(const std::uint8_t* bytes, std::size_t n, NaiveFloodMessage* out);

/// The record as a node holds and sends it. False (nothing written) if a value is out of range:
/// negative or too large indices, from == to, non-finite values (after rounding to float32),
/// sigmas <= 0, range < 0.
bool encodeNaiveFloodOdometry(const Odometry& odometry, std::vector<std::uint8_t>* out);
bool encodeNaiveFloodMeasurement(const BearingRangeMeasurement& measurement, std::vector<std::uint8_t>* out);

struct NaiveFloodStats {
  std::uint64_t messages_sent = 0;          ///< written by poll()
  std::uint64_t bytes_sent = 0;
  std::uint64_t summaries_sent = 0;
  std::uint64_t records_messages_sent = 0;
  std::uint64_t records_sent = 0;           ///< records carried by those
  std::uint64_t messages_received = 0;      ///< every onMessage() call
  std::uint64_t bytes_received = 0;
  std::uint64_t messages_dropped = 0;       ///< malformed
  std::uint64_t messages_ignored = 0;       ///< well formed, but from ourselves, or a robot / origin not in the team
  std::uint64_t records_received = 0;       ///< records in accepted RECORDS messages
  std::uint64_t records_appended = 0;       ///< of those, new ones added to a log
  std::uint64_t records_duplicate = 0;      ///< of those, already held
  std::uint64_t records_messages_gap = 0;   ///< RECORDS starting past what we hold (ignored)
  NaiveFloodError last_drop = NaiveFloodError::kOk;
};

class NaiveFloodNode {
 public:
  /// `config` must pass validateNaiveFloodConfig (checked by assert; an invalid config leaves the
  /// node inert: it sends nothing and drops everything).
  explicit NaiveFloodNode(const NaiveFloodConfig& config);

  int self() const { return self_; }
  const std::vector<int>& team() const { return team_; }  ///< increasing ids
  std::size_t mtu() const { return mtu_; }

  /// Appends a record to the own log (its index is the own count before the call). False (log
  /// unchanged) if the record cannot be encoded (see encodeNaiveFlood*).
  bool appendOwnOdometry(const Odometry& odometry);
  bool appendOwnMeasurement(const BearingRangeMeasurement& measurement);

  /// The next due message (at most mtu bytes) into *out (replaced), or false if nothing is due.
  /// Order: the SUMMARY round (when due), then RECORDS, round robin over the origins owed.
  /// An earlier `now` than before counts as no time passed.
  bool poll(double now, std::vector<std::uint8_t>* out);
  /// One received datagram. Malformed ones are counted in stats().messages_dropped only.
  void onMessage(const std::uint8_t* bytes, std::size_t n, double now);

  // --- introspection
  std::size_t recordsHeld(int origin) const;  ///< 0 for a robot not in the team
  std::size_t bytesHeld(int origin) const;    ///< encoded bytes of those records
  /// The encoded bytes of record `index` of `origin` (empty if not held).
  std::vector<std::uint8_t> recordBytes(int origin, std::size_t index) const;
  /// True if a RECORDS range of `origin` is owed (scheduled to be sent).
  bool owes(int origin) const;
  const NaiveFloodStats& stats() const { return stats_; }

  /// The RobotData rebuilt from the records held of `origin`: poses 0..P-1 where P - 1 is the
  /// end of the contiguous odometry chain 0-1-...(P = 1 with records but no chain, 0 with no
  /// records), initial estimates by dead reckoning along that chain (pose 0 at the origin),
  /// every odometry and measurement held whose poses are all < P, in log order.
  RobotData knownRobot(int origin) const;
  /// `shape` with each robot's data replaced by knownRobot(id) (robots not in the team get
  /// empty data); truth and frames_init are copied. Ready for solveNaive().
  Scenario knownScenario(const Scenario& shape) const;

 private:
  struct Log {
    std::vector<std::uint8_t> bytes;
    std::vector<std::uint32_t> offsets;  ///< start of each record in bytes
    std::size_t size() const { return offsets.size(); }
    std::size_t recordSize(std::size_t i) const {
      return (i + 1 < offsets.size() ? offsets[i + 1] : bytes.size()) - offsets[i];
    }
  };
  struct Broadcast {
    double time = 0;
    std::uint32_t first = 0;
    std::uint32_t end = 0;
  };
  struct Origin {
    Log log;
    bool owed = false;
    std::uint32_t owed_from = 0;     ///< the next record index to send when owed
    std::vector<Broadcast> recent;   ///< RECORDS of this origin sent or heard within the holdoff
  };

  bool appendOwn(const std::vector<std::uint8_t>& record);
  Origin* find(int origin);
  const Origin* find(int origin) const;
  void owe(Origin* o, std::uint32_t from);
  void remember(Origin* o, std::uint32_t first, std::uint32_t end);
  std::uint32_t pastRecent(Origin* o, std::uint32_t count);
  void writeSummary(std::vector<std::uint8_t>* out);
  bool writeRecords(std::vector<std::uint8_t>* out);
  void finish(std::vector<std::uint8_t>* out);

  bool valid_ = false;
  int self_ = 0;
  std::vector<int> team_;
  std::size_t mtu_ = 0;
  double summary_interval_s_ = 1.0;
  double neighbour_timeout_s_ = 3.0;
  double recent_holdoff_s_ = 0.5;
  std::map<int, Origin> origins_;  ///< every team member
  double now_ = 0;
  bool summary_ever_ = false;
  double summary_started_ = 0;
  std::size_t summary_next_ = 0;   ///< team index of the next entry of a round in progress
  bool summary_in_round_ = false;
  bool heard_ever_ = false;
  double heard_last_ = 0;          ///< when a team peer was last heard
  int records_last_origin_ = -1;   ///< round robin
  std::size_t own_pushed_ = 0;     ///< own records already considered for a push
  NaiveFloodStats stats_;
};

}  // namespace ddfsam::sim
