// AppPort (cpp/src/port/finger_port.hpp): the port of a firmware app in this process, driven
// directly on the firmware tests' scripted HAL. A command through the port is the app's own
// command (the one its protocol server applies for the message: the same state results), its
// state reads back from the app, a refusal comes back as the app's status and changes nothing,
// and paths go through the owner's feeder as given.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "firmware_testing.hpp"
#include "port/finger_port.hpp"

namespace p = qdd::protocol;
using qdd::ControlMode;
using qdd::Status;
using qdd::Vec2;
using qdd::firmware_testing::FirmwareTest;
using qdd::firmware_testing::register_of;
using qdd::firmware_testing::ScriptedHal;
using qdd::firmware_testing::wire;
using qdd::port::AppPort;
using qdd::port::Failure;
using qdd::port::Outcome;

namespace {

// The fixture's app behind an AppPort whose feeder appends the segments to the app's ring and
// starts it (what sim::DirectHost does for a path that fits), counting the calls.
class AppPortTest : public FirmwareTest {
 protected:
  AppPortTest()
      : port(&app,
             [this](const qdd::TrajectorySegment<float>* s, std::size_t n,
                    const qdd::firmware::TrajectoryGains& g, bool loop) {
               ++follows;
               for (std::size_t k = 0; k < n; ++k) {
                 const Status st = app.trajectory_append(s[k]);
                 if (st != Status::kOk) return st;
               }
               return app.trajectory_start(g, loop);
             },
             [this] {
               ++stops;
               return app.trajectory_clear();
             }) {}
  static void expect_refused(const Outcome& o, Status why) {
    EXPECT_FALSE(o.ok());
    EXPECT_EQ(o.failure, Failure::kRefused);
    EXPECT_EQ(o.status, why);
    EXPECT_TRUE(o.error.empty());  // in process there is no link to fail
  }
  static qdd::JointImpedanceCommand<float> joint() {
    qdd::JointImpedanceCommand<float> c;
    c.theta_d = Vec2<float>(1.0f, 0.8f);
    c.stiffness = Vec2<float>(0.5f, 0.5f);
    c.damping = Vec2<float>(0.01f, 0.01f);
    return c;
  }
  static qdd::CartesianImpedanceCommand<float> cartesian() {
    qdd::CartesianImpedanceCommand<float> c;
    c.x_d = Vec2<float>(0.01f, 0.07f);
    c.stiffness = Vec2<float>(200.0f, 300.0f);
    c.damping = Vec2<float>(2.0f, 3.0f);
    c.force_limit = Vec2<float>(4.0f, 5.0f);
    return c;
  }
  AppPort port;
  int follows = 0, stops = 0;
};

}  // namespace

TEST_F(AppPortTest, CommandsAreTheAppsAndItsStateReadsBack) {
  EXPECT_FALSE(port.remote());
  EXPECT_TRUE(port.who().empty());
  EXPECT_EQ(&port.app(), &app);
  Outcome o = port.set_joint_impedance(joint());
  EXPECT_TRUE(o.ok());
  EXPECT_EQ(o.status, Status::kOk);
  EXPECT_EQ(app.controller().state().mode, ControlMode::kJoint);
  EXPECT_EQ(app.controller().joint_command().stiffness, joint().stiffness);
  EXPECT_EQ(app.controller().joint_command().damping, joint().damping);
  run(0.001);  // the referenced encoders give back the placed pose (one count = 0.38 mrad)
  EXPECT_NEAR(app.controller().state().theta[0], 1.0f, 1e-3f);
  EXPECT_NEAR(app.controller().state().theta[1], 0.8f, 1e-3f);

  ASSERT_TRUE(port.set_cartesian_impedance(cartesian()).ok());
  EXPECT_EQ(app.controller().state().mode, ControlMode::kCartesian);
  EXPECT_EQ(app.controller().cartesian_command().x_d, cartesian().x_d);
  EXPECT_EQ(app.controller().cartesian_command().force_limit, cartesian().force_limit);

  ASSERT_TRUE(port.set_motor_currents(Vec2<float>(1.5f, -0.5f)).ok());
  run(0.002);
  EXPECT_EQ(app.controller().state().mode, ControlMode::kCurrent);
  // The references are the requested currents (float rounding of kt * i / kt only).
  EXPECT_NEAR(app.controller().state().iq_ref[0], 1.5f, 1e-6f);
  EXPECT_NEAR(app.controller().state().iq_ref[1], -0.5f, 1e-6f);

  qdd::StiffnessTrigger<float> t;
  t.then = cartesian();
  EXPECT_TRUE(port.arm_trigger(t).ok());
  EXPECT_TRUE(port.disarm_trigger().ok());
  ASSERT_TRUE(port.set_idle().ok());
  EXPECT_EQ(app.controller().state().mode, ControlMode::kIdle);
  EXPECT_EQ(port.faults(), 0);
}

