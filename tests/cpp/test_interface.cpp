// Tests derived from the interface table (qdd/interface.hpp, issue 22): every message row, every
// bounded field and every telemetry column is checked from the table itself, so a new row is
// tested without writing a test. What a row cannot say (a valid command of each type) comes
// from valid_samples() below; a state-changing row without one is tested with its
// default-constructed payload, which then has to be a command the app applies.
//  - the message table against the generated structs: sizes, lengths, ids, directions, answers;
//  - the firmware app's dispatch against the table: length, session, re-send rules;
//  - every field bound: a value breaking it is refused and changes nothing;
//  - telemetry: every column set round-trips within half a count, sizes, the default set's rate;
//  - the serial schema: a column is produced exactly when the telemetry columns it needs are.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "finger_app.hpp"
#include "qdd/controller.hpp"
#include "qdd/protocol.hpp"
#include "record/schema.hpp"
#include "serial/finger_link.hpp"

namespace p = qdd::protocol;
using qdd::Status;
using qdd::Vec2;
using qdd::firmware::FingerApp;
using TC = p::TelemetryColumn;
using Bytes = std::vector<std::uint8_t>;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// ---- The table's rows as the generated structs see them ------------------------------------

template <class S>
S default_msg() {
  S m{};
  if constexpr (std::is_same_v<S, p::Telemetry>) m.columns = p::kAllTelemetryColumns;
  return m;
}

template <class S>
Bytes encode(const S& m) {
  p::Frame f;
  EXPECT_TRUE(p::pack(p::MsgType::kPing, 0, m, &f));
  return Bytes(f.payload, f.payload + f.length);
}

template <class S>
bool unpack_as(const p::Frame& f) {
  S m = default_msg<S>();
  return p::unpack(f, &m);
}

struct RowOps {
  p::MsgType type;
  const char* payload;               // the struct's name as the X-macro row names it
  const char* struct_name;           // the struct's kName
  Bytes (*default_payload)();        // a default-constructed struct, encoded (through pack)
  bool (*unpack)(const p::Frame&);   // unpack() into the struct
};

template <class S>
Bytes default_payload() {
  return encode(default_msg<S>());
}

const std::vector<RowOps>& row_ops() {
  static const std::vector<RowOps> ops = {
#define QDD_TEST_ROW(name, id, payload, answer, rules, meaning)                      \
  RowOps{p::MsgType::k##name, #payload, p::payload::kName, &default_payload<p::payload>, \
         &unpack_as<p::payload>},
      QDD_MESSAGES(QDD_TEST_ROW)
#undef QDD_TEST_ROW
  };
  return ops;
}

const RowOps& ops_of(p::MsgType t) {
  for (const RowOps& o : row_ops())
    if (o.type == t) return o;
  static const RowOps none{};
  ADD_FAILURE() << "no ops for type " << static_cast<int>(t);
  return none;
}

std::vector<const p::MessageInfo*> rows() {
  std::size_t n = 0;
  const p::MessageInfo* m = p::messages(&n);
  std::vector<const p::MessageInfo*> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(&m[i]);
  return out;
}

std::vector<const p::MessageInfo*> host_rows() {
  std::vector<const p::MessageInfo*> out;
  for (const p::MessageInfo* m : rows())
    if ((m->rules & p::kFromDevice) == 0) out.push_back(m);
  return out;
}

// Every struct with fields, by name (the payloads and the structs nested in them).
struct StructFields {
  const char* name;
  const p::FieldInfo* fields;
  std::size_t count;
  std::size_t size;
};
template <class S>
void add_struct(std::vector<StructFields>* v) {
  if constexpr (!std::is_same_v<S, p::Telemetry>) {
    for (const StructFields& s : *v)
      if (std::strcmp(s.name, S::kName) == 0) return;
    v->push_back({S::kName, S::fields(), S::kFieldCount, S::kSize});
  }
}
const std::vector<StructFields>& all_structs() {
  static const std::vector<StructFields> v = [] {
    std::vector<StructFields> out;
#define QDD_TEST_STRUCT(name, id, payload, answer, rules, meaning) add_struct<p::payload>(&out);
    QDD_MESSAGES(QDD_TEST_STRUCT)
#undef QDD_TEST_STRUCT
    add_struct<p::MotorCalibration>(&out);  // nested in CalibrationResultMsg only
    return out;
  }();
  return v;
}
const StructFields* struct_named(const char* name) {
  for (const StructFields& s : all_structs())
    if (std::strcmp(s.name, name) == 0) return &s;
  return nullptr;
}

bool primitive(const char* type) {
  for (const char* t : {"u8", "i8", "u16", "u32", "f32"})
    if (std::strcmp(type, t) == 0) return true;
  return false;
}

// One primitive element of a payload: a scalar, one half of a pair, or one inside a nested
// struct, at its byte offset (from the FieldInfo sizes, in table order).
struct FlatField {
  std::string path;  // e.g. "then.force_limit[1]"
  const p::FieldInfo* info;
  std::size_t offset;
  std::size_t size;
};
void flatten(const p::FieldInfo* fields, std::size_t count, std::size_t base,
             const std::string& prefix, std::vector<FlatField>* out) {
  std::size_t offset = base;
  for (std::size_t i = 0; i < count; ++i) {
    const p::FieldInfo& f = fields[i];
    const std::size_t element = f.bytes / f.count;
    for (std::size_t k = 0; k < f.count; ++k) {
      std::string path = prefix + f.name;
      if (f.count > 1) path += "[" + std::to_string(k) + "]";
      const std::size_t at = offset + k * element;
      if (primitive(f.type)) {
        out->push_back({path, &f, at, element});
      } else {
        const StructFields* s = struct_named(f.type);
        EXPECT_NE(s, nullptr) << "field " << path << " of unknown struct type " << f.type;
        if (s != nullptr) flatten(s->fields, s->count, at, path + ".", out);
      }
    }
    offset += f.bytes;
  }
}

