#pragma once
//! The finger's interface table: every message of the link, its fields and its request rules,
//! and every telemetry column, defined once here (docs/interface.md says why an X-macro table).
//!
//! Everything else comes from these tables: the message structs and their codecs
//! (qdd/protocol.hpp expands the field lists), the payload sizes, the firmware app's dispatch
//! checks (length, session) and its request bookkeeping (which messages move ack_seq, which
//! are read-only and served again on a re-send), the host client's request rules (which
//! commands end a trajectory, which are answered by a plain Ack so telemetry's ack_seq proves
//! them applied), telemetry packing and unpacking by the columns a client subscribed to, the
//! serial backend's column set, the Python bindings of these tables (qddhand.core.MESSAGES,
//! TELEMETRY_COLUMNS) and the generated tables of docs/protocol.md.
//!
//! Adding a command: one row in QDD_MESSAGES, its field list QDD_FIELDS_<Name>, the app's
//! handler (firmware/app/finger_app.cpp) and a Python method. Adding a telemetry column: one
//! row in QDD_TELEMETRY_COLUMNS (plus the physics that fills the report field it reads).
//!
//! A field row: F(type, name, count, default, unit, bound, meaning). count 1 is a scalar,
//! 2 a pair (per joint, motor or axis); type is a wire type (u8, u16, u32, i8, f32) or another
//! message's struct. bound names the rule the firmware enforces (docs/protocol.md lists them;
//! tests/cpp/firmware/test_interface.cpp sends a value breaking each rule and expects a refusal).

#include <cstdint>

