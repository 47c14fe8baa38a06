// The simulated radio (sim_host/include/ddfsam_sim/radio.hpp): delivery timing against the
// documented formula, the half-duplex transmitter, the range boundary, loss statistics and seed
// determinism, deaths and rejoins, mtu refusal, counters against sums kept here, delivery order,
// the link log against a brute-force pair scan, and the CLI parser.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "ddfsam_sim/radio.hpp"
#include "ddfsam_sim/random.hpp"

using namespace ddfsam::sim;

namespace {

RadioParams params(double range, double bw, std::size_t mtu, double loss, double latency) {
  RadioParams p;
  p.range_m = range;
  p.bandwidth_bytes_per_s = bw;
  p.mtu = mtu;
  p.loss = loss;
  p.latency_s = latency;
  return p;
}

std::vector<std::uint8_t> message(std::size_t n, std::uint8_t seed) {
  std::vector<std::uint8_t> m(n);
  for (std::size_t i = 0; i < n; ++i) m[i] = static_cast<std::uint8_t>(seed + 7 * i);
  return m;
}

constexpr double kInf = std::numeric_limits<double>::infinity();

// For one seed and loss rate: whether each of `count` messages from 0 reached 1 (two nodes side
// by side, one message at a time).
std::vector<bool> lossPattern(std::uint64_t seed, double loss, int count) {
  Radio radio(2, params(30, 1000, 64, loss, 0.0), seed);
  radio.setPosition(1, 1.0, 0.0);
  std::vector<bool> got;
  const auto m = message(10, 1);
  double t = 0;
  for (int i = 0; i < count; ++i) {
    REQUIRE(radio.send(0, m.data(), m.size(), t));
    t += 1.0;
    const auto d = radio.deliverUntil(t);
    REQUIRE(d.size() <= 1);
    got.push_back(d.size() == 1);
  }
  return got;
}

}  // namespace

TEST_CASE("Radio delivery time is start plus bytes over bandwidth plus latency", "[radio]") {
  Radio radio(2, params(30, 1000, 256, 0.0, 0.025), 1);
  radio.setPosition(0, 0, 0);
  radio.setPosition(1, 5, 0);
  const auto a = message(100, 3);
  const auto b = message(50, 9);

  REQUIRE(radio.send(0, a.data(), a.size(), 1.0));
  const double end_a = 1.0 + 100.0 / 1000.0;
  const double due_a = 1.0 + 100.0 / 1000.0 + 0.025;
  // Sent while the transmitter is busy: starts when the first message has left.
  REQUIRE(radio.send(0, b.data(), b.size(), 1.05));
  const double due_b = end_a + 50.0 / 1000.0 + 0.025;

  CHECK(radio.deliverUntil(std::nextafter(due_a, -kInf)).empty());
  std::vector<Delivery> d = radio.deliverUntil(due_a);
  REQUIRE(d.size() == 1);
  CHECK(d[0].time == due_a);  // exactly
  CHECK(d[0].sender == 0);
  CHECK(d[0].receiver == 1);
  CHECK(d[0].transmission == 0);
  CHECK(d[0].bytes == a);

  CHECK(radio.deliverUntil(std::nextafter(due_b, -kInf)).empty());
  d = radio.deliverUntil(due_b + 10);
  REQUIRE(d.size() == 1);
  CHECK(d[0].time == due_b);
  CHECK(d[0].transmission == 1);
  CHECK(d[0].bytes == b);
  CHECK(radio.pendingDeliveries() == 0);
  CHECK(radio.pendingTransmissions() == 0);
}

TEST_CASE("Radio transmitter is busy until its message has left", "[radio]") {
  Radio radio(2, params(30, 2000, 256, 0.0, 0.01), 1);
  const auto m = message(200, 1);
  CHECK(radio.canSend(0, 0.0));
  CHECK(radio.transmitterFreeAt(0) == -kInf);
  REQUIRE(radio.send(0, m.data(), m.size(), 2.0));
  const double end = 2.0 + 200.0 / 2000.0;
  CHECK(radio.transmitterFreeAt(0) == end);
  CHECK_FALSE(radio.canSend(0, 2.0));
  CHECK_FALSE(radio.canSend(0, 2.05));
  CHECK_FALSE(radio.canSend(0, std::nextafter(end, -kInf)));
  CHECK(radio.canSend(0, end));
  CHECK(radio.canSend(1, 2.05));  // each node has its own transmitter
  // Queued messages stack up end to end.
  REQUIRE(radio.send(0, m.data(), m.size(), 2.0));
  REQUIRE(radio.send(0, m.data(), m.size(), 2.0));
  const double end3 = (end + 200.0 / 2000.0) + 200.0 / 2000.0;
  CHECK(radio.transmitterFreeAt(0) == end3);
  CHECK_FALSE(radio.canSend(0, std::nextafter(end3, -kInf)));
  CHECK(radio.canSend(0, end3));
  // A send after an idle gap starts at `now`, not at the old free time.
  REQUIRE(radio.send(0, m.data(), m.size(), 10.0));
  CHECK(radio.transmitterFreeAt(0) == 10.0 + 200.0 / 2000.0);
}

