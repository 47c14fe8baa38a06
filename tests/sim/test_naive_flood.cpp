// The naive baseline's flooding (sim_host/include/ddfsam_sim/naive_flood.hpp) over the real
// simulated radio: complete, exact (float32) logs with full connectivity, relay across a chain,
// completion under 30% loss with no corrupted record, every single-byte corruption and truncation
// dropped, the layout of docs/naive-flood.md checked against bytes written here, and determinism.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "ddfsam/core/crc32c.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/naive_flood.hpp"
#include "ddfsam_sim/radio.hpp"
#include "ddfsam_sim/scenario.hpp"

using namespace ddfsam::sim;

namespace {

TeamScenarioParams small() {
  TeamScenarioParams p;
  p.robots = 3;
  p.poses = 30;
  p.landmarks = 60;
  p.field_half_size = 30;
  p.seed = 7;
  return p;
}

const Scenario& scenario() {
  static const Scenario s = generateTeamScenario(small());
  return s;
}

NaiveFloodConfig config(int self, int robots, std::size_t mtu = 256, double interval = 1.0) {
  NaiveFloodConfig c;
  c.self = self;
  c.robots = robots;
  c.mtu = mtu;
  c.summary_interval_s = interval;
  return c;
}

// --- an independent encoder of the documented layout
void w8(std::vector<std::uint8_t>* b, std::uint8_t v) { b->push_back(v); }
void w16(std::vector<std::uint8_t>* b, std::uint16_t v) {
  w8(b, v & 0xFF);
  w8(b, v >> 8);
}
void w32(std::vector<std::uint8_t>* b, std::uint32_t v) {
  w16(b, v & 0xFFFF);
  w16(b, v >> 16);
}
void wf(std::vector<std::uint8_t>* b, double d) {
  const float f = static_cast<float>(d);
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  w32(b, u);
}
void seal(std::vector<std::uint8_t>* b) { w32(b, ddfsam::crc32c(ddfsam::Span<const std::uint8_t>(b->data(), b->size()))); }

std::vector<std::uint8_t> summaryBytes(std::uint16_t sender, const std::vector<std::pair<std::uint16_t, std::uint32_t>>& entries) {
  std::vector<std::uint8_t> b;
  w8(&b, 0xA1);
  w8(&b, 1);
  w16(&b, sender);
  w8(&b, static_cast<std::uint8_t>(entries.size()));
  for (const auto& e : entries) {
    w16(&b, e.first);
    w32(&b, e.second);
  }
  seal(&b);
  return b;
}

void odometryBytes(std::vector<std::uint8_t>* b, const Odometry& o) {
  w8(b, 1);
  w32(b, static_cast<std::uint32_t>(o.from));
  w32(b, static_cast<std::uint32_t>(o.to));
  wf(b, o.delta.x);
  wf(b, o.delta.y);
  wf(b, o.delta.theta);
  wf(b, o.info[0][0]);
  wf(b, o.info[0][1]);
  wf(b, o.info[0][2]);
  wf(b, o.info[1][1]);
  wf(b, o.info[1][2]);
  wf(b, o.info[2][2]);
}

void measurementBytes(std::vector<std::uint8_t>* b, const BearingRangeMeasurement& m) {
  w8(b, 2);
  w32(b, static_cast<std::uint32_t>(m.pose));
  w16(b, m.landmark);
  wf(b, m.bearing);
  wf(b, m.range);
  wf(b, m.sigma_bearing);
  wf(b, m.sigma_range);
}

std::vector<std::uint8_t> recordsHeader(std::uint16_t sender, std::uint16_t origin, std::uint32_t first, std::uint16_t count) {
  std::vector<std::uint8_t> b;
  w8(&b, 0xA1);
  w8(&b, 2);
  w16(&b, sender);
  w16(&b, origin);
  w32(&b, first);
  w16(&b, count);
  return b;
}

double f32(double d) { return static_cast<double>(static_cast<float>(d)); }

std::size_t recordCount(const RobotData& r) { return r.odometry.size() + r.measurements.size(); }

// --- a team flooding over the real radio
struct FloodRun {
  std::vector<NaiveFloodNode> nodes;
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a of every emitted message, in order
  std::uint64_t messages = 0;
  double finished_at = -1;  // when every node held everything (-1: never)
  std::vector<RadioNodeCounters> counters;
};

bool complete(const std::vector<NaiveFloodNode>& nodes, const Scenario& sc) {
  for (const NaiveFloodNode& n : nodes)
    for (const RobotData& r : sc.robots)
      if (n.recordsHeld(r.id) != recordCount(r)) return false;
  return true;
}

// Robots append pose k's records (odometry k-1 -> k, then the measurements at k) at k * 0.2 s and
// flood them; stops once every node holds everything or at `until`.
FloodRun flood(const Scenario& sc, const std::vector<std::pair<double, double>>& positions, double loss,
               std::uint64_t seed, double until) {
  const int n = static_cast<int>(sc.robots.size());
  RadioParams params;
  params.loss = loss;
  Radio radio(n, params, seed);
  FloodRun run;
  for (int r = 0; r < n; ++r) {
    radio.setPosition(r, positions[r].first, positions[r].second);
    run.nodes.emplace_back(config(r, n, params.mtu, 1.0));
  }
  std::vector<std::size_t> next_odometry(n, 0), next_measurement(n, 0);
  std::vector<int> next_pose(n, 0);
  const int poses = static_cast<int>(sc.robots[0].initial.size());
  const double dt = 0.01, pose_period = 0.2;
  std::vector<std::uint8_t> msg;
  for (long step = 0;; ++step) {
    const double t = step * dt;
    if (t > until) break;
    for (int r = 0; r < n; ++r) {
      const RobotData& data = sc.robots[r];
      while (next_pose[r] < poses && next_pose[r] * pose_period <= t) {
        const int k = next_pose[r]++;
        while (next_odometry[r] < data.odometry.size() && data.odometry[next_odometry[r]].to == k)
          REQUIRE(run.nodes[r].appendOwnOdometry(data.odometry[next_odometry[r]++]));
        while (next_measurement[r] < data.measurements.size() && data.measurements[next_measurement[r]].pose == k)
          REQUIRE(run.nodes[r].appendOwnMeasurement(data.measurements[next_measurement[r]++]));
      }
    }
    for (const Delivery& d : radio.deliverUntil(t)) run.nodes[d.receiver].onMessage(d.bytes.data(), d.bytes.size(), d.time);
    for (int r = 0; r < n; ++r) {
      if (!radio.canSend(r, t) || !run.nodes[r].poll(t, &msg)) continue;
      REQUIRE(msg.size() <= params.mtu);
      REQUIRE(radio.send(r, msg.data(), msg.size(), t));
      ++run.messages;
      run.hash = (run.hash ^ static_cast<std::uint64_t>(r)) * 1099511628211ull;
      for (std::uint8_t b : msg) run.hash = (run.hash ^ b) * 1099511628211ull;
    }
    if (next_pose[0] == poses && complete(run.nodes, sc)) {
      run.finished_at = t;
      break;
    }
  }
  for (int r = 0; r < n; ++r) run.counters.push_back(radio.counters(r));
  return run;
}

// Every node's records equal the origin's own bytes, record by record.
void requireSameRecords(const FloodRun& run, const Scenario& sc) {
  for (const NaiveFloodNode& node : run.nodes)
    for (const RobotData& r : sc.robots)
      for (std::size_t i = 0; i < node.recordsHeld(r.id); ++i)
        REQUIRE(node.recordBytes(r.id, i) == run.nodes[r.id].recordBytes(r.id, i));
}

const std::vector<std::pair<double, double>> kTogether = {{0, 0}, {1, 0}, {0, 1}};
const std::vector<std::pair<double, double>> kChain = {{0, 0}, {20, 0}, {40, 0}};  // range 30: 0 and 2 never linked

}  // namespace

