// The link protocol: CRC, COBS, frame round trips, exact payload sizes, robustness of the reader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "qdd/protocol.hpp"
#include "qdd/trajectory.hpp"

namespace p = qdd::protocol;
using TC = qdd::protocol::TelemetryColumn;
[[maybe_unused]] float scale_of(TC c) {
  return qdd::protocol::kTelemetryColumns[static_cast<std::size_t>(c)].scale;
}
using qdd::Status;

TEST(Protocol, Crc16CheckValue) {
  // CRC-16/CCITT-FALSE catalogue check value.
  const char* s = "123456789";
  EXPECT_EQ(p::crc16(reinterpret_cast<const std::uint8_t*>(s), 9), 0x29B1);
}

TEST(Protocol, CobsRoundTripHasNoZeros) {
  std::mt19937 rng(1);
  for (std::size_t n : {0u, 1u, 2u, 253u, 254u, 255u, 300u}) {
    std::vector<std::uint8_t> in(n);
    for (auto& b : in) b = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0 : rng());
    std::vector<std::uint8_t> enc(n + n / 254 + 2), dec(n + 1);
    std::size_t ne = 0, nd = 0;
    ASSERT_EQ(p::cobs_encode(in.data(), n, enc.data(), enc.size(), &ne), Status::kOk) << n;
    EXPECT_LE(ne, n + n / 254 + 1);
    for (std::size_t i = 0; i < ne; ++i) EXPECT_NE(enc[i], 0);
    ASSERT_EQ(p::cobs_decode(enc.data(), ne, dec.data(), dec.size(), &nd), Status::kOk) << n;
    ASSERT_EQ(nd, n);
    if (n > 0) {
      EXPECT_EQ(std::memcmp(in.data(), dec.data(), n), 0);
    }
  }
}

TEST(Protocol, CobsEncodeRespectsCapacity) {
  std::uint8_t in[10] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, out[10];
  std::size_t n = 0;
  EXPECT_EQ(p::cobs_encode(in, 10, out, 10, &n), Status::kBufferTooSmall);
}

TEST(Protocol, PayloadSizesMatchTheDocumentedLayouts) {
  p::Frame f;
  EXPECT_TRUE(p::pack(p::MsgType::kHello, 0, p::Hello{}, &f));
  EXPECT_EQ(f.length, p::kHelloSize);
  EXPECT_TRUE(p::pack(p::MsgType::kHelloReply, 0, p::HelloReply{}, &f));
  EXPECT_EQ(f.length, p::kHelloReplySize);
  EXPECT_TRUE(p::pack(p::MsgType::kJointImpedance, 0, p::JointImpedanceMsg{}, &f));
  EXPECT_EQ(f.length, p::kJointSize);
  EXPECT_TRUE(p::pack(p::MsgType::kCartesianImpedance, 0, p::CartesianImpedanceMsg{}, &f));
  EXPECT_EQ(f.length, p::kCartesianSize);
  EXPECT_TRUE(p::pack(p::MsgType::kMotorCurrents, 0, p::MotorCurrentsMsg{}, &f));
  EXPECT_EQ(f.length, p::kMotorCurrentsSize);
  EXPECT_TRUE(p::pack(p::MsgType::kArmTrigger, 0, p::ArmTriggerMsg{}, &f));
  EXPECT_EQ(f.length, p::kArmTriggerSize);
  EXPECT_TRUE(p::pack(p::MsgType::kTrajAppend, 0, p::TrajSegmentMsg{}, &f));
  EXPECT_EQ(f.length, p::kSegmentSize);
  EXPECT_TRUE(p::pack(p::MsgType::kTrajStart, 0, p::TrajStartMsg{}, &f));
  EXPECT_EQ(f.length, p::kTrajStartSize);
  EXPECT_TRUE(p::pack(p::MsgType::kAck, 0, p::AckMsg{}, &f));
  EXPECT_EQ(f.length, p::kAckSize);
  EXPECT_TRUE(p::pack(p::MsgType::kStats, 0, p::StatsMsg{}, &f));
  EXPECT_EQ(f.length, p::kStatsSize);
  EXPECT_TRUE(p::pack(p::MsgType::kTelemetry, 0, p::Telemetry{}, &f));
  EXPECT_EQ(f.length, p::kDefaultTelemetrySize);
  // 1 kHz telemetry must fit 921600 baud (10 bits per byte) with room for replies.
  std::uint8_t wire[p::kMaxWire];
  std::size_t n = 0;
  ASSERT_EQ(p::encode_frame(f, wire, sizeof(wire), &n), Status::kOk);
  EXPECT_LE(static_cast<double>(n) * 1000.0, 0.8 * 921600.0 / 10.0);
}

