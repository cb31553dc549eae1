// The host client (qdd_serial) against the firmware app (qdd_firmware_app) over a real
// pseudo-terminal, in C++ so that the sanitizer builds cover the client's threads: handshake,
// acknowledged commands, telemetry, heartbeat, and a device that vanishes mid-session.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "pty_device.hpp"
#include "serial/finger_link.hpp"

namespace p = qdd::protocol;
using qdd::Status;
using qdd::serial::FingerLink;
using qdd::serial::LinkStatus;
using qdd::serial_testing::PtyDevice;

TEST(FirmwareLink, HandshakeCommandsAndTelemetryOverAPty) {
  PtyDevice dev;
  FingerLink link;
  std::string error;
  qdd::serial::LinkOptions opt;
  opt.telemetry_rate = 500;
  ASSERT_EQ(link.open(dev.path(), opt, qdd::HandConfig<float>{}, &error), LinkStatus::kOk)
      << error;
  EXPECT_EQ(link.device().protocol_version, p::kProtocolVersion);
  EXPECT_EQ(link.device().finger_id, 0);

  p::JointImpedanceMsg m;
  m.theta_d[0] = 1.8f;
  m.theta_d[1] = -0.2f;
  m.stiffness[0] = m.stiffness[1] = 0.5f;
  Status st = Status::kOk;
  std::uint16_t seq = 0;
  ASSERT_EQ(link.request_msg(p::MsgType::kJointImpedance, m, nullptr, &st, &error, &seq),
            LinkStatus::kOk)
      << error;
  qdd::serial::FingerSample s;
  ASSERT_EQ(link.wait_ack_seq(seq, 0.5, &s), LinkStatus::kOk);
  EXPECT_EQ(s.report.mode, qdd::ControlMode::kJoint);
  // The report is rebuilt with the core's maps: theta = G q, x = fk(theta).
  qdd::Transmission<float> tr;
  const qdd::HandConfig<float> cfg{};
  ASSERT_EQ(qdd::Transmission<float>::create(cfg.transmission.n1, cfg.transmission.n2, &tr),
            Status::kOk);
  EXPECT_NEAR((tr.joint_angles(s.report.q) - s.report.theta).norm(), 0.0f, 1e-6f);
  EXPECT_TRUE(std::isnan(s.report.iq_ref[0]));  // not carried by telemetry
  EXPECT_EQ(dev.mode(), qdd::ControlMode::kJoint);

  // After wait_applied the latest state reflects every command applied before it.
  ASSERT_EQ(link.request(p::MsgType::kSetIdle, nullptr, 0, nullptr, &st, &error), LinkStatus::kOk);
  ASSERT_EQ(link.wait_applied(0.5, &s), LinkStatus::kOk);
  EXPECT_EQ(s.report.mode, qdd::ControlMode::kIdle);
  ASSERT_EQ(link.request_msg(p::MsgType::kJointImpedance, m, nullptr, &st, &error),
            LinkStatus::kOk);
  ASSERT_EQ(link.wait_applied(0.5, &s), LinkStatus::kOk);
  EXPECT_EQ(s.report.mode, qdd::ControlMode::kJoint);
  // A refused command comes back as kRefused with the device's status.
  m.damping[0] = -1.0f;
  EXPECT_EQ(link.request_msg(p::MsgType::kJointImpedance, m, nullptr, &st, &error),
            LinkStatus::kRefused);
  EXPECT_EQ(st, Status::kNegative);

  // Telemetry at 500 Hz for 0.3 s of device time, none lost; heartbeats keep the watchdog fed.
  ASSERT_EQ(link.wait_device_time(s.device_time + 0.3, 2.0), LinkStatus::kOk);
  const auto stats = link.stats();
  EXPECT_GT(stats.telemetry, 100u);
  EXPECT_EQ(stats.telemetry_lost, 0u);
  EXPECT_EQ(stats.bad_frames, 0u);
  EXPECT_EQ(dev.counters().watchdog_trips, 0u);
  link.close();
}