TEST_CASE("naive flood with full connectivity gives every node every record, exactly", "[naive_flood]") {
  const Scenario& sc = scenario();
  const FloodRun run = flood(sc, kTogether, 0.0, 1, 60.0);
  REQUIRE(run.finished_at > 0);
  requireSameRecords(run, sc);
  for (std::size_t r = 0; r < run.nodes.size(); ++r) {
    // The node's byte count is the radio's.
    CHECK(run.nodes[r].stats().bytes_sent == run.counters[r].bytes_sent);
    CHECK(run.nodes[r].stats().messages_sent == run.counters[r].messages_sent);
    CHECK(run.nodes[r].stats().messages_dropped == 0);
  }
  // Node 2's rebuilt scenario equals the original, field by field, within float32 rounding.
  const Scenario known = run.nodes[2].knownScenario(sc);
  REQUIRE(known.robots.size() == sc.robots.size());
  CHECK(known.frames_init.size() == sc.frames_init.size());
  CHECK(known.truth.landmarks.size() == sc.truth.landmarks.size());
  for (std::size_t r = 0; r < sc.robots.size(); ++r) {
    const RobotData& a = sc.robots[r];
    const RobotData& b = known.robots[r];
    CHECK(b.id == a.id);
    REQUIRE(b.initial.size() == a.initial.size());
    for (std::size_t i = 0; i < a.initial.size(); ++i) {
      CHECK(std::abs(b.initial[i].x - a.initial[i].x) < 1e-3);
      CHECK(std::abs(b.initial[i].y - a.initial[i].y) < 1e-3);
      CHECK(std::abs(b.initial[i].theta - a.initial[i].theta) < 1e-4);
    }
    REQUIRE(b.odometry.size() == a.odometry.size());
    for (std::size_t i = 0; i < a.odometry.size(); ++i) {
      const Odometry& x = a.odometry[i];
      const Odometry& y = b.odometry[i];
      CHECK(y.from == x.from);
      CHECK(y.to == x.to);
      CHECK(y.delta.x == f32(x.delta.x));
      CHECK(y.delta.y == f32(x.delta.y));
      CHECK(y.delta.theta == f32(x.delta.theta));
      for (int u = 0; u < 3; ++u)
        for (int v = 0; v < 3; ++v) CHECK(y.info[u][v] == f32(x.info[u <= v ? u : v][u <= v ? v : u]));
    }
    REQUIRE(b.measurements.size() == a.measurements.size());
    for (std::size_t i = 0; i < a.measurements.size(); ++i) {
      const BearingRangeMeasurement& x = a.measurements[i];
      const BearingRangeMeasurement& y = b.measurements[i];
      CHECK(y.pose == x.pose);
      CHECK(y.landmark == x.landmark);
      CHECK(y.bearing == f32(x.bearing));
      CHECK(y.range == f32(x.range));
      CHECK(y.sigma_bearing == f32(x.sigma_bearing));
      CHECK(y.sigma_range == f32(x.sigma_range));
    }
  }
  // And the naive solve on it lands where the solve on the original does.
  const NaiveResult want = solveNaive(sc);
  const NaiveResult got = solveNaive(known);
  REQUIRE(want.status == ddfsam::Status::kOk);
  REQUIRE(got.status == ddfsam::Status::kOk);
  REQUIRE(got.landmarks.size() == want.landmarks.size());
  for (std::size_t j = 0; j < want.landmarks.size(); ++j) {
    CHECK(got.landmarks[j].id == want.landmarks[j].id);
    CHECK(std::hypot(got.landmarks[j].x - want.landmarks[j].x, got.landmarks[j].y - want.landmarks[j].y) < 1e-3);
  }
}