TEST(Protocol, TelemetryRoundTripWithinQuantisation) {
  p::Telemetry t;
  t.time_us = 123456789u;
  t.ack_seq = 65535;
  t.at(TC::kQ)[0] = 12.5f; t.at(TC::kQ)[1] = -3.25f;
  t.at(TC::kQDot)[0] = 400.0f; t.at(TC::kQDot)[1] = -0.001f;
  t.mode = 2;
  t.at(TC::kDesired)[0] = 0.031f; t.at(TC::kDesired)[1] = 0.072f;
  t.at(TC::kForceCommand)[0] = 1.2345f; t.at(TC::kForceCommand)[1] = -70.0f;  // beyond int16 range: saturates
  t.at(TC::kIQ)[0] = 7.9994f; t.at(TC::kIQ)[1] = -1.2f;
  t.at(TC::kID)[0] = 0.0004f; t.at(TC::kID)[1] = NAN;
  t.at(TC::kTauJoint)[0] = 0.5f; t.at(TC::kTauJoint)[1] = -9.0f;  // beyond int16 range: saturates
  t.at(TC::kTauMotor)[0] = 0.21f; t.at(TC::kTauMotor)[1] = -0.0001f;
  t.at(TC::kTemperature)[0] = 25.0f; t.at(TC::kTemperature)[1] = 79.99f;
  t.faults = 0x31; t.flags = 0xA2; t.at(TC::kLink)[0] = 7; t.at(TC::kLink)[1] = 9;
  p::Frame f;
  ASSERT_TRUE(p::pack(p::MsgType::kTelemetry, 42, t, &f));
  std::uint8_t wire[p::kMaxWire];
  std::size_t n = 0;
  ASSERT_EQ(p::encode_frame(f, wire, sizeof(wire), &n), Status::kOk);
  EXPECT_EQ(wire[0], 0);  // a delimiter before and after
  EXPECT_EQ(wire[n - 1], 0);
  p::Frame g;
  ASSERT_EQ(p::decode_frame(wire + 1, n - 2, &g), Status::kOk);
  EXPECT_EQ(g.type, p::MsgType::kTelemetry);
  EXPECT_EQ(g.seq, 42);
  p::Telemetry u;
  ASSERT_TRUE(p::unpack(g, &u));
  EXPECT_EQ(u.time_us, t.time_us);
  EXPECT_EQ(u.ack_seq, t.ack_seq);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(u.at(TC::kQ)[k], t.at(TC::kQ)[k]);  // float32 travels exactly
    EXPECT_EQ(u.at(TC::kQDot)[k], t.at(TC::kQDot)[k]);
    EXPECT_EQ(u.at(TC::kDesired)[k], t.at(TC::kDesired)[k]);
    EXPECT_NEAR(u.at(TC::kIQ)[k], t.at(TC::kIQ)[k], 0.5e-3);  // half a count
    EXPECT_NEAR(u.at(TC::kTauMotor)[k], t.at(TC::kTauMotor)[k], 0.5e-4);
    EXPECT_NEAR(u.at(TC::kTemperature)[k], t.at(TC::kTemperature)[k], 0.5e-2);
  }
  EXPECT_NEAR(u.at(TC::kID)[0], t.at(TC::kID)[0], 0.5e-3);
  EXPECT_TRUE(std::isnan(u.at(TC::kID)[1]));
  EXPECT_NEAR(u.at(TC::kTauJoint)[1], -32767 * scale_of(TC::kTauJoint), 1e-6);
  EXPECT_NEAR(u.at(TC::kForceCommand)[0], t.at(TC::kForceCommand)[0], 0.5 * scale_of(TC::kForceCommand));
  EXPECT_NEAR(u.at(TC::kForceCommand)[1], -32767 * scale_of(TC::kForceCommand), 1e-5);
  EXPECT_EQ(u.mode, 2);
  EXPECT_EQ(u.faults, t.faults);
  EXPECT_EQ(u.flags, t.flags);
  EXPECT_EQ(u.at(TC::kLink)[0], 7);
  EXPECT_EQ(u.at(TC::kLink)[1], 9);
}