// Writes v as the field's wire type at `at` (little-endian).
void put_value(std::uint8_t* at, const char* type, double v) {
  p::Writer w(at, 4);
  if (std::strcmp(type, "f32") == 0) w.f32(static_cast<float>(v));
  if (std::strcmp(type, "u8") == 0 || std::strcmp(type, "i8") == 0)
    w.u8(static_cast<std::uint8_t>(static_cast<std::int64_t>(v)));
  if (std::strcmp(type, "u16") == 0) w.u16(static_cast<std::uint16_t>(v));
  if (std::strcmp(type, "u32") == 0) w.u32(static_cast<std::uint32_t>(v));
}

const char* bound_name(p::Bound b) {
  switch (b) {
    case p::Bound::kAny: return "any";
    case p::Bound::kFinite: return "finite";
    case p::Bound::kNonNegative: return "non_negative";
    case p::Bound::kPositive: return "positive";
    case p::Bound::kMaxCurrent: return "max_current";
    case p::Bound::kSwitch: return "switch";
    case p::Bound::kSegmentKind: return "segment_kind";
    case p::Bound::kSteps: return "steps";
    case p::Bound::kRegister: return "register";
    case p::Bound::kFieldRule: return "field_rule";
    case p::Bound::kColumns: return "columns";
  }
  return "?";
}

// ---- A firmware app driven with bytes (the approach of test_firmware.cpp) ------------------

// A motionless finger: fixed encoder counts, zero currents; the clock is set by the test.
class ScriptedHal : public qdd::firmware::Hal {
 public:
  std::uint32_t now_us = 0;
  Bytes out, in;
  std::uint32_t raw[2] = {1000, 2000};
  std::uint32_t micros() override { return now_us; }
  void read_sensors(qdd::FingerSensors<float>* s) override {
    s->encoder_raw[0] = raw[0];
    s->encoder_raw[1] = raw[1];
    for (auto& c : s->currents) c = {0.0f, 0.0f, 0.0f};
  }
  void write_duties(const qdd::FingerDuties<float>&) override {}
  std::size_t serial_read(std::uint8_t* buf, std::size_t cap) override {
    const std::size_t n = in.size() < cap ? in.size() : cap;
    std::copy(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(n), buf);
    in.erase(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(n));
    return n;
  }
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override {
    out.insert(out.end(), buf, buf + n);
    return n;
  }
};

// Everything a refused command must leave as it was.
struct Snapshot {
  qdd::ControlMode mode;
  bool armed, running, calibrating, safe;
  std::size_t ring;
  std::uint32_t columns, divider, config_hash, applied;
  std::uint16_t ack_seq;
  std::uint8_t faults;
  Bytes commands;  // the active joint and Cartesian commands, bit for bit
};
bool operator==(const Snapshot& a, const Snapshot& b) {
  return a.mode == b.mode && a.armed == b.armed && a.running == b.running &&
         a.calibrating == b.calibrating && a.safe == b.safe && a.ring == b.ring &&
         a.columns == b.columns && a.divider == b.divider && a.config_hash == b.config_hash &&
         a.applied == b.applied && a.ack_seq == b.ack_seq && a.faults == b.faults &&
         a.commands == b.commands;
}

template <class T>
void append_bits(Bytes* out, const T& v) {
  const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
  out->insert(out->end(), b, b + sizeof(T));
}

class Device {
 public:
  Device() {
    EXPECT_EQ(app.init(&hal, qdd::HandConfig<float>{}, 0), Status::kOk);
    place_at(1.0f, 0.8f);  // inside the joint limits
    run_ticks(50);         // ten impedance ticks: the state is a measurement
    replies();
  }
  // Joint angles (t1, t2): q = G^-1 theta, counts consistent with q, referenced there.
  void place_at(float t1, float t2) {
    qdd::Transmission<float> tr;
    const auto& c = app.config().transmission;
    EXPECT_EQ(qdd::Transmission<float>::create(c.n1, c.n2, &tr), Status::kOk);
    const Vec2<float> q = tr.motor_angles(Vec2<float>(t1, t2));
    const float turn = 2.0f * qdd::kPi<float>;
    const float cpr = app.config().encoder.counts_per_rev;
    for (int m = 0; m < 2; ++m) {
      const float single = q[m] - turn * std::floor(q[m] / turn);
      hal.raw[m] = static_cast<std::uint32_t>(std::lround(single / turn * cpr)) %
                   static_cast<std::uint32_t>(cpr);
    }
    app.set_encoder_reference(hal.raw, q);
  }
  void run_ticks(int n) {
    for (int i = 0; i < n; ++i) {
      hal.now_us += 200;
      app.foc_tick();
      app.poll();
    }
  }
  void send(p::MsgType type, std::uint16_t seq, const Bytes& payload) {
    p::Frame f;
    ASSERT_EQ(p::make_frame(type, seq, payload.data(), payload.size(), &f), Status::kOk);
    std::uint8_t w[p::kMaxWire];
    std::size_t n = 0;
    ASSERT_EQ(p::encode_frame(f, w, sizeof(w), &n), Status::kOk);
    hal.in.insert(hal.in.end(), w, w + n);
    app.poll();
  }
  // Every frame the app sent since the last call (telemetry left out).
  std::vector<p::Frame> replies() {
    std::vector<p::Frame> frames;
    p::FrameReader r;
    p::Frame f;
    Status e;
    for (std::uint8_t b : hal.out)
      if (r.push(b, &f, &e) == p::FrameReader::Result::kFrame && f.type != p::MsgType::kTelemetry)
        frames.push_back(f);
    hal.out.clear();
    return frames;
  }
  void handshake() {
    p::Hello h;
    h.session_id = 0x22u;
    send(p::MsgType::kHello, 1, encode(h));
    const auto r = replies();
    ASSERT_EQ(r.size(), 1u);
    ASSERT_EQ(r[0].type, p::MsgType::kHelloReply);
  }
  Snapshot snapshot() const {
    Snapshot s{};
    const auto& st = app.controller().state();
    s.mode = st.mode;
    s.armed = st.trigger_armed;
    s.running = app.trajectory().running();
    s.calibrating = app.calibrating();
    s.safe = app.in_safe_state();
    s.ring = app.trajectory().size();
    s.columns = app.telemetry_columns();
    s.divider = app.telemetry_divider();
    s.config_hash = p::config_hash(app.config());
    s.applied = app.counters().commands_applied;
    s.ack_seq = app.ack_seq();
    s.faults = app.faults();
    const auto& j = app.controller().joint_command();
    const auto& c = app.controller().cartesian_command();
    for (const Vec2<float>* v : {&j.theta_d, &j.stiffness, &j.damping, &c.x_d, &c.stiffness,
                                 &c.damping, &c.force_limit}) {
      append_bits(&s.commands, (*v)[0]);
      append_bits(&s.commands, (*v)[1]);
    }
    return s;
  }

