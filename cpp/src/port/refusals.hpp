#pragma once
//! What a refused command means to its caller: the reasons the finger port's users read (the
//! bindings' CommandRefusedError, "<command>: refused: <status> (<why>)"), one row per status,
//! or per command and status where a command's refusal means more. The first matching row
//! wins; a status no row names reads "an argument <status_reason>". Host only.
//!
//! A row's reason is `before`, the detail its `detail` names (filled by the caller, who has
//! it: the latched faults' names, a constant of the app), then `after`.

#include <cstdint>
#include <cstring>

#include "qdd/status.hpp"

namespace qdd::port {

//! The value a refusal's reason quotes between its two texts.
enum class RefusalDetail : std::uint8_t {
  kNone,                //!< none: the reason is `before` `after`
  kFaultNames,          //!< the latched faults' names
  kJointLimitMargin,    //!< kJointLimitMargin (rad)
  kTrajectoryCapacity,  //!< the trajectory ring's slots (firmware::kTrajectoryCapacity)
};

//! One refusal reason.
struct Refusal {
  const char* command;  //!< the command it is for ("motor_currents"), or nullptr: any
  Status status;
  const char* before;
  RefusalDetail detail;
  const char* after;
};

//! The reasons, specific rows (a command named) before general ones.
inline constexpr Refusal kRefusals[] = {
    {"motor_currents", Status::kOutOfRange,
     "i_q: each motor's current must lie within +-motor.max_current (A)", RefusalDetail::kNone,
     ""},
    {nullptr, Status::kFault, "a latched fault blocks motion: ", RefusalDetail::kFaultNames,
     "; call clear_faults()"},
    {nullptr, Status::kWrongMode,
     "not in this mode: parameters change only while the finger is idle and no trajectory runs "
     "(call idle() first); a looping trajectory takes no segments",
     RefusalDetail::kNone, ""},
    {nullptr, Status::kUnreachable, "the target lies beyond the finger's reach l1 + l2",
     RefusalDetail::kNone, ""},
    {nullptr, Status::kJointLimit, "theta_d lies more than kJointLimitMargin (",
     RefusalDetail::kJointLimitMargin,
     " rad) outside the joint limits (finger.theta1_min..theta1_max, "
     "finger.theta2_min..theta2_max)"},
    {nullptr, Status::kBufferTooSmall, "the trajectory ring is full: a looping path must fit its ",
     RefusalDetail::kTrajectoryCapacity, " segments"},
    {nullptr, Status::kUnknownField, "no such parameter register", RefusalDetail::kNone, ""},
};

//! The reason for `command` refused with `status`, or nullptr: then "an argument" and the
//! status's reason.
inline const Refusal* find_refusal(const char* command, Status status) {
  for (const Refusal& r : kRefusals)
    if (r.status == status && (r.command == nullptr || std::strcmp(r.command, command) == 0))
      return &r;
  return nullptr;
}

}  // namespace qdd::port