TEST_CASE("Radio range boundary: just inside delivers, just outside does not", "[radio]") {
  Radio radio(5, params(30, 1000, 64, 0.0, 0.0), 1);
  radio.setPosition(0, 0, 0);
  radio.setPosition(1, 30.0 - 1e-9, 0);  // just inside
  radio.setPosition(2, 30.0 + 1e-9, 0);  // just outside
  radio.setPosition(3, 18.0, -24.0);     // exactly 30 m (boundary included)
  radio.setPosition(4, 0.0, -30.0 - 1e-9);
  CHECK(radio.linked(0, 1));
  CHECK(radio.linked(1, 0));
  CHECK_FALSE(radio.linked(0, 2));
  CHECK(radio.linked(0, 3));
  CHECK_FALSE(radio.linked(0, 4));
  CHECK_FALSE(radio.linked(0, 0));
  CHECK(radio.linked(1, 2));  // 2e-9 apart

  const auto m = message(10, 5);
  REQUIRE(radio.send(0, m.data(), m.size(), 0.0));
  const auto d = radio.deliverUntil(1.0);
  std::vector<int> receivers;
  for (const Delivery& x : d) receivers.push_back(x.receiver);
  CHECK(receivers == std::vector<int>{1, 3});

  // Positions are those last set when the transmission ends (is resolved), not when it started.
  REQUIRE(radio.send(0, m.data(), m.size(), 2.0));
  radio.setPosition(2, 29.0, 0);
  radio.setPosition(1, 31.0, 0);
  receivers.clear();
  for (const Delivery& x : radio.deliverUntil(3.0)) receivers.push_back(x.receiver);
  CHECK(receivers == std::vector<int>{2, 3});
}

TEST_CASE("Radio with loss 0 delivers every message to every node in range", "[radio]") {
  Radio radio(4, params(30, 500, 128, 0.0, 0.002), 42);
  const double xs[4] = {0, 10, 20, -5};
  for (int i = 0; i < 4; ++i) radio.setPosition(i, xs[i], 1.0);
  Random rng(3);
  std::vector<int> expected(4, 0);
  double t = 0;
  for (int k = 0; k < 200; ++k) {
    const int sender = k % 4;
    const auto m = message(1 + rng.next() % 128, static_cast<std::uint8_t>(k));
    REQUIRE(radio.send(sender, m.data(), m.size(), t));
    for (int r = 0; r < 4; ++r)
      if (r != sender) ++expected[r];
    t += 0.01;
  }
  std::vector<int> got(4, 0);
  for (const Delivery& d : radio.deliverUntil(1e9)) ++got[d.receiver];
  CHECK(got == expected);
  for (int r = 0; r < 4; ++r) CHECK(radio.counters(r).messages_lost == 0);
}

TEST_CASE("Radio with loss 0.5 drops a binomial fraction of messages", "[radio]") {
  const int n = 4000;
  const std::vector<bool> got = lossPattern(2024, 0.5, n);
  int delivered = 0;
  for (bool g : got) delivered += g ? 1 : 0;
  const double mean = 0.5 * n;
  const double sigma = std::sqrt(n * 0.5 * 0.5);
  INFO("delivered " << delivered << " of " << n);
  CHECK(std::abs(delivered - mean) <= 5 * sigma);
  CHECK(delivered > 0);
  CHECK(delivered < n);

  // The counters agree with what came out.
  Radio radio(3, params(30, 1000, 64, 0.5, 0.0), 5);
  const auto m = message(8, 2);
  for (int k = 0; k < 500; ++k) REQUIRE(radio.send(0, m.data(), m.size(), k * 1.0));
  const auto d = radio.deliverUntil(1e9);
  std::uint64_t received[3] = {0, 0, 0};
  for (const Delivery& x : d) ++received[x.receiver];
  for (int r = 1; r < 3; ++r) {
    CHECK(radio.counters(r).messages_received == received[r]);
    CHECK(radio.counters(r).messages_received + radio.counters(r).messages_lost == 500);
  }
}

