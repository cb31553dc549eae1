// The portable finger firmware over a scripted HAL: handshake, command application, rejection
// and counting of bad frames, watchdog, telemetry rate, parameter registers, trajectories.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "finger_app.hpp"

namespace p = qdd::protocol;
using TC = qdd::protocol::TelemetryColumn;
[[maybe_unused]] float scale_of(TC c) {
  return qdd::protocol::kTelemetryColumns[static_cast<std::size_t>(c)].scale;
}
using qdd::Status;
using qdd::firmware::FingerApp;

namespace {

// A motionless finger: fixed encoder counts, zero currents; the clock is set by the test.
class ScriptedHal : public qdd::firmware::Hal {
 public:
  std::uint32_t now_us = 0;
  std::vector<std::uint8_t> out;
  std::vector<std::uint8_t> in;
  qdd::FingerDuties<float> last_duties{};
  float phase_a_current = 0.0f;  // A, injected on both motors (thermal test)
  std::uint32_t raw[2] = {1000, 2000};  // single-turn encoder counts
  std::uint32_t micros() override { return now_us; }
  void read_sensors(qdd::FingerSensors<float>* s) override {
    s->encoder_raw[0] = raw[0];
    s->encoder_raw[1] = raw[1];
    for (auto& c : s->currents) c = {phase_a_current, -0.5f * phase_a_current, -0.5f * phase_a_current};
  }
  void write_duties(const qdd::FingerDuties<float>& d) override { last_duties = d; }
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

template <class Msg>
std::vector<std::uint8_t> wire(p::MsgType type, std::uint16_t seq, const Msg& msg) {
  p::Frame f;
  p::pack(type, seq, msg, &f);
  std::vector<std::uint8_t> w(p::kMaxWire);
  std::size_t n = 0;
  p::encode_frame(f, w.data(), w.size(), &n);
  w.resize(n);
  return w;
}

std::vector<std::uint8_t> wire_empty(p::MsgType type, std::uint16_t seq) {
  p::Frame f;
  f.type = type;
  f.seq = seq;
  f.length = 0;
  std::vector<std::uint8_t> w(p::kMaxWire);
  std::size_t n = 0;
  p::encode_frame(f, w.data(), w.size(), &n);
  w.resize(n);
  return w;
}

class FirmwareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(app.init(&hal, qdd::HandConfig<float>{}, 1), Status::kOk);
    place_at(1.0f, 0.8f);  // inside the joint limits
  }
  // Puts the motionless finger at joint angles (t1, t2): q = G^-1 theta, encoder counts
  // consistent with q (absolute encoders, zero at q = 0), and references the tracker there.
  void place_at(float t1, float t2) {
    const float n1 = 2.57f;
    const qdd::Vec2<float> q(n1 * (t1 + t2), n1 * (t2 - t1));
    for (int m = 0; m < 2; ++m) {
      const float turn = 2.0f * qdd::kPi<float>;
      const float single = q[m] - turn * std::floor(q[m] / turn);
      hal.raw[m] = static_cast<std::uint32_t>(std::lround(single / turn * 16384.0f)) % 16384u;
    }
    app.set_encoder_reference(hal.raw, q);
  }
  void send(const std::vector<std::uint8_t>& w) {
    hal.in.insert(hal.in.end(), w.begin(), w.end());
    app.poll();
  }
  // Decodes everything the app sent since the last call.
  std::vector<p::Frame> replies() {
    std::vector<p::Frame> frames;
    p::FrameReader r;
    p::Frame f;
    Status e;
    for (std::uint8_t b : hal.out)
      if (r.push(b, &f, &e) == p::FrameReader::Result::kFrame) frames.push_back(f);
    hal.out.clear();
    return frames;
  }
  void run(double seconds) {
    const int ticks = static_cast<int>(std::lround(seconds * 5000.0));
    for (int i = 0; i < ticks; ++i) {
      hal.now_us += 200;
      app.foc_tick();
      app.poll();
    }
  }
  void handshake() {
    p::Hello h;
    h.session_id = 0xABCD1234u;
    send(wire(p::MsgType::kHello, 1, h));
    replies();
  }
  p::AckMsg last_ack(p::MsgType type = p::MsgType::kAck) {
    p::AckMsg a;
    for (const p::Frame& f : replies())
      if (f.type == type) p::unpack(f, &a);
    return a;
  }
  static p::JointImpedanceMsg joint_cmd() {
    p::JointImpedanceMsg m;
    m.theta_d[0] = 1.0f;
    m.theta_d[1] = 0.8f;
    m.stiffness[0] = m.stiffness[1] = 0.5f;
    m.damping[0] = m.damping[1] = 0.01f;
    return m;
  }
  ScriptedHal hal;
  FingerApp app;
};

}  // namespace

