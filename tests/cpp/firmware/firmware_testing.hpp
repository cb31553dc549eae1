#pragma once
// Helpers shared by the firmware app's tests (test_firmware_*.cpp) and the port's AppPort test:
// a scripted HAL (a motionless finger whose clock the test sets), frames on the wire, and the
// FirmwareTest fixture (an app on that HAL, fed bytes and read back frame by frame).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "finger_app.hpp"

namespace qdd::firmware_testing {

namespace p = qdd::protocol;
using TC = qdd::protocol::TelemetryColumn;
using qdd::Status;
using qdd::firmware::FingerApp;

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
inline std::vector<std::uint8_t> wire(p::MsgType type, std::uint16_t seq, const Msg& msg) {
  p::Frame f;
  p::pack(type, seq, msg, &f);
  std::vector<std::uint8_t> w(p::kMaxWire);
  std::size_t n = 0;
  p::encode_frame(f, w.data(), w.size(), &n);
  w.resize(n);
  return w;
}

inline std::vector<std::uint8_t> wire_empty(p::MsgType type, std::uint16_t seq) {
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

inline std::vector<std::uint8_t> wire_raw(p::MsgType type, std::uint16_t seq,
                                          const std::vector<std::uint8_t>& payload) {
  p::Frame f;
  p::make_frame(type, seq, payload.data(), payload.size(), &f);
  std::vector<std::uint8_t> w(p::kMaxWire);
  std::size_t n = 0;
  p::encode_frame(f, w.data(), w.size(), &n);
  w.resize(n);
  return w;
}

inline std::vector<std::uint8_t> param_wire(bool set, std::uint16_t seq, std::uint16_t reg,
                                            float v) {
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

inline std::uint16_t register_of(const char* name) {
  std::size_t count = 0;
  const qdd::ConfigField<float>* fields = qdd::config_fields<float>(&count);
  return static_cast<std::uint16_t>(qdd::find_config_field<float>(name) - fields);
}

}  // namespace qdd::firmware_testing
