#pragma once
//! The binary link between the PC and each finger's MCU (issue 4; layouts in docs/protocol.md).
//!
//! Only setpoints, gains, trajectories and telemetry cross the link: every real-time loop closes
//! on the MCU (the thesis's first architecture went unstable from serial lag). One header, used
//! by the firmware and the host client alike; portable: no heap, no exceptions, float.
//!
//! A frame on the wire is 0x00, COBS(header | payload | crc16), 0x00: a delimiter before and
//! after, so line noise between frames ends at the next frame's leading delimiter and costs
//! only the garbled bytes (the reader skips the empty frame between two delimiters):
//!   header  = type (u8), seq (u16 LE)
//!   crc16   = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over header and payload, LE
//! All multi-byte fields are little-endian; floats are IEEE-754 binary32.

#include <cstddef>
#include <cstdint>

#include "qdd/hand_config.hpp"
#include "qdd/kinematics.hpp"
#include "qdd/report.hpp"
#include "qdd/status.hpp"
#include "qdd/transmission.hpp"

namespace qdd::protocol {

constexpr std::uint16_t kProtocolVersion = 3;      //!< bumped on any incompatible change
constexpr std::size_t kHeaderSize = 3;             //!< type + seq
constexpr std::size_t kCrcSize = 2;                //!< CRC-16
constexpr std::size_t kMaxPayload = 96;            //!< largest payload of any message
constexpr std::size_t kMaxRaw = kHeaderSize + kMaxPayload + kCrcSize;  //!< before COBS
//! Largest frame on the wire: COBS adds one byte per 254 and the leading code byte, plus the
//! two 0x00 delimiters.
constexpr std::size_t kMaxWire = kMaxRaw + kMaxRaw / 254 + 3;

//! Message types. Host -> device below 0x80, device -> host from 0x80.
enum class MsgType : std::uint8_t {
  kHello = 0x01,               //!< handshake request: protocol version, session id
  kPing = 0x02,                //!< keep-alive / latency probe, answered by kPong
  kSetIdle = 0x10,             //!< mode idle (zero current)
  kJointImpedance = 0x11,      //!< mode joint impedance with setpoint and gains
  kCartesianImpedance = 0x12,  //!< mode Cartesian impedance with setpoint, gains, force limit
  kArmTrigger = 0x13,          //!< stiffness trigger: displacement + Cartesian command
  kDisarmTrigger = 0x14,       //!< disarm a waiting trigger
  kClearFaults = 0x15,         //!< clear latched faults (controller and firmware)
  kSetTelemetry = 0x16,        //!< telemetry rate (Hz, 0 = off)
  kMotorCurrents = 0x17,       //!< mode current: both motors' i_q references
  kGetParam = 0x20,            //!< read one parameter register
  kSetParam = 0x21,            //!< write one parameter register (idle mode only)
  kGetStats = 0x22,            //!< achieved loop rates and link counters, answered by kStats
  kTrajAppend = 0x30,          //!< append a segment to the MCU's trajectory ring
  kTrajStart = 0x31,           //!< start the ring with Cartesian gains
  kTrajClear = 0x32,           //!< stop and empty the ring
  kCalibrate = 0x40,           //!< start a calibration run (docs/calibration.md), acked
  kGetCalibration = 0x41,      //!< the calibration's state and findings, answered by kCalibrationResult
  kHelloReply = 0x81,          //!< handshake answer
  kPong = 0x82,                //!< answer to kPing (echoes its payload)
  kAck = 0x83,                 //!< a command was applied (or refused: status != ok)
  kParamValue = 0xA0,          //!< answer to kGetParam / kSetParam
  kStats = 0xA1,               //!< answer to kGetStats
  kCalibrationResult = 0xA2,   //!< answer to kGetCalibration
  kTelemetry = 0xC0,           //!< the streamed state
  kError = 0xE0,               //!< a frame could not be served
};

//! One decoded frame (header fields + payload bytes).
struct Frame {
  MsgType type = MsgType::kPing;       //!< message type
  std::uint16_t seq = 0;               //!< sender's sequence number; replies echo the command's
  std::uint8_t length = 0;             //!< payload bytes used
  std::uint8_t payload[kMaxPayload]{};  //!< payload
};

//! Fills *out with a frame of n payload bytes (payload may be null when n == 0). Returns
//! kBufferTooSmall when n > kMaxPayload: a payload is never truncated.
Status make_frame(MsgType type, std::uint16_t seq, const std::uint8_t* payload, std::size_t n,
                  Frame* out);

//! CRC-16/CCITT-FALSE of n bytes (check value of "123456789" is 0x29B1).
std::uint16_t crc16(const std::uint8_t* data, std::size_t n, std::uint16_t crc = 0xFFFF);

//! Consistent Overhead Byte Stuffing: out holds no 0x00. kBufferTooSmall if cap is short.
Status cobs_encode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap,
                   std::size_t* out_n);
