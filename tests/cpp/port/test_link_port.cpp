// LinkPort (cpp/src/port/link_port.hpp): the port of a finger over its serial link, against the
// firmware app at the other end of a real pseudo-terminal (the serial tests' PtyDevice). Each
// command travels as its message and the device applies it; a refusal is the device's status
// and changes nothing there; a closed link or a vanished device is a failure of the link, named.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "port/link_port.hpp"
#include "pty_device.hpp"
#include "serial/finger_link.hpp"

using qdd::ControlMode;
using qdd::Status;
using qdd::Vec2;
using qdd::firmware::FingerApp;
using qdd::port::Failure;
using qdd::port::LinkPort;
using qdd::port::Outcome;
using qdd::serial::FingerLink;
using qdd::serial::LinkStatus;
using qdd::serial_testing::PtyDevice;

namespace {

// The PtyDevice's joint pose (its encoder reference): theta = (1.8, -0.2) rad.
qdd::JointImpedanceCommand<float> joint() {
  qdd::JointImpedanceCommand<float> c;
  c.theta_d = Vec2<float>(1.8f, -0.2f);
  c.stiffness = Vec2<float>(0.5f, 0.5f);
  c.damping = Vec2<float>(0.01f, 0.02f);
  return c;
}

std::uint16_t register_of(const char* name) {
  std::size_t count = 0;
  const qdd::ConfigField<float>* fields = qdd::config_fields<float>(&count);
  return static_cast<std::uint16_t>(qdd::find_config_field<float>(name) - fields);
}

void expect_refused(const Outcome& o, Status why) {
  EXPECT_FALSE(o.ok());
  EXPECT_EQ(o.failure, Failure::kRefused);
  EXPECT_EQ(o.status, why);
}

class LinkPortTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ASSERT_EQ(link.open(dev.path(), qdd::serial::LinkOptions{}, qdd::HandConfig<float>{}, &error),
              LinkStatus::kOk)
        << error;
  }
  void TearDown() override { link.close(); }
  // The report after the device applied the port's last command (its ack_seq in telemetry).
  qdd::serial::FingerSample applied() {
    qdd::serial::FingerSample s;
    EXPECT_EQ(link.wait_ack_seq(port.last_seq(), 1.0, &s), LinkStatus::kOk);
    return s;
  }
  PtyDevice dev;
  FingerLink link;
  LinkPort port{&link, [this] { return "left finger (" + dev.path() + ")"; }};
};

}  // namespace

TEST_F(LinkPortTest, CommandsTravelAsTheirMessagesAndTheDeviceAppliesThem) {
  EXPECT_TRUE(port.remote());
  EXPECT_EQ(port.who(), "left finger (" + dev.path() + ")");
  ASSERT_TRUE(port.set_joint_impedance(joint()).ok());
  EXPECT_EQ(applied().report.mode, ControlMode::kJoint);
  // float32 on the wire: the device holds exactly what was sent.
  dev.with_app([](const FingerApp& app) {
    EXPECT_EQ(app.controller().joint_command().theta_d, joint().theta_d);
    EXPECT_EQ(app.controller().joint_command().damping, joint().damping);
    return 0;
  });

  qdd::CartesianImpedanceCommand<float> c;
  c.x_d = Vec2<float>(0.01f, 0.07f);
  c.stiffness = Vec2<float>(200.0f, 300.0f);
  c.damping = Vec2<float>(2.0f, 3.0f);
  c.force_limit = Vec2<float>(4.0f, 5.0f);
  ASSERT_TRUE(port.set_cartesian_impedance(c).ok());
  EXPECT_EQ(applied().report.mode, ControlMode::kCartesian);
  dev.with_app([&](const FingerApp& app) {
    EXPECT_EQ(app.controller().cartesian_command().x_d, c.x_d);
    EXPECT_EQ(app.controller().cartesian_command().stiffness, c.stiffness);
    EXPECT_EQ(app.controller().cartesian_command().force_limit, c.force_limit);
    return 0;
  });

  ASSERT_TRUE(port.set_motor_currents(Vec2<float>(0.3f, -0.2f)).ok());
  EXPECT_EQ(applied().report.mode, ControlMode::kCurrent);
  EXPECT_EQ(dev.with_app([](const FingerApp& app) { return app.controller().current_command(); }),
            Vec2<float>(0.3f, -0.2f));

  qdd::StiffnessTrigger<float> t;
  t.then = c;
  EXPECT_TRUE(port.arm_trigger(t).ok());
  EXPECT_TRUE(port.disarm_trigger().ok());
  ASSERT_TRUE(port.set_idle().ok());
  EXPECT_EQ(applied().report.mode, ControlMode::kIdle);
  EXPECT_EQ(dev.mode(), ControlMode::kIdle);
  EXPECT_EQ(port.faults(), 0);
}

