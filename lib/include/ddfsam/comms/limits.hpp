// Numbers the slot cache, the messages and the protocol share: the broadcast address and the
// largest blob the comms module carries.
#pragma once

#include <cstdint>

namespace ddfsam::comms {

/// 0xFFFF is the broadcast address on the radio, never a robot.
constexpr std::uint16_t kBroadcastId = 0xFFFF;
/// Largest blob a slot may be configured for, and the largest length a message may announce
/// (4 MiB: far above a radio blob, low enough that offsets never overflow 32 bits).
constexpr std::uint32_t kMaxBlobBytes = 1u << 22;

}  // namespace ddfsam::comms