// The same commands as protocol messages to a second app on its own HAL: the port and the
// protocol server leave the two controllers with the same commands.
TEST_F(AppPortTest, ACommandThroughThePortIsWhatItsMessageDoes) {
  ScriptedHal other_hal;
  qdd::firmware::FingerApp other;
  ASSERT_EQ(other.init(&other_hal, qdd::HandConfig<float>{}, 1), Status::kOk);
  // Referenced as the fixture's place_at(1.0, 0.8) references its app: q = G^-1 theta.
  other_hal.raw[0] = hal.raw[0];
  other_hal.raw[1] = hal.raw[1];
  other.set_encoder_reference(other_hal.raw,
                              Vec2<float>(2.57f * (1.0f + 0.8f), 2.57f * (0.8f - 1.0f)));
  auto deliver = [&](const std::vector<std::uint8_t>& w) {
    other_hal.in.insert(other_hal.in.end(), w.begin(), w.end());
    other.poll();
  };
  p::Hello h;
  deliver(wire(p::MsgType::kHello, 1, h));
  const qdd::CartesianImpedanceCommand<float> c = cartesian();
  p::CartesianImpedanceMsg m;
  for (int i = 0; i < 2; ++i) {
    m.x_d[i] = c.x_d[i];
    m.stiffness[i] = c.stiffness[i];
    m.damping[i] = c.damping[i];
    m.force_limit[i] = c.force_limit[i];
  }
  deliver(wire(p::MsgType::kCartesianImpedance, 2, m));
  ASSERT_TRUE(port.set_cartesian_impedance(c).ok());
  EXPECT_EQ(other.controller().state().mode, app.controller().state().mode);
  const auto& a = app.controller().cartesian_command();
  const auto& b = other.controller().cartesian_command();
  EXPECT_EQ(a.x_d, b.x_d);
  EXPECT_EQ(a.stiffness, b.stiffness);
  EXPECT_EQ(a.damping, b.damping);
  EXPECT_EQ(a.force_limit, b.force_limit);
  // A message the server refuses, the port refuses with the status the server acked.
  m.stiffness[0] = -1.0f;
  other_hal.out.clear();
  deliver(wire(p::MsgType::kCartesianImpedance, 3, m));
  qdd::CartesianImpedanceCommand<float> bad = c;
  bad.stiffness[0] = -1.0f;
  const Outcome o = port.set_cartesian_impedance(bad);
  p::FrameReader r;
  p::Frame f;
  Status e;
  p::AckMsg ack;
  for (std::uint8_t byte : other_hal.out)
    if (r.push(byte, &f, &e) == p::FrameReader::Result::kFrame && f.type == p::MsgType::kAck)
      p::unpack(f, &ack);
  EXPECT_EQ(static_cast<std::uint8_t>(o.status), ack.status);
  expect_refused(o, Status::kNegative);
}

TEST_F(AppPortTest, ARefusedCommandReturnsItsStatusAndChangesNothing) {
  ASSERT_TRUE(port.set_joint_impedance(joint()).ok());
  qdd::JointImpedanceCommand<float> bad = joint();
  bad.damping[0] = -1.0f;
  bad.stiffness[1] = 7.0f;
  expect_refused(port.set_joint_impedance(bad), Status::kNegative);
  EXPECT_EQ(app.controller().joint_command().stiffness, joint().stiffness);
  EXPECT_EQ(app.controller().joint_command().damping, joint().damping);
  // A fingertip 5 m out is beyond l1 + l2; the mode stays.
  qdd::CartesianImpedanceCommand<float> far = cartesian();
  far.x_d = Vec2<float>(5.0f, 0.0f);
  expect_refused(port.set_cartesian_impedance(far), Status::kUnreachable);
  EXPECT_EQ(app.controller().state().mode, ControlMode::kJoint);
  // Currents beyond motor.max_current (8 A) or NaN.
  const float limit = app.config().motor.max_current;
  expect_refused(port.set_motor_currents(Vec2<float>(limit * 1.001f, 0.0f)), Status::kOutOfRange);
  expect_refused(port.set_motor_currents(Vec2<float>(NAN, 0.0f)), Status::kNotFinite);
  EXPECT_EQ(app.controller().state().mode, ControlMode::kJoint);
  // Registers are written only while idle; the value stays as it was.
  const std::uint16_t reg = register_of("control.safe_damping");
  const float before = app.config().control.safe_damping;
  float v = before * 2.0f;
  expect_refused(port.set_param(reg, &v), Status::kWrongMode);
  EXPECT_EQ(app.config().control.safe_damping, before);
  expect_refused(port.start_calibration(qdd::firmware::CalibrationSettings{}), Status::kWrongMode);
  EXPECT_FALSE(app.calibrating());
  EXPECT_EQ(app.counters().commands_applied, 1u);
}