TEST_CASE("Radio loss decisions depend only on the seed", "[radio]") {
  const auto a = lossPattern(11, 0.3, 300);
  const auto b = lossPattern(11, 0.3, 300);
  const auto c = lossPattern(12, 0.3, 300);
  CHECK(a == b);
  CHECK(a != c);
  // One uniform per candidate whatever the rate: with the same seed, a copy lost at 0.3 is lost
  // at 0.6 too.
  const auto worse = lossPattern(11, 0.6, 300);
  int lost_a = 0, lost_worse = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i]) {
      CHECK_FALSE(worse[i]);
      ++lost_a;
    }
    if (!worse[i]) ++lost_worse;
  }
  CHECK(lost_worse > lost_a);
}

TEST_CASE("Radio dead node neither sends nor receives, and rejoins", "[radio]") {
  Radio radio(3, params(30, 1000, 64, 0.0, 0.5), 1);
  radio.setPosition(1, 5, 0);
  radio.setPosition(2, 0, 5);
  const auto m = message(20, 4);

  REQUIRE(radio.setAlive(1, false));
  CHECK_FALSE(radio.alive(1));
  CHECK_FALSE(radio.canSend(1, 0.0));
  CHECK_FALSE(radio.send(1, m.data(), m.size(), 0.0));
  CHECK(radio.counters(1).messages_sent == 0);
  CHECK_FALSE(radio.linked(0, 1));
  CHECK(radio.linked(0, 2));

  REQUIRE(radio.send(0, m.data(), m.size(), 0.0));
  auto d = radio.deliverUntil(10.0);
  REQUIRE(d.size() == 1);
  CHECK(d[0].receiver == 2);

  // A copy already on its way (resolved, latency running) is dropped if the receiver dies first.
  REQUIRE(radio.send(0, m.data(), m.size(), 20.0));
  const double end = 20.0 + 20.0 / 1000.0;
  CHECK(radio.deliverUntil(end).empty());  // resolved: the copy to 2 waits out the latency
  CHECK(radio.pendingDeliveries() == 1);
  radio.setAlive(2, false);
  CHECK(radio.pendingDeliveries() == 0);
  CHECK(radio.deliverUntil(end + 1.0).empty());
  CHECK(radio.counters(2).messages_dropped_dead == 1);

  // Rejoin: node 1 and 2 are back, send and receive.
  radio.setAlive(1, true);
  radio.setAlive(2, true);
  CHECK(radio.canSend(1, 30.0));
  CHECK(radio.linked(0, 1));
  REQUIRE(radio.send(1, m.data(), m.size(), 30.0));
  d = radio.deliverUntil(40.0);
  REQUIRE(d.size() == 2);
  CHECK(d[0].receiver == 0);
  CHECK(d[1].receiver == 2);
  CHECK(d[0].sender == 1);

  // A sender that dies mid-transmission: its message (and what it queued) never arrives, and
  // its transmitter is idle when it comes back.
  REQUIRE(radio.send(0, m.data(), m.size(), 50.0));
  REQUIRE(radio.send(0, m.data(), m.size(), 50.0));
  CHECK_FALSE(radio.canSend(0, 50.01));
  radio.setAlive(0, false);
  radio.setAlive(0, true);
  CHECK(radio.canSend(0, 50.01));
  CHECK(radio.deliverUntil(60.0).empty());
  CHECK(radio.counters(0).messages_aborted == 2);
}

TEST_CASE("Radio refuses messages above the mtu", "[radio]") {
  Radio radio(2, params(30, 1000, 64, 0.0, 0.0), 1);
  const auto big = message(65, 1);
  const auto fit = message(64, 1);
  CHECK_FALSE(radio.send(0, big.data(), big.size(), 0.0));
  CHECK(radio.canSend(0, 0.0));
  CHECK(radio.bytesTotal() == 0);
  CHECK(radio.transmissions() == 0);
  CHECK_FALSE(radio.send(0, fit.data(), 0, 0.0));
  CHECK_FALSE(radio.send(0, nullptr, 10, 0.0));
  CHECK_FALSE(radio.send(2, fit.data(), fit.size(), 0.0));   // no such node
  CHECK_FALSE(radio.send(-1, fit.data(), fit.size(), 0.0));
  CHECK_FALSE(radio.send(0, fit.data(), fit.size(), std::nan("")));
  CHECK(radio.bytesTotal() == 0);
  CHECK(radio.send(0, fit.data(), fit.size(), 0.0));
  CHECK(radio.bytesTotal() == 64);
  const auto d = radio.deliverUntil(1.0);
  REQUIRE(d.size() == 1);
  CHECK(d[0].bytes == fit);
}