TEST(Protocol, UnpackRejectsWrongLength) {
  p::Frame f;
  ASSERT_TRUE(p::pack(p::MsgType::kJointImpedance, 1, p::JointImpedanceMsg{}, &f));
  p::JointImpedanceMsg m;
  EXPECT_TRUE(p::unpack(f, &m));
  f.length = static_cast<std::uint8_t>(f.length - 1);
  EXPECT_FALSE(p::unpack(f, &m));
  f.length = static_cast<std::uint8_t>(f.length + 2);
  EXPECT_FALSE(p::unpack(f, &m));
}

namespace {
std::vector<std::uint8_t> wire_of(std::uint16_t seq) {
  p::CartesianImpedanceMsg m;
  m.x_d[0] = 0.01f * static_cast<float>(seq);
  p::Frame f;
  p::pack(p::MsgType::kCartesianImpedance, seq, m, &f);
  std::vector<std::uint8_t> w(p::kMaxWire);
  std::size_t n = 0;
  p::encode_frame(f, w.data(), w.size(), &n);
  w.resize(n);
  return w;
}
}  // namespace

TEST(Protocol, ReaderDetectsEverySingleBitFlip) {
  const std::vector<std::uint8_t> w = wire_of(5);
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    for (int b = 0; b < 8; ++b) {
      std::vector<std::uint8_t> c = w;
      c[i] = static_cast<std::uint8_t>(c[i] ^ (1u << b));
      p::FrameReader r;
      p::Frame f;
      Status err = Status::kOk;
      int frames = 0;
      for (std::uint8_t byte : c)
        if (r.push(byte, &f, &err) == p::FrameReader::Result::kFrame) ++frames;
      EXPECT_EQ(frames, 0) << "byte " << i << " bit " << b;
    }
  }
}

TEST(Protocol, ReaderResynchronisesAfterTruncationAndGarbage) {
  std::vector<std::uint8_t> stream;
  std::vector<std::uint8_t> a = wire_of(1), b = wire_of(2), c = wire_of(3);
  stream.insert(stream.end(), a.begin(), a.begin() + 10);  // truncated, then b's bytes follow
  stream.insert(stream.end(), b.begin(), b.end());
  for (int i = 0; i < 500; ++i) stream.push_back(0x55);  // overlong garbage
  stream.push_back(0);
  stream.insert(stream.end(), c.begin(), c.end());
  p::FrameReader r;
  p::Frame f;
  Status err = Status::kOk;
  std::vector<std::uint16_t> seqs;
  int errors = 0;
  for (std::uint8_t byte : stream) {
    const auto res = r.push(byte, &f, &err);
    if (res == p::FrameReader::Result::kFrame) seqs.push_back(f.seq);
    if (res == p::FrameReader::Result::kError) ++errors;
  }
  // b's leading delimiter ends a's head (one bad frame), so b survives; the garbage is
  // another bad frame; c survives.
  ASSERT_EQ(seqs.size(), 2u);
  EXPECT_EQ(seqs[0], 2);
  EXPECT_EQ(seqs[1], 3);
  EXPECT_EQ(errors, 2);
}

