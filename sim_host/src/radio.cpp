#include "ddfsam_sim/radio.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace ddfsam::sim {

namespace {

std::string show(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

void fail(std::string* error, const std::string& message) {
  if (error) *error = "radio: " + message;
}

/// A finite decimal number; the whole text must be one (no surrounding blanks).
bool parseNumber(const std::string& key, const std::string& text, double* value, std::string* error) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) {
    fail(error, key + ": not a number: '" + text + "'");
    return false;
  }
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) {
    fail(error, key + ": not a number: '" + text + "'");
    return false;
  }
  if (!std::isfinite(v)) {
    fail(error, key + ": NaN or infinite value: '" + text + "'");
    return false;
  }
  *value = v;
  return true;
}

/// A whole number of bytes written in decimal digits, at most kRadioMaxMtu.
bool parseMtu(const std::string& text, std::size_t* value, std::string* error) {
  if (text.empty()) {
    fail(error, "mtu: not a number: ''");
    return false;
  }
  std::size_t v = 0;
  for (char c : text) {
    if (c < '0' || c > '9') {
      fail(error, "mtu: not a whole number of bytes: '" + text + "'");
      return false;
    }
    v = v * 10 + static_cast<std::size_t>(c - '0');
    if (v > kRadioMaxMtu) {
      fail(error, "mtu must be in [" + std::to_string(kRadioMinMtu) + ", " + std::to_string(kRadioMaxMtu) +
                      "] bytes, got '" + text + "'");
      return false;
    }
  }
  *value = v;
  return true;
}

}  // namespace

bool validateRadioParams(const RadioParams& p, std::string* error) {
  if (!(std::isfinite(p.range_m) && p.range_m > 0)) {
    fail(error, "range must be a positive number of metres, got " + show(p.range_m));
    return false;
  }
  if (!(std::isfinite(p.bandwidth_bytes_per_s) && p.bandwidth_bytes_per_s > 0)) {
    fail(error, "bw must be a positive number of bytes per second, got " + show(p.bandwidth_bytes_per_s));
    return false;
  }
  if (p.mtu < kRadioMinMtu || p.mtu > kRadioMaxMtu) {
    fail(error, "mtu must be in [" + std::to_string(kRadioMinMtu) + ", " + std::to_string(kRadioMaxMtu) +
                    "] bytes, got " + std::to_string(p.mtu));
    return false;
  }
  if (!(p.loss >= 0 && p.loss < 1)) {
    fail(error, "loss must be in [0, 1), got " + show(p.loss));
    return false;
  }
  if (!(std::isfinite(p.latency_s) && p.latency_s >= 0)) {
    fail(error, "latency must be a non-negative number of seconds, got " + show(p.latency_s));
    return false;
  }
  return true;
}

bool parseRadioParams(const std::string& spec, RadioParams* out, std::string* error) {
  RadioParams p;
  if (!spec.empty()) {
    bool seen[5] = {false, false, false, false, false};
    static const char* const kKeys[5] = {"range", "bw", "mtu", "loss", "latency"};
    std::size_t begin = 0;
    while (true) {
      const std::size_t comma = spec.find(',', begin);
      const std::string item = spec.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin);
      if (item.empty()) {
        fail(error, "empty item in '" + spec + "' (expected key=value[,key=value...])");
        return false;
      }
      const std::size_t eq = item.find('=');
      if (eq == std::string::npos) {
        fail(error, "'" + item + "' is not key=value");
        return false;
      }
      const std::string key = item.substr(0, eq);
      const std::string value = item.substr(eq + 1);
      int k = 0;
      while (k < 5 && key != kKeys[k]) ++k;
      if (k == 5) {
        fail(error, "unknown key '" + key + "' (expected range, bw, mtu, loss, latency)");
        return false;
      }
      if (seen[k]) {
        fail(error, "key '" + key + "' given twice");
        return false;
      }
      seen[k] = true;
      bool ok = true;
      switch (k) {
        case 0: ok = parseNumber(key, value, &p.range_m, error); break;
        case 1: ok = parseNumber(key, value, &p.bandwidth_bytes_per_s, error); break;
        case 2: ok = parseMtu(value, &p.mtu, error); break;
        case 3: ok = parseNumber(key, value, &p.loss, error); break;
        default: ok = parseNumber(key, value, &p.latency_s, error); break;
      }
      if (!ok) return false;
      if (comma == std::string::npos) break;
      begin = comma + 1;
    }
  }
  if (!validateRadioParams(p, error)) return false;
  *out = p;
  return true;
}

// --- Radio

Radio::Radio(int nodes, const RadioParams& params, std::uint64_t seed)
    : params_(params), random_(seed), nodes_(static_cast<std::size_t>(std::max(nodes, 0))) {
  assert(validateRadioParams(params, nullptr));
}