TEST_CASE("Radio counters match sums kept by the caller", "[radio]") {
  const int nodes = 5;
  Radio radio(nodes, params(25, 3000, 200, 0.2, 0.003), 77);
  Random rng(9);
  std::uint64_t total = 0;
  std::vector<std::uint64_t> sent(nodes, 0), received(nodes, 0), copies(nodes, 0);
  double t = 0;
  for (int step = 0; step < 400; ++step) {
    for (int i = 0; i < nodes; ++i) radio.setPosition(i, rng.uniform(-20, 20), rng.uniform(-20, 20));
    for (int i = 0; i < nodes; ++i) {
      if (!radio.canSend(i, t)) continue;
      const std::size_t n = 1 + rng.next() % 200;
      const auto m = message(n, static_cast<std::uint8_t>(step));
      REQUIRE(radio.send(i, m.data(), n, t));
      total += n;
      sent[i] += n;
    }
    t += 0.02;
    for (const Delivery& d : radio.deliverUntil(t)) {
      received[d.receiver] += d.bytes.size();
      ++copies[d.receiver];
    }
  }
  for (const Delivery& d : radio.deliverUntil(t + 100)) {
    received[d.receiver] += d.bytes.size();
    ++copies[d.receiver];
  }
  CHECK(radio.bytesTotal() == total);
  std::uint64_t sum_received = 0, sum_lost = 0;
  for (int i = 0; i < nodes; ++i) {
    CHECK(radio.counters(i).bytes_sent == sent[i]);
    CHECK(radio.counters(i).bytes_received == received[i]);
    CHECK(radio.counters(i).messages_received == copies[i]);
    sum_received += received[i];
    sum_lost += radio.counters(i).messages_lost;
  }
  CHECK(sum_received > 0);
  CHECK(sum_lost > 0);
  CHECK(radio.pendingTransmissions() == 0);
  CHECK(radio.pendingDeliveries() == 0);
}

TEST_CASE("Radio deliveries come out by time, transmission, receiver", "[radio]") {
  Radio radio(4, params(30, 1000, 64, 0.0, 0.0), 1);
  const auto m = message(10, 0);
  // Same size at the same time: all end together; transmission numbers follow send() order.
  REQUIRE(radio.send(2, m.data(), m.size(), 0.0));
  REQUIRE(radio.send(0, m.data(), m.size(), 0.0));
  REQUIRE(radio.send(3, m.data(), m.size(), 0.0));
  // A shorter one sent later that still arrives first.
  const auto s = message(5, 0);
  REQUIRE(radio.send(1, s.data(), s.size(), 0.001));
  const auto d = radio.deliverUntil(1.0);
  REQUIRE(d.size() == 12);
  for (int k = 0; k < 3; ++k) {
    CHECK(d[k].sender == 1);
    CHECK(d[k].time == 0.001 + 5.0 / 1000.0);
  }
  CHECK(d[0].receiver == 0);
  CHECK(d[1].receiver == 2);
  CHECK(d[2].receiver == 3);
  const int senders[3] = {2, 0, 3};
  for (int g = 0; g < 3; ++g) {
    int prev = -1;
    for (int k = 0; k < 3; ++k) {
      const Delivery& x = d[3 + 3 * g + k];
      CHECK(x.sender == senders[g]);
      CHECK(x.transmission == static_cast<std::uint64_t>(g));
      CHECK(x.receiver > prev);
      prev = x.receiver;
    }
  }
}

TEST_CASE("Radio link log records every linked pair", "[radio]") {
  const int nodes = 6;
  Radio radio(nodes, params(12, 1000, 64, 0.0, 0.0), 1);
  radio.recordLinks(0.0);  // disabled: nothing
  CHECK(radio.linkLog().empty());
  radio.setLinkLogEnabled(true);
  Random rng(4);
  std::vector<LinkRecord> expected;
  for (int step = 0; step < 20; ++step) {
    double x[nodes], y[nodes];
    bool up[nodes];
    for (int i = 0; i < nodes; ++i) {
      x[i] = rng.uniform(-15, 15);
      y[i] = rng.uniform(-15, 15);
      up[i] = rng.uniform() > 0.2;
      radio.setPosition(i, x[i], y[i]);
      radio.setAlive(i, up[i]);
    }
    const double t = step * 0.5;
    for (int a = 0; a < nodes; ++a)
      for (int b = a + 1; b < nodes; ++b) {
        const bool in = up[a] && up[b] && std::hypot(x[a] - x[b], y[a] - y[b]) <= 12.0;
        CHECK(radio.linked(a, b) == in);
        if (in) expected.push_back(LinkRecord{t, a, b});
      }
    radio.recordLinks(t);
  }
  const auto& log = radio.linkLog();
  REQUIRE(log.size() == expected.size());
  CHECK_FALSE(log.empty());
  for (std::size_t k = 0; k < log.size(); ++k) {
    CHECK(log[k].time == expected[k].time);
    CHECK(log[k].a == expected[k].a);
    CHECK(log[k].b == expected[k].b);
  }
  radio.clearLinkLog();
  CHECK(radio.linkLog().empty());
}

