// The finger firmware's trajectory ring over a scripted HAL: a path played on the MCU, and a path
// longer than the ring streamed through the protocol.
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