TEST_F(FirmwareTest, HandshakeReportsVersionsFingerAndSession) {
  p::Hello h;
  h.session_id = 77;
  send(wire(p::MsgType::kHello, 9, h));
  const auto frames = replies();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].type, p::MsgType::kHelloReply);
  EXPECT_EQ(frames[0].seq, 9);
  p::HelloReply r;
  ASSERT_TRUE(p::unpack(frames[0], &r));
  EXPECT_EQ(r.protocol_version, p::kProtocolVersion);
  EXPECT_EQ(r.firmware_version, qdd::firmware::kFirmwareVersion);
  EXPECT_EQ(r.finger_id, 1);
  EXPECT_EQ(r.session_id, 77u);
  std::size_t count = 0;
  qdd::config_fields<float>(&count);
  EXPECT_EQ(r.register_count, count);
  EXPECT_FLOAT_EQ(r.impedance_rate, 1000.0f);
}

TEST_F(FirmwareTest, VersionMismatchAndMissingHandshakeAreRefused) {
  p::Hello h;
  h.protocol_version = p::kProtocolVersion + 1;
  send(wire(p::MsgType::kHello, 1, h));
  p::AckMsg e = last_ack(p::MsgType::kError);
  EXPECT_EQ(e.status, static_cast<std::uint8_t>(Status::kVersionMismatch));
  send(wire(p::MsgType::kJointImpedance, 2, joint_cmd()));
  e = last_ack(p::MsgType::kError);
  EXPECT_EQ(e.status, static_cast<std::uint8_t>(Status::kWrongMode));
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kIdle);
}

TEST_F(FirmwareTest, ValidCommandIsAppliedAndAcked) {
  handshake();
  send(wire(p::MsgType::kJointImpedance, 5, joint_cmd()));
  const p::AckMsg a = last_ack();
  EXPECT_EQ(a.status, 0);
  EXPECT_EQ(a.command, static_cast<std::uint8_t>(p::MsgType::kJointImpedance));
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kJoint);
  EXPECT_FLOAT_EQ(app.controller().joint_command().stiffness[0], 0.5f);
  p::Telemetry t;
  app.fill_telemetry(&t);
  EXPECT_EQ(t.ack_seq, 5);
  run(0.001);  // the referenced encoders give back the placed pose (one count = 0.38 mrad)
  EXPECT_NEAR(app.controller().state().theta[0], 1.0f, 1e-3f);
  EXPECT_NEAR(app.controller().state().theta[1], 0.8f, 1e-3f);
}

TEST_F(FirmwareTest, InvalidValuesAreRefusedNotApplied) {
  handshake();
  p::JointImpedanceMsg m = joint_cmd();
  m.stiffness[1] = -1.0f;
  send(wire(p::MsgType::kJointImpedance, 3, m));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kNegative));
  m = joint_cmd();
  m.theta_d[0] = NAN;
  send(wire(p::MsgType::kJointImpedance, 4, m));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kNotFinite));
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kIdle);
  EXPECT_EQ(app.counters().rx_rejected, 2u);
}

TEST_F(FirmwareTest, MotorCurrentsAreHeldAsGivenAndRefusedBeyondTheLimit) {
  handshake();
  p::MotorCurrentsMsg m;
  m.i_q[0] = 1.5f;
  m.i_q[1] = -0.5f;
  send(wire(p::MsgType::kMotorCurrents, 6, m));
  EXPECT_EQ(last_ack().status, 0);
  run(0.002);
  const auto& st = app.controller().state();
  EXPECT_EQ(st.mode, qdd::ControlMode::kCurrent);
  const float kt = app.controller().torque_constant();
  // The references are the requested currents (float rounding of kt * i / kt only).
  EXPECT_NEAR(st.iq_ref[0], 1.5f, 1e-6f);
  EXPECT_NEAR(st.iq_ref[1], -0.5f, 1e-6f);
  EXPECT_NEAR(st.tau_motor[0], 1.5f * kt, 1e-7f);
  EXPECT_FALSE(st.current_limited);
  EXPECT_TRUE(std::isnan(app.report().theta_desired[0]));
  EXPECT_TRUE(std::isnan(app.report().x_desired[0]));
  p::Telemetry t;
  app.fill_telemetry(&t);
  EXPECT_EQ(t.mode, 3);
  // Exactly the limit is allowed; beyond it (or NaN) is refused and the old references stay.
  m.i_q[0] = 8.0f;
  send(wire(p::MsgType::kMotorCurrents, 7, m));
  EXPECT_EQ(last_ack().status, 0);
  m.i_q[0] = 8.01f;
  send(wire(p::MsgType::kMotorCurrents, 8, m));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kOutOfRange));
  m.i_q[0] = NAN;
  send(wire(p::MsgType::kMotorCurrents, 9, m));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kNotFinite));
  EXPECT_FLOAT_EQ(app.controller().current_command()[0], 8.0f);
  // The watchdog guards this mode as every other: no command for 0.2 s -> safe state.
  run(0.25);
  EXPECT_TRUE(app.in_safe_state());
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kJoint);
}

