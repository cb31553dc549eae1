#pragma once
//! The finger's report: what the firmware application knows after each impedance tick, in one
//! struct. Every backend reads this one struct -- the simulated hand directly, the MuJoCo world
//! directly, the serial link through telemetry (docs/state.md lists which fields travel and
//! which the host rebuilds with the same core functions). Names, units and frames here are the
//! names, units and frames of `Finger.state` and of recordings.

#include <cstdint>

#include "qdd/controller.hpp"

namespace qdd {

//! Firmware fault bits, above the controller's FaultBits (bits 0-1) in one byte.
enum FirmwareFaultBits : std::uint8_t {
  kFwFaultWatchdog = 1u << 4,    //!< no valid command or heartbeat within control.watchdog_timeout
  kFwFaultJointLimit = 1u << 5,  //!< a joint left its limits by more than kJointLimitMargin
};

//! Every fault bit with its name (the one table the host decodes faults with).
struct FaultName {
  std::uint8_t bit;  //!< the bit's mask
  const char* name;  //!< short name, e.g. "watchdog"
  const char* what;  //!< what trips it and what it does
};
constexpr FaultName kFaultNames[] = {
    {static_cast<std::uint8_t>(kFaultOverTemperature), "over_temperature",
     "a winding temperature estimate passed motor.max_temperature; currents zeroed"},
    {static_cast<std::uint8_t>(kFaultSensor), "sensor",
     "a NaN/inf current reading or an encoder jump of more than 1/8 turn; currents zeroed"},
    {kFwFaultWatchdog, "watchdog",
     "no command or heartbeat within control.watchdog_timeout while active; safe state"},
    {kFwFaultJointLimit, "joint_limit",
     "a joint beyond its limit by more than kJointLimitMargin while active; safe state"},
};
constexpr std::size_t kFaultNameCount = sizeof(kFaultNames) / sizeof(kFaultNames[0]);

//! Rad beyond a joint limit that trips kFwFaultJointLimit: the stops sit at the limits, so a
//! joint this far past one means a slipped belt or a wrong encoder reference, not motion.
constexpr float kJointLimitMargin = 0.15f;

//! One-bit flags of a report.
enum ReportFlagBits : std::uint8_t {
  kReportSpecialCase = 1u << 0,     //!< tau* engaged on this tick
  kReportForceLimited = 1u << 1,    //!< the Cartesian force limit clamped
  kReportCurrentLimited = 1u << 2,  //!< a motor current reference hit motor.max_current
  kReportTriggerArmed = 1u << 3,    //!< a stiffness trigger waits
  kReportTriggerFired = 1u << 4,    //!< it has fired since it was armed
  kReportTrajectory = 1u << 5,      //!< the trajectory ring is running
  kReportSafeState = 1u << 6,       //!< damping-only safe state after a trip
};

//! Every flag bit with its name (the schema's column name) and meaning.
struct FlagName {
  std::uint8_t bit;  //!< the bit's mask
  const char* name;  //!< column name, e.g. "force_limited"
  const char* what;  //!< what it means
};
constexpr FlagName kReportFlagNames[] = {
    {kReportSpecialCase, "special_case_active", "tau* engaged on this tick"},
    {kReportForceLimited, "force_limited", "the Cartesian force limit clamped"},
    {kReportCurrentLimited, "current_limited", "a motor current reference hit motor.max_current"},
    {kReportTriggerArmed, "trigger_armed", "a stiffness trigger waits"},
    {kReportTriggerFired, "trigger_fired", "it has fired since it was armed"},
    {kReportTrajectory, "trajectory_running", "the trajectory ring is running"},
    {kReportSafeState, "safe_state", "damping-only safe state after a trip"},
};

//! The finger after one impedance tick (SI units, finger frame; see docs/state.md).
struct FingerReport {
  std::uint32_t time_us = 0;        //!< device clock at the tick (us, wraps at 2^32)
  std::uint32_t tick = 0;           //!< impedance ticks since init
  ControlMode mode = ControlMode::kIdle;  //!< what the impedance loop does
  std::uint8_t faults = 0;          //!< FaultBits | FirmwareFaultBits latched
  std::uint8_t flags = 0;           //!< ReportFlagBits
  std::uint8_t trajectory_free = 0;  //!< segments the trajectory ring can still take
  Vec2<float> q{0.0f, 0.0f};        //!< motor angles (rad, multi-turn)
  Vec2<float> q_dot{0.0f, 0.0f};    //!< motor velocities (rad/s)
  Vec2<float> theta{0.0f, 0.0f};    //!< joint angles (rad)
  Vec2<float> theta_dot{0.0f, 0.0f};  //!< joint velocities (rad/s)
  Vec2<float> x{0.0f, 0.0f};        //!< fingertip position (m)
  Vec2<float> x_dot{0.0f, 0.0f};    //!< fingertip velocity (m/s)
  Vec2<float> i_q{0.0f, 0.0f};      //!< measured i_q (A)
  Vec2<float> i_d{0.0f, 0.0f};      //!< measured i_d (A)
  Vec2<float> iq_ref{0.0f, 0.0f};   //!< i_q references (A)
  Vec2<float> u_q{0.0f, 0.0f};      //!< commanded U_q (V)
  Vec2<float> u_d{0.0f, 0.0f};      //!< commanded U_d (V)
  Vec2<float> tau_joint_desired{0.0f, 0.0f};  //!< impedance law's joint torques, before limits
  Vec2<float> tau_joint{0.0f, 0.0f};  //!< applied joint torques after limits (N m)
  Vec2<float> tau_motor{0.0f, 0.0f};  //!< motor torque references after limits (N m)
  Vec2<float> temperature{25.0f, 25.0f};  //!< winding temperature estimates (deg C)
  //! Seconds each motor may still carry motor.max_current before its limit derates
  //! (qdd::thermal_budget of the estimate; over serial rebuilt from the temperature).
  Vec2<float> thermal_budget{0.0f, 0.0f};
  Vec2<float> force{0.0f, 0.0f};    //!< J^-T tau_joint (N): what proprioception measures
  Vec2<float> force_command{0.0f, 0.0f};  //!< Cartesian law after the limit (N); 0 otherwise
  Vec2<float> x_desired{0.0f, 0.0f};  //!< Cartesian setpoint (m); NaN unless Cartesian
  Vec2<float> theta_desired{0.0f, 0.0f};  //!< joint setpoint (rad); NaN unless joint mode
};

}  // namespace qdd