TEST(Protocol, NoiseBetweenFramesCostsOnlyItself) {
  // Line noise with no 0x00 in it, right before a frame: the frame's leading delimiter ends
  // it, so the frame decodes (with a single trailing delimiter it would have been lost).
  std::mt19937 rng(3);
  p::FrameReader r;
  p::Frame f;
  Status err = Status::kOk;
  int frames = 0, errors = 0;
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 1 + k % 17; ++i) {
      const std::uint8_t byte = static_cast<std::uint8_t>(1 + rng() % 255);  // never 0x00
      (void)r.push(byte, &f, &err);
    }
    for (std::uint8_t byte : wire_of(static_cast<std::uint16_t>(k))) {
      const auto res = r.push(byte, &f, &err);
      if (res == p::FrameReader::Result::kFrame) {
        EXPECT_EQ(f.seq, k);
        ++frames;
      }
      errors += res == p::FrameReader::Result::kError;
    }
  }
  EXPECT_EQ(frames, 100);
  EXPECT_EQ(errors, 100);  // each burst of noise: one bad frame
}

TEST(Protocol, RandomBytesNeverCrashAndRarelyPass) {
  std::mt19937 rng(7);
  p::FrameReader r;
  p::Frame f;
  Status err = Status::kOk;
  int frames = 0, errors = 0;
  for (int i = 0; i < 200000; ++i) {
    const std::uint8_t byte = static_cast<std::uint8_t>(rng() % 16 == 0 ? 0 : rng());
    const auto res = r.push(byte, &f, &err);
    frames += res == p::FrameReader::Result::kFrame;
    errors += res == p::FrameReader::Result::kError;
  }
  // A 16-bit CRC lets about 1 in 65536 random frames through.
  EXPECT_GT(errors, 5000);
  EXPECT_LE(frames, 3);
}

TEST(Trajectory, CircleAndLinesFollowTheirGeometry) {
  qdd::TrajectoryPlayer<float, 8> player;
  qdd::TrajectorySegment<float> circle;
  circle.kind = qdd::TrajectorySegmentKind::kCircle;
  circle.duration = 1.0f;
  circle.point = qdd::Vec2<float>(0.0f, 0.06f);
  circle.radius = 0.02f;
  circle.angle0 = 0.0f;
  circle.angle1 = 2.0f * qdd::kPi<float>;
  ASSERT_EQ(player.append(circle), Status::kOk);
  qdd::TrajectorySegment<float> line;
  line.kind = qdd::TrajectorySegmentKind::kLine;
  line.duration = 0.5f;
  line.point = qdd::Vec2<float>(0.02f, 0.08f);
  ASSERT_EQ(player.append(line), Status::kOk);
  ASSERT_EQ(player.start(qdd::Vec2<float>(0.02f, 0.06f), false), Status::kOk);
  for (int i = 0; i < 1000; ++i) {
    const qdd::Vec2<float> x = player.sample(1e-3f);
    EXPECT_NEAR((x - circle.point).norm(), 0.02f, 1e-5f);
  }
  for (int i = 0; i < 250; ++i) player.sample(1e-3f);  // half the line: mid point
  EXPECT_NEAR(player.target()[0], 0.02f, 1e-4f);
  EXPECT_NEAR(player.target()[1], 0.07f, 1e-4f);
  for (int i = 0; i < 400; ++i) player.sample(1e-3f);
  EXPECT_FALSE(player.running());
  EXPECT_NEAR(player.target()[1], 0.08f, 1e-6f);
}