TEST_CASE("naive flood relays across a chain 0 - 1 - 2 whose ends never meet", "[naive_flood]") {
  const Scenario& sc = scenario();
  const FloodRun run = flood(sc, kChain, 0.0, 2, 120.0);
  REQUIRE(run.finished_at > 0);
  CHECK(run.nodes[2].recordsHeld(0) == recordCount(sc.robots[0]));
  CHECK(run.nodes[0].recordsHeld(2) == recordCount(sc.robots[2]));
  requireSameRecords(run, sc);
  // The ends heard only the middle (a copy may still be on its way when the run stops).
  CHECK(run.counters[0].bytes_received + run.counters[2].bytes_received <= 2 * run.counters[1].bytes_sent);
  CHECK(run.counters[0].bytes_received > 0);
}

TEST_CASE("naive flood completes under 30 percent loss without a corrupted record", "[naive_flood]") {
  const Scenario& sc = scenario();
  const FloodRun together = flood(sc, kTogether, 0.3, 3, 300.0);
  REQUIRE(together.finished_at > 0);
  requireSameRecords(together, sc);
  const FloodRun chain = flood(sc, kChain, 0.3, 4, 300.0);
  REQUIRE(chain.finished_at > 0);
  requireSameRecords(chain, sc);
  for (const NaiveFloodNode& n : chain.nodes) CHECK(n.stats().messages_dropped == 0);
}