TEST_F(FirmwareTest, CorruptedTruncatedAndRandomFramesAreCountedNeverApplied) {
  handshake();
  const auto good = wire(p::MsgType::kJointImpedance, 5, joint_cmd());
  // Every single-byte corruption of the frame body.
  int sent = 0;
  for (std::size_t i = 0; i + 1 < good.size(); ++i) {
    auto bad = good;
    bad[i] = static_cast<std::uint8_t>(bad[i] ^ 0x5A);
    send(bad);
    ++sent;
  }
  // Truncations, each ended by a delimiter.
  for (std::size_t k = 1; k + 1 < good.size(); k += 3) {
    std::vector<std::uint8_t> t(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(k));
    t.push_back(0);
    send(t);
    ++sent;
  }
  // Random noise.
  std::uint32_t x = 12345;
  std::vector<std::uint8_t> noise;
  for (int i = 0; i < 5000; ++i) {
    x = x * 1664525u + 1013904223u;
    noise.push_back(static_cast<std::uint8_t>(x >> 24));
  }
  send(noise);
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kIdle);
  EXPECT_EQ(app.counters().commands_applied, 0u);
  const auto& c = app.counters();
  // Each corrupted or truncated frame is counted as bad (CRC or framing); the noise adds more.
  EXPECT_GE(c.rx_bad_crc + c.rx_bad_frame + c.rx_bad_payload, static_cast<std::uint32_t>(sent));
  // And the link still works afterwards.
  send(std::vector<std::uint8_t>{0});
  send(good);
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kJoint);
}

TEST_F(FirmwareTest, WatchdogTripsToDampedSafeStateAndLatches) {
  handshake();
  send(wire(p::MsgType::kJointImpedance, 5, joint_cmd()));
  replies();
  const float timeout = app.controller().config().control.watchdog_timeout;
  run(0.9 * timeout);
  EXPECT_EQ(app.firmware_faults(), 0);
  run(0.2 * timeout + 0.002);
  EXPECT_EQ(app.firmware_faults() & qdd::kFwFaultWatchdog, qdd::kFwFaultWatchdog);
  EXPECT_TRUE(app.in_safe_state());
  const auto& cmd = app.controller().joint_command();
  EXPECT_EQ(cmd.stiffness[0], 0.0f);
  EXPECT_EQ(cmd.stiffness[1], 0.0f);
  EXPECT_FLOAT_EQ(cmd.damping[0], app.controller().config().control.safe_damping);
  // Latched: motion refused until the faults are cleared.
  send(wire(p::MsgType::kJointImpedance, 6, joint_cmd()));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kFault));
  send(wire_empty(p::MsgType::kClearFaults, 7));
  EXPECT_EQ(last_ack().status, 0);
  send(wire(p::MsgType::kJointImpedance, 8, joint_cmd()));
  EXPECT_EQ(last_ack().status, 0);
  EXPECT_FALSE(app.in_safe_state());
  EXPECT_EQ(app.counters().watchdog_trips, 1u);
}

TEST_F(FirmwareTest, PingsKeepTheWatchdogFed) {
  handshake();
  send(wire(p::MsgType::kJointImpedance, 5, joint_cmd()));
  for (int i = 0; i < 20; ++i) {
    run(0.05);
    send(wire_empty(p::MsgType::kPing, static_cast<std::uint16_t>(10 + i)));
  }
  EXPECT_EQ(app.firmware_faults(), 0);
}

TEST_F(FirmwareTest, TelemetryRateIsADivisorOfTheImpedanceRate) {
  handshake();
  p::SetTelemetryMsg m;
  m.rate_hz = 250.0f;
  send(wire(p::MsgType::kSetTelemetry, 2, m));
  EXPECT_EQ(last_ack().status, 0);
  run(0.1);
  int n = 0;
  for (const auto& f : replies()) n += f.type == p::MsgType::kTelemetry;
  EXPECT_NEAR(n, 25, 1);
  m.rate_hz = 5000.0f;  // above the impedance rate
  send(wire(p::MsgType::kSetTelemetry, 3, m));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kOutOfRange));
}