TEST_F(LinkPortTest, ARefusalIsTheDevicesStatusAndChangesNothing) {
  ASSERT_TRUE(port.set_joint_impedance(joint()).ok());
  applied();
  qdd::JointImpedanceCommand<float> bad = joint();
  bad.damping[0] = -1.0f;
  bad.stiffness[1] = 7.0f;
  expect_refused(port.set_joint_impedance(bad), Status::kNegative);
  qdd::CartesianImpedanceCommand<float> far;
  far.x_d = Vec2<float>(5.0f, 0.0f);  // beyond l1 + l2
  expect_refused(port.set_cartesian_impedance(far), Status::kUnreachable);
  const std::uint16_t reg = register_of("control.safe_damping");
  float v = 0.05f;
  expect_refused(port.set_param(reg, &v), Status::kWrongMode);  // not while it drives
  dev.with_app([&](const FingerApp& app) {
    EXPECT_EQ(app.controller().state().mode, ControlMode::kJoint);
    EXPECT_EQ(app.controller().joint_command().stiffness, joint().stiffness);
    EXPECT_EQ(app.controller().joint_command().damping, joint().damping);
    EXPECT_NE(app.config().control.safe_damping, 0.05f);
    return 0;
  });
}

TEST_F(LinkPortTest, RegistersReadAndWriteWhileIdle) {
  const std::uint16_t reg = register_of("control.safe_damping");
  float v = 0.05f;
  ASSERT_TRUE(port.set_param(reg, &v).ok());
  EXPECT_EQ(v, 0.05f);
  EXPECT_EQ(dev.with_app([](const FingerApp& app) { return app.config().control.safe_damping; }),
            0.05f);
  float got = 0.0f;
  ASSERT_TRUE(port.get_param(reg, &got).ok());
  EXPECT_EQ(got, 0.05f);
  v = -1.0f;
  expect_refused(port.set_param(reg, &v), Status::kNegative);
  std::size_t count = 0;
  qdd::config_fields<float>(&count);
  expect_refused(port.get_param(static_cast<std::uint16_t>(count), &got), Status::kUnknownField);
}

// Three holds of 10 ms by the fingertip: played on the device and done; stop empties the ring.
TEST_F(LinkPortTest, FollowPlaysAPathOnTheDevice) {
  qdd::serial::FingerSample s;
  ASSERT_EQ(link.wait_device_time(0.01, 1.0), LinkStatus::kOk);
  ASSERT_TRUE(link.latest(&s));
  std::vector<qdd::TrajectorySegment<float>> path(3);
  for (std::size_t i = 0; i < path.size(); ++i) {
    path[i].kind = qdd::TrajectorySegmentKind::kHold;
    path[i].duration = 0.01f;
    path[i].point = s.report.x + Vec2<float>(1e-4f * static_cast<float>(i), 0.0f);
  }
  qdd::firmware::TrajectoryGains g;
  g.stiffness = Vec2<float>(50.0f, 50.0f);
  const Outcome o = port.follow(path.data(), path.size(), g, false);
  ASSERT_TRUE(o.ok()) << o.error;
  EXPECT_EQ(o.segment, -1);
  ASSERT_EQ(link.wait_device_time(s.device_time + 0.1, 2.0), LinkStatus::kOk);
  ASSERT_TRUE(link.latest(&s));
  EXPECT_EQ(s.report.flags & qdd::kReportTrajectory, 0);  // played to its end
  EXPECT_NEAR(s.report.x_desired[0], path.back().point[0], 1e-6f);
  EXPECT_TRUE(port.stop_trajectory().ok());
  // A looping path must fit the ring (8 slots): refused before anything is appended.
  path.resize(9, path.back());
  const Outcome loop = port.follow(path.data(), path.size(), g, true);
  expect_refused(loop, Status::kBufferTooSmall);
  EXPECT_EQ(dev.with_app([](const FingerApp& app) { return app.trajectory().size(); }), 0u);
}

