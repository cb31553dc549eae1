#pragma once
//! The one state and recording schema of every backend (host only). A column is a field of the
//! finger's FingerReport (qdd/report.hpp: what the firmware application knows) or a quantity
//! only a simulator knows (the plant's or the world's truth). Each column names the backends
//! that produce it; a backend that cannot produce a column leaves it out and never fills it
//! with something else. docs/state.md is generated from this table (tests check it).

#include <cstddef>
#include <cstdint>

#include "qdd/interface.hpp"
#include "qdd/report.hpp"

namespace qdd::record {

//! Backends, as a bit mask.
enum Backend : std::uint8_t {
  kInternal = 1u << 0,  //!< Hand.simulated(): the firmware app on the internal plant
  kMujoco = 1u << 1,    //!< Hand.simulated(world="mujoco"): the app on the MuJoCo world
  kSerial = 1u << 2,    //!< Hand.connect(): real fingers or the virtual hand, by telemetry
  kAllBackends = kInternal | kMujoco | kSerial,
  kSimulated = kInternal | kMujoco,
};

//! The schema: one row per per-finger column ("<side>.<name>" in Python), the one definition
//! the enum, the rows (columns()), the values (column_values()), FingerState's attributes,
//! docs/state.md and the stub come from. A row:
//!   X(Id, name, width, unit, frame, source, backends, telemetry, meaning)
//! source says where the value is: report(field) a FingerReport field, flag(bit) a
//! ReportFlagBits bit of the report, header(field) a report scalar, truth(field) a PlantTruth
//! field. telemetry: the telemetry columns (T(kColumn) | ...) a serial link needs for it.
#define QDD_STATE_COLUMNS(X)                                                                     \
  X(kSeq, seq, 1, "", "", header(tick), kAll, 0,                                                   \
    "the report's sequence number: impedance ticks since the app was configured "                  \
    "(simulators; a parameter write restarts it), telemetry frames over serial; +1 per row,"       \
    " so a gap is a lost sample")                                                                  \
  X(kMode, mode, 1, "", "", header(mode), kAll, 0,                                                 \
    "control mode: 0 idle, 1 joint, 2 Cartesian, 3 motor currents")                                \
  X(kFaults, faults, 1, "", "", header(faults), kAll, 0,                                           \
    "latched fault bits (names: qddhand.fault_names); 0 when none")                                \
  X(kSpecialCase, special_case_active, 1, "", "", flag(kReportSpecialCase), kAll, 0,               \
    "1 while the tau* rule replaces the joint-2 torque")                                           \
  X(kForceLimited, force_limited, 1, "", "", flag(kReportForceLimited), kAll, 0,                   \
    "1 when the Cartesian force limit clamped this tick")                                          \
  X(kCurrentLimited, current_limited, 1, "", "", flag(kReportCurrentLimited), kAll, 0,             \
    "1 when a motor current reference hit its limit (motor.max_current, thermally derated)")       \
  X(kTriggerArmed, trigger_armed, 1, "", "", flag(kReportTriggerArmed), kAll, 0,                   \
    "1 while a stiffness trigger waits")                                                           \
  X(kTriggerFired, trigger_fired, 1, "", "", flag(kReportTriggerFired), kAll, 0,                   \
    "1 once the armed trigger has fired")                                                          \
  X(kTrajectoryRunning, trajectory_running, 1, "", "", flag(kReportTrajectory), kAll, 0,           \
    "1 while the firmware's trajectory ring plays")                                                \
  X(kSafeState, safe_state, 1, "", "", flag(kReportSafeState), kAll, 0,                            \
    "1 in the damping-only safe state after a watchdog or joint-limit trip")                       \
  X(kQ, q, 2, "rad", "motor", report(q), kAll, T(kQ),                                              \
    "motor angles from the encoders (multi-turn)")                                                 \
  X(kQDot, q_dot, 2, "rad/s", "motor", report(q_dot), kAll, T(kQDot),                              \
    "motor velocities, filtered encoder differences over one impedance period")                    \
  X(kTheta, theta, 2, "rad", "joint", report(theta), kAll, T(kQ),                                  \
    "joint angles, G q")                                                                           \
  X(kThetaDot, theta_dot, 2, "rad/s", "joint", report(theta_dot), kAll, T(kQDot),                  \
    "joint velocities, G q_dot")                                                                   \
  X(kX, x, 2, "m", "finger", report(x), kAll, T(kQ),                                               \
    "fingertip position, fk(theta)")                                                               \
  X(kXDot, x_dot, 2, "m/s", "finger", report(x_dot), kAll, T(kQ) | T(kQDot),                       \
    "fingertip velocity, J(theta) theta_dot")                                                      \
  X(kIQ, i_q, 2, "A", "motor", report(i_q), kAll, T(kIQ),                                          \
    "measured quadrature currents")                                                                \
  X(kID, i_d, 2, "A", "motor", report(i_d), kAll, T(kID),                                          \
    "measured direct currents")                                                                    \
  X(kTauJoint, tau_joint, 2, "N m", "joint", report(tau_joint), kAll, T(kTauJoint),                \
    "joint torques the motor references stand for, after the current limit")                       \
  X(kTauMotor, tau_motor, 2, "N m", "motor", report(tau_motor), kAll, T(kTauMotor),                \
    "motor torque references after the current limit")                                             \
  X(kTemperature, temperature, 2, "degC", "motor", report(temperature), kAll, T(kTemperature),     \
    "winding temperature estimates of the thermal model")                                          \
  X(kThermalBudget, thermal_budget, 2, "s", "motor", report(thermal_budget), kAll,                 \
    T(kTemperature),                                                                               \
    "seconds each motor may still carry motor.max_current before its current limit derates "       \
    "(docs/hand.md section 4); inf when that current is sustainable")                              \
  X(kForce, force, 2, "N", "finger", report(force), kAll, T(kQ) | T(kTauJoint),                    \
    "fingertip force the applied joint torques stand for, J^-T tau_joint (proprioception); "       \
    "NaN at a singular pose")                                                                      \
  X(kForceCommand, force_command, 2, "N", "finger", report(force_command), kAll, T(kForceCommand), \
    "the Cartesian law's force after the force limit; 0 in joint and idle mode")                   \
  X(kXDesired, x_desired, 2, "m", "finger", report(x_desired), kAll, T(kDesired),                  \
    "Cartesian setpoint in effect (trajectory samples included); NaN unless Cartesian")            \
  X(kThetaDesired, theta_desired, 2, "rad", "joint", report(theta_desired), kAll, T(kDesired),     \
    "joint setpoint in effect; NaN unless joint mode")                                             \
  X(kIqRef, iq_ref, 2, "A", "motor", report(iq_ref), kAll, T(kIqRef),                              \
    "i_q references")                                                                              \
  X(kUQ, u_q, 2, "V", "motor", report(u_q), kAll, T(kUQ),                                          \
    "commanded U_q")                                                                               \
  X(kUD, u_d, 2, "V", "motor", report(u_d), kAll, T(kUD),                                          \
    "commanded U_d")                                                                               \
  X(kTauJointDesired, tau_joint_desired, 2, "N m", "joint", report(tau_joint_desired), kAll,       \
    T(kTauJointDesired),                                                                           \
    "the impedance law's joint torques before limits")                                             \
  X(kThetaTrue, theta_true, 2, "rad", "joint", truth(theta), kSim, 0,                              \
    "true joint angles")                                                                           \
  X(kThetaDotTrue, theta_dot_true, 2, "rad/s", "joint", truth(theta_dot), kSim, 0,                 \
    "true joint velocities")                                                                       \
  X(kXTrue, x_true, 2, "m", "finger", truth(x), kSim, 0,                                           \
    "true fingertip position")                                                                     \
  X(kContactForce, contact_force, 2, "N", "finger", truth(contact_force), kSim, 0,                 \
    "contact force on the finger: the surface (internal) or every contact of the finger's "        \
    "links (MuJoCo), on the finger")                                                               \
  X(kIQTrue, i_q_true, 2, "A", "motor", truth(i_q), kSim, 0,                                       \
    "true quadrature currents")                                                                    \
  X(kIDTrue, i_d_true, 2, "A", "motor", truth(i_d), kSim, 0,                                       \
    "true direct currents")                                                                        \
  X(kTemperatureTrue, temperature_true, 2, "degC", "motor", truth(temperature), kSim, 0,           \
    "true winding temperatures")                                                                   \
  X(kShaftTorque, shaft_torque, 2, "N m", "motor", truth(shaft_torque), kInternal, 0,              \
    "torque each motor delivers to the transmission (the internal plant's dynamometer)")

enum class Column : std::uint8_t {
#define QDD_STATE_ENUM(id, name, width, unit, frame, source, backends, telemetry, meaning) id,
  QDD_STATE_COLUMNS(QDD_STATE_ENUM)
#undef QDD_STATE_ENUM
  kCount
};
constexpr std::size_t kColumnCount = static_cast<std::size_t>(Column::kCount);

//! Where a column's values come from.
enum class Source : std::uint8_t {
  kReport,  //!< FingerReport, filled by the firmware application each impedance tick
  kTruth,   //!< the simulated plant or world (PlantTruth)
};

//! One column of the schema.
struct ColumnInfo {
  Column id;            //!< the column
  const char* name;     //!< Python name, e.g. "force_command"
  std::uint8_t width;   //!< 1 (flags, mode, faults) or 2 (one value per joint/motor/axis)
  const char* unit;     //!< SI unit ("" for flags and codes)
  const char* frame;    //!< "finger", "joint", "motor" or "" (scalars)
  Source source;        //!< who produces it
  std::uint8_t backends;  //!< Backend mask (kSerial: when its telemetry columns are subscribed)
  //! Over serial: the telemetry columns (protocol::TelemetryColumn bits) it travels in or is
  //! rebuilt from; 0 for what every frame's header carries. Ignored without kSerial.
  std::uint32_t telemetry;
  const char* meaning;  //!< one sentence
};

//! A set of columns (bit i: Column i).
using ColumnSet = std::uint64_t;
static_assert(static_cast<std::size_t>(Column::kCount) <= 64, "a ColumnSet holds every column");
//! The bit of one column.
constexpr ColumnSet column_bit(Column c) { return ColumnSet{1} << static_cast<unsigned>(c); }

//! The schema, kColumnCount rows in Column order.
const ColumnInfo* columns();
//! One column's row.
inline const ColumnInfo& column(Column c) { return columns()[static_cast<std::size_t>(c)]; }
//! True when backend (one Backend bit) can produce column c (over serial: given its telemetry).
inline bool produces(std::uint8_t backend, Column c) { return (column(c).backends & backend) != 0; }
//! The columns a serial link produces with these telemetry columns subscribed: every kSerial
//! column whose telemetry columns are all among them. So a column that does not travel is
//! absent, never a zero.
ColumnSet serial_columns(std::uint32_t telemetry);
//! The columns a simulator backend (kInternal or kMujoco) produces; for kSerial, the columns of
//! a link with every telemetry column subscribed.
ColumnSet backend_columns(std::uint8_t backend);

//! What only a simulator knows about one finger (SI units, finger frame / per motor).
struct PlantTruth {
  Vec2<double> theta{0, 0};          //!< true joint angles (rad)
  Vec2<double> theta_dot{0, 0};      //!< true joint velocities (rad/s)
  Vec2<double> x{0, 0};              //!< true fingertip position (m)
  Vec2<double> contact_force{0, 0};  //!< contact force on the fingertip link(s) (N)
  Vec2<double> i_q{0, 0};            //!< true i_q (A)
  Vec2<double> i_d{0, 0};            //!< true i_d (A)
  Vec2<double> temperature{25, 25};  //!< true winding temperatures (deg C)
  Vec2<double> shaft_torque{0, 0};   //!< torque each motor delivers to the transmission (N m)
};

//! A column's values from a report (kReport columns) or the truth (kTruth; truth may be null
//! for report columns). out gets width() values.
void column_values(Column c, const FingerReport& report, const PlantTruth* truth, double out[2]);

//! Names of the fault bits set in `faults` (FaultBits | FirmwareFaultBits), joined by ", ";
//! writes at most cap - 1 characters (always terminated); "" when none.
void fault_names(std::uint8_t faults, char* out, std::size_t cap);

}  // namespace qdd::record
