// The finger firmware's protocol handling over a scripted HAL: handshake, commands applied and
// acked or refused, bad frames counted and never applied, a full transmit buffer, the replies
// docs/protocol.md describes, and repeats of an applied seq.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "firmware_testing.hpp"

namespace p = qdd::protocol;
using TC = qdd::protocol::TelemetryColumn;
using qdd::Status;
using qdd::firmware_testing::FirmwareTest;
using qdd::firmware_testing::param_wire;
using qdd::firmware_testing::register_of;
using qdd::firmware_testing::wire;
using qdd::firmware_testing::wire_empty;
using qdd::firmware_testing::wire_raw;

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

// docs/protocol.md, "Replies": which refusals are an Ack with a status and which an Error, and
// which frames move ack_seq.
// (77 lines: one walk through that section in its order, each step on the state the last left.)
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