TEST_F(FirmwareTest, ParameterRegistersFollowTheFieldTable) {
  handshake();
  const qdd::ConfigField<float>* f = qdd::find_config_field<float>("control.safe_damping");
  ASSERT_NE(f, nullptr);
  std::size_t count = 0;
  const qdd::ConfigField<float>* fields = qdd::config_fields<float>(&count);
  const std::uint16_t reg = static_cast<std::uint16_t>(f - fields);
  p::ParamMsg m;
  m.reg = reg;
  m.value = 0.05f;
  const float q0 = app.controller().state().q[0];
  send(wire_empty(p::MsgType::kPing, 1));
  {
    p::Frame fr;
    p::Writer w(fr.payload, p::kMaxPayload);
    m.encode(w);
    fr.type = p::MsgType::kSetParam;
    fr.seq = 4;
    fr.length = static_cast<std::uint8_t>(w.size());
    std::vector<std::uint8_t> bytes(p::kMaxWire);
    std::size_t n = 0;
    p::encode_frame(fr, bytes.data(), bytes.size(), &n);
    bytes.resize(n);
    replies();
    send(bytes);
  }
  auto frames = replies();
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_EQ(frames[0].type, p::MsgType::kParamValue);
  p::ParamMsg back;
  p::Reader r(frames[0].payload, frames[0].length);
  ASSERT_TRUE(back.decode(r));
  EXPECT_EQ(back.reg, reg);
  EXPECT_FLOAT_EQ(back.value, 0.05f);
  EXPECT_FLOAT_EQ(app.controller().config().control.safe_damping, 0.05f);
  EXPECT_FLOAT_EQ(app.controller().state().q[0], q0);  // the encoder reference survived
  // A value breaking a rule is refused and nothing changes; an unknown register likewise.
  auto set = [&](std::uint16_t rg, float v) {
    p::Frame fr;
    p::Writer w(fr.payload, p::kMaxPayload);
    p::ParamMsg pm;
    pm.reg = rg;
    pm.value = v;
    pm.encode(w);
    fr.type = p::MsgType::kSetParam;
    fr.seq = 5;
    fr.length = static_cast<std::uint8_t>(w.size());
    std::vector<std::uint8_t> bytes(p::kMaxWire);
    std::size_t n = 0;
    p::encode_frame(fr, bytes.data(), bytes.size(), &n);
    bytes.resize(n);
    send(bytes);
    return last_ack(p::MsgType::kError);
  };
  EXPECT_EQ(set(reg, -1.0f).status, static_cast<std::uint8_t>(Status::kNegative));
  EXPECT_FLOAT_EQ(app.controller().config().control.safe_damping, 0.05f);
  EXPECT_EQ(set(static_cast<std::uint16_t>(count), 1.0f).status,
            static_cast<std::uint8_t>(Status::kUnknownField));
  // Not while a motion mode is active.
  send(wire(p::MsgType::kJointImpedance, 6, joint_cmd()));
  replies();
  EXPECT_EQ(set(reg, 0.03f).status, static_cast<std::uint8_t>(Status::kWrongMode));
}

TEST_F(FirmwareTest, TrajectoryRunsOnTheMcu) {
  handshake();
  p::TrajSegmentMsg seg;
  seg.kind = static_cast<std::uint8_t>(p::SegmentKind::kCircle);
  seg.duration = 0.5f;
  seg.point[0] = 0.0f;
  seg.point[1] = 0.06f;
  seg.radius = 0.02f;
  seg.angle0 = 0.0f;
  seg.angle1 = 6.2831853f;
  send(wire(p::MsgType::kTrajAppend, 2, seg));
  EXPECT_EQ(last_ack().status, 0);
  p::TrajStartMsg start;
  start.stiffness[0] = start.stiffness[1] = 100.0f;
  start.damping[0] = start.damping[1] = 1.0f;
  start.force_limit[0] = start.force_limit[1] = INFINITY;
  send(wire(p::MsgType::kTrajStart, 3, start));
  EXPECT_EQ(last_ack().status, 0);
  for (int i = 0; i < 10; ++i) {
    run(0.03);
    send(wire_empty(p::MsgType::kPing, 9));
    const qdd::Vec2<float> xd = app.controller().cartesian_command().x_d;
    EXPECT_NEAR((xd - qdd::Vec2<float>(0.0f, 0.06f)).norm(), 0.02f, 1e-4f);
  }
  run(0.3);
  EXPECT_FALSE(app.trajectory().running());
}

