// The finger firmware's rates and registers over a scripted HAL: the telemetry rate, parameter
// registers by the field table, a change of the impedance rate, and the achieved rates it reports.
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

// (62 lines: a write, its read-back and its refusals on one register, in the order a host meets
// them.)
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