//! Inverse of cobs_encode (input without the delimiter). kBadFrame on a malformed code.
Status cobs_decode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap,
                   std::size_t* out_n);

//! Frame -> wire bytes, both delimiters included; cap >= kMaxWire always suffices.
Status encode_frame(const Frame& frame, std::uint8_t* out, std::size_t cap, std::size_t* out_n);
//! Wire bytes of one frame (delimiters excluded) -> frame. kBadFrame or kCrcMismatch on error.
Status decode_frame(const std::uint8_t* wire, std::size_t n, Frame* frame);

//! Splits a byte stream at 0x00 delimiters and decodes each frame. Bytes of an overlong frame
//! are dropped up to the next delimiter (the frame is counted as bad), so a lost delimiter
//! costs at most two frames and never desynchronises the stream.
class FrameReader {
 public:
  enum class Result : std::uint8_t {
    kNone,   //!< byte consumed, no frame completed
    kFrame,  //!< *frame holds a valid frame
    kError,  //!< a frame ended but was bad; *error says why
  };
  //! Feeds one byte.
  Result push(std::uint8_t byte, Frame* frame, Status* error);
  //! Discards a partial frame.
  void reset() {
    used_ = 0;
    overflow_ = false;
  }

 private:
  std::uint8_t buf_[kMaxWire]{};
  std::size_t used_ = 0;
  bool overflow_ = false;
};

//! Little-endian writer over a caller's buffer; ok() turns false on overflow (nothing written).
class Writer {
 public:
  Writer(std::uint8_t* buf, std::size_t cap) : buf_(buf), cap_(cap) {}
  void u8(std::uint8_t v);                  //!< one byte
  void u16(std::uint16_t v);                //!< two bytes LE
  void u32(std::uint32_t v);                //!< four bytes LE
  void i16(std::int16_t v) { u16(static_cast<std::uint16_t>(v)); }  //!< two bytes LE
  void f32(float v);                        //!< IEEE binary32 LE
  //! A physical value as a scaled int16 (value / scale), saturating; NaN -> -32768.
  void scaled(float v, float scale);
  std::size_t size() const { return used_; }  //!< bytes written
  bool ok() const { return ok_; }             //!< no overflow

 private:
  std::uint8_t* buf_;
  std::size_t cap_;
  std::size_t used_ = 0;
  bool ok_ = true;
};

//! Little-endian reader; ok() turns false when reading past the end (values read as 0).
class Reader {
 public:
  Reader(const std::uint8_t* buf, std::size_t n) : buf_(buf), n_(n) {}
  std::uint8_t u8();                        //!< one byte
  std::uint16_t u16();                      //!< two bytes LE
  std::uint32_t u32();                      //!< four bytes LE
  std::int16_t i16() { return static_cast<std::int16_t>(u16()); }  //!< two bytes LE
  float f32();                              //!< IEEE binary32 LE
  float scaled(float scale);                //!< inverse of Writer::scaled (-32768 -> NaN)
  bool ok() const { return ok_; }           //!< nothing read past the end
  bool done() const { return ok_ && used_ == n_; }  //!< everything read, exactly

 private:
  const std::uint8_t* buf_;
  std::size_t n_;
  std::size_t used_ = 0;
  bool ok_ = true;
};

