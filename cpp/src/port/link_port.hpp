#pragma once
//! The FingerPort of a finger over its serial link: each command encoded as its protocol
//! message and requested (the answer waited for, re-sends and the feeder in FingerLink).

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "port/finger_port.hpp"
#include "qdd/protocol.hpp"
#include "serial/finger_link.hpp"

namespace qdd::port {

class LinkPort final : public FingerPort {
 public:
  LinkPort(serial::FingerLink* link, std::function<std::string()> who)
      : link_(link), who_(std::move(who)) {}

  //! A link status (and the device's status, its sentence) as an outcome.
  static Outcome of(serial::LinkStatus s, Status st, std::string error) {
    using serial::LinkStatus;
    Outcome o;
    o.status = st;
    o.error = std::move(error);
    switch (s) {
      case LinkStatus::kOk: o.failure = Failure::kNone; break;
      case LinkStatus::kRefused: o.failure = Failure::kRefused; break;
      case LinkStatus::kDisconnected: o.failure = Failure::kDisconnected; break;
      case LinkStatus::kSilent: o.failure = Failure::kLost; break;
      case LinkStatus::kTimeout: o.failure = Failure::kTimeout; break;
      case LinkStatus::kVersionMismatch: o.failure = Failure::kVersion; break;
      default: o.failure = Failure::kLink; break;
    }
    return o;
  }

  Outcome set_idle() override { return send(protocol::MsgType::kSetIdle, nullptr, 0); }
  Outcome set_joint_impedance(const JointImpedanceCommand<float>& c) override {
    protocol::JointImpedanceMsg m;
    put(c.theta_d, m.theta_d);
    put(c.stiffness, m.stiffness);
    put(c.damping, m.damping);
    return command(protocol::MsgType::kJointImpedance, m);
  }
  Outcome set_cartesian_impedance(const CartesianImpedanceCommand<float>& c) override {
    return command(protocol::MsgType::kCartesianImpedance, cartesian(c));
  }
  Outcome set_motor_currents(const Vec2<float>& i_q) override {
    protocol::MotorCurrentsMsg m;
    put(i_q, m.i_q);
    return command(protocol::MsgType::kMotorCurrents, m);
  }
  Outcome arm_trigger(const StiffnessTrigger<float>& t) override {
    protocol::ArmTriggerMsg m;
    m.displacement = t.displacement;
    m.then = cartesian(t.then);
    return command(protocol::MsgType::kArmTrigger, m);
  }
  Outcome disarm_trigger() override { return send(protocol::MsgType::kDisarmTrigger, nullptr, 0); }
  Outcome clear_faults() override { return send(protocol::MsgType::kClearFaults, nullptr, 0); }
  Outcome follow(const TrajectorySegment<float>* segments, std::size_t n,
                 const firmware::TrajectoryGains& gains, bool loop) override {
    std::vector<protocol::TrajSegmentMsg> path(n);
    for (std::size_t i = 0; i < n; ++i) {
      protocol::TrajSegmentMsg& m = path[i];
      m.kind = static_cast<std::uint8_t>(segments[i].kind);
      m.duration = segments[i].duration;
      m.point[0] = segments[i].point[0];
      m.point[1] = segments[i].point[1];
      m.radius = segments[i].radius;
      m.angle0 = segments[i].angle0;
      m.angle1 = segments[i].angle1;
    }
    protocol::TrajStartMsg start;
    put(gains.stiffness, start.stiffness);
    put(gains.damping, start.damping);
    put(gains.force_limit, start.force_limit);
    start.loop = loop ? 1 : 0;
    Status st = Status::kOk;
    std::string error;
    int failed = -1;
    const serial::LinkStatus s = link_->follow(path, start, &st, &error, &failed);
    Outcome o = of(s, st, std::move(error));
    o.segment = failed;
    return o;
  }
  Outcome stop_trajectory() override { return send(protocol::MsgType::kTrajClear, nullptr, 0); }
  Outcome get_param(std::uint16_t reg, float* value) override { return param(false, reg, value); }
  Outcome set_param(std::uint16_t reg, float* value) override { return param(true, reg, value); }
  Outcome start_calibration(const firmware::CalibrationSettings& settings) override {
    const std::uint8_t b = settings.steps;
    return send(protocol::MsgType::kCalibrate, &b, 1);
  }
  std::uint8_t faults() const override {
    serial::FingerSample last;
    return link_->latest(&last) ? last.report.faults : 0;
  }
  std::string who() const override { return who_(); }
  bool remote() const override { return true; }
  //! The seq of the last command sent (for FingerLink::wait_ack_seq).
  std::uint16_t last_seq() const { return last_seq_; }

 private:
  static void put(const Vec2<float>& v, float* out) {
    out[0] = v[0];
    out[1] = v[1];
  }
  static protocol::CartesianImpedanceMsg cartesian(const CartesianImpedanceCommand<float>& c) {
    protocol::CartesianImpedanceMsg m;
    put(c.x_d, m.x_d);
    put(c.stiffness, m.stiffness);
    put(c.damping, m.damping);
    put(c.force_limit, m.force_limit);
    return m;
  }
  Outcome send(protocol::MsgType type, const std::uint8_t* payload, std::size_t n) {
    Status st = Status::kOk;
    std::string error;
    std::uint16_t seq = 0;
    const serial::LinkStatus s = link_->request(type, payload, n, nullptr, &st, &error, &seq);
    last_seq_ = seq;
    return of(s, st, std::move(error));
  }
  template <class Msg>
  Outcome command(protocol::MsgType type, const Msg& msg) {
    std::uint8_t payload[protocol::kMaxPayload];
    protocol::Writer w(payload, sizeof(payload));
    msg.encode(w);
    return send(type, payload, w.size());
  }
  Outcome param(bool set, std::uint16_t reg, float* value) {
    Status st = Status::kOk;
    std::string error;
    const serial::LinkStatus s = link_->param(set, reg, value, &st, &error);
    return of(s, st, std::move(error));
  }

  serial::FingerLink* link_;
  std::function<std::string()> who_;
  std::uint16_t last_seq_ = 0;
};

}  // namespace qdd::port