TEST_F(AppPortTest, RegistersReadAndWriteWhileIdle) {
  const std::uint16_t reg = register_of("control.safe_damping");
  float v = 0.05f;
  ASSERT_TRUE(port.set_param(reg, &v).ok());
  EXPECT_EQ(v, 0.05f);  // what the finger holds
  EXPECT_EQ(app.config().control.safe_damping, 0.05f);
  float got = 0.0f;
  ASSERT_TRUE(port.get_param(reg, &got).ok());
  EXPECT_EQ(got, 0.05f);
  v = -1.0f;
  expect_refused(port.set_param(reg, &v), Status::kNegative);
  EXPECT_EQ(app.config().control.safe_damping, 0.05f);
  std::size_t count = 0;
  qdd::config_fields<float>(&count);
  expect_refused(port.get_param(static_cast<std::uint16_t>(count), &got), Status::kUnknownField);
}

// No heartbeat for longer than control.watchdog_timeout in a motion mode: the app's safe state,
// seen through the port's faults(); motion refused with kFault until clear_faults.
TEST_F(AppPortTest, FaultsAreTheAppsAndClearFaultsClearsThem) {
  ASSERT_TRUE(port.set_joint_impedance(joint()).ok());
  run(1.1 * app.config().control.watchdog_timeout + 0.002);
  ASSERT_TRUE(app.in_safe_state());
  EXPECT_EQ(port.faults(), app.faults());
  EXPECT_EQ(port.faults() & qdd::kFwFaultWatchdog, qdd::kFwFaultWatchdog);
  expect_refused(port.set_joint_impedance(joint()), Status::kFault);
  EXPECT_EQ(app.controller().joint_command().stiffness, Vec2<float>(0.0f, 0.0f));  // damped only
  ASSERT_TRUE(port.clear_faults().ok());
  EXPECT_EQ(port.faults(), 0);
  EXPECT_TRUE(port.set_joint_impedance(joint()).ok());
  EXPECT_FALSE(app.in_safe_state());
}

TEST_F(AppPortTest, PathsGoThroughTheOwnersFeederAsGiven) {
  run(0.002);
  const Vec2<float> x0 = app.report().x;
  std::vector<qdd::TrajectorySegment<float>> path(3);
  for (std::size_t i = 0; i < path.size(); ++i) {
    path[i].kind = qdd::TrajectorySegmentKind::kHold;
    path[i].duration = 0.01f;
    path[i].point = x0 + Vec2<float>(1e-3f * static_cast<float>(i), 0.0f);
  }
  qdd::firmware::TrajectoryGains g;
  g.stiffness = Vec2<float>(100.0f, 100.0f);
  ASSERT_TRUE(port.follow(path.data(), path.size(), g, false).ok());
  EXPECT_EQ(follows, 1);
  EXPECT_TRUE(app.trajectory().running());
  EXPECT_EQ(app.trajectory().size(), path.size());
  EXPECT_EQ(app.controller().state().mode, ControlMode::kCartesian);
  ASSERT_TRUE(port.stop_trajectory().ok());
  EXPECT_EQ(stops, 1);
  EXPECT_FALSE(app.trajectory().running());
  // The feeder's refusal is the port's: a segment of negative duration.
  path[1].duration = -1.0f;
  const Outcome o = port.follow(path.data(), path.size(), g, false);
  EXPECT_EQ(follows, 2);
  EXPECT_EQ(o.failure, Failure::kRefused);
  EXPECT_NE(o.status, Status::kOk);
  EXPECT_FALSE(app.trajectory().running());
}