TEST(FirmwareLink, VanishedDeviceFailsFastAndCleanly) {
  PtyDevice dev;
  FingerLink link;
  std::string error;
  ASSERT_EQ(link.open(dev.path(), qdd::serial::LinkOptions{}, qdd::HandConfig<float>{}, &error),
            LinkStatus::kOk)
      << error;
  dev.vanish();
  const auto t0 = std::chrono::steady_clock::now();
  Status st = Status::kOk;
  LinkStatus s = LinkStatus::kOk;
  for (int i = 0; i < 50 && s == LinkStatus::kOk; ++i) {
    s = link.request(p::MsgType::kPing, nullptr, 0, nullptr, &st, &error, nullptr, 0.2);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(s == LinkStatus::kDisconnected || s == LinkStatus::kTimeout)
      << qdd::serial::link_status_name(s);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  EXPECT_EQ(link.wait_device_time(1e9, 0.2), link.connected() ? LinkStatus::kTimeout
                                                               : LinkStatus::kDisconnected);
  link.close();
  link.close();
}

TEST(FirmwareLink, MissingPortIsAnOpenError) {
  FingerLink link;
  std::string error;
  EXPECT_EQ(link.open("/dev/does-not-exist", qdd::serial::LinkOptions{},
                      qdd::HandConfig<float>{}, &error),
            LinkStatus::kOpenFailed);
  EXPECT_NE(error.find("cannot open"), std::string::npos);
}

TEST(FirmwareLink, FeederStreamsAPathLongerThanTheRing) {
  PtyDevice dev;
  FingerLink link;
  std::string error;
  ASSERT_EQ(link.open(dev.path(), qdd::serial::LinkOptions{}, qdd::HandConfig<float>{}, &error),
            LinkStatus::kOk)
      << error;
  qdd::serial::FingerSample s;
  ASSERT_EQ(link.wait_device_time(0.01, 1.0), LinkStatus::kOk);
  ASSERT_TRUE(link.latest(&s));
  // 20 holds of 10 ms around the (motionless) fingertip: 2.5 rings' worth.
  std::vector<p::TrajSegmentMsg> path(20);
  for (std::size_t i = 0; i < path.size(); ++i) {
    path[i].kind = static_cast<std::uint8_t>(p::SegmentKind::kHold);
    path[i].duration = 0.01f;
    path[i].point[0] = s.report.x[0] + 1e-4f * static_cast<float>(i);
    path[i].point[1] = s.report.x[1];
  }
  p::TrajStartMsg start;
  start.stiffness[0] = start.stiffness[1] = 50.0f;
  start.force_limit[0] = start.force_limit[1] = INFINITY;
  Status st = Status::kOk;
  int failed = 0;
  ASSERT_EQ(link.follow(path, start, &st, &error, &failed), LinkStatus::kOk) << error;
  EXPECT_EQ(link.feed_queued(), 12u);  // the ring took 8 before the start
  const double t0 = s.device_time;
  ASSERT_EQ(link.wait_device_time(t0 + 0.35, 2.0), LinkStatus::kOk);
  ASSERT_TRUE(link.latest(&s));
  const auto stats = link.stats();
  EXPECT_EQ(stats.feed_sent, 12u);
  EXPECT_EQ(stats.feed_refused, 0u);
  EXPECT_EQ(stats.feed_underruns, 0u);
  EXPECT_EQ(link.feed_queued(), 0u);
  EXPECT_EQ(s.report.flags & qdd::kReportTrajectory, 0);  // played to its end
  EXPECT_NEAR(s.report.x_desired[0], path.back().point[0], 1e-6f);
  // A looping path must fit the ring: refused before anything is appended.
  start.loop = 1;
  EXPECT_EQ(link.follow(path, start, &st, &error, &failed), LinkStatus::kRefused);
  EXPECT_EQ(st, Status::kBufferTooSmall);
  link.close();
}

TEST(FingerLink, DefaultTelemetryRateIsWhatTheLineCarries) {
  // 70-byte frames at 10 bits per byte in 80 % of 921600 baud: 1053 per second.
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(1000.0, 921600.0), 1000.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(500.0, 921600.0), 500.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(2000.0, 921600.0), 1000.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(5000.0, 921600.0), 5000.0 / 5.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(1000.0, 460800.0), 500.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(1000.0, 1500000.0), 1000.0);
}