  ScriptedHal hal;
  FingerApp app;
};

// The answer of one seq among frames: its type and status (ParamValue etc.: ok).
struct Answer {
  int count = 0;
  p::MsgType type = p::MsgType::kNone;
  std::uint8_t status = 0, command = 0;
};
Answer answer_of(const std::vector<p::Frame>& frames, std::uint16_t seq) {
  Answer a;
  for (const p::Frame& f : frames) {
    if (f.seq != seq) continue;
    ++a.count;
    a.type = f.type;
    p::AckMsg m;
    if ((f.type == p::MsgType::kAck || f.type == p::MsgType::kError) && p::unpack(f, &m)) {
      a.status = m.status;
      a.command = m.command;
    } else {
      a.status = 0;
    }
  }
  return a;
}

// ---- Valid commands (what the table cannot say) ---------------------------------------------

struct Sample {
  p::MsgType type;
  const char* label;
  Bytes payload;
  std::function<void(Device&)> setup;  // before it is sent (after the handshake)
};

std::uint16_t register_of(const char* name) {
  std::size_t n = 0;
  const qdd::ConfigField<float>* f = qdd::config_fields<float>(&n);
  for (std::size_t i = 0; i < n; ++i)
    if (std::strcmp(f[i].name, name) == 0) return static_cast<std::uint16_t>(i);
  ADD_FAILURE() << "no register " << name;
  return 0;
}

p::CartesianImpedanceMsg cartesian_at(const Vec2<float>& x) {
  p::CartesianImpedanceMsg m;
  for (int i = 0; i < 2; ++i) {
    m.x_d[i] = x[i];
    m.stiffness[i] = 100.0f;
    m.damping[i] = 1.0f;
    m.force_limit[i] = 5.0f;
  }
  return m;
}

std::vector<Sample> valid_samples() {
  const qdd::HandConfig<float> cfg{};
  qdd::Finger2R<float> finger;
  EXPECT_EQ(qdd::make_finger(cfg, &finger), Status::kOk);
  const Vec2<float> x = finger.forward(Vec2<float>(1.0f, 0.8f));  // where the finger is
  std::vector<Sample> s;
  auto add = [&](p::MsgType t, const char* label, const Bytes& b,
                 std::function<void(Device&)> setup = nullptr) { s.push_back({t, label, b, setup}); };
  {
    p::JointImpedanceMsg m;
    for (int i = 0; i < 2; ++i) {
      m.theta_d[i] = i == 0 ? 1.0f : 0.8f;
      m.stiffness[i] = 0.5f;
      m.damping[i] = 0.01f;
    }
    add(p::MsgType::kJointImpedance, "hold", encode(m));
  }
  add(p::MsgType::kCartesianImpedance, "hold", encode(cartesian_at(x)));
  {
    p::ArmTriggerMsg m;
    m.displacement = 0.005f;
    m.then = cartesian_at(x);
    add(p::MsgType::kArmTrigger, "hold", encode(m));
  }
  {
    p::SetTelemetryMsg m;
    m.rate_hz = 100.0f;
    m.columns = p::kDefaultTelemetryColumns;
    m.layout = 1;
    add(p::MsgType::kSetTelemetry, "100 Hz", encode(m));
  }
  {
    p::MotorCurrentsMsg m;
    m.i_q[0] = 0.1f;
    m.i_q[1] = -0.1f;
    add(p::MsgType::kMotorCurrents, "small", encode(m));
  }
  {
    p::GetParamMsg m;
    m.reg = register_of("control.safe_damping");
    add(p::MsgType::kGetParam, "safe_damping", encode(m));
  }
  {
    p::ParamMsg m;
    m.reg = register_of("control.safe_damping");
    m.value = cfg.control.safe_damping * 1.5f;
    add(p::MsgType::kSetParam, "safe_damping", encode(m));
  }
  {
    p::TrajSegmentMsg m;
    m.kind = static_cast<std::uint8_t>(p::SegmentKind::kLine);
    m.duration = 0.2f;
    m.point[0] = x[0];
    m.point[1] = x[1] - 0.005f;
    add(p::MsgType::kTrajAppend, "line", encode(m));
    m.kind = static_cast<std::uint8_t>(p::SegmentKind::kCircle);
    m.point[0] = x[0] - 0.005f;
    m.point[1] = x[1];
    m.radius = 0.005f;
    m.angle0 = 0.0f;
    m.angle1 = 3.0f;
    add(p::MsgType::kTrajAppend, "circle", encode(m));
    m.kind = static_cast<std::uint8_t>(p::SegmentKind::kHold);
    m.point[0] = x[0];
    m.point[1] = x[1];
    m.radius = 0.0f;
    add(p::MsgType::kTrajAppend, "hold", encode(m));
  }
  {
    p::TrajStartMsg m;
    for (int i = 0; i < 2; ++i) {
      m.stiffness[i] = 100.0f;
      m.damping[i] = 1.0f;
      m.force_limit[i] = kInf;
    }
    m.loop = 0;
    add(p::MsgType::kTrajStart, "one hold segment", encode(m), [x](Device& d) {
      qdd::TrajectorySegment<float> seg;
      seg.kind = qdd::TrajectorySegmentKind::kHold;
      seg.duration = 0.2f;
      seg.point = x;
      ASSERT_EQ(d.app.trajectory_append(seg), Status::kOk);
    });
  }
  {
    p::CalibrateMsg m;
    m.steps = 1;  // sense offsets only
    add(p::MsgType::kCalibrate, "sense offsets", encode(m));
  }
  return s;
}

