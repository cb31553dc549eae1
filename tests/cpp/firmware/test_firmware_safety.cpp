// The finger firmware's safe state over a scripted HAL: the watchdog (tripping, latching, fed by
// pings), a joint beyond its limit and over-temperature.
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
