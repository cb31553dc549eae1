// Tests derived from the interface table (qdd/interface.hpp, issue 22): every message row, every
// bounded field and every telemetry column is checked from the table itself, so a new row is
// tested without writing a test. What a row cannot say (a valid command of each type) comes
// from valid_samples() below; a state-changing row without one is tested with its
// default-constructed payload, which then has to be a command the app applies.
//  - the message table against the generated structs: sizes, lengths, ids, directions, answers;
//  - the firmware app's dispatch against the table: length, session, re-send rules;
//  - every field bound: a value breaking it is refused and changes nothing;
// (telemetry and the serial schema: test_interface_telemetry.cpp).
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
#include "firmware_testing.hpp"
#include "qdd/controller.hpp"
#include "qdd/protocol.hpp"

namespace p = qdd::protocol;
using qdd::Status;
using qdd::Vec2;
using qdd::firmware::FingerApp;
using TC = p::TelemetryColumn;
using Bytes = std::vector<std::uint8_t>;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

#include "interface_rows.hpp"  // the rows as the generated structs see them

// ---- A firmware app driven with bytes (the approach of test_firmware_*.cpp) ----------------

using qdd::firmware_testing::ScriptedHal;  // a motionless finger whose clock the test sets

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
                                   p::bound_name(f.info->bound) + ") = " + std::to_string(v);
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
