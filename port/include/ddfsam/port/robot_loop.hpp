// RobotLoop: the target-agnostic main-loop driver of one Robot on a ddfsam_port (port.h).
// step(now) moves the radio traffic and keeps the neighbourhood map fresh:
//   1. drains received datagrams (up to a budget) into robot.onMessage(),
//   2. sends what robot.tick() has due (up to a budget; a datagram the link refuses with
//      DDFSAM_PORT_AGAIN is kept and offered first on the next step, never lost in between),
//   3. calls robot.refreshNeighborhood() when robot.neighborhoodStale() (and the robot has shared
//      once: before that there is no own graph to fix the gauge) and the last refresh is at least
//      min_refresh_interval_us old.
// Measurements and share() stay with the caller: only it knows when the robot moved and when a
// new condensed graph is worth its bytes. No heap, no exceptions: the two datagram buffers come
// from the caller (bufferBytes()), the RobotLoop object itself is a few dozen bytes.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ddfsam/core/assert.hpp"
#include "ddfsam/core/span.hpp"
#include "ddfsam/core/status.hpp"
#include "ddfsam/neighborhood/neighborhood_map.hpp"
#include "ddfsam/port/port.h"
#include "ddfsam/robot.hpp"

namespace ddfsam::port {

struct RobotLoopConfig {
  /// Datagrams taken from port->receive per step (the rest wait in the port's queue).
  std::uint32_t max_receives_per_step = 64;
  /// Datagrams sent per step: the radio's budget (a duty-cycle or bandwidth limit per step).
  std::uint32_t max_sends_per_step = 16;
  /// Refresh the neighbourhood map automatically when the slots changed.
  bool refresh_when_stale = true;
  /// ... but not more often than this (microseconds of `now`): a refresh is the costly part.
  std::uint64_t min_refresh_interval_us = 0;
  neighborhood::NeighborhoodParams neighborhood;
};

/// What one step() did.
struct StepCounts {
  std::uint32_t received = 0;       ///< datagrams handed to robot.onMessage()
  std::uint32_t rejected = 0;       ///< ... of which onMessage() refused (malformed)
  std::uint32_t truncated = 0;      ///< datagrams the port discarded as too large
  std::uint32_t sent = 0;           ///< datagrams the port accepted
  std::uint32_t send_deferred = 0;  ///< 1 if a datagram is waiting for the link (DDFSAM_PORT_AGAIN)
  std::uint32_t link_errors = 0;    ///< DDFSAM_PORT_ERROR from send or receive
  std::size_t bytes_sent = 0;
  std::size_t bytes_received = 0;
  bool refreshed = false;           ///< refreshNeighborhood() ran
  Status refresh_status = Status::kOk;  ///< its status when it ran
  Status tick_status = Status::kOk;     ///< first non-kOk robot.tick() status, if any
};

/// Sums over every step since init().
struct LoopTotals {
  std::uint64_t steps = 0;
  std::uint64_t received = 0;
  std::uint64_t rejected = 0;
  std::uint64_t truncated = 0;
  std::uint64_t sent = 0;
  std::uint64_t link_errors = 0;
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_received = 0;
  std::uint32_t refreshes = 0;
  Status last_refresh_status = Status::kNotInitialized;  ///< until the first refresh
};

class RobotLoop {
 public:
  /// Bytes of the datagram buffers init() needs for a team of this mtu: one received datagram and
  /// one outgoing (possibly deferred) one.
  static std::size_t bufferBytes(std::uint32_t mtu) { return 2 * static_cast<std::size_t>(mtu); }

  /// `robot` must be initialized (Robot::initialized()) and outlive the loop; `port` (with now_us
  /// set) too. `buffer` holds at least bufferBytes(robot.protocol().config().mtu).
  /// kInvalidArgument otherwise.
  Status init(Robot* robot, const ddfsam_port* port, Span<std::uint8_t> buffer, const RobotLoopConfig& config = {});

  /// One round at time `now` (microseconds, the robot's protocol clock). Calls no hook but
  /// send/receive (and log on a link error).
  StepCounts step(std::uint64_t now);
  /// The same at port->now_us().
  StepCounts step();

  /// Forces a refresh of the neighbourhood map now (e.g. at the end of a mission).
  Status refreshNow(std::uint64_t now);

  const LoopTotals& totals() const { return totals_; }
  /// A datagram is waiting for the link.
  bool sendPending() const { return pending_bytes_ != 0; }

 private:
  void logLine(int level, const char* message) const;

  Robot* robot_ = nullptr;
  const ddfsam_port* port_ = nullptr;
  RobotLoopConfig config_;
  std::uint8_t* rx_ = nullptr;
  std::uint8_t* tx_ = nullptr;
  std::size_t mtu_ = 0;
  std::size_t pending_bytes_ = 0;
  std::uint64_t last_refresh_ = 0;
  bool ever_refreshed_ = false;
  LoopTotals totals_;
};

/// Installs a ddfsam assert handler (ddfsam::setAssertHandler) that calls port->assert_failed and,
/// should that return, aborts. The port must outlive every later assertion; nullptr (or a port
/// without assert_failed) restores the library default. Returns the previous handler.
AssertHandler routeAsserts(const ddfsam_port* port);

}  // namespace ddfsam::port