// ---- Messages. Each has encode(Writer&) and decode(Reader&) -> bool (exact length). ----------

//! kHello (6 B): the host's protocol version and a session id the device echoes.
struct Hello {
  std::uint16_t protocol_version = kProtocolVersion;  //!< host's version
  std::uint32_t session_id = 0;                       //!< chosen by the host per connection
  void encode(Writer& w) const;                       //!< serialise
  bool decode(Reader& r);                             //!< parse; false if malformed
};

//! A fingerprint of a hand description: FNV-1a (32 bit) over every register's float32 value,
//! little-endian, in register order. Equal descriptions give equal hashes on the MCU and the
//! host, so a client whose description matches the device's skips reading every register.
std::uint32_t config_hash(const HandConfig<float>& config);

//! kHelloReply (21 B): who answers.
struct HelloReply {
  std::uint16_t protocol_version = kProtocolVersion;  //!< device's version
  std::uint32_t firmware_version = 0;                 //!< major << 16 | minor << 8 | patch
  std::uint8_t finger_id = 0;                         //!< 0 left, 1 right
  std::uint32_t session_id = 0;                       //!< echoed from Hello
  std::uint16_t register_count = 0;                   //!< parameter registers served
  float impedance_rate = 0;                           //!< Hz; telemetry rates divide it
  std::uint32_t config_hash = 0;                      //!< config_hash() of its description
  void encode(Writer& w) const;                       //!< serialise
  bool decode(Reader& r);                             //!< parse; false if malformed
};

//! kJointImpedance (24 B): theta_d (rad), stiffness (N m/rad), damping (N m s/rad).
struct JointImpedanceMsg {
  float theta_d[2]{}, stiffness[2]{}, damping[2]{};  //!< per joint
  void encode(Writer& w) const;                      //!< serialise
  bool decode(Reader& r);                            //!< parse; false if malformed
};

//! kCartesianImpedance (32 B): x_d (m), stiffness (N/m), damping (N s/m), force limit (N; inf
//! = none).
struct CartesianImpedanceMsg {
  float x_d[2]{}, stiffness[2]{}, damping[2]{}, force_limit[2]{};  //!< per axis
  void encode(Writer& w) const;                                     //!< serialise
  bool decode(Reader& r);                                           //!< parse; false if malformed
};