TEST_F(FirmwareTest, FullTransmitBufferDropsWholeFramesWithoutBlocking) {
  handshake();
  for (int i = 0; i < 2000; ++i) {
    const auto w = wire_empty(p::MsgType::kPing, static_cast<std::uint16_t>(i));
    app.receive(w.data(), w.size());  // no poll(): nothing drains
  }
  EXPECT_GT(app.counters().tx_dropped, 0u);
  EXPECT_LE(app.tx_pending(), qdd::firmware::kTxBufferSize);
  app.poll();
  const auto frames = replies();
  for (const auto& f : frames) EXPECT_EQ(f.type, p::MsgType::kPong);
}

TEST_F(FirmwareTest, JointBeyondItsLimitTripsTheSafeState) {
  place_at(-0.3f, 0.8f);  // 0.3 rad below finger.theta1_min: past the 0.15 rad margin
  handshake();
  p::JointImpedanceMsg m = joint_cmd();
  send(wire(p::MsgType::kJointImpedance, 5, m));
  EXPECT_EQ(last_ack().status, 0);
  run(0.002);
  EXPECT_EQ(app.firmware_faults() & qdd::kFwFaultJointLimit, qdd::kFwFaultJointLimit);
  EXPECT_TRUE(app.in_safe_state());
  EXPECT_EQ(app.controller().joint_command().stiffness[0], 0.0f);
  p::Telemetry t;
  app.fill_telemetry(&t);
  EXPECT_EQ(t.faults & qdd::kFwFaultJointLimit, qdd::kFwFaultJointLimit);
  send(wire(p::MsgType::kJointImpedance, 6, m));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kFault));
}

TEST_F(FirmwareTest, OverTemperatureIsReportedAndBlocksMotion) {
  handshake();
  // 30 A measured: 1.5 R i^2 = 270 W into 40 J/K heats 55 K in about 8 s (winding model).
  hal.phase_a_current = 30.0f;
  bool hot = false;
  for (int k = 0; k < 40 && !hot; ++k) {
    run(0.5);
    send(wire_empty(p::MsgType::kPing, 3));
    hot = (app.controller().state().faults & qdd::kFaultOverTemperature) != 0;
  }
  ASSERT_TRUE(hot);
  EXPECT_GT(app.controller().state().temperature[0],
            app.controller().config().motor.max_temperature);
  p::Telemetry t;
  app.fill_telemetry(&t);
  EXPECT_EQ(t.faults & qdd::kFaultOverTemperature, qdd::kFaultOverTemperature);
  EXPECT_NEAR(t.at(TC::kTemperature)[0], app.controller().state().temperature[0], 0.01f);
  replies();
  send(wire(p::MsgType::kJointImpedance, 4, joint_cmd()));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kFault));
}

namespace {

std::vector<std::uint8_t> wire_raw(p::MsgType type, std::uint16_t seq,
                                   const std::vector<std::uint8_t>& payload) {
  p::Frame f;
  p::make_frame(type, seq, payload.data(), payload.size(), &f);
  std::vector<std::uint8_t> w(p::kMaxWire);
  std::size_t n = 0;
  p::encode_frame(f, w.data(), w.size(), &n);
  w.resize(n);
  return w;
}

std::vector<std::uint8_t> param_wire(bool set, std::uint16_t seq, std::uint16_t reg, float v) {
  p::ParamMsg m;
  m.reg = reg;
  m.value = v;
  p::GetParamMsg g;
  g.reg = reg;
  std::vector<std::uint8_t> payload(p::kParamSize);
  p::Writer w(payload.data(), payload.size());
  if (set)
    m.encode(w);
  else
    g.encode(w);
  payload.resize(w.size());
  return wire_raw(set ? p::MsgType::kSetParam : p::MsgType::kGetParam, seq, payload);
}

std::uint16_t register_of(const char* name) {
  std::size_t count = 0;
  const qdd::ConfigField<float>* fields = qdd::config_fields<float>(&count);
  return static_cast<std::uint16_t>(qdd::find_config_field<float>(name) - fields);
}

}  // namespace

