#pragma once
// What the parts of the serial client share (cpp/src/serial/*.cpp; not installed, not API):
// the sequence-number order, the bounds and periods the port, the requests, the telemetry and
// the feeder agree on, and the seconds in words for error messages.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "qdd/protocol.hpp"

namespace qdd::serial::detail {

// Sequence numbers wrap: seq `s` has been reached by `now` when it lies within half the range
// behind it.
inline bool reached(std::uint16_t now, std::uint16_t s) {
  return static_cast<std::uint16_t>(now - s) < 0x8000u;
}

// Which commands end a running trajectory (the feeder stops too) and which are answered by a
// plain Ack: the interface table's rules (protocol::ends_trajectory, protocol::answered_by_ack).
using protocol::answered_by_ack;
using protocol::ends_trajectory;

constexpr int kHandshakeSends = 8;                // Hello and SetTelemetry at connect
constexpr double kLivenessPoll = 0.01;            // s between liveness checks in a wait
constexpr std::size_t kAppliedSeenMax = 32;       // waited-for seqs remembered as applied
constexpr double kFeedResend = 0.02;              // s before the feeder re-sends its append
constexpr double kMinResend = 0.01;               // s: the shortest re-send interval

inline std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g s", s);
  return buf;
}

constexpr std::size_t kRecordReserve = 20000;     // rows (20 s at 1 kHz) reserved at start
constexpr std::size_t kRecordMaxRows = 10000000;  // bound on one recording (~2.8 h at 1 kHz)

}  // namespace qdd::serial::detail
