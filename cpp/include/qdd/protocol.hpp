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
#include "qdd/interface.hpp"
#include "qdd/kinematics.hpp"
#include "qdd/report.hpp"
#include "qdd/status.hpp"
#include "qdd/transmission.hpp"

namespace qdd::protocol {

//! Bumped on any incompatible change. 4: telemetry columns chosen by the client (SetTelemetry
//! carries a column mask and a layout tag each frame echoes); GetParam has its own 2-byte
//! payload; a version mismatch names the device's version in the Error's detail. 5:
//! CalibrationResult says which record is in use (applied_steps).
constexpr std::uint16_t kProtocolVersion = 5;
constexpr std::size_t kHeaderSize = 3;             //!< type + seq
constexpr std::size_t kCrcSize = 2;                //!< CRC-16
constexpr std::size_t kMaxPayload = 96;            //!< largest payload of any message
constexpr std::size_t kMaxRaw = kHeaderSize + kMaxPayload + kCrcSize;  //!< before COBS
//! Largest frame on the wire: COBS adds one byte per 254 and the leading code byte, plus the
//! two 0x00 delimiters.
constexpr std::size_t kMaxWire = kMaxRaw + kMaxRaw / 254 + 3;

//! Message types (the interface table's QDD_MESSAGES). Host -> device below 0x80, device ->
//! host from 0x80. kNone is no message: the answer of messages nobody answers.
enum class MsgType : std::uint8_t {
  kNone = 0x00,
#define QDD_MSG_ENUM(name, id, payload, answer, rules, meaning) k##name = id,
  QDD_MESSAGES(QDD_MSG_ENUM)
#undef QDD_MSG_ENUM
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

// ---- Messages, generated from the interface table (qdd/interface.hpp) -------------------------
// Each payload struct has its fields as members (a pair is a float[2]), visit(), encode(Writer&),
// decode(Reader&) -> bool (everything read; unpack() also wants the exact length), kSize (its
// payload bytes) and kName.

namespace detail {
template <class T, int N>
struct Storage {
  using Type = T[N];
};
template <class T>
struct Storage<T, 1> {
  using Type = T;
};
template <class T, int N>
using Field = typename Storage<T, N>::Type;

// Wire sizes: primitives by their width, structs by their kSize, arrays by their count.
template <class T>
constexpr std::size_t wire_size() {
  return T::kSize;
}
template <>
constexpr std::size_t wire_size<std::uint8_t>() { return 1; }
template <>
constexpr std::size_t wire_size<std::int8_t>() { return 1; }
template <>
constexpr std::size_t wire_size<std::uint16_t>() { return 2; }
template <>
constexpr std::size_t wire_size<std::uint32_t>() { return 4; }
template <>
constexpr std::size_t wire_size<float>() { return 4; }

// Wire type names, for the interface's documentation.
template <class T>
constexpr const char* wire_name() {
  return T::kName;
}
template <>
constexpr const char* wire_name<std::uint8_t>() { return "u8"; }
template <>
constexpr const char* wire_name<std::int8_t>() { return "i8"; }
template <>
constexpr const char* wire_name<std::uint16_t>() { return "u16"; }
template <>
constexpr const char* wire_name<std::uint32_t>() { return "u32"; }
template <>
constexpr const char* wire_name<float>() { return "f32"; }

// One field to the wire and back: primitives, nested messages and arrays of either.
inline void put(Writer& w, std::uint8_t v) { w.u8(v); }
inline void put(Writer& w, std::int8_t v) { w.u8(static_cast<std::uint8_t>(v)); }
inline void put(Writer& w, std::uint16_t v) { w.u16(v); }
inline void put(Writer& w, std::uint32_t v) { w.u32(v); }
inline void put(Writer& w, float v) { w.f32(v); }
template <class M>
void put(Writer& w, const M& m) {
  m.encode(w);
}
template <class T, std::size_t N>
void put(Writer& w, const T (&a)[N]) {
  for (const T& v : a) put(w, v);
}
inline void get(Reader& r, std::uint8_t& v) { v = r.u8(); }
inline void get(Reader& r, std::int8_t& v) { v = static_cast<std::int8_t>(r.u8()); }
inline void get(Reader& r, std::uint16_t& v) { v = r.u16(); }
inline void get(Reader& r, std::uint32_t& v) { v = r.u32(); }
inline void get(Reader& r, float& v) { v = r.f32(); }
template <class M>
void get(Reader& r, M& m) {
  m.decode(r);
}
template <class T, std::size_t N>
void get(Reader& r, T (&a)[N]) {
  for (T& v : a) get(r, v);
}

struct Put {
  Writer& w;
  template <class T>
  void operator()(const T& v) const { put(w, v); }
};
struct Get {
  Reader& r;
  template <class T>
  void operator()(T& v) const { get(r, v); }
};
}  // namespace detail

struct FieldInfo;
namespace detail {
// A nested struct's fields (null for a primitive), for the interface's documentation. All of
// it is constant data, so a firmware that never reads it links none of it.
template <class T>
constexpr const FieldInfo* nested_fields() {
  return T::kFields;
}
template <class T>
constexpr std::uint8_t nested_count() {
  return static_cast<std::uint8_t>(T::kFieldCount);
}
#define QDD_PRIMITIVE_FIELDS(T)                    \
  template <>                                      \
  constexpr const FieldInfo* nested_fields<T>() {  \
    return nullptr;                                \
  }                                                \
  template <>                                      \
  constexpr std::uint8_t nested_count<T>() {       \
    return 0;                                      \
  }
QDD_PRIMITIVE_FIELDS(std::uint8_t)
QDD_PRIMITIVE_FIELDS(std::int8_t)
QDD_PRIMITIVE_FIELDS(std::uint16_t)
QDD_PRIMITIVE_FIELDS(std::uint32_t)
QDD_PRIMITIVE_FIELDS(float)
#undef QDD_PRIMITIVE_FIELDS
}  // namespace detail

//! One field of a payload as the interface table defines it (docs and tests read these).
struct FieldInfo {
  const char* name;     //!< member name
  const char* type;     //!< wire type (u8, u16, u32, i8, f32) or a struct's name
  std::uint8_t count;   //!< 1 scalar, 2 pair
  std::uint16_t bytes;  //!< bytes on the wire, count included
  const char* unit;     //!< SI unit ("" for codes)
  Bound bound;          //!< the rule the firmware enforces
  const char* meaning;  //!< one sentence
  const FieldInfo* nested;    //!< a struct's own fields (null for a wire type)
  std::uint8_t nested_count;  //!< rows of nested
};

#define QDD_FIELD_MEMBER(type, name, count, init, unit, bound, meaning) \
  detail::Field<type, count> name = {init};  //!< meaning
#define QDD_FIELD_VISIT(type, name, count, init, unit, bound, meaning) v(name);
#define QDD_FIELD_BYTES(type, name, count, init, unit, bound, meaning) \
  +detail::wire_size<type>() * count
#define QDD_FIELD_COUNT(type, name, count, init, unit, bound, meaning) +1
#define QDD_FIELD_INFO(type, name, count, init, unit, bound, meaning)                            \
  FieldInfo{#name, detail::wire_name<type>(), count,                                             \
            static_cast<std::uint16_t>(detail::wire_size<type>() * count), unit, Bound::bound, \
            meaning, detail::nested_fields<type>(), detail::nested_count<type>()},
//! A payload struct from its field list QDD_FIELDS_<Struct>.
#define QDD_MESSAGE_STRUCT(Struct)                                                     \
  struct Struct {                                                                      \
    QDD_FIELDS_##Struct(QDD_FIELD_MEMBER)                                              \
    static constexpr const char* kName = #Struct;                                      \
    static constexpr std::size_t kSize = 0 QDD_FIELDS_##Struct(QDD_FIELD_BYTES);      \
    static constexpr std::size_t kFieldCount = 0 QDD_FIELDS_##Struct(QDD_FIELD_COUNT); \
    template <class V>                                                                 \
    void visit(V&& v) {                                                                \
      (void)v;                                                                         \
      QDD_FIELDS_##Struct(QDD_FIELD_VISIT)                                             \
    }                                                                                  \
    template <class V>                                                                 \
    void visit(V&& v) const {                                                          \
      (void)v;                                                                         \
      QDD_FIELDS_##Struct(QDD_FIELD_VISIT)                                             \
    }                                                                                  \
    void encode(Writer& w) const { visit(detail::Put{w}); } /*!< serialise */         \
    bool decode(Reader& r) { /*!< parse; false if short */                            \
      visit(detail::Get{r});                                                           \
      return r.ok();                                                                   \
    }                                                                                  \
    /*! kFieldCount rows and an empty one */                                          \
    static constexpr FieldInfo kFields[kFieldCount + 1] = {                            \
        QDD_FIELDS_##Struct(QDD_FIELD_INFO) FieldInfo{}};                              \
    static constexpr const FieldInfo* fields() { return kFields; } /*!< the rows */   \
  };

QDD_MESSAGE_STRUCT(EmptyMsg)
QDD_MESSAGE_STRUCT(Hello)
QDD_MESSAGE_STRUCT(HelloReply)
QDD_MESSAGE_STRUCT(JointImpedanceMsg)
QDD_MESSAGE_STRUCT(CartesianImpedanceMsg)
QDD_MESSAGE_STRUCT(MotorCurrentsMsg)
QDD_MESSAGE_STRUCT(ArmTriggerMsg)
QDD_MESSAGE_STRUCT(SetTelemetryMsg)
QDD_MESSAGE_STRUCT(GetParamMsg)
QDD_MESSAGE_STRUCT(ParamMsg)
QDD_MESSAGE_STRUCT(TrajSegmentMsg)
QDD_MESSAGE_STRUCT(TrajStartMsg)
QDD_MESSAGE_STRUCT(AckMsg)
QDD_MESSAGE_STRUCT(StatsMsg)
QDD_MESSAGE_STRUCT(CalibrateMsg)
//! One motor's calibration (docs/calibration.md): what a run found, what the firmware's record
//! stores (firmware/app/calibration.hpp) and what kCalibrationResult carries.
QDD_MESSAGE_STRUCT(MotorCalibration)
QDD_MESSAGE_STRUCT(CalibrationResultMsg)

//! Trajectory segment kinds (see trajectory.hpp).
enum class SegmentKind : std::uint8_t { kHold = 0, kLine = 1, kCircle = 2 };

//! A fingerprint of a hand description: FNV-1a (32 bit) over every register's float32 value,
//! little-endian, in register order. Equal descriptions give equal hashes on the MCU and the
//! host, so a client whose description matches the device's skips reading every register.
std::uint32_t config_hash(const HandConfig<float>& config);

//! kTelemetry: the finger's report (qdd/report.hpp) as the subscribed columns carry it. On the
//! wire: time_us u32, ack_seq u16, mode, flags, faults, trajectory_free, layout (u8 each), then
//! each subscribed column of the telemetry table in table order. What is an exact map of the
//! columns is not sent and the client rebuilds it with the same core functions
//! (report_from_telemetry): theta = G q, theta_dot = G q_dot, x = fk(theta),
//! x_dot = J theta_dot, force = J^-T tau_joint, thermal_budget from the temperature.
struct Telemetry {
  static constexpr const char* kName = "Telemetry";
  std::uint32_t time_us = 0;         //!< device clock at the tick (us)
  std::uint16_t ack_seq = 0;         //!< seq of the last command applied
  std::uint8_t mode = 0;             //!< ControlMode
  std::uint8_t flags = 0;            //!< ReportFlagBits
  std::uint8_t faults = 0;           //!< FaultBits | FirmwareFaultBits
  std::uint8_t trajectory_free = 0;  //!< free slots of the trajectory ring (streaming)
  std::uint8_t layout = 0;           //!< the subscription's tag (SetTelemetryMsg::layout)
  //! Which columns this frame holds (not on the wire: the subscription the layout stands for).
  std::uint32_t columns = kDefaultTelemetryColumns;
  //! Each column's pair, by TelemetryColumn (NaN where not carried).
  float value[kTelemetryColumnCount][2]{};
  //! One column's pair.
  float* at(TelemetryColumn c) { return value[static_cast<std::size_t>(c)]; }
  const float* at(TelemetryColumn c) const { return value[static_cast<std::size_t>(c)]; }
  void encode(Writer& w) const;  //!< serialise the header and the columns in `columns`
  bool decode(Reader& r);        //!< parse with `columns` set first; false if malformed
};

namespace detail {
// The report field each column carries, by the table's `carries` (null: the column's own
// meaning, e.g. the setpoint of the mode or the link counters).
#define QDD_REPORT_FIELD_report(name) &FingerReport::name
#define QDD_REPORT_FIELD_own(name) nullptr
#define QDD_REPORT_FIELD(id, name, carries, wire, scale, unit, frame, dflt, meaning) \
  QDD_REPORT_FIELD_##carries(name),
inline constexpr Vec2<float> FingerReport::*kReportFields[] = {
    QDD_TELEMETRY_COLUMNS(QDD_REPORT_FIELD)};
#undef QDD_REPORT_FIELD
#undef QDD_REPORT_FIELD_report
#undef QDD_REPORT_FIELD_own
static_assert(sizeof(kReportFields) / sizeof(kReportFields[0]) == kTelemetryColumnCount,
              "one report field per column");
}  // namespace detail

//! The FingerReport field a telemetry column carries as it is (interface.hpp's `carries` =
//! report), or nullptr for a column with a meaning of its own (the setpoint, the link counters).
constexpr Vec2<float> FingerReport::*report_field(TelemetryColumn c) {
  return detail::kReportFields[static_cast<std::size_t>(c)];
}

//! Packs a report (the device side): every column's value (the link counters left as they are).
void telemetry_from_report(const FingerReport& report, std::uint16_t ack_seq, Telemetry* t);
//! Rebuilds the report a telemetry frame stands for (the host side), with the finger's own
//! transmission and kinematics. A column not carried leaves its fields NaN, and so does every
//! field rebuilt from it (record::serial_columns() says which schema columns remain).
void report_from_telemetry(const Telemetry& t, const Transmission<float>& transmission,
                           const Finger2R<float>& finger, FingerReport* report);

//! One message as the interface table defines it.
struct MessageInfo {
  MsgType type;             //!< its type byte
  const char* name;         //!< e.g. "JointImpedance"
  const char* payload;      //!< the payload struct's name
  std::size_t size;         //!< payload bytes (the largest, for kVariable)
  MsgType answer;           //!< what the device answers with (kNone: nothing)
  std::uint8_t rules;       //!< MessageRule bits
  const char* meaning;      //!< one sentence
  const FieldInfo* fields;  //!< the payload's fields (field_count rows)
  std::size_t field_count;  //!< fields
};

//! Largest payload of a Ping (echoed by Pong).
constexpr std::size_t kMaxPingPayload = 16;

namespace detail {
template <class S>
constexpr std::size_t payload_size() {
  return S::kSize;
}
template <>
constexpr std::size_t payload_size<Telemetry>() {
  return telemetry_payload_size(kAllTelemetryColumns);
}
template <class S>
constexpr const FieldInfo* payload_fields() {
  return S::kFields;
}
template <>
constexpr const FieldInfo* payload_fields<Telemetry>() {
  return nullptr;
}
template <class S>
constexpr std::size_t payload_field_count() {
  return S::kFieldCount;
}
template <>
constexpr std::size_t payload_field_count<Telemetry>() {
  return 0;
}
}  // namespace detail

//! The message table with its documentation (names, meanings, fields), one row per
//! QDD_MESSAGES row, in table order: for the bindings, the docs and the tests. The firmware
//! reads message_row() instead, which carries no text, so the descriptions stay out of the
//! MCU's flash.
const MessageInfo* messages(std::size_t* count);
//! The documented row of one type; null for a type not in the table.
const MessageInfo* message_info(MsgType type);

//! What the app and the client need of a message: the same table's rules, without text.
struct MessageRow {
  MsgType type;        //!< its type byte
  std::uint8_t size;   //!< payload bytes (the largest, for kVariable)
  MsgType answer;      //!< what the device answers with (kNone: nothing)
  std::uint8_t rules;  //!< MessageRule bits
};
//! The rule row of one type; null for a type not in the table.
const MessageRow* message_row(MsgType type);
//! The rule bits of a type (0 for an unknown type).
inline std::uint8_t message_rules(MsgType type) {
  const MessageRow* m = message_row(type);
  return m == nullptr ? 0 : m->rules;
}
//! True when a running trajectory is over once this command is applied.
inline bool ends_trajectory(MsgType type) { return (message_rules(type) & kEndsTrajectory) != 0; }
//! True when the device answers this command with a plain Ack: telemetry's ack_seq showing
//! it then proves it applied (the others answer with data the client needs).
inline bool answered_by_ack(MsgType type) {
  const MessageRow* m = message_row(type);
  return m != nullptr && m->answer == MsgType::kAck;
}
//! True for a command that changes nothing (never moves ack_seq; a re-send is served again).
inline bool read_only(MsgType type) { return (message_rules(type) & kReadOnly) != 0; }

//! Payload sizes (bytes), from the table.
constexpr std::size_t kHelloSize = Hello::kSize, kHelloReplySize = HelloReply::kSize,
                      kJointSize = JointImpedanceMsg::kSize,
                      kCartesianSize = CartesianImpedanceMsg::kSize,
                      kArmTriggerSize = ArmTriggerMsg::kSize,
                      kSetTelemetrySize = SetTelemetryMsg::kSize, kGetParamSize = GetParamMsg::kSize,
                      kParamSize = ParamMsg::kSize, kSegmentSize = TrajSegmentMsg::kSize,
                      kTrajStartSize = TrajStartMsg::kSize, kAckSize = AckMsg::kSize,
                      kStatsSize = StatsMsg::kSize, kCalibrateSize = CalibrateMsg::kSize,
                      kCalibrationResultSize = CalibrationResultMsg::kSize,
                      kMotorCurrentsSize = MotorCurrentsMsg::kSize,
                      kDefaultTelemetrySize = telemetry_payload_size(kDefaultTelemetryColumns),
                      kFullTelemetrySize = telemetry_payload_size(kAllTelemetryColumns);
static_assert(kFullTelemetrySize <= kMaxPayload, "every telemetry column fits one frame");
static_assert(CalibrationResultMsg::kSize <= kMaxPayload, "the largest reply fits one frame");

//! Bytes one frame of n payload bytes takes on the wire at most: COBS(header | payload | CRC),
//! its code byte and the two delimiters.
constexpr std::size_t wire_bytes(std::size_t payload) {
  return kHeaderSize + payload + kCrcSize + (kHeaderSize + payload + kCrcSize) / 254 + 3;
}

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