// The valid samples of one row (its default-constructed payload when it has none).
std::vector<Sample> samples_of(const p::MessageInfo& row) {
  std::vector<Sample> out;
  for (Sample& s : valid_samples())
    if (s.type == row.type) out.push_back(s);
  if (out.empty()) out.push_back({row.type, "default", ops_of(row.type).default_payload(), nullptr});
  return out;
}

// Bounds the app does not enforce for a sample (FINDINGS, reported to the lead; the firmware
// is not changed here). Each entry must stay unenforced: once the app refuses the value, this
// test fails and asks for the entry to be removed.
struct Unenforced {
  p::MsgType type;
  const char* sample;  // the sample's label, or "*" for every sample
  const char* path;    // the field path, e.g. "then.force_limit[0]"
  const char* why;
};
// None now: the two findings of the first run were the table's (a zero force limit is a valid
// "no force on this axis", a line's radius is unused), and the table was corrected.
const Unenforced kUnenforced[] = {
    {p::MsgType::kNone, "", "", "no entry"},
};
const Unenforced* known_unenforced(p::MsgType t, const char* sample, const std::string& path) {
  for (const Unenforced& u : kUnenforced)
    if (u.type == t && path == u.path && (std::strcmp(u.sample, "*") == 0 || std::strcmp(u.sample, sample) == 0))
      return &u;
  return nullptr;
}

// The values breaking a bound.
std::vector<double> breaking(p::Bound b, const qdd::HandConfig<float>& cfg) {
  std::size_t registers = 0;
  qdd::config_fields<float>(&registers);
  switch (b) {
    case p::Bound::kFinite: return {static_cast<double>(kNaN)};
    case p::Bound::kNonNegative: return {-1.0};
    case p::Bound::kPositive: return {0.0};
    case p::Bound::kMaxCurrent: return {2.0 * static_cast<double>(cfg.motor.max_current)};
    case p::Bound::kSwitch: return {2.0};
    case p::Bound::kSegmentKind: return {7.0};
    case p::Bound::kSteps: return {0.0, 16.0};
    case p::Bound::kRegister: return {static_cast<double>(registers)};
    case p::Bound::kColumns: return {static_cast<double>(1u << 31)};
    case p::Bound::kAny:
    case p::Bound::kFieldRule: return {};
  }
  return {};
}

// ---- Telemetry helpers -----------------------------------------------------------------------

// The report field each column carries (null: desired, link), from the table.
#define QDD_TEST_FIELD_report(name) &qdd::FingerReport::name
#define QDD_TEST_FIELD_own(name) nullptr
#define QDD_TEST_FIELD(id, name, carries, wire, scale, unit, frame, dflt, meaning) \
  QDD_TEST_FIELD_##carries(name),
constexpr Vec2<float> qdd::FingerReport::*kReportFields[] = {QDD_TELEMETRY_COLUMNS(QDD_TEST_FIELD)};
#undef QDD_TEST_FIELD
static_assert(sizeof(kReportFields) / sizeof(kReportFields[0]) == p::kTelemetryColumnCount,
              "one entry per column");

// Column sets: default, all, each single column, and random masks (fixed seed).
std::vector<std::uint32_t> column_sets() {
  std::vector<std::uint32_t> sets = {p::kDefaultTelemetryColumns, p::kAllTelemetryColumns, 0u};
  for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) sets.push_back(1u << c);
  std::mt19937 rng(22);
  for (int k = 0; k < 64; ++k) sets.push_back(static_cast<std::uint32_t>(rng()) & p::kAllTelemetryColumns);
  return sets;
}