// docs/protocol.md, "Replies": which refusals are an Ack with a status and which an Error, and
// which frames move ack_seq.
TEST_F(FirmwareTest, DispatchAnswersAsTheProtocolDocumentSays) {
  handshake();
  auto only = [&](p::MsgType type, std::uint16_t seq) {
    const auto frames = replies();
    EXPECT_EQ(frames.size(), 1u);
    p::AckMsg a;
    if (frames.size() == 1) {
      EXPECT_EQ(frames[0].type, type);
      EXPECT_EQ(frames[0].seq, seq);
      p::unpack(frames[0], &a);
    }
    return a;
  };
  // Wrong payload length, unknown type, a device->host type: Error bad_frame.
  send(wire_raw(p::MsgType::kJointImpedance, 10, std::vector<std::uint8_t>(23, 0)));
  EXPECT_EQ(only(p::MsgType::kError, 10).status, static_cast<std::uint8_t>(Status::kBadFrame));
  send(wire_raw(static_cast<p::MsgType>(0x7F), 11, {}));
  EXPECT_EQ(only(p::MsgType::kError, 11).status, static_cast<std::uint8_t>(Status::kBadFrame));
  send(wire_raw(p::MsgType::kAck, 12, {0, 0, 0}));
  EXPECT_EQ(only(p::MsgType::kError, 12).status, static_cast<std::uint8_t>(Status::kBadFrame));
  // Ping: Pong echoes up to 16 bytes; 17 is an Error.
  const std::vector<std::uint8_t> echo = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  send(wire_raw(p::MsgType::kPing, 13, echo));
  {
    const auto frames = replies();
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].type, p::MsgType::kPong);
    EXPECT_EQ(std::vector<std::uint8_t>(frames[0].payload, frames[0].payload + frames[0].length),
              echo);
  }
  std::vector<std::uint8_t> long_ping(17, 7);
  send(wire_raw(p::MsgType::kPing, 14, long_ping));
  EXPECT_EQ(only(p::MsgType::kError, 14).status, static_cast<std::uint8_t>(Status::kBadFrame));
  // A command's refusal is an Ack with the status; ack_seq does not move.
  p::Telemetry t;
  p::CartesianImpedanceMsg far;
  far.x_d[0] = 5.0f;  // 5 m: beyond l1 + l2
  far.stiffness[0] = far.stiffness[1] = 100.0f;
  send(wire(p::MsgType::kCartesianImpedance, 15, far));
  EXPECT_EQ(only(p::MsgType::kAck, 15).status, static_cast<std::uint8_t>(Status::kUnreachable));
  app.fill_telemetry(&t);
  EXPECT_EQ(t.ack_seq, 0);
  // GetParam / SetParam refusals are Errors with the register's low byte as detail.
  std::size_t count = 0;
  qdd::config_fields<float>(&count);
  send(param_wire(false, 16, static_cast<std::uint16_t>(0x0100 + count), 0.0f));
  p::AckMsg e = only(p::MsgType::kError, 16);
  EXPECT_EQ(e.status, static_cast<std::uint8_t>(Status::kUnknownField));
  EXPECT_EQ(e.detail, static_cast<std::uint8_t>(count & 0xFF));
  const std::uint16_t damping = register_of("control.safe_damping");
  send(param_wire(true, 17, damping, -1.0f));
  e = only(p::MsgType::kError, 17);
  EXPECT_EQ(e.status, static_cast<std::uint8_t>(Status::kNegative));
  EXPECT_EQ(e.detail, damping & 0xFF);
  // GetParam answers without moving ack_seq; an applied SetParam moves it.
  send(param_wire(false, 18, damping, 0.0f));
  EXPECT_EQ(replies().at(0).type, p::MsgType::kParamValue);
  app.fill_telemetry(&t);
  EXPECT_EQ(t.ack_seq, 0);
  send(param_wire(true, 19, damping, 0.04f));
  EXPECT_EQ(replies().at(0).type, p::MsgType::kParamValue);
  app.fill_telemetry(&t);
  EXPECT_EQ(t.ack_seq, 19);
  // An applied command moves it; Hello and ClearFaults leave the mode as it was.
  send(wire(p::MsgType::kJointImpedance, 20, joint_cmd()));
  EXPECT_EQ(only(p::MsgType::kAck, 20).status, 0);
  app.fill_telemetry(&t);
  EXPECT_EQ(t.ack_seq, 20);
  p::Hello h;
  h.session_id = 5;
  send(wire(p::MsgType::kHello, 21, h));
  EXPECT_EQ(replies().at(0).type, p::MsgType::kHelloReply);
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kJoint);
  EXPECT_EQ(app.session_id(), 5u);
  send(wire_empty(p::MsgType::kClearFaults, 22));
  EXPECT_EQ(only(p::MsgType::kAck, 22).status, 0);
  EXPECT_EQ(app.controller().state().mode, qdd::ControlMode::kJoint);
}