TEST_CASE("Radio parameters parse from the CLI form", "[radio]") {
  RadioParams p;
  std::string error;

  SECTION("defaults") {
    p.range_m = 1;  // overwritten by the defaults
    REQUIRE(parseRadioParams("", &p, &error));
    CHECK(p.range_m == 30.0);
    CHECK(p.bandwidth_bytes_per_s == 2000.0);
    CHECK(p.mtu == 256);
    CHECK(p.loss == 0.0);
    CHECK(p.latency_s == 0.01);
  }
  SECTION("every key") {
    REQUIRE(parseRadioParams("range=12.5,bw=250,mtu=64,loss=0.25,latency=0", &p, &error));
    CHECK(p.range_m == 12.5);
    CHECK(p.bandwidth_bytes_per_s == 250.0);
    CHECK(p.mtu == 64);
    CHECK(p.loss == 0.25);
    CHECK(p.latency_s == 0.0);
  }
  SECTION("a subset in any order") {
    REQUIRE(parseRadioParams("loss=0.1,range=8", &p, &error));
    CHECK(p.range_m == 8.0);
    CHECK(p.loss == 0.1);
    CHECK(p.mtu == 256);
    CHECK(p.bandwidth_bytes_per_s == 2000.0);
    REQUIRE(parseRadioParams("mtu=32", &p, &error));  // the minimum
    CHECK(p.mtu == kRadioMinMtu);
    CHECK(p.range_m == 30.0);
    REQUIRE(parseRadioParams("latency=1e-3,bw=1.5e4", &p, &error));
    CHECK(p.latency_s == 1e-3);
    CHECK(p.bandwidth_bytes_per_s == 15000.0);
  }
  SECTION("rejections name the problem on one line and leave the output alone") {
    struct Bad {
      const char* spec;
      const char* says;
    };
    const Bad bad[] = {
        {"speed=3", "unknown key 'speed'"},
        {"range=abc", "range: not a number"},
        {"range=", "range: not a number"},
        {"range=5m", "range: not a number"},
        {"range= 5", "range: not a number"},
        {"range=nan", "range: NaN or infinite"},
        {"bw=inf", "bw: NaN or infinite"},
        {"loss=1", "loss must be in [0, 1)"},
        {"loss=1.5", "loss must be in [0, 1)"},
        {"loss=-0.1", "loss must be in [0, 1)"},
        {"bw=0", "bw must be a positive"},
        {"bw=-10", "bw must be a positive"},
        {"range=0", "range must be a positive"},
        {"range=-3", "range must be a positive"},
        {"mtu=0", "mtu must be in [32,"},
        {"mtu=31", "mtu must be in [32,"},
        {"mtu=99999999999999999999999", "mtu must be in [32,"},
        {"mtu=12.5", "mtu: not a whole number"},
        {"mtu=-64", "mtu: not a whole number"},
        {"latency=-0.01", "latency must be a non-negative"},
        {"range=5,range=6", "key 'range' given twice"},
        {"range=5,", "empty item"},
        {",range=5", "empty item"},
        {"range=5,,bw=3", "empty item"},
        {"range", "'range' is not key=value"},
    };
    for (const Bad& b : bad) {
      INFO(b.spec);
      RadioParams q;
      q.range_m = 77;
      error.clear();
      CHECK_FALSE(parseRadioParams(b.spec, &q, &error));
      CHECK(q.range_m == 77);
      CHECK(error.find(b.says) != std::string::npos);
      CHECK(error.find('\n') == std::string::npos);
      INFO(error);
      CHECK(error.rfind("radio: ", 0) == 0);
    }
    CHECK_FALSE(parseRadioParams("loss=2", &p, nullptr));  // no message wanted
  }
  SECTION("validation of a struct built in code") {
    RadioParams q;
    CHECK(validateRadioParams(q, &error));
    q.mtu = 16;
    CHECK_FALSE(validateRadioParams(q, &error));
    CHECK(error.find("mtu") != std::string::npos);
  }
}
