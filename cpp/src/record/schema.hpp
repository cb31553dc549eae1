#pragma once
//! The one state and recording schema of every backend (host only). A column is a field of the
//! finger's FingerReport (qdd/report.hpp: what the firmware application knows) or a quantity
//! only a simulator knows (the plant's or the world's truth). Each column names the backends
//! that produce it; a backend that cannot produce a column leaves it out and never fills it
//! with something else. docs/state.md is generated from this table (tests check it).

#include <cstddef>
#include <cstdint>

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

//! Per-finger columns ("<side>.<name>" in Python).
enum class Column : std::uint8_t {
  // the report, on every backend
  kSeq, kMode, kFaults, kSpecialCase, kForceLimited, kCurrentLimited, kTriggerArmed, kTriggerFired,
  kTrajectoryRunning, kSafeState,
  kQ, kQDot, kTheta, kThetaDot, kX, kXDot, kIQ, kID, kTauJoint, kTauMotor, kTemperature,
  kThermalBudget,
  kForce, kForceCommand, kXDesired, kThetaDesired,
  // the report, not carried by telemetry
  kIqRef, kUQ, kUD, kTauJointDesired,
  // a simulator's truth (hardware cannot see it)
  kThetaTrue, kThetaDotTrue, kXTrue, kContactForce, kIQTrue, kIDTrue, kTemperatureTrue,
  kShaftTorque,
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
  std::uint8_t backends;  //!< Backend mask
  const char* meaning;  //!< one sentence
};

//! The schema, kColumnCount rows in Column order.
const ColumnInfo* columns();
//! One column's row.
inline const ColumnInfo& column(Column c) { return columns()[static_cast<std::size_t>(c)]; }
//! True when backend (one Backend bit) produces column c.
inline bool produces(std::uint8_t backend, Column c) { return (column(c).backends & backend) != 0; }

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