// SetParam control.impedance_rate 500 Hz: foc_period() doubles, telemetry (asked at 1 kHz:
// divider round(500 / 1000) -> 1) comes every 2 ms of device time, and q_dot is right for an
// encoder turning at a constant 3 rad/s when the caller ticks at the new foc_period().
TEST_F(FirmwareTest, ImpedanceRateChangeRepacesTicksTelemetryAndVelocity) {
  handshake();
  p::SetTelemetryMsg tel;
  tel.rate_hz = 1000.0f;
  send(wire(p::MsgType::kSetTelemetry, 2, tel));
  EXPECT_EQ(last_ack().status, 0);
  send(param_wire(true, 3, register_of("control.impedance_rate"), 500.0f));
  ASSERT_EQ(replies().at(0).type, p::MsgType::kParamValue);
  EXPECT_FLOAT_EQ(app.foc_period(), 1.0f / 2500.0f);
  EXPECT_EQ(app.telemetry_divider(), 1u);
  const double omega = 3.0;  // rad/s on both motors
  double t = 0, q0[2] = {0, 0};
  std::uint32_t raw0[2] = {hal.raw[0], hal.raw[1]};
  for (int m = 0; m < 2; ++m) q0[m] = raw0[m] / 16384.0 * 2 * qdd::kPi<double>;
  while (t < 0.2) {
    const float dt = app.foc_period();
    t += dt;
    hal.now_us = static_cast<std::uint32_t>(std::lround(t * 1e6));
    for (int m = 0; m < 2; ++m)
      hal.raw[m] = static_cast<std::uint32_t>(
                       std::lround((q0[m] + omega * t) / (2 * qdd::kPi<double>) * 16384.0)) %
                   16384u;
    app.foc_tick();
    app.poll();
  }
  std::vector<std::uint32_t> times;
  p::Telemetry last;
  for (const p::Frame& f : replies())
    if (f.type == p::MsgType::kTelemetry && p::unpack(f, &last)) times.push_back(last.time_us);
  ASSERT_GT(times.size(), 90u);
  for (std::size_t i = 1; i < times.size(); ++i) EXPECT_NEAR(times[i] - times[i - 1], 2000.0, 1.0);
  // One count (0.38 mrad) per 2 ms is 0.19 rad/s of quantisation, filtered.
  EXPECT_NEAR(last.at(TC::kQDot)[0], omega, 0.1);
  EXPECT_NEAR(last.at(TC::kQDot)[1], omega, 0.1);
}

// A path of 20 segments through the 8-slot ring over the protocol: the host appends while
// Telemetry.trajectory_free shows room; a full ring refuses with buffer_too_small (an Ack).
TEST_F(FirmwareTest, TrajectoryStreamsThroughTheProtocol) {
  handshake();
  p::SetTelemetryMsg tel;
  tel.rate_hz = 1000.0f;
  send(wire(p::MsgType::kSetTelemetry, 2, tel));
  replies();
  run(0.002);
  const qdd::Vec2<float> x0 = app.report().x;
  auto segment = [&](int i) {
    p::TrajSegmentMsg s;
    s.kind = static_cast<std::uint8_t>(p::SegmentKind::kHold);
    s.duration = 0.01f;
    s.point[0] = x0[0] + 1e-3f * static_cast<float>(i);
    s.point[1] = x0[1];
    return s;
  };
  std::uint16_t seq = 10;
  int next = 0;
  for (; next < 8; ++next) {
    send(wire(p::MsgType::kTrajAppend, seq++, segment(next)));
    EXPECT_EQ(last_ack().status, 0);
  }
  send(wire(p::MsgType::kTrajAppend, seq++, segment(next)));
  EXPECT_EQ(last_ack().status, static_cast<std::uint8_t>(Status::kBufferTooSmall));
  p::TrajStartMsg start;
  start.stiffness[0] = start.stiffness[1] = 100.0f;
  start.force_limit[0] = start.force_limit[1] = INFINITY;
  send(wire(p::MsgType::kTrajStart, seq++, start));
  EXPECT_EQ(last_ack().status, 0);
  std::vector<float> targets;
  for (int tick = 0; tick < 300; ++tick) {
    run(0.001);
    p::Telemetry t;
    for (const p::Frame& f : replies())
      if (f.type == p::MsgType::kTelemetry) p::unpack(f, &t);
    targets.push_back(app.controller().cartesian_command().x_d[0]);
    for (int room = t.trajectory_free; room > 0 && next < 20; --room, ++next) {
      send(wire(p::MsgType::kTrajAppend, seq++, segment(next)));
      EXPECT_EQ(last_ack().status, 0);
    }
  }
  EXPECT_EQ(next, 20);
  EXPECT_FALSE(app.trajectory().running());
  // Every segment's point was the target for its 10 ms, in order.
  for (int i = 0; i < 20; ++i) {
    const float want = x0[0] + 1e-3f * static_cast<float>(i);
    const auto hits = std::count_if(targets.begin(), targets.end(),
                                    [&](float v) { return std::fabs(v - want) < 1e-6f; });
    EXPECT_GE(hits, 9) << "segment " << i;
  }
}

