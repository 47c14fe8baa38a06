#include "ddfsam/port/robot_loop.hpp"

#include <cstdlib>

namespace ddfsam::port {

Status RobotLoop::init(Robot* robot, const ddfsam_port* port, Span<std::uint8_t> buffer, const RobotLoopConfig& config) {
  robot_ = nullptr;
  // An uninitialized Robot has no protocol: its mtu is a default and every call would fail.
  if (robot == nullptr || !robot->initialized() || port == nullptr || port->now_us == nullptr)
    return Status::kInvalidArgument;
  const std::size_t mtu = robot->protocol().config().mtu;
  if (mtu == 0 || buffer.data() == nullptr || buffer.size() < bufferBytes(static_cast<std::uint32_t>(mtu)))
    return Status::kInvalidArgument;
  robot_ = robot;
  port_ = port;
  config_ = config;
  mtu_ = mtu;
  rx_ = buffer.data();
  tx_ = buffer.data() + mtu;
  pending_bytes_ = 0;
  last_refresh_ = 0;
  ever_refreshed_ = false;
  totals_ = LoopTotals{};
  return Status::kOk;
}

void RobotLoop::logLine(int level, const char* message) const { ddfsam_port_log(port_, level, message); }

StepCounts RobotLoop::step() { return step(port_ != nullptr ? port_->now_us(port_->context) : 0); }

StepCounts RobotLoop::step(std::uint64_t now) {
  StepCounts counts;
  if (robot_ == nullptr) {
    counts.tick_status = Status::kNotInitialized;
    return counts;
  }
  // 1. Drain the link.
  if (port_->receive != nullptr) {
    for (std::uint32_t i = 0; i < config_.max_receives_per_step; ++i) {
      std::size_t size = 0;
      const int rc = port_->receive(port_->context, rx_, mtu_, &size);
      if (rc == DDFSAM_PORT_AGAIN) break;
      if (rc == DDFSAM_PORT_TRUNCATED) {
        ++counts.truncated;
        continue;
      }
      if (rc != DDFSAM_PORT_OK) {
        ++counts.link_errors;
        logLine(DDFSAM_LOG_WARN, "ddfsam port: receive failed");
        break;
      }
      if (size == 0 || size > mtu_) continue;  // a port bug: nothing sane to hand on
      ++counts.received;
      counts.bytes_received += size;
      if (robot_->onMessage(Span<const std::uint8_t>(rx_, size), now) != Status::kOk) ++counts.rejected;
    }
  }
  // 2. Send what is due, the deferred datagram first.
  if (port_->send != nullptr) {
    bool link_open = true;
    auto offer = [&](std::size_t size) {
      const int rc = port_->send(port_->context, tx_, size);
      if (rc == DDFSAM_PORT_OK) {
        ++counts.sent;
        counts.bytes_sent += size;
        pending_bytes_ = 0;
      } else if (rc == DDFSAM_PORT_AGAIN) {
        pending_bytes_ = size;
        counts.send_deferred = 1;
        link_open = false;
      } else {
        ++counts.link_errors;
        pending_bytes_ = 0;  // dropped: the protocol re-requests what goes missing
        link_open = false;
        logLine(DDFSAM_LOG_WARN, "ddfsam port: send failed");
      }
    };
    if (pending_bytes_ != 0) offer(pending_bytes_);
    while (link_open && counts.sent < config_.max_sends_per_step) {
      std::size_t written = 0;
      const Status st = robot_->tick(now, Span<std::uint8_t>(tx_, mtu_), &written);
      if (st != Status::kOk) {
        if (counts.tick_status == Status::kOk) counts.tick_status = st;
        break;
      }
      if (written == 0) break;
      offer(written);
    }
  }
  // 3. Keep the neighbourhood map fresh.
  // (Before the robot's first share there is no own graph, no gauge: nothing to refresh.)
  if (config_.refresh_when_stale && robot_->ownBlobBytes() != 0 && robot_->neighborhoodStale() &&
      (!ever_refreshed_ || now - last_refresh_ >= config_.min_refresh_interval_us)) {
    counts.refreshed = true;
    counts.refresh_status = refreshNow(now);
  }
  ++totals_.steps;
  totals_.received += counts.received;
  totals_.rejected += counts.rejected;
  totals_.truncated += counts.truncated;
  totals_.sent += counts.sent;
  totals_.link_errors += counts.link_errors;
  totals_.bytes_sent += counts.bytes_sent;
  totals_.bytes_received += counts.bytes_received;
  return counts;
}

Status RobotLoop::refreshNow(std::uint64_t now) {
  if (robot_ == nullptr) return Status::kNotInitialized;
  const Status st = robot_->refreshNeighborhood(config_.neighborhood);
  last_refresh_ = now;
  ever_refreshed_ = true;
  ++totals_.refreshes;
  totals_.last_refresh_status = st;
  return st;
}

namespace {

const ddfsam_port* g_assert_port = nullptr;

void portAssertHandler(const char* expression, const char* file, int line) {
  const ddfsam_port* port = g_assert_port;
  if (port != nullptr && port->assert_failed != nullptr) port->assert_failed(port->context, expression, file, line);
  std::abort();  // assert_failed must not return; if it does, halt anyway
}

}  // namespace

AssertHandler routeAsserts(const ddfsam_port* port) {
  if (port == nullptr || port->assert_failed == nullptr) {
    g_assert_port = nullptr;
    return setAssertHandler(nullptr);
  }
  g_assert_port = port;
  return setAssertHandler(&portAssertHandler);
}

}  // namespace ddfsam::port