namespace qdd::protocol {

// ---- Field lists (one per payload struct) ---------------------------------------------------
// NOLINTBEGIN: the tables are macros by design (one definition every compiler can read).

#define QDD_FIELDS_EmptyMsg(F)

#define QDD_FIELDS_Hello(F)                                                                        \
  F(std::uint16_t, protocol_version, 1, kProtocolVersion, "", kAny, "host's protocol version")     \
  F(std::uint32_t, session_id, 1, 0, "", kAny, "chosen by the host per connection, echoed")

#define QDD_FIELDS_HelloReply(F)                                                                   \
  F(std::uint16_t, protocol_version, 1, kProtocolVersion, "", kAny, "device's protocol version")   \
  F(std::uint32_t, firmware_version, 1, 0, "", kAny, "major << 16 | minor << 8 | patch")           \
  F(std::uint8_t, finger_id, 1, 0, "", kAny, "0 left, 1 right")                                    \
  F(std::uint32_t, session_id, 1, 0, "", kAny, "echoed from Hello")                                \
  F(std::uint16_t, register_count, 1, 0, "", kAny, "parameter registers served")                   \
  F(float, impedance_rate, 1, 0, "Hz", kAny, "impedance loop rate; telemetry rates divide it")     \
  F(std::uint32_t, config_hash, 1, 0, "", kAny, "config_hash() of the device's description")

#define QDD_FIELDS_JointImpedanceMsg(F)                                                            \
  F(float, theta_d, 2, 0, "rad", kFinite, "joint setpoint, within the joint limits")               \
  F(float, stiffness, 2, 0, "N m/rad", kNonNegative, "joint stiffness")                            \
  F(float, damping, 2, 0, "N m s/rad", kNonNegative, "joint damping")

#define QDD_FIELDS_CartesianImpedanceMsg(F)                                                        \
  F(float, x_d, 2, 0, "m", kFinite, "fingertip setpoint (finger frame), within reach")             \
  F(float, stiffness, 2, 0, "N/m", kNonNegative, "Cartesian stiffness per axis")                   \
  F(float, damping, 2, 0, "N s/m", kNonNegative, "Cartesian damping per axis")                     \
  F(float, force_limit, 2, 0, "N", kNonNegative, "force limit per axis (inf: none)")

#define QDD_FIELDS_MotorCurrentsMsg(F)                                                             \
  F(float, i_q, 2, 0, "A", kMaxCurrent, "i_q references, each within motor.max_current")

#define QDD_FIELDS_ArmTriggerMsg(F)                                                                \
  F(float, displacement, 1, 0, "m", kPositive, "fingertip travel that fires the trigger")          \
  F(CartesianImpedanceMsg, then, 1, , "", kAny, "the Cartesian command it switches to")

#define QDD_FIELDS_SetTelemetryMsg(F)                                                              \
  F(float, rate_hz, 1, 0, "Hz", kNonNegative, "rate; rounded to a divisor of the impedance "       \
                                               "rate, 0 stops the stream")                         \
  F(std::uint32_t, columns, 1, kDefaultTelemetryColumns, "", kColumns,                             \
    "telemetry columns (bit i: column i of the telemetry table)")                                  \
  F(std::uint8_t, layout, 1, 0, "", kAny, "the client's tag for this column set, echoed by "       \
                                          "every frame that has it")

#define QDD_FIELDS_GetParamMsg(F)                                                                  \
  F(std::uint16_t, reg, 1, 0, "", kRegister, "register id: index of the parameter table")

#define QDD_FIELDS_ParamMsg(F)                                                                     \
  F(std::uint16_t, reg, 1, 0, "", kRegister, "register id: index of the parameter table")          \
  F(float, value, 1, 0, "SI", kFieldRule, "value, checked by the parameter's rule")

#define QDD_FIELDS_TrajSegmentMsg(F)                                                               \
  F(std::uint8_t, kind, 1, 0, "", kSegmentKind, "0 hold, 1 line, 2 circle")                        \
  F(float, duration, 1, 0, "s", kPositive, "segment duration")                                     \
  F(float, point, 2, 0, "m", kFinite, "hold: the point; line: end point; circle: centre")          \
  F(float, radius, 1, 0, "m", kAny, "circle radius, > 0 for a circle (unused otherwise)")          \
  F(float, angle0, 1, 0, "rad", kFinite, "circle start angle")                                     \
  F(float, angle1, 1, 0, "rad", kFinite, "circle end angle; > angle0 is counter-clockwise")

#define QDD_FIELDS_TrajStartMsg(F)                                                                 \
  F(float, stiffness, 2, 0, "N/m", kNonNegative, "Cartesian stiffness for the run")                \
  F(float, damping, 2, 0, "N s/m", kNonNegative, "Cartesian damping for the run")                  \
  F(float, force_limit, 2, 0, "N", kNonNegative, "force limit per axis (inf: none)")               \
  F(std::uint8_t, loop, 1, 0, "", kSwitch, "1: restart the ring when done")

#define QDD_FIELDS_AckMsg(F)                                                                       \
  F(std::uint8_t, command, 1, 0, "", kAny, "message type of the command answered")                 \
  F(std::uint8_t, status, 1, 0, "", kAny, "Status (0 ok)")                                         \
  F(std::uint8_t, detail, 1, 0, "", kAny,                                                          \
    "detail: the register's low byte of a refused parameter, the device's protocol "               \
    "version of a version mismatch, else 0")

#define QDD_FIELDS_StatsMsg(F)                                                                     \
  F(float, foc_rate, 1, 0, "Hz", kAny, "FOC ticks per second achieved")                            \
  F(float, impedance_rate, 1, 0, "Hz", kAny, "impedance ticks per second achieved")                \
  F(std::uint32_t, rx_ok, 1, 0, "", kAny, "frames with good framing and CRC")                      \
  F(std::uint32_t, rx_bad, 1, 0, "", kAny, "frames rejected: CRC, framing, length, type")          \
  F(std::uint32_t, rx_rejected, 1, 0, "", kAny, "well-formed commands refused")                    \
  F(std::uint32_t, rx_duplicate, 1, 0, "", kAny, "repeats of an applied seq, not applied")         \
  F(std::uint32_t, commands_applied, 1, 0, "", kAny, "commands that changed the state")            \
  F(std::uint32_t, tx_dropped, 1, 0, "", kAny, "outgoing frames dropped (link full)")              \
  F(std::uint32_t, telemetry_sent, 1, 0, "", kAny, "telemetry frames queued")                      \
  F(std::uint32_t, watchdog_trips, 1, 0, "", kAny, "times the watchdog fired")

#define QDD_FIELDS_CalibrateMsg(F)                                                                 \
  F(std::uint8_t, steps, 1, 15, "", kSteps,                                                       \
    "bits: 1 sense offsets, 2 alignment, 4 homing, 8 cogging")

#define QDD_FIELDS_MotorCalibration(F)                                                             \
  F(float, direction, 1, 1.0f, "", kAny, "+1/-1: encoder counts vs the phase order")               \
  F(float, electrical_offset, 1, 0, "rad", kAny, "theta_e = p angle(directed count) - offset")     \
  F(float, pole_pairs, 1, 0, "", kAny, "measured by the alignment sweep")                          \
  F(float, spread, 1, 0, "rad", kAny, "the sweep's largest sample deviation (electrical)")         \
  F(float, current_offset_a, 1, 0, "A", kAny, "sense offset of phase a, subtracted")               \
  F(float, current_offset_b, 1, 0, "A", kAny, "sense offset of phase b, subtracted")               \
  F(float, current, 1, 0, "A", kAny, "mean |i| during the sweep")                                  \
  F(std::uint32_t, zero_count, 1, 0, "", kAny, "directed encoder count at motor angle 0")          \
  F(float, cog_sin, 1, 0, "A", kAny, "cogging i_q: cog_sin sin(P a) + cog_cos cos(P a)")           \
  F(float, cog_cos, 1, 0, "A", kAny, "see cog_sin")

#define QDD_FIELDS_CalibrationResultMsg(F)                                                         \
  F(std::uint8_t, state, 1, 0, "", kAny, "0 none, 1 running, 2 done, 3 failed, 4 loaded")          \
  F(std::uint8_t, phase, 1, 0, "", kAny, "the run's phase")                                        \
  F(std::uint8_t, error, 1, 0, "", kAny, "CalibrationError")                                       \
  F(std::int8_t, motor, 1, -1, "", kAny, "the motor an error concerns (-1: the finger)")           \
  F(std::uint8_t, stored, 1, 0, "", kAny, "1: the record was stored")                              \
  F(std::uint8_t, steps, 1, 0, "", kAny, "steps the record holds")                                 \
  F(std::uint8_t, applied_steps, 1, 0, "", kAny, "steps of the record in use (0: none)")           \
  F(float, value, 1, 0, "", kAny, "the value seen")                                                \
  F(float, reference, 1, 0, "", kAny, "the reference expected")                                    \
  F(MotorCalibration, motors, 2, , "", kAny, "each motor's findings")

// ---- Messages --------------------------------------------------------------------------------
// X(Name, id, payload, answer, rules, meaning). payload names the struct (its fields:
// QDD_FIELDS_<payload>; Telemetry's columns: QDD_TELEMETRY_COLUMNS); answer is the message type
// the device answers with (None: no answer); rules are MessageRule bits. Host -> device below
// 0x80, device -> host from 0x80.
#define QDD_MESSAGES(X)                                                                            \
  X(Hello, 0x01, Hello, HelloReply, 0, "handshake: protocol version, session id")                  \
  X(Ping, 0x02, EmptyMsg, Pong, kVariable | kReadOnly,                                             \
    "keep-alive and latency probe (up to 16 bytes, echoed by Pong)")                               \
  X(SetIdle, 0x10, EmptyMsg, Ack, kNeedsSession | kEndsTrajectory, "mode idle (zero current)")     \
  X(JointImpedance, 0x11, JointImpedanceMsg, Ack, kNeedsSession | kEndsTrajectory,                 \
    "mode joint impedance with setpoint and gains")                                                \
  X(CartesianImpedance, 0x12, CartesianImpedanceMsg, Ack, kNeedsSession | kEndsTrajectory,         \
    "mode Cartesian impedance with setpoint, gains, force limit")                                  \
  X(ArmTrigger, 0x13, ArmTriggerMsg, Ack, kNeedsSession,                                           \
    "stiffness trigger: displacement, then a Cartesian command")                                   \
  X(DisarmTrigger, 0x14, EmptyMsg, Ack, kNeedsSession, "disarm a waiting trigger")                 \
  X(ClearFaults, 0x15, EmptyMsg, Ack, kNeedsSession, "clear latched faults")                       \
  X(SetTelemetry, 0x16, SetTelemetryMsg, Ack, kNeedsSession, "telemetry rate and columns")         \
  X(MotorCurrents, 0x17, MotorCurrentsMsg, Ack, kNeedsSession | kEndsTrajectory,                   \
    "mode current: both motors' i_q references")                                                   \
  X(GetParam, 0x20, GetParamMsg, ParamValue, kNeedsSession | kReadOnly, "read one register")       \
  X(SetParam, 0x21, ParamMsg, ParamValue, kNeedsSession,                                           \
    "write one register (idle only); answered with the value held")                                \
  X(GetStats, 0x22, EmptyMsg, Stats, kNeedsSession | kReadOnly,                                    \
    "achieved loop rates and link counters")                                                       \
  X(TrajAppend, 0x30, TrajSegmentMsg, Ack, kNeedsSession, "append a segment to the ring")          \
  X(TrajStart, 0x31, TrajStartMsg, Ack, kNeedsSession, "start the ring with Cartesian gains")      \
  X(TrajClear, 0x32, EmptyMsg, Ack, kNeedsSession | kEndsTrajectory, "stop and empty the ring")    \
  X(Calibrate, 0x40, CalibrateMsg, Ack, kNeedsSession, "start a calibration run")                  \
  X(GetCalibration, 0x41, EmptyMsg, CalibrationResult, kNeedsSession | kReadOnly,                  \
    "the calibration's state and findings")                                                        \
  X(HelloReply, 0x81, HelloReply, None, kFromDevice, "handshake answer")                           \
  X(Pong, 0x82, EmptyMsg, None, kFromDevice | kVariable, "answer to Ping (its payload echoed)")    \
  X(Ack, 0x83, AckMsg, None, kFromDevice, "a command applied (status 0) or refused")               \
  X(ParamValue, 0xA0, ParamMsg, None, kFromDevice, "answer to GetParam and SetParam")              \
  X(Stats, 0xA1, StatsMsg, None, kFromDevice, "answer to GetStats")                                \
  X(CalibrationResult, 0xA2, CalibrationResultMsg, None, kFromDevice,                              \
    "answer to GetCalibration")                                                                    \
  X(Telemetry, 0xC0, Telemetry, None, kFromDevice | kVariable,                                     \
    "the streamed state: a header and the subscribed columns")                                     \
  X(Error, 0xE0, AckMsg, None, kFromDevice, "a frame that could not be served, and why")

// ---- Telemetry columns -------------------------------------------------------------------------
// X(Id, name, carries, wire, scale, unit, frame, default, meaning). Bit i of a subscription is
// row i; each column is a pair (per motor or joint or axis). wire: kF32 (binary32) or kI16
// (value / scale as a saturating int16, NaN -> -32768) or kU16 (a counter). carries: `report`,
// the FingerReport field of that name, or `own`: `desired` (theta_desired in joint mode,
// x_desired in Cartesian mode) and `link` (the device's rx_ok and rx_bad counters, wrapped to
// 16 bits). default 1: in the set connect() asks for, which fits 1 kHz at 921600 baud beside
// the replies.
#define QDD_TELEMETRY_COLUMNS(X)                                                                   \
  X(kQ, q, report, kF32, 1.0f, "rad", "motor", 1, "motor angles (multi-turn)")                     \
  X(kQDot, q_dot, report, kF32, 1.0f, "rad/s", "motor", 1, "motor velocities")                     \
  X(kDesired, desired, own, kF32, 1.0f, "rad | m", "joint | finger", 1,                            \
    "theta_desired in joint mode, x_desired in Cartesian mode, else NaN")                          \
  X(kIQ, i_q, report, kI16, 1e-3f, "A", "motor", 1, "measured i_q")                                \
  X(kID, i_d, report, kI16, 1e-3f, "A", "motor", 1, "measured i_d")                                \
  X(kTauJoint, tau_joint, report, kI16, 1e-4f, "N m", "joint", 1, "applied joint torques")         \
  X(kTauMotor, tau_motor, report, kI16, 1e-4f, "N m", "motor", 1, "motor torque references")       \
  X(kTemperature, temperature, report, kI16, 1e-2f, "degC", "motor", 1,                            \
    "winding temperature estimates")                                                               \
  X(kForceCommand, force_command, report, kI16, 2e-3f, "N", "finger", 1,                           \
    "Cartesian law's force after the limit")                                                       \
  X(kLink, link, own, kU16, 1.0f, "", "", 1,                                                       \
    "the device's rx_ok and rx_bad counters (wrap at 2^16)")                                       \
  X(kIqRef, iq_ref, report, kI16, 1e-3f, "A", "motor", 0, "i_q references")                        \
  X(kUQ, u_q, report, kI16, 1e-3f, "V", "motor", 0, "commanded U_q")                               \
  X(kUD, u_d, report, kI16, 1e-3f, "V", "motor", 0, "commanded U_d")                               \
  X(kTauJointDesired, tau_joint_desired, report, kI16, 1e-4f, "N m", "joint", 0,                   \
    "impedance law's joint torques before limits")

// NOLINTEND

//! How a message's payload length is checked and how the app and the client treat it.
enum MessageRule : std::uint8_t {
  kNeedsSession = 1u << 0,    //!< refused (wrong_mode) before a Hello was served
  kReadOnly = 1u << 1,        //!< changes nothing: never moves ack_seq, served again on a re-send
  kEndsTrajectory = 1u << 2,  //!< a running trajectory is over once it is applied
  kVariable = 1u << 3,        //!< payload of variable length (the handler checks it)
  kFromDevice = 1u << 4,      //!< device -> host
};

//! Wire types of telemetry columns.
enum class Wire : std::uint8_t { kF32, kI16, kU16 };
//! Bytes a telemetry column pair takes on the wire.
constexpr std::uint8_t wire_pair_bytes(Wire w) { return w == Wire::kF32 ? 8 : 4; }

//! Rules a command field's value must meet (the app enforces them; tests check each).
enum class Bound : std::uint8_t {
  kAny,          //!< anything the type holds
  kFinite,       //!< finite
  kNonNegative,  //!< >= 0 (not NaN; inf only where the meaning says so)
  kPositive,     //!< > 0 (inf allowed where the meaning says so)
  kMaxCurrent,   //!< finite, |v| <= motor.max_current
  kSwitch,       //!< 0 or 1
  kSegmentKind,  //!< a SegmentKind
  kSteps,        //!< calibration step bits, 1..15
  kRegister,     //!< a register id of the parameter table
  kFieldRule,    //!< the parameter's own rule (docs/protocol.md's register table)
  kColumns,      //!< bits of telemetry columns that exist
};

//! A bound's short name, e.g. "non_negative" (docs and test messages); never null.
constexpr const char* bound_name(Bound b) {
  switch (b) {
    case Bound::kAny: return "any";
    case Bound::kFinite: return "finite";
    case Bound::kNonNegative: return "non_negative";
    case Bound::kPositive: return "positive";
    case Bound::kMaxCurrent: return "max_current";
    case Bound::kSwitch: return "switch";
    case Bound::kSegmentKind: return "segment_kind";
    case Bound::kSteps: return "steps";
    case Bound::kRegister: return "register";
    case Bound::kFieldRule: return "field_rule";
    case Bound::kColumns: return "columns";
  }
  return "?";
}

//! Telemetry columns, in table order (bit i of a subscription).
enum class TelemetryColumn : std::uint8_t {
#define QDD_TEL_ENUM(id, name, carries, wire, scale, unit, frame, dflt, meaning) id,
  QDD_TELEMETRY_COLUMNS(QDD_TEL_ENUM)
#undef QDD_TEL_ENUM
  kCount
};
constexpr std::size_t kTelemetryColumnCount = static_cast<std::size_t>(TelemetryColumn::kCount);
static_assert(kTelemetryColumnCount <= 32, "a subscription is a 32-bit mask");

//! One telemetry column as the table defines it.
struct TelemetryColumnInfo {
  const char* name;     //!< the report field it carries (or desired / link)
  Wire wire;            //!< wire type
  float scale;          //!< SI units per count (kI16)
  const char* unit;     //!< SI unit
  const char* frame;    //!< motor, joint, finger
  bool in_default;      //!< in the set connect() asks for
  const char* meaning;  //!< one sentence
};

//! The telemetry table, kTelemetryColumnCount rows.
constexpr TelemetryColumnInfo kTelemetryColumns[] = {
#define QDD_TEL_INFO(id, name, carries, wire, scale, unit, frame, dflt, meaning)                   \
  {#name, Wire::wire, scale, unit, frame, dflt != 0, meaning},
    QDD_TELEMETRY_COLUMNS(QDD_TEL_INFO)
#undef QDD_TEL_INFO
};

//! Bit of one telemetry column.
constexpr std::uint32_t column_bit(TelemetryColumn c) {
  return 1u << static_cast<std::uint32_t>(c);
}
//! Every column that exists.
constexpr std::uint32_t kAllTelemetryColumns =
    kTelemetryColumnCount == 32 ? 0xFFFFFFFFu : (1u << kTelemetryColumnCount) - 1u;
//! The columns connect() asks for unless told otherwise.
constexpr std::uint32_t default_columns() {
  std::uint32_t m = 0;
  for (std::size_t i = 0; i < kTelemetryColumnCount; ++i)
    if (kTelemetryColumns[i].in_default) m |= 1u << i;
  return m;
}
constexpr std::uint32_t kDefaultTelemetryColumns = default_columns();

//! Fixed part of a telemetry frame's payload: time_us u32, ack_seq u16, mode, flags, faults,
//! trajectory_free and layout u8.
constexpr std::size_t kTelemetryHeaderSize = 11;
//! Payload bytes of a telemetry frame with these columns.
constexpr std::size_t telemetry_payload_size(std::uint32_t columns) {
  std::size_t n = kTelemetryHeaderSize;
  for (std::size_t i = 0; i < kTelemetryColumnCount; ++i)
    if ((columns >> i) & 1u) n += wire_pair_bytes(kTelemetryColumns[i].wire);
  return n;
}

}  // namespace qdd::protocol