double Radio::airtime(std::size_t bytes) const { return static_cast<double>(bytes) / params_.bandwidth_bytes_per_s; }

bool Radio::setPosition(int node, double x, double y) {
  if (!valid(node)) return false;
  nodes_[node].x = x;
  nodes_[node].y = y;
  return true;
}

bool Radio::setAlive(int node, bool alive) {
  if (!valid(node)) return false;
  Node& n = nodes_[node];
  if (n.alive == alive) return true;
  n.alive = alive;
  if (!alive) {
    for (auto it = transmissions_.begin(); it != transmissions_.end();) {
      if (it->second.sender == node) {
        ++n.counters.messages_aborted;
        it = transmissions_.erase(it);
      } else {
        ++it;
      }
    }
    for (auto it = deliveries_.begin(); it != deliveries_.end();) {
      if (it->second.receiver == node) {
        ++n.counters.messages_dropped_dead;
        it = deliveries_.erase(it);
      } else {
        ++it;
      }
    }
    n.tx_free = -std::numeric_limits<double>::infinity();
  }
  return true;
}

bool Radio::alive(int node) const { return valid(node) && nodes_[node].alive; }

bool Radio::canSend(int node, double now) const {
  return valid(node) && nodes_[node].alive && nodes_[node].tx_free <= now;
}

double Radio::transmitterFreeAt(int node) const {
  return valid(node) ? nodes_[node].tx_free : -std::numeric_limits<double>::infinity();
}

bool Radio::send(int node, const std::uint8_t* bytes, std::size_t n, double now) {
  if (!valid(node) || !nodes_[node].alive || n == 0 || n > params_.mtu || bytes == nullptr || !std::isfinite(now))
    return false;
  Node& sender = nodes_[node];
  const double start = std::max(now, sender.tx_free);
  const double end = start + airtime(n);
  Transmission tx;
  tx.sender = node;
  tx.bytes.assign(bytes, bytes + n);
  transmissions_.emplace(TransmissionKey(end, next_transmission_), std::move(tx));
  ++next_transmission_;
  sender.tx_free = end;
  ++sender.counters.messages_sent;
  sender.counters.bytes_sent += n;
  bytes_total_ += n;
  return true;
}

bool Radio::inRange(const Node& a, const Node& b) const {
  const double dx = a.x - b.x;
  const double dy = a.y - b.y;
  return dx * dx + dy * dy <= params_.range_m * params_.range_m;
}

void Radio::resolve(const TransmissionKey& key, const Transmission& tx) {
  const Node& sender = nodes_[tx.sender];
  if (!sender.alive) return;  // cannot happen: a death aborts the node's transmissions
  const double time = key.first + params_.latency_s;
  for (int r = 0; r < nodes(); ++r) {
    Node& receiver = nodes_[r];
    if (r == tx.sender || !receiver.alive || !inRange(sender, receiver)) continue;
    const double u = random_.uniform();  // drawn for every candidate, whatever the loss rate
    if (u < params_.loss) {
      ++receiver.counters.messages_lost;
      continue;
    }
    Delivery d;
    d.receiver = r;
    d.sender = tx.sender;
    d.time = time;
    d.transmission = key.second;
    d.bytes = tx.bytes;
    deliveries_.emplace(DeliveryKey(time, key.second, r), std::move(d));
  }
}

std::vector<Delivery> Radio::deliverUntil(double now) {
  while (!transmissions_.empty() && transmissions_.begin()->first.first <= now) {
    auto it = transmissions_.begin();
    resolve(it->first, it->second);
    transmissions_.erase(it);
  }
  std::vector<Delivery> out;
  while (!deliveries_.empty() && std::get<0>(deliveries_.begin()->first) <= now) {
    auto it = deliveries_.begin();
    Node& receiver = nodes_[it->second.receiver];
    ++receiver.counters.messages_received;
    receiver.counters.bytes_received += it->second.bytes.size();
    out.push_back(std::move(it->second));
    deliveries_.erase(it);
  }
  return out;
}

bool Radio::linked(int a, int b) const {
  if (!valid(a) || !valid(b) || a == b) return false;
  const Node& na = nodes_[a];
  const Node& nb = nodes_[b];
  return na.alive && nb.alive && inRange(na, nb);
}

void Radio::recordLinks(double now) {
  if (!link_log_enabled_) return;
  for (int a = 0; a < nodes(); ++a)
    for (int b = a + 1; b < nodes(); ++b)
      if (linked(a, b)) link_log_.push_back(LinkRecord{now, a, b});
}

const RadioNodeCounters& Radio::counters(int node) const {
  assert(valid(node));
  return nodes_[node].counters;
}

}  // namespace ddfsam::sim