TEST_CASE("naive flood messages follow the documented layout byte by byte", "[naive_flood]") {
  const Scenario& sc = scenario();
  const Odometry& o = sc.robots[1].odometry[0];
  const BearingRangeMeasurement& m = sc.robots[1].measurements[0];
  NaiveFloodNode node(config(1, 3));
  REQUIRE(node.appendOwnOdometry(o));
  REQUIRE(node.appendOwnMeasurement(m));
  CHECK(node.recordsHeld(1) == 2);
  CHECK(node.bytesHeld(1) == kNaiveFloodOdometryBytes + kNaiveFloodMeasurementBytes);
  std::vector<std::uint8_t> out;
  // First poll: the summary round (every team member, increasing id, own count included).
  REQUIRE(node.poll(0.0, &out));
  CHECK(out == summaryBytes(1, {{0, 0}, {1, 2}, {2, 0}}));
  CHECK(out.size() == 9 + 6 * 3);
  // Nobody heard yet: the own records are not pushed, nothing else is due.
  CHECK_FALSE(node.poll(0.1, &out));
  // A peer that lacks record 1: the node sends it, from the peer's count on.
  const auto peer = summaryBytes(0, {{0, 0}, {1, 1}, {2, 0}});
  node.onMessage(peer.data(), peer.size(), 0.2);
  CHECK(node.owes(1));
  REQUIRE(node.poll(0.3, &out));
  std::vector<std::uint8_t> want = recordsHeader(1, 1, 1, 1);
  measurementBytes(&want, m);
  seal(&want);
  CHECK(out == want);
  CHECK(out.size() == kNaiveFloodRecordsOverhead + kNaiveFloodMeasurementBytes);
  CHECK_FALSE(node.owes(1));
  // A new own record while a peer is around is pushed at once.
  REQUIRE(node.appendOwnOdometry(sc.robots[1].odometry[1]));
  REQUIRE(node.poll(0.4, &out));
  want = recordsHeader(1, 1, 2, 1);
  odometryBytes(&want, sc.robots[1].odometry[1]);
  seal(&want);
  CHECK(out == want);
  CHECK(out.size() == kNaiveFloodRecordsOverhead + kNaiveFloodOdometryBytes);
  CHECK_FALSE(node.poll(0.5, &out));
  // The next round after the interval.
  REQUIRE(node.poll(1.0, &out));
  CHECK(out == summaryBytes(1, {{0, 0}, {1, 3}, {2, 0}}));
  NaiveFloodMessage decoded;
  REQUIRE(decodeNaiveFloodMessage(want.data(), want.size(), &decoded) == NaiveFloodError::kOk);
  CHECK(decoded.type == kNaiveFloodRecords);
  CHECK(decoded.origin == 1);
  CHECK(decoded.first == 2);
  REQUIRE(decoded.records.size() == 1);
  CHECK(decoded.records[0].odometry.delta.x == f32(sc.robots[1].odometry[1].delta.x));
}

TEST_CASE("naive flood splits a summary round across messages at a small mtu", "[naive_flood]") {
  NaiveFloodNode node(config(3, 20, kNaiveFloodMinMtu));
  std::vector<std::uint8_t> out;
  std::vector<std::uint16_t> origins;
  while (node.poll(0.0, &out)) {
    CHECK(out.size() <= kNaiveFloodMinMtu);
    NaiveFloodMessage msg;
    REQUIRE(decodeNaiveFloodMessage(out.data(), out.size(), &msg) == NaiveFloodError::kOk);
    REQUIRE(msg.type == kNaiveFloodSummary);
    for (const auto& e : msg.summary) origins.push_back(e.origin);
  }
  CHECK(node.stats().summaries_sent == 3);  // (61 - 9) / 6 = 8 entries each
  REQUIRE(origins.size() == 20);
  for (std::size_t k = 0; k < origins.size(); ++k) CHECK(origins[k] == k);
  // Records are packed to the mtu: one odometry (45) per message at 61 bytes.
  const Scenario& sc = scenario();
  for (int i = 0; i < 3; ++i) REQUIRE(node.appendOwnOdometry(sc.robots[0].odometry[i]));
  const auto peer = summaryBytes(0, {{3, 0}});
  node.onMessage(peer.data(), peer.size(), 0.1);
  std::uint32_t next = 0;
  while (node.poll(0.2, &out)) {
    NaiveFloodMessage msg;
    REQUIRE(decodeNaiveFloodMessage(out.data(), out.size(), &msg) == NaiveFloodError::kOk);
    CHECK(out.size() == kNaiveFloodMinMtu);
    CHECK(msg.first == next);
    next += static_cast<std::uint32_t>(msg.records.size());
  }
  CHECK(next == 3);
}