//! kMotorCurrents (8 B): i_q references (A) of motors 0 and 1, each within motor.max_current.
struct MotorCurrentsMsg {
  float i_q[2]{};                //!< per motor
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kArmTrigger (36 B): displacement (m) then the Cartesian command to switch to.
struct ArmTriggerMsg {
  float displacement = 0;      //!< threshold (m), > 0
  CartesianImpedanceMsg then;  //!< applied when the fingertip moved farther than that
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kSetTelemetry (4 B): rate (Hz); the device rounds to a divisor of its impedance rate.
struct SetTelemetryMsg {
  float rate_hz = 0;             //!< 0 stops the stream
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kGetParam (2 B), kSetParam (6 B), kParamValue (6 B). Register id = index into
//! config_fields<T>() of hand_config.hpp, so names, units and rules are shared.
struct ParamMsg {
  std::uint16_t reg = 0;  //!< register id
  float value = 0;        //!< SI value (unused by kGetParam)
  void encode(Writer& w, bool with_value) const;  //!< serialise
  bool decode(Reader& r, bool with_value);        //!< parse; false if malformed
};

//! Trajectory segment kinds (see trajectory.hpp).
enum class SegmentKind : std::uint8_t { kHold = 0, kLine = 1, kCircle = 2 };

//! kTrajAppend (25 B): one segment of the fingertip path (finger frame).
struct TrajSegmentMsg {
  std::uint8_t kind = 0;    //!< SegmentKind
  float duration = 0;       //!< s, > 0
  float point[2]{};         //!< hold: the point; line: end point; circle: centre (m)
  float radius = 0;         //!< circle radius (m)
  float angle0 = 0;         //!< circle start angle (rad)
  float angle1 = 0;         //!< circle end angle (rad); > angle0 is counter-clockwise
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kTrajStart (25 B): Cartesian gains for the run and whether to loop the ring.
struct TrajStartMsg {
  float stiffness[2]{}, damping[2]{}, force_limit[2]{};  //!< as in CartesianImpedanceMsg
  std::uint8_t loop = 0;                                 //!< 1: restart when done
  void encode(Writer& w) const;                          //!< serialise
  bool decode(Reader& r);                                //!< parse; false if malformed
};

//! kAck (3 B) and kError (3 B): which message (by the frame's seq) and the status code.
struct AckMsg {
  std::uint8_t command = 0;  //!< MsgType of the command answered
  std::uint8_t status = 0;   //!< Status (0 = ok)
  std::uint8_t detail = 0;   //!< error detail (e.g. offending register low byte), else 0
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kStats (40 B): the loop rates the MCU achieved, measured on its own clock over the last
//! second (0 until a second has passed), and its link and safety counters (wrapping u32).
struct StatsMsg {
  float foc_rate = 0;              //!< FOC ticks per second achieved (Hz)
  float impedance_rate = 0;        //!< impedance ticks per second achieved (Hz)
  std::uint32_t rx_ok = 0;         //!< frames with good framing and CRC
  std::uint32_t rx_bad = 0;        //!< frames rejected: CRC, framing, payload length or type
  std::uint32_t rx_rejected = 0;   //!< well-formed commands refused
  std::uint32_t rx_duplicate = 0;  //!< repeats of an applied seq, answered but not applied
  std::uint32_t commands_applied = 0;  //!< commands that changed the application's state
  std::uint32_t tx_dropped = 0;    //!< outgoing frames dropped because the link was full
  std::uint32_t telemetry_sent = 0;    //!< telemetry frames queued
  std::uint32_t watchdog_trips = 0;    //!< times the watchdog fired
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

constexpr float kCurrentScale = 1e-3f;      //!< A per count (i_q, i_d)
constexpr float kTorqueScale = 1e-4f;       //!< N m per count (tau_joint, tau_motor)
constexpr float kTemperatureScale = 1e-2f;  //!< deg C per count

constexpr float kForceScale = 2e-3f;        //!< N per count (force_command; +-65 N)

//! kTelemetry (62 B): the finger's report (qdd/report.hpp), packed to fit 1 kHz in 921600 baud
//! beside the replies. Motor angles and velocities and the setpoint travel as float32;
//! currents, torques, temperatures and the commanded force as scaled int16 (1 mA, 0.1 mN m,
//! 0.01 deg C, 2 mN; saturating). What is an exact map of these is not sent and the client
//! rebuilds it with the same core functions (report_from_telemetry): theta = G q,
//! theta_dot = G q_dot, x = fk(theta), x_dot = J theta_dot, force = J^-T tau_joint.
struct Telemetry {
  std::uint32_t time_us = 0;     //!< device clock at the tick (us)
  std::uint16_t ack_seq = 0;     //!< seq of the last command applied
  std::uint8_t mode = 0;         //!< ControlMode
  std::uint8_t flags = 0;        //!< ReportFlagBits
  std::uint8_t faults = 0;       //!< FaultBits | FirmwareFaultBits
  std::uint8_t trajectory_free = 0;  //!< free slots of the trajectory ring (streaming)
  float q[2]{};                  //!< motor angles (rad, multi-turn)
  float q_dot[2]{};              //!< motor velocities (rad/s)
  float desired[2]{};            //!< theta_d (rad) in joint mode, x_d (m) in Cartesian, else NaN
  float i_q[2]{};                //!< measured i_q (A)
  float i_d[2]{};                //!< measured i_d (A)
  float tau_joint[2]{};          //!< applied joint torques (N m)
  float tau_motor[2]{};          //!< motor torque references (N m)
  float temperature[2]{};        //!< winding temperature estimates (deg C)
  float force_command[2]{};      //!< Cartesian law's force after the limit (N)
  std::uint16_t rx_ok = 0;       //!< valid frames received (wraps)
  std::uint16_t rx_bad = 0;      //!< frames rejected for framing/CRC/length (wraps)
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kCalibrate (1 B): which steps to run (bits: 1 sense offsets, 2 alignment, 4 homing,
//! 8 cogging).
struct CalibrateMsg {
  std::uint8_t steps = 15;
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! One motor's calibration (docs/calibration.md): what a run found, what the firmware's record
//! stores (firmware/app/calibration.hpp) and what kCalibrationResult carries; 40 B either way.
struct MotorCalibration {
  float direction = 1.0f;         //!< +1/-1: encoder counts vs the phase order
  float electrical_offset = 0.0f; //!< rad: theta_e = p angle(directed count) - offset
  float pole_pairs = 0.0f;        //!< measured by the alignment sweep
  float spread = 0.0f;            //!< the sweep's largest sample deviation (electrical rad)
  float current_offset_a = 0.0f;  //!< sense offset of phase a (A), subtracted
  float current_offset_b = 0.0f;  //!< sense offset of phase b (A), subtracted
  float current = 0.0f;           //!< mean |i| during the sweep (A)
  std::uint32_t zero_count = 0;   //!< directed encoder count at motor angle 0 (joint zero)
  //! Cogging as the i_q (A) that cancels it: cog_sin sin(P a) + cog_cos cos(P a), a the
  //! directed encoder angle, P = motor.cogging_periods (the feedforward's two coefficients).
  float cog_sin = 0.0f;
  float cog_cos = 0.0f;  //!< see cog_sin
  void encode(Writer& w) const;  //!< serialise (40 B)
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! kCalibrationResult (94 B): state (0 none, 1 running, 2 done, 3 failed, 4 loaded at boot),
//! phase, error code with the motor it concerns (-1: the finger) and the value seen against
//! the reference expected, whether the record was stored, the steps the record holds, and
//! each motor's findings (firmware/app/calibration.hpp).
struct CalibrationResultMsg {
  std::uint8_t state = 0, phase = 0, error = 0;
  std::int8_t motor = -1;
  std::uint8_t stored = 0, steps = 0;
  float value = 0, reference = 0;
  MotorCalibration motors[2]{};
  void encode(Writer& w) const;  //!< serialise
  bool decode(Reader& r);        //!< parse; false if malformed
};

//! Packs a report (the device side).
void telemetry_from_report(const FingerReport& report, std::uint16_t ack_seq, Telemetry* t);
//! Rebuilds the report a telemetry frame stands for (the host side), with the finger's own
//! transmission and kinematics. Not carried, left NaN: iq_ref, u_q, u_d, tau_joint_desired;
void report_from_telemetry(const Telemetry& t, const Transmission<float>& transmission,
                           const Finger2R<float>& finger, FingerReport* report);

//! Payload sizes (bytes), checked against the encoders by the tests.
constexpr std::size_t kHelloSize = 6, kHelloReplySize = 21, kJointSize = 24, kCartesianSize = 32,
                      kArmTriggerSize = 36, kSetTelemetrySize = 4, kGetParamSize = 2,
                      kParamSize = 6, kSegmentSize = 25, kTrajStartSize = 25, kAckSize = 3,
                      kTelemetrySize = 62, kStatsSize = 40, kCalibrateSize = 1,
                      kCalibrationResultSize = 94, kMotorCurrentsSize = 8;

//! Builds a frame from a message: frame->length set, ok false if the payload overflowed.
template <class Msg>
bool pack(MsgType type, std::uint16_t seq, const Msg& msg, Frame* frame) {
  frame->type = type;
  frame->seq = seq;
  Writer w(frame->payload, kMaxPayload);
  msg.encode(w);
  frame->length = static_cast<std::uint8_t>(w.size());
  return w.ok();
}

//! Parses a frame's payload into a message; false unless the length matches exactly.
template <class Msg>
bool unpack(const Frame& frame, Msg* msg) {
  Reader r(frame.payload, frame.length);
  return msg->decode(r) && r.done();
}

}  // namespace qdd::protocol