// A finite report at a regular pose (theta = (1.0, 0.8)), every field a distinct value.
qdd::FingerReport finite_report(qdd::ControlMode mode) {
  const qdd::HandConfig<float> cfg{};
  qdd::Transmission<float> tr;
  EXPECT_EQ(qdd::Transmission<float>::create(cfg.transmission.n1, cfg.transmission.n2, &tr),
            Status::kOk);
  qdd::FingerReport r;
  r.time_us = 123456;
  r.mode = mode;
  r.flags = 0x05;
  r.trajectory_free = 7;
  r.q = tr.motor_angles(Vec2<float>(1.0f, 0.8f));
  r.q_dot = Vec2<float>(0.3f, -0.2f);
  r.i_q = Vec2<float>(1.2f, -0.7f);
  r.i_d = Vec2<float>(0.05f, -0.04f);
  r.iq_ref = Vec2<float>(1.3f, -0.8f);
  r.u_q = Vec2<float>(2.1f, -1.6f);
  r.u_d = Vec2<float>(0.2f, -0.1f);
  r.tau_joint_desired = Vec2<float>(0.06f, -0.05f);
  r.tau_joint = Vec2<float>(0.05f, -0.03f);
  r.tau_motor = Vec2<float>(0.011f, -0.009f);
  r.temperature = Vec2<float>(80.0f, 81.5f);
  r.force_command = Vec2<float>(0.4f, -0.3f);
  r.theta_desired = Vec2<float>(1.05f, 0.75f);
  r.x_desired = Vec2<float>(0.05f, 0.07f);
  return r;
}

}  // namespace

// ---- The message table -------------------------------------------------------------------------

TEST(InterfaceTable, EveryRowMatchesItsStruct) {
  std::set<int> ids;
  for (const p::MessageInfo* m : rows()) {
    SCOPED_TRACE(m->name);
    const RowOps& ops = ops_of(m->type);
    EXPECT_TRUE(ids.insert(static_cast<int>(m->type)).second) << "id used twice";
    EXPECT_EQ(p::message_info(m->type), m);
    EXPECT_STREQ(m->payload, ops.struct_name);
    // size: the encoded payload of a default-constructed struct (every column for Telemetry;
    // for Ping and Pong, opaque, the largest they may carry).
    const Bytes b = ops.default_payload();
    const bool opaque = (m->rules & p::kVariable) != 0 && m->type != p::MsgType::kTelemetry;
    EXPECT_EQ(m->size, opaque ? p::kMaxPingPayload : b.size());
    EXPECT_LE(m->size, p::kMaxPayload);
    // The field rows add up to the size.
    std::size_t bytes = 0;
    for (std::size_t i = 0; i < m->field_count; ++i) {
      EXPECT_NE(m->fields[i].name, nullptr);
      EXPECT_GE(m->fields[i].count, 1u);
      bytes += m->fields[i].bytes;
    }
    if (m->type != p::MsgType::kTelemetry) {
      EXPECT_EQ(bytes, opaque ? 0u : m->size);
    }
    // The struct decodes its own encoding, and a fixed-size one nothing but its size.
    p::Frame f;
    ASSERT_EQ(p::make_frame(m->type, 1, b.data(), b.size(), &f), Status::kOk);
    EXPECT_TRUE(ops.unpack(f));
    if ((m->rules & p::kVariable) == 0) {
      Bytes longer = b;
      longer.push_back(0);
      ASSERT_EQ(p::make_frame(m->type, 1, longer.data(), longer.size(), &f), Status::kOk);
      EXPECT_FALSE(ops.unpack(f)) << "length + 1 accepted";
      if (!b.empty()) {
        ASSERT_EQ(p::make_frame(m->type, 1, b.data(), b.size() - 1, &f), Status::kOk);
        EXPECT_FALSE(ops.unpack(f)) << "length - 1 accepted";
      }
    }
    // Directions and answers.
    const bool from_device = (m->rules & p::kFromDevice) != 0;
    EXPECT_EQ(static_cast<int>(m->type) >= 0x80, from_device) << "host -> device below 0x80";
    if (from_device) {
      EXPECT_EQ(m->answer, p::MsgType::kNone) << "nobody answers the device";
      EXPECT_EQ(m->rules & (p::kNeedsSession | p::kReadOnly | p::kEndsTrajectory), 0)
          << "request rules on a device -> host message";
    } else {
      const p::MessageInfo* a = p::message_info(m->answer);
      ASSERT_NE(a, nullptr) << "answer not in the table";
      EXPECT_NE(a->rules & p::kFromDevice, 0) << "answered with a host -> device type";
      EXPECT_FALSE((m->rules & p::kReadOnly) != 0 && (m->rules & p::kEndsTrajectory) != 0)
          << "a read-only command cannot end a trajectory";
    }
  }
  EXPECT_EQ(p::message_info(p::MsgType::kNone), nullptr);
}

TEST(InterfaceTable, EveryFieldHasItsBytesAndANestedStructIsKnown) {
  for (const p::MessageInfo* m : rows()) {
    if (m->fields == nullptr) continue;
    SCOPED_TRACE(m->name);
    std::vector<FlatField> flat;
    flatten(m->fields, m->field_count, 0, "", &flat);
    std::size_t end = 0;
    for (const FlatField& f : flat) {
      EXPECT_EQ(f.offset, end) << f.path << ": fields are packed in table order";
      end = f.offset + f.size;
    }
    const bool opaque = (m->rules & p::kVariable) != 0 && m->type != p::MsgType::kTelemetry;
    EXPECT_EQ(end, opaque ? 0u : m->size);
  }
}

// ---- The app's dispatch against the table ----------------------------------------------------