TEST_CASE("naive flood drops every single-byte corruption and truncation and counts it", "[naive_flood]") {
  const Scenario& sc = scenario();
  NaiveFloodNode sender(config(0, 3));
  REQUIRE(sender.appendOwnOdometry(sc.robots[0].odometry[0]));
  REQUIRE(sender.appendOwnMeasurement(sc.robots[0].measurements[0]));
  const auto peer = summaryBytes(1, {{0, 0}});
  sender.onMessage(peer.data(), peer.size(), 0.0);
  std::vector<std::uint8_t> summary, records;
  REQUIRE(sender.poll(0.0, &summary));
  REQUIRE(sender.poll(0.0, &records));
  REQUIRE(records.size() == kNaiveFloodRecordsOverhead + kNaiveFloodOdometryBytes + kNaiveFloodMeasurementBytes);
  NaiveFloodNode receiver(config(1, 3));
  std::uint64_t sent = 0;
  for (const std::vector<std::uint8_t>* original : {&summary, &records}) {
    for (std::size_t i = 0; i < original->size(); ++i) {
      for (int x = 1; x < 256; ++x) {
        std::vector<std::uint8_t> bad = *original;
        bad[i] = static_cast<std::uint8_t>(bad[i] ^ x);
        receiver.onMessage(bad.data(), bad.size(), 0.0);
        ++sent;
      }
    }
    for (std::size_t n = 0; n < original->size(); ++n) {
      receiver.onMessage(original->data(), n, 0.0);
      ++sent;
    }
  }
  receiver.onMessage(nullptr, 0, 0.0);
  ++sent;
  CHECK(receiver.stats().messages_dropped == sent);
  CHECK(receiver.recordsHeld(0) == 0);
  CHECK_FALSE(receiver.owes(0));
  std::vector<std::uint8_t> out;
  REQUIRE(receiver.poll(0.0, &out));  // its own first summary
  CHECK_FALSE(receiver.poll(0.0, &out));  // and nothing owed from any of the garbage
  receiver.onMessage(records.data(), records.size(), 0.0);
  CHECK(receiver.recordsHeld(0) == 2);
  CHECK(receiver.stats().messages_dropped == sent);
}