// Closing the link leaves the finger limp (FingerLink::close sends SetIdle); a command through
// the port afterwards is a disconnection and never reaches the device.
TEST_F(LinkPortTest, AClosedLinkIsDisconnectedAndNothingIsSent) {
  ASSERT_TRUE(port.set_joint_impedance(joint()).ok());
  applied();
  link.close();
  auto applied_count = [&] {
    return dev.with_app([](const FingerApp& app) { return app.counters().commands_applied; });
  };
  // The close's two frames (SetIdle, then SetTelemetry at rate 0) applied: the count is still.
  auto closed = [&] {
    return dev.with_app([](const FingerApp& app) {
      return app.controller().state().mode == ControlMode::kIdle && app.telemetry_divider() == 0;
    });
  };
  const auto t0 = std::chrono::steady_clock::now();
  while (!closed() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(closed());
  const std::uint32_t before = applied_count();
  const Outcome o = port.set_joint_impedance(joint());
  EXPECT_FALSE(o.ok());
  EXPECT_EQ(o.failure, Failure::kDisconnected);
  EXPECT_FALSE(o.error.empty());
  float v = 0.0f;
  EXPECT_EQ(port.get_param(register_of("control.safe_damping"), &v).failure,
            Failure::kDisconnected);
  EXPECT_EQ(port.set_idle().failure, Failure::kDisconnected);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // 20 device ticks
  EXPECT_EQ(applied_count(), before);
  EXPECT_EQ(dev.mode(), ControlMode::kIdle);
}

// The device closes its end: the port names the link's failure within a bounded time (the
// client's hang-up detection or, at worst, its request timeout), never a refusal or success.
TEST_F(LinkPortTest, AVanishedDeviceIsALinkFailureNotARefusal) {
  dev.vanish();
  const auto t0 = std::chrono::steady_clock::now();
  Outcome o;
  for (int i = 0; i < 50 && o.ok(); ++i) {
    o = port.set_idle();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(o.failure == Failure::kDisconnected || o.failure == Failure::kTimeout ||
              o.failure == Failure::kLost)
      << static_cast<int>(o.failure) << ": " << o.error;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

TEST(LinkPort, EveryLinkStatusHasItsFailure) {
  const struct {
    LinkStatus link;
    Failure failure;
  } table[] = {
      {LinkStatus::kOk, Failure::kNone},
      {LinkStatus::kOpenFailed, Failure::kLink},
      {LinkStatus::kDisconnected, Failure::kDisconnected},
      {LinkStatus::kTimeout, Failure::kTimeout},
      {LinkStatus::kVersionMismatch, Failure::kVersion},
      {LinkStatus::kRefused, Failure::kRefused},
      {LinkStatus::kBadReply, Failure::kLink},
      {LinkStatus::kSilent, Failure::kLost},
  };
  for (const auto& row : table) {
    const Outcome o = LinkPort::of(row.link, Status::kNegative, "why");
    EXPECT_EQ(o.failure, row.failure) << qdd::serial::link_status_name(row.link);
    EXPECT_EQ(o.ok(), row.link == LinkStatus::kOk);
    EXPECT_EQ(o.status, Status::kNegative);  // the device's status, kept as given
    EXPECT_EQ(o.error, "why");
  }
}