TEST(InterfaceDispatch, WrongLengthIsABadFrame) {
  for (const p::MessageInfo* m : host_rows()) {
    if ((m->rules & p::kVariable) != 0) continue;
    SCOPED_TRACE(m->name);
    Device d;
    d.handshake();
    const Snapshot before = d.snapshot();
    const Bytes good = ops_of(m->type).default_payload();
    std::vector<Bytes> wrong = {Bytes(good.size() + 1, 0)};
    if (!good.empty()) wrong.push_back(Bytes(good.size() - 1, 0));
    std::uint16_t seq = 40;
    for (const Bytes& w : wrong) {
      const std::uint32_t bad = d.app.counters().rx_bad_payload;
      d.send(m->type, seq, w);
      const Answer a = answer_of(d.replies(), seq);
      EXPECT_EQ(a.count, 1) << "length " << w.size();
      EXPECT_EQ(a.type, p::MsgType::kError) << "length " << w.size();
      EXPECT_EQ(a.status, static_cast<std::uint8_t>(Status::kBadFrame)) << "length " << w.size();
      EXPECT_EQ(a.command, static_cast<std::uint8_t>(m->type));
      EXPECT_EQ(d.app.counters().rx_bad_payload, bad + 1);
      ++seq;
    }
    EXPECT_TRUE(d.snapshot() == before);
  }
  // The variable-length host -> device rows: Ping, up to kMaxPingPayload bytes.
  Device d;
  d.send(p::MsgType::kPing, 5, Bytes(p::kMaxPingPayload + 1, 1));
  const Answer a = answer_of(d.replies(), 5);
  EXPECT_EQ(a.type, p::MsgType::kError);
  EXPECT_EQ(a.status, static_cast<std::uint8_t>(Status::kBadFrame));
}

TEST(InterfaceDispatch, SessionRowsAreRefusedBeforeHello) {
  for (const p::MessageInfo* m : host_rows()) {
    SCOPED_TRACE(m->name);
    Device d;  // no Hello
    const Snapshot before = d.snapshot();
    d.send(m->type, 3, ops_of(m->type).default_payload());
    const Answer a = answer_of(d.replies(), 3);
    EXPECT_EQ(a.count, 1);
    if ((m->rules & p::kNeedsSession) != 0) {
      EXPECT_EQ(a.type, p::MsgType::kError);
      EXPECT_EQ(a.status, static_cast<std::uint8_t>(Status::kWrongMode));
      EXPECT_EQ(a.command, static_cast<std::uint8_t>(m->type));
      EXPECT_TRUE(d.snapshot() == before);
    } else {
      EXPECT_EQ(a.type, m->answer) << "served without a session";
    }
  }
}

TEST(InterfaceDispatch, ReadOnlyRowsAreServedOnEverySend) {
  for (const p::MessageInfo* m : host_rows()) {
    // Read-only rows, and rows outside the session bookkeeping (Hello), are served again.
    if ((m->rules & p::kReadOnly) == 0 && (m->rules & p::kNeedsSession) != 0) continue;
    for (const Sample& s : samples_of(*m)) {
      SCOPED_TRACE(std::string(m->name) + " / " + s.label);
      Device d;
      d.handshake();
      if (s.setup) s.setup(d);
      const Snapshot before = d.snapshot();
      for (int k = 0; k < 2; ++k) {
        d.send(m->type, 7, s.payload);
        const Answer a = answer_of(d.replies(), 7);
        EXPECT_EQ(a.count, 1) << "send " << k;
        EXPECT_EQ(a.type, m->answer) << "send " << k << ": answered with its answer type";
        EXPECT_EQ(a.status, 0) << "send " << k;
      }
      EXPECT_EQ(d.app.counters().rx_duplicate, 0u);
      if ((m->rules & p::kReadOnly) != 0) {
        EXPECT_TRUE(d.snapshot() == before) << "a read-only row changed the state";
        EXPECT_EQ(d.app.ack_seq(), before.ack_seq) << "a read-only row moved ack_seq";
      }
    }
  }
}

TEST(InterfaceDispatch, StateChangingRowsAreAppliedOnce) {
  for (const p::MessageInfo* m : host_rows()) {
    if ((m->rules & p::kReadOnly) != 0 || (m->rules & p::kNeedsSession) == 0) continue;
    for (const Sample& s : samples_of(*m)) {
      SCOPED_TRACE(std::string(m->name) + " / " + s.label);
      Device d;
      d.handshake();
      if (s.setup) s.setup(d);
      const std::uint32_t applied = d.app.counters().commands_applied;
      d.send(m->type, 9, s.payload);
      Answer a = answer_of(d.replies(), 9);
      ASSERT_EQ(a.count, 1);
      EXPECT_EQ(a.type, m->answer);
      ASSERT_EQ(a.status, 0) << "the sample is not a valid command: add one to valid_samples()";
      EXPECT_GT(d.app.counters().commands_applied, applied);
      EXPECT_EQ(d.app.ack_seq(), 9);
      const Snapshot after = d.snapshot();
      // The same seq again: answered the same way, applied no second time.
      d.send(m->type, 9, s.payload);
      a = answer_of(d.replies(), 9);
      EXPECT_EQ(a.count, 1);
      EXPECT_EQ(a.type, m->answer);
      EXPECT_EQ(a.status, 0);
      EXPECT_EQ(d.app.counters().rx_duplicate, 1u);
      EXPECT_TRUE(d.snapshot() == after) << "a re-send was applied again";
      // A new seq is applied again (the ring then holds two segments, etc.).
      d.send(m->type, 10, s.payload);
      a = answer_of(d.replies(), 10);
      EXPECT_EQ(a.count, 1);
      EXPECT_EQ(d.app.counters().rx_duplicate, 1u);
    }
  }
}

// ---- Every bounded field --------------------------------------------------------------------