TEST_CASE("naive flood rejects well-checksummed messages that break the layout", "[naive_flood]") {
  const Scenario& sc = scenario();
  auto reason = [](const std::vector<std::uint8_t>& b) { return decodeNaiveFloodMessage(b.data(), b.size(), nullptr); };
  auto records = [&](std::uint16_t sender, std::uint16_t origin, std::uint32_t first, std::uint16_t count, int measurements) {
    std::vector<std::uint8_t> b = recordsHeader(sender, origin, first, count);
    for (int i = 0; i < measurements; ++i) measurementBytes(&b, sc.robots[0].measurements[i]);
    return b;
  };
  auto sealed = [](std::vector<std::uint8_t> b) {
    seal(&b);
    return b;
  };
  CHECK(reason(sealed(records(1, 0, 0, 2, 2))) == NaiveFloodError::kOk);
  CHECK(reason(sealed(records(1, 0, 0, 3, 2))) == NaiveFloodError::kBadLength);  // count says more
  CHECK(reason(sealed(records(1, 0, 0, 1, 2))) == NaiveFloodError::kBadLength);  // trailing bytes
  CHECK(reason(sealed(records(1, 0, 0, 0, 0))) == NaiveFloodError::kBadLength);  // empty
  CHECK(reason(sealed(records(0xFFFF, 0, 0, 2, 2))) == NaiveFloodError::kBadField);
  CHECK(reason(sealed(records(1, 0xFFFF, 0, 2, 2))) == NaiveFloodError::kBadField);
  CHECK(reason(sealed(records(1, 0, 0xFFFFFFFFu, 2, 2))) == NaiveFloodError::kBadField);
  std::vector<std::uint8_t> tag = records(1, 0, 0, 1, 1);
  tag[12] = 7;
  CHECK(reason(sealed(tag)) == NaiveFloodError::kBadField);
  std::vector<std::uint8_t> sigma = records(1, 0, 0, 1, 1);
  for (int i = 0; i < 4; ++i) sigma[12 + 15 + i] = 0;  // sigma_bearing = 0
  CHECK(reason(sealed(sigma)) == NaiveFloodError::kBadField);
  std::vector<std::uint8_t> nan = records(1, 0, 0, 1, 1);
  for (int i = 0; i < 4; ++i) nan[12 + 7 + i] = 0xFF;  // bearing NaN
  CHECK(reason(sealed(nan)) == NaiveFloodError::kBadField);
  CHECK(reason(summaryBytes(1, {})) == NaiveFloodError::kBadLength);
  CHECK(reason(summaryBytes(1, {{2, 0}, {1, 0}})) == NaiveFloodError::kBadField);  // not increasing
  CHECK(reason(summaryBytes(1, {{0xFFFF, 0}})) == NaiveFloodError::kBadField);
  std::vector<std::uint8_t> type = summaryBytes(1, {{0, 0}});
  type[1] = 3;
  type.resize(type.size() - 4);
  CHECK(reason(sealed(type)) == NaiveFloodError::kBadType);
  std::vector<std::uint8_t> version = summaryBytes(1, {{0, 0}});
  version[0] = 0xC1;
  CHECK(reason(version) == NaiveFloodError::kBadVersion);
  // The encoders refuse what would not decode.
  std::vector<std::uint8_t> out;
  BearingRangeMeasurement m = sc.robots[0].measurements[0];
  m.sigma_range = 0;
  CHECK_FALSE(encodeNaiveFloodMeasurement(m, &out));
  m = sc.robots[0].measurements[0];
  m.range = 1e39;  // not finite in float32
  CHECK_FALSE(encodeNaiveFloodMeasurement(m, &out));
  Odometry o = sc.robots[0].odometry[0];
  o.to = o.from;
  CHECK_FALSE(encodeNaiveFloodOdometry(o, &out));
  o = sc.robots[0].odometry[0];
  o.from = -1;
  CHECK_FALSE(encodeNaiveFloodOdometry(o, &out));
  CHECK(out.empty());
}

TEST_CASE("naive flood appends only contiguous records and ignores what is not for it", "[naive_flood]") {
  const Scenario& sc = scenario();
  NaiveFloodNode node(config(1, 3));
  auto records = [&](std::uint16_t sender, std::uint16_t origin, std::uint32_t first, std::uint16_t count) {
    std::vector<std::uint8_t> b = recordsHeader(sender, origin, first, count);
    for (std::uint32_t i = first; i < first + count; ++i) measurementBytes(&b, sc.robots[0].measurements[i]);
    seal(&b);
    return b;
  };
  auto give = [&](const std::vector<std::uint8_t>& b) { node.onMessage(b.data(), b.size(), 0.0); };
  give(records(2, 0, 2, 2));  // a gap: ignored
  CHECK(node.recordsHeld(0) == 0);
  CHECK(node.stats().records_messages_gap == 1);
  give(records(2, 0, 0, 2));
  CHECK(node.recordsHeld(0) == 2);
  give(records(2, 0, 1, 3));  // overlaps by one
  CHECK(node.recordsHeld(0) == 4);
  CHECK(node.stats().records_duplicate == 1);
  give(records(2, 0, 0, 4));  // all duplicates
  CHECK(node.recordsHeld(0) == 4);
  CHECK(node.stats().records_appended == 4);
  for (std::uint32_t i = 0; i < 4; ++i) {
    std::vector<std::uint8_t> want;
    REQUIRE(encodeNaiveFloodMeasurement(sc.robots[0].measurements[i], &want));
    CHECK(node.recordBytes(0, i) == want);
  }
  const std::uint64_t ignored = node.stats().messages_ignored;
  give(records(1, 0, 4, 1));  // from ourselves
  give(records(7, 0, 4, 1));  // from outside the team
  give(records(2, 9, 0, 1));  // of an origin outside the team
  give(records(2, 1, 0, 1));  // of our own origin
  CHECK(node.stats().messages_ignored == ignored + 4);
  CHECK(node.recordsHeld(0) == 4);
  CHECK(node.recordsHeld(1) == 0);
  // Measurements only, no odometry: the rebuilt robot has pose 0 and the measurements on it.
  const RobotData r = node.knownRobot(0);
  CHECK(r.initial.size() == 1);
  std::size_t on_pose0 = 0;
  for (std::uint32_t i = 0; i < 4; ++i) on_pose0 += sc.robots[0].measurements[i].pose == 0;
  CHECK(r.measurements.size() == on_pose0);
  CHECK(node.knownRobot(2).initial.empty());
  // A heard summary makes the node owe exactly the range the peer lacks.
  // (At 1 s: the records above were heard at 0 s, within the holdoff they would count as on the air.)
  const auto peer = summaryBytes(2, {{0, 3}});
  node.onMessage(peer.data(), peer.size(), 1.0);
  std::vector<std::uint8_t> out;
  REQUIRE(node.poll(1.0, &out));  // first summary
  REQUIRE(node.poll(1.0, &out));
  NaiveFloodMessage msg;
  REQUIRE(decodeNaiveFloodMessage(out.data(), out.size(), &msg) == NaiveFloodError::kOk);
  CHECK(msg.type == kNaiveFloodRecords);
  CHECK(msg.origin == 0);
  CHECK(msg.first == 3);
  CHECK(msg.records.size() == 1);
  CHECK_FALSE(node.poll(1.0, &out));
}

