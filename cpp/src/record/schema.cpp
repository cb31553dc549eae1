#include "record/schema.hpp"

#include <cstring>

namespace qdd::record {

namespace {

constexpr std::uint8_t kAll = kAllBackends;
constexpr std::uint8_t kSim = kSimulated;
using C = Column;
using S = Source;

// The schema. Meaning, unit and frame are what users read in docs/state.md.
constexpr ColumnInfo kColumns[] = {
    {C::kSeq, "seq", 1, "", "", S::kReport, kAll,
     "the report's sequence number: impedance ticks since the app was configured "
     "(simulators; a parameter write restarts it), telemetry frames over serial; +1 per row, "
     "so a gap is a lost sample"},
    {C::kMode, "mode", 1, "", "", S::kReport, kAll, "control mode: 0 idle, 1 joint, 2 Cartesian, 3 motor currents"},
    {C::kFaults, "faults", 1, "", "", S::kReport, kAll,
     "latched fault bits (names: qddhand.fault_names); 0 when none"},
    {C::kSpecialCase, "special_case_active", 1, "", "", S::kReport, kAll,
     "1 while the tau* rule replaces the joint-2 torque"},
    {C::kForceLimited, "force_limited", 1, "", "", S::kReport, kAll,
     "1 when the Cartesian force limit clamped this tick"},
    {C::kCurrentLimited, "current_limited", 1, "", "", S::kReport, kAll,
     "1 when a motor current reference hit its limit (motor.max_current, thermally derated)"},
    {C::kTriggerArmed, "trigger_armed", 1, "", "", S::kReport, kAll,
     "1 while a stiffness trigger waits"},
    {C::kTriggerFired, "trigger_fired", 1, "", "", S::kReport, kAll,
     "1 once the armed trigger has fired"},
    {C::kTrajectoryRunning, "trajectory_running", 1, "", "", S::kReport, kAll,
     "1 while the firmware's trajectory ring plays"},
    {C::kSafeState, "safe_state", 1, "", "", S::kReport, kAll,
     "1 in the damping-only safe state after a watchdog or joint-limit trip"},
    {C::kQ, "q", 2, "rad", "motor", S::kReport, kAll, "motor angles from the encoders (multi-turn)"},
    {C::kQDot, "q_dot", 2, "rad/s", "motor", S::kReport, kAll,
     "motor velocities, filtered encoder differences over one impedance period"},
    {C::kTheta, "theta", 2, "rad", "joint", S::kReport, kAll, "joint angles, G q"},
    {C::kThetaDot, "theta_dot", 2, "rad/s", "joint", S::kReport, kAll, "joint velocities, G q_dot"},
    {C::kX, "x", 2, "m", "finger", S::kReport, kAll, "fingertip position, fk(theta)"},
    {C::kXDot, "x_dot", 2, "m/s", "finger", S::kReport, kAll,
     "fingertip velocity, J(theta) theta_dot"},
    {C::kIQ, "i_q", 2, "A", "motor", S::kReport, kAll, "measured quadrature currents"},
    {C::kID, "i_d", 2, "A", "motor", S::kReport, kAll, "measured direct currents"},
    {C::kTauJoint, "tau_joint", 2, "N m", "joint", S::kReport, kAll,
     "joint torques the motor references stand for, after the current limit"},
    {C::kTauMotor, "tau_motor", 2, "N m", "motor", S::kReport, kAll,
     "motor torque references after the current limit"},
    {C::kTemperature, "temperature", 2, "degC", "motor", S::kReport, kAll,
     "winding temperature estimates of the thermal model"},
    {C::kThermalBudget, "thermal_budget", 2, "s", "motor", S::kReport, kAll,
     "seconds each motor may still carry motor.max_current before its current limit derates "
     "(docs/hand.md section 4); inf when that current is sustainable"},
    {C::kForce, "force", 2, "N", "finger", S::kReport, kAll,
     "fingertip force the applied joint torques stand for, J^-T tau_joint (proprioception); "
     "NaN at a singular pose"},
    {C::kForceCommand, "force_command", 2, "N", "finger", S::kReport, kAll,
     "the Cartesian law's force after the force limit; 0 in joint and idle mode"},
    {C::kXDesired, "x_desired", 2, "m", "finger", S::kReport, kAll,
     "Cartesian setpoint in effect (trajectory samples included); NaN unless Cartesian"},
    {C::kThetaDesired, "theta_desired", 2, "rad", "joint", S::kReport, kAll,
     "joint setpoint in effect; NaN unless joint mode"},
    {C::kIqRef, "iq_ref", 2, "A", "motor", S::kReport, kSim,
     "i_q references (not carried by telemetry)"},
    {C::kUQ, "u_q", 2, "V", "motor", S::kReport, kSim, "commanded U_q (not carried by telemetry)"},
    {C::kUD, "u_d", 2, "V", "motor", S::kReport, kSim, "commanded U_d (not carried by telemetry)"},
    {C::kTauJointDesired, "tau_joint_desired", 2, "N m", "joint", S::kReport, kSim,
     "the impedance law's joint torques before limits (not carried by telemetry)"},
    {C::kThetaTrue, "theta_true", 2, "rad", "joint", S::kTruth, kSim, "true joint angles"},
    {C::kThetaDotTrue, "theta_dot_true", 2, "rad/s", "joint", S::kTruth, kSim,
     "true joint velocities"},
    {C::kXTrue, "x_true", 2, "m", "finger", S::kTruth, kSim, "true fingertip position"},
    {C::kContactForce, "contact_force", 2, "N", "finger", S::kTruth, kSim,
     "contact force on the finger: the surface (internal) or every contact of the finger's "
     "links (MuJoCo), on the finger"},
    {C::kIQTrue, "i_q_true", 2, "A", "motor", S::kTruth, kSim, "true quadrature currents"},
    {C::kIDTrue, "i_d_true", 2, "A", "motor", S::kTruth, kSim, "true direct currents"},
    {C::kTemperatureTrue, "temperature_true", 2, "degC", "motor", S::kTruth, kSim,
     "true winding temperatures"},
    {C::kShaftTorque, "shaft_torque", 2, "N m", "motor", S::kTruth, kInternal,
     "torque each motor delivers to the transmission (the internal plant's dynamometer)"},
};
static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "one row per Column");

constexpr bool in_order() {
  for (std::size_t i = 0; i < kColumnCount; ++i)
    if (static_cast<std::size_t>(kColumns[i].id) != i) return false;
  return true;
}
static_assert(in_order(), "kColumns is in Column order");

void put(const Vec2<float>& v, double out[2]) {
  out[0] = static_cast<double>(v[0]);
  out[1] = static_cast<double>(v[1]);
}
void put(const Vec2<double>& v, double out[2]) {
  out[0] = v[0];
  out[1] = v[1];
}
void flag(const FingerReport& r, std::uint8_t bit, double out[2]) {
  out[0] = (r.flags & bit) != 0 ? 1.0 : 0.0;
}

}  // namespace