TEST(InterfaceBounds, AValueBreakingABoundIsRefusedAndChangesNothing) {
  const qdd::HandConfig<float> cfg{};
  std::set<std::string> unenforced_seen;
  int checked = 0;
  for (const p::MessageInfo* m : host_rows()) {
    if (m->fields == nullptr) continue;
    std::vector<FlatField> flat;
    flatten(m->fields, m->field_count, 0, "", &flat);
    for (const FlatField& f : flat) {
      for (double v : breaking(f.info->bound, cfg)) {
        for (const Sample& s : samples_of(*m)) {
          const std::string what = std::string(m->name) + " / " + s.label + ": " + f.path + " (" +
                                   bound_name(f.info->bound) + ") = " + std::to_string(v);
          SCOPED_TRACE(what);
          Device d;
          d.handshake();
          if (s.setup) s.setup(d);
          Bytes payload = s.payload;
          ASSERT_LE(f.offset + f.size, payload.size());
          put_value(payload.data() + f.offset, f.info->type, v);
          const Snapshot before = d.snapshot();
          d.send(m->type, 20, payload);
          const Answer a = answer_of(d.replies(), 20);
          ASSERT_EQ(a.count, 1);
          const bool refused = (a.type == p::MsgType::kAck || a.type == p::MsgType::kError) &&
                               a.status != 0;
          const Unenforced* known = known_unenforced(m->type, s.label, f.path);
          ++checked;
          if (known != nullptr) {
            EXPECT_FALSE(refused) << "now enforced: remove it from kUnenforced (" << known->why << ")";
            unenforced_seen.insert(what);
            continue;
          }
          EXPECT_TRUE(refused) << "the app accepted a value breaking the field's bound";
          EXPECT_TRUE(d.snapshot() == before) << "a refused command changed the state";
        }
      }
    }
  }
  EXPECT_GT(checked, 40);
  std::printf("  %d bound-breaking commands sent, %zu of them accepted (kUnenforced)\n", checked,
              unenforced_seen.size());
  for (const std::string& u : unenforced_seen) std::printf("  unenforced (kUnenforced): %s\n", u.c_str());
}

// ---- Telemetry --------------------------------------------------------------------------------

TEST(InterfaceTelemetry, EveryColumnSetRoundTripsWithinHalfACount) {
  for (std::uint32_t columns : column_sets()) {
    SCOPED_TRACE("columns 0x" + std::to_string(columns));
    for (qdd::ControlMode mode : {qdd::ControlMode::kJoint, qdd::ControlMode::kCartesian}) {
      // Distinct finite values, a fraction of a count off the grid of the scaled columns.
      qdd::FingerReport r = finite_report(mode);
      for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
        if (kReportFields[c] == nullptr) continue;
        const float scale = p::kTelemetryColumns[c].scale;
        for (int k = 0; k < 2; ++k) {
          const float counts = static_cast<float>(100 + 37 * static_cast<int>(c) + 13 * k) + 0.3f;
          (r.*kReportFields[c])[k] =
              p::kTelemetryColumns[c].wire == p::Wire::kF32 ? 0.25f * counts : counts * scale;
        }
      }
      p::Telemetry t;
      p::telemetry_from_report(r, 0x1234, &t);
      t.columns = columns;
      t.layout = 0x5A;
      t.at(TC::kLink)[0] = 4321.0f;
      t.at(TC::kLink)[1] = 17.0f;
      p::Frame f;
      ASSERT_TRUE(p::pack(p::MsgType::kTelemetry, 1, t, &f));
      EXPECT_EQ(f.length, p::telemetry_payload_size(columns));
      EXPECT_EQ(f.payload[10], 0x5A) << "the layout tag at payload offset 10";
      p::Telemetry back;
      back.columns = columns;
      ASSERT_TRUE(p::unpack(f, &back));
      EXPECT_EQ(back.time_us, t.time_us);
      EXPECT_EQ(back.ack_seq, t.ack_seq);
      EXPECT_EQ(back.mode, t.mode);
      EXPECT_EQ(back.flags, t.flags);
      EXPECT_EQ(back.trajectory_free, t.trajectory_free);
      EXPECT_EQ(back.layout, t.layout);
      for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
        const p::TelemetryColumnInfo& info = p::kTelemetryColumns[c];
        for (int k = 0; k < 2; ++k) {
          if (((columns >> c) & 1u) == 0) {
            EXPECT_TRUE(std::isnan(back.value[c][k])) << info.name << " not carried";
            continue;
          }
          ASSERT_TRUE(std::isfinite(t.value[c][k])) << info.name;
          const float tol = info.wire == p::Wire::kI16 ? 0.5f * info.scale * (1.0f + 1e-4f) : 0.0f;
          EXPECT_LE(std::fabs(back.value[c][k] - t.value[c][k]), tol) << info.name << "[" << k << "]";
        }
      }
      // Exactly its size: one byte more or less does not decode.
      for (int d : {-1, 1}) {
        p::Frame g = f;
        g.length = static_cast<std::uint8_t>(f.length + d);
        p::Telemetry x;
        x.columns = columns;
        EXPECT_FALSE(p::unpack(g, &x)) << "length " << static_cast<int>(g.length);
      }
    }
  }
}

TEST(InterfaceTelemetry, SizesFollowTheColumns) {
  std::size_t full = p::kTelemetryHeaderSize;
  for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
    const std::size_t pair = p::kTelemetryColumns[c].wire == p::Wire::kF32 ? 8 : 4;
    EXPECT_EQ(p::telemetry_payload_size(1u << c), p::kTelemetryHeaderSize + pair);
    full += pair;
  }
  EXPECT_EQ(p::kFullTelemetrySize, full);
  EXPECT_EQ(p::telemetry_payload_size(p::kAllTelemetryColumns), full);
  EXPECT_EQ(p::kDefaultTelemetrySize, p::telemetry_payload_size(p::kDefaultTelemetryColumns));
  EXPECT_EQ(p::telemetry_payload_size(0), p::kTelemetryHeaderSize);
  EXPECT_LE(p::kFullTelemetrySize, p::kMaxPayload);
}