TEST_CASE("naive flood does not resend what was broadcast within the holdoff", "[naive_flood]") {
  const Scenario& sc = scenario();
  NaiveFloodNode node(config(0, 3));  // recent_holdoff_s = 0.5
  for (int i = 0; i < 3; ++i) REQUIRE(node.appendOwnMeasurement(sc.robots[0].measurements[i]));
  std::vector<std::uint8_t> out;
  REQUIRE(node.poll(0.0, &out));  // summary
  const auto lacks_all = summaryBytes(1, {{0, 0}});
  node.onMessage(lacks_all.data(), lacks_all.size(), 0.0);
  REQUIRE(node.poll(0.0, &out));  // records 0..2
  CHECK_FALSE(node.owes(0));
  // A summary written while those were on the air: nothing to resend.
  node.onMessage(lacks_all.data(), lacks_all.size(), 0.2);
  CHECK_FALSE(node.owes(0));
  // Another own record: a summary showing 0 now owes only the new one...
  REQUIRE(node.appendOwnMeasurement(sc.robots[0].measurements[3]));
  node.onMessage(lacks_all.data(), lacks_all.size(), 0.3);
  CHECK(node.owes(0));
  REQUIRE(node.poll(0.3, &out));
  NaiveFloodMessage msg;
  REQUIRE(decodeNaiveFloodMessage(out.data(), out.size(), &msg) == NaiveFloodError::kOk);
  CHECK(msg.first == 3);
  CHECK(msg.records.size() == 1);
  // ... and once the holdoff has passed, the peer's count is believed: everything again.
  node.onMessage(lacks_all.data(), lacks_all.size(), 0.9);
  REQUIRE(node.poll(0.9, &out));
  REQUIRE(decodeNaiveFloodMessage(out.data(), out.size(), &msg) == NaiveFloodError::kOk);
  CHECK(msg.first == 0);
  CHECK(msg.records.size() == 4);
  // With the rule disabled, every summary is believed at once.
  NaiveFloodConfig c = config(0, 3);
  c.recent_holdoff_s = 0;
  NaiveFloodNode eager(c);
  REQUIRE(eager.appendOwnMeasurement(sc.robots[0].measurements[0]));
  REQUIRE(eager.poll(0.0, &out));
  eager.onMessage(lacks_all.data(), lacks_all.size(), 0.0);
  REQUIRE(eager.poll(0.0, &out));
  eager.onMessage(lacks_all.data(), lacks_all.size(), 0.1);
  CHECK(eager.owes(0));
}

TEST_CASE("naive flood is deterministic: same inputs, same bytes", "[naive_flood]") {
  const Scenario& sc = scenario();
  const FloodRun a = flood(sc, kChain, 0.3, 11, 300.0);
  const FloodRun b = flood(sc, kChain, 0.3, 11, 300.0);
  REQUIRE(a.finished_at > 0);
  CHECK(a.messages == b.messages);
  CHECK(a.hash == b.hash);
  CHECK(a.finished_at == b.finished_at);
  for (std::size_t r = 0; r < a.nodes.size(); ++r) CHECK(a.nodes[r].stats().bytes_sent == b.nodes[r].stats().bytes_sent);
  const FloodRun c = flood(sc, kChain, 0.3, 12, 300.0);  // another loss pattern, other bytes
  CHECK(c.hash != a.hash);
}