// A re-sent command (same seq) whose first copy was applied is answered again and applied
// once: a trajectory segment takes one slot, however often it arrives. A refused command's seq
// is not remembered (its repeat is judged again), a new session forgets every seq, and the
// window holds kSeqWindow seqs.
TEST_F(FirmwareTest, RepeatsOfAnAppliedSeqAreAnsweredAndAppliedOnce) {
  handshake();
  const qdd::Vec2<float> x0 = app.report().x;
  p::TrajSegmentMsg s;
  s.kind = static_cast<std::uint8_t>(p::SegmentKind::kHold);
  s.duration = 0.01f;
  s.point[0] = x0[0];
  s.point[1] = x0[1];
  const auto seg = wire(p::MsgType::kTrajAppend, 40, s);
  for (int k = 0; k < 3; ++k) {
    send(seg);
    const p::AckMsg a = last_ack();
    EXPECT_EQ(a.status, 0);
    EXPECT_EQ(a.command, static_cast<std::uint8_t>(p::MsgType::kTrajAppend));
  }
  EXPECT_EQ(app.trajectory().size(), 1u);
  EXPECT_EQ(app.counters().rx_duplicate, 2u);
  EXPECT_EQ(app.ack_seq(), 40);
  // A refusal is not remembered: the same seq is judged again (and refused again).
  p::TrajSegmentMsg bad = s;
  bad.duration = -1.0f;
  const auto refused = wire(p::MsgType::kTrajAppend, 41, bad);
  send(refused);
  EXPECT_NE(last_ack().status, 0);
  send(refused);
  EXPECT_NE(last_ack().status, 0);
  EXPECT_EQ(app.counters().rx_duplicate, 2u);
  // Seqs within the window stay known, older ones fall out of it.
  for (std::uint16_t q = 42; q < 42 + qdd::firmware::kSeqWindow; ++q) {
    send(wire_empty(p::MsgType::kTrajClear, q));
    EXPECT_EQ(last_ack().status, 0);
  }
  EXPECT_EQ(app.counters().rx_duplicate, 2u);
  send(wire_empty(p::MsgType::kTrajClear, 42 + 1));  // inside: a repeat
  last_ack();
  EXPECT_EQ(app.counters().rx_duplicate, 3u);
  send(seg);  // seq 40 is 33 behind the newest: out of the window, applied as new
  EXPECT_EQ(last_ack().status, 0);
  EXPECT_EQ(app.trajectory().size(), 1u);  // the ring was cleared, now holds it again
  EXPECT_EQ(app.counters().rx_duplicate, 3u);
  // A new session forgets the old seqs.
  handshake();
  send(wire_empty(p::MsgType::kTrajClear, 42 + 2));
  last_ack();
  EXPECT_EQ(app.counters().rx_duplicate, 3u);
  EXPECT_EQ(app.ack_seq(), 42 + 2);
}

// GetStats answers with the rates achieved on the HAL's clock: the scripted clock runs the FOC
// tick every 200 us, so 5000 Hz FOC and 1000 Hz impedance, and with ticks every 400 us half.
TEST_F(FirmwareTest, StatsReportTheAchievedRatesAndCounters) {
  handshake();
  auto stats = [&]() {
    send(wire_empty(p::MsgType::kGetStats, 7));
    p::StatsMsg m;
    for (const p::Frame& f : replies())
      if (f.type == p::MsgType::kStats) {
        EXPECT_TRUE(p::unpack(f, &m));
      }
    return m;
  };
  EXPECT_EQ(stats().foc_rate, 0.0f);  // not a second yet
  run(1.1);
  p::StatsMsg m = stats();
  EXPECT_NEAR(m.foc_rate, 5000.0f, 1.0f);
  EXPECT_NEAR(m.impedance_rate, 1000.0f, 0.2f);
  EXPECT_GE(m.rx_ok, 2u);
  EXPECT_EQ(m.watchdog_trips, 0u);
  for (int i = 0; i < 6000; ++i) {  // a board that manages only every other tick
    hal.now_us += 400;
    app.foc_tick();
    app.poll();
  }
  m = stats();
  EXPECT_NEAR(m.foc_rate, 2500.0f, 1.0f);
  EXPECT_NEAR(m.impedance_rate, 500.0f, 0.2f);
  EXPECT_EQ(app.counters().rx_duplicate, 0u);  // GetStats is never taken for a repeat
}