TEST(InterfaceTelemetry, TheDefaultColumnsFitOneKilohertzAt921600Baud) {
  // 8N1: 10 bits per byte; telemetry may take 80 % of the line (the client's rule).
  const double frames = 0.8 * 921600.0 / 10.0 / static_cast<double>(p::wire_bytes(p::kDefaultTelemetrySize));
  EXPECT_GE(frames, 1000.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_capacity(921600.0, p::kDefaultTelemetryColumns), frames);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(1000.0, 921600.0, p::kDefaultTelemetryColumns), 1000.0);
}

// ---- The serial schema: a column is present exactly when its telemetry is ---------------------

namespace {

// The report a closed FingerLink shows after one telemetry frame with these columns (the real
// client path: layout tag -> columns -> report_from_telemetry -> thermal budget).
qdd::FingerReport through_link(std::uint32_t columns, qdd::ControlMode mode) {
  qdd::serial::FingerLink link;
  EXPECT_EQ(link.set_config(qdd::HandConfig<float>{}), Status::kOk);
  Status device = Status::kOk;
  std::string why;
  // Closed: the request fails, but tag 1 already stands for these columns.
  EXPECT_EQ(link.set_telemetry(0.0, columns, &device, &why), qdd::serial::LinkStatus::kDisconnected);
  p::Telemetry t;
  p::telemetry_from_report(finite_report(mode), 3, &t);
  t.columns = columns;
  t.layout = 1;
  t.at(TC::kLink)[0] = 10.0f;
  t.at(TC::kLink)[1] = 1.0f;
  p::Frame f;
  EXPECT_TRUE(p::pack(p::MsgType::kTelemetry, 1, t, &f));
  std::uint8_t w[p::kMaxWire];
  std::size_t n = 0;
  EXPECT_EQ(p::encode_frame(f, w, sizeof(w), &n), Status::kOk);
  link.ingest(w, n);
  qdd::serial::FingerSample s;
  EXPECT_TRUE(link.latest(&s));
  EXPECT_EQ(link.stats().telemetry, 1u);
  EXPECT_EQ(s.columns, columns);
  return s.report;
}

qdd::ControlMode mode_for(qdd::record::Column c) {
  return c == qdd::record::Column::kXDesired ? qdd::ControlMode::kCartesian : qdd::ControlMode::kJoint;
}

// Schema columns the serial client fills although a telemetry column they need is absent
// (FINDINGS, reported to the lead; cpp/src/serial is not changed here). Each entry must stay a
// finding: once the value is NaN, this test fails and asks for the entry to be removed.
// None now (the first run found thermal_budget +inf without the temperature column: fixed in
// FingerLink::on_telemetry).
const qdd::record::Column kFilledWhenAbsent[] = {qdd::record::Column::kCount};

}  // namespace

TEST(InterfaceSchema, ASerialColumnIsNeverASilentValue) {
  using qdd::record::Column;
  const qdd::record::ColumnInfo* cols = qdd::record::columns();
  int serial = 0;
  for (std::size_t i = 0; i < qdd::record::kColumnCount; ++i) {
    const qdd::record::ColumnInfo& c = cols[i];
    if ((c.backends & qdd::record::kSerial) == 0) {
      EXPECT_EQ(qdd::record::serial_columns(p::kAllTelemetryColumns) & qdd::record::column_bit(c.id), 0u)
          << c.name << ": not a serial column, yet produced over serial";
      continue;
    }
    SCOPED_TRACE(c.name);
    ++serial;
    EXPECT_EQ(c.telemetry & ~p::kAllTelemetryColumns, 0u) << "telemetry columns that do not exist";
    // Subscribed: produced, and finite.
    EXPECT_NE(qdd::record::serial_columns(c.telemetry) & qdd::record::column_bit(c.id), 0u);
    {
      const qdd::FingerReport r = through_link(c.telemetry, mode_for(c.id));
      double v[2] = {kNaN, kNaN};
      qdd::record::column_values(c.id, r, nullptr, v);
      for (int k = 0; k < c.width; ++k) {
        EXPECT_TRUE(std::isfinite(v[k])) << "[" << k << "] = " << v[k];
      }
    }
    // Any one of its telemetry columns removed: absent, and NaN in the report.
    for (std::size_t b = 0; b < p::kTelemetryColumnCount; ++b) {
      const std::uint32_t bit = 1u << b;
      if ((c.telemetry & bit) == 0) continue;
      SCOPED_TRACE(std::string("without ") + p::kTelemetryColumns[b].name);
      const std::uint32_t fewer = c.telemetry & ~bit;
      EXPECT_EQ(qdd::record::serial_columns(fewer) & qdd::record::column_bit(c.id), 0u)
          << "produced without a column it needs";
      // Also with every other column subscribed.
      for (std::uint32_t others : {fewer, p::kAllTelemetryColumns & ~bit}) {
        const qdd::FingerReport r = through_link(others, mode_for(c.id));
        double v[2] = {0.0, 0.0};
        qdd::record::column_values(c.id, r, nullptr, v);
        const bool nan = std::isnan(v[0]) && (c.width < 2 || std::isnan(v[1]));
        const bool known = std::find(std::begin(kFilledWhenAbsent), std::end(kFilledWhenAbsent),
                                     c.id) != std::end(kFilledWhenAbsent);
        if (known) {
          EXPECT_FALSE(nan) << "now NaN: remove it from kFilledWhenAbsent";
          if (!nan) std::printf("  finding (kFilledWhenAbsent): %s without %s reads %g\n", c.name,
                                p::kTelemetryColumns[b].name, v[0]);
        } else {
          EXPECT_TRUE(nan) << "a value (" << v[0] << ", " << v[1]
                           << ") where the telemetry it needs is absent";
        }
      }
    }
  }
  EXPECT_GT(serial, 20);
}