const ColumnInfo* columns() { return kColumns; }

void column_values(Column c, const FingerReport& r, const PlantTruth* t, double out[2]) {
  switch (c) {
    case C::kSeq: out[0] = static_cast<double>(r.tick); return;
    case C::kMode: out[0] = static_cast<double>(r.mode); return;
    case C::kFaults: out[0] = static_cast<double>(r.faults); return;
    case C::kSpecialCase: return flag(r, kReportSpecialCase, out);
    case C::kForceLimited: return flag(r, kReportForceLimited, out);
    case C::kCurrentLimited: return flag(r, kReportCurrentLimited, out);
    case C::kTriggerArmed: return flag(r, kReportTriggerArmed, out);
    case C::kTriggerFired: return flag(r, kReportTriggerFired, out);
    case C::kTrajectoryRunning: return flag(r, kReportTrajectory, out);
    case C::kSafeState: return flag(r, kReportSafeState, out);
    case C::kQ: return put(r.q, out);
    case C::kQDot: return put(r.q_dot, out);
    case C::kTheta: return put(r.theta, out);
    case C::kThetaDot: return put(r.theta_dot, out);
    case C::kX: return put(r.x, out);
    case C::kXDot: return put(r.x_dot, out);
    case C::kIQ: return put(r.i_q, out);
    case C::kID: return put(r.i_d, out);
    case C::kTauJoint: return put(r.tau_joint, out);
    case C::kTauMotor: return put(r.tau_motor, out);
    case C::kTemperature: return put(r.temperature, out);
    case C::kThermalBudget: return put(r.thermal_budget, out);
    case C::kForce: return put(r.force, out);
    case C::kForceCommand: return put(r.force_command, out);
    case C::kXDesired: return put(r.x_desired, out);
    case C::kThetaDesired: return put(r.theta_desired, out);
    case C::kIqRef: return put(r.iq_ref, out);
    case C::kUQ: return put(r.u_q, out);
    case C::kUD: return put(r.u_d, out);
    case C::kTauJointDesired: return put(r.tau_joint_desired, out);
    default: break;
  }
  if (t == nullptr) {
    out[0] = out[1] = 0.0;
    return;
  }
  switch (c) {
    case C::kThetaTrue: return put(t->theta, out);
    case C::kThetaDotTrue: return put(t->theta_dot, out);
    case C::kXTrue: return put(t->x, out);
    case C::kContactForce: return put(t->contact_force, out);
    case C::kIQTrue: return put(t->i_q, out);
    case C::kIDTrue: return put(t->i_d, out);
    case C::kTemperatureTrue: return put(t->temperature, out);
    case C::kShaftTorque: return put(t->shaft_torque, out);
    default: out[0] = out[1] = 0.0; return;
  }
}

void fault_names(std::uint8_t faults, char* out, std::size_t cap) {
  if (cap == 0) return;
  out[0] = '\0';
  std::size_t used = 0;
  for (const FaultName& f : kFaultNames) {
    if ((faults & f.bit) == 0) continue;
    const char* parts[2] = {used ? ", " : "", f.name};
    for (const char* p : parts)
      for (; *p != '\0' && used + 1 < cap; ++p) out[used++] = *p;
  }
  out[used] = '\0';
}

}  // namespace qdd::record