TEST(Trajectory, RejectsBadSegmentsAndOverflow) {
  qdd::TrajectoryPlayer<float, 2> player;
  qdd::TrajectorySegment<float> s;
  s.duration = 0.0f;
  EXPECT_EQ(player.append(s), Status::kNotPositive);
  s.duration = 1.0f;
  s.kind = qdd::TrajectorySegmentKind::kCircle;
  EXPECT_EQ(player.append(s), Status::kNotPositive);  // radius 0
  s.kind = static_cast<qdd::TrajectorySegmentKind>(9);
  EXPECT_EQ(player.append(s), Status::kOutOfRange);
  s.kind = qdd::TrajectorySegmentKind::kHold;
  EXPECT_EQ(player.append(s), Status::kOk);
  EXPECT_EQ(player.append(s), Status::kOk);
  EXPECT_EQ(player.append(s), Status::kBufferTooSmall);
  EXPECT_EQ(player.start(qdd::Vec2<float>(0, 0), true), Status::kOk);
  EXPECT_EQ(player.append(s), Status::kWrongMode);  // a looping ring is fixed
}

TEST(Trajectory, StreamsThroughASmallRing) {
  // A 20-segment staircase through a 3-slot ring, topped up as slots free: the targets are
  // those of the whole path, and a ring that runs dry stops at its last point.
  qdd::TrajectoryPlayer<float, 3> player;
  auto step = [](int k) {
    qdd::TrajectorySegment<float> s;
    s.kind = qdd::TrajectorySegmentKind::kLine;
    s.duration = 0.01f;
    s.point = qdd::Vec2<float>(0.001f * static_cast<float>(k + 1), 0.05f);
    return s;
  };
  int next = 0;
  while (player.free() > 0) ASSERT_EQ(player.append(step(next++)), Status::kOk);
  EXPECT_EQ(player.append(step(next)), Status::kBufferTooSmall);
  ASSERT_EQ(player.start(qdd::Vec2<float>(0.0f, 0.05f), false), Status::kOk);
  for (int i = 1; i <= 200; ++i) {
    const qdd::Vec2<float> x = player.sample(1e-3f);
    EXPECT_NEAR(x[0], 1e-4f * static_cast<float>(i), 2e-6f) << "period " << i;
    while (next < 20 && player.free() > 0) ASSERT_EQ(player.append(step(next++)), Status::kOk);
  }
  EXPECT_NEAR(player.sample(1e-3f)[0], 0.02f, 1e-6f);  // one more period: past the end
  EXPECT_FALSE(player.running());
  EXPECT_EQ(player.size(), 0u);
}

TEST(Trajectory, TinySegmentsAreRefusedAndSamplingIsBounded) {
  // Found by the fuzzer: a looping ring of 1e-38 s segments spun forever in one sample().
  qdd::TrajectoryPlayer<float, 4> player;
  qdd::TrajectorySegment<float> s;
  s.duration = 1e-38f;
  EXPECT_EQ(player.append(s), Status::kOutOfRange);
  s.duration = static_cast<float>(qdd::kMinSegmentDuration);
  for (int i = 0; i < 4; ++i) ASSERT_EQ(player.append(s), Status::kOk);
  ASSERT_EQ(player.start(qdd::Vec2<float>(0, 0), true), Status::kOk);
  for (int i = 0; i < 100; ++i) player.sample(1.0f);  // returns: at most two passes per call
  EXPECT_TRUE(player.running());
}

TEST(Protocol, MakeFrameRefusesOversizedPayloadsInsteadOfCutting) {
  std::uint8_t big[p::kMaxPayload + 1] = {};
  big[p::kMaxPayload] = 7;
  p::Frame f;
  EXPECT_EQ(p::make_frame(p::MsgType::kPing, 3, big, sizeof(big), &f), Status::kBufferTooSmall);
  ASSERT_EQ(p::make_frame(p::MsgType::kPing, 3, big, p::kMaxPayload, &f), Status::kOk);
  EXPECT_EQ(f.length, p::kMaxPayload);
  EXPECT_EQ(f.seq, 3);
  ASSERT_EQ(p::make_frame(p::MsgType::kPing, 4, nullptr, 0, &f), Status::kOk);
  EXPECT_EQ(f.length, 0);
}
