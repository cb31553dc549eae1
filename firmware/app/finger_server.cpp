// The finger app's protocol server (finger_app.hpp): frames in, the interface table's checks
// (qdd/interface.hpp: length, session, re-sends), one handler per message type, replies and
// telemetry out. The commands it calls are the app's (finger_app.cpp), the same every direct
// backend calls.
#include <cstring>

#include "finger_app.hpp"

namespace qdd::firmware {

namespace p = qdd::protocol;

namespace {

Vec2<float> vec(const float* v) { return Vec2<float>(v[0], v[1]); }

CartesianImpedanceCommand<float> cartesian_from(const p::CartesianImpedanceMsg& m) {
  CartesianImpedanceCommand<float> c;
  c.x_d = vec(m.x_d);
  c.stiffness = vec(m.stiffness);
  c.damping = vec(m.damping);
  c.force_limit = vec(m.force_limit);
  return c;
}

}  // namespace

// ---- The protocol server ------------------------------------------------------------------

void FingerApp::receive(const std::uint8_t* data, std::size_t n) {
  p::Frame frame;
  Status err = Status::kOk;
  for (std::size_t i = 0; i < n; ++i) {
    switch (reader_.push(data[i], &frame, &err)) {
      case p::FrameReader::Result::kNone: break;
      case p::FrameReader::Result::kFrame:
        ++counters_.rx_ok;
        handle_frame(frame);
        break;
      case p::FrameReader::Result::kError:
        if (err == Status::kCrcMismatch)
          ++counters_.rx_bad_crc;
        else
          ++counters_.rx_bad_frame;
        break;
    }
  }
}

//! A row of the dispatch table: the message type and its handler. Length, session and
//! re-send rules are the interface table's (p::message_row).
struct FingerApp::Handler {
  p::MsgType type;
  void (FingerApp::*serve)(const p::Frame&);
};

namespace {
using T = p::MsgType;
}  // namespace

void FingerApp::handle_frame(const p::Frame& frame) {
  static constexpr Handler kTable[] = {
      {T::kHello, &FingerApp::on_hello},
      {T::kPing, &FingerApp::on_ping},
      {T::kSetIdle, &FingerApp::on_set_idle},
      {T::kJointImpedance, &FingerApp::on_joint},
      {T::kCartesianImpedance, &FingerApp::on_cartesian},
      {T::kMotorCurrents, &FingerApp::on_motor_currents},
      {T::kArmTrigger, &FingerApp::on_arm_trigger},
      {T::kDisarmTrigger, &FingerApp::on_disarm_trigger},
      {T::kClearFaults, &FingerApp::on_clear_faults},
      {T::kSetTelemetry, &FingerApp::on_set_telemetry},
      {T::kGetParam, &FingerApp::on_param},
      {T::kSetParam, &FingerApp::on_param},
      {T::kTrajAppend, &FingerApp::on_traj_append},
      {T::kTrajStart, &FingerApp::on_traj_start},
      {T::kTrajClear, &FingerApp::on_traj_clear},
      {T::kGetStats, &FingerApp::on_get_stats},
      {T::kCalibrate, &FingerApp::on_calibrate},
      {T::kGetCalibration, &FingerApp::on_get_calibration},
  };
  const p::MessageRow* info = p::message_row(frame.type);
  const Handler* handler = nullptr;
  for (const Handler& h : kTable)
    if (h.type == frame.type) handler = &h;
  // An unknown type or a device -> host type.
  if (info == nullptr || handler == nullptr) return error(frame, Status::kBadFrame);
  if ((info->rules & p::kVariable) == 0 && frame.length != info->size)
    return error(frame, Status::kBadFrame);
  const bool session = (info->rules & p::kNeedsSession) != 0;
  if (session && !handshaken_) return error(frame, Status::kWrongMode);
  heartbeat();  // any well-formed frame of a session shows the host is alive
  if (session && (info->rules & p::kReadOnly) == 0 && applied_before(frame.seq)) {
    // The host re-sent a command whose answer it lost: answer again, apply nothing. So
    // every command is safe to re-send, a trajectory segment or a trigger included.
    ++counters_.rx_duplicate;
    if (info->answer == T::kAck) {
      p::AckMsg a;
      a.command = static_cast<std::uint8_t>(frame.type);
      reply_msg(T::kAck, frame.seq, a);
      return;
    }
    p::ParamMsg m;  // SetParam: the value the device holds
    if (!p::unpack(frame, &m) || get_param(m.reg, &m.value) != Status::kOk) return;
    reply_msg(T::kParamValue, frame.seq, m);
    return;
  }
  (this->*handler->serve)(frame);
}

void FingerApp::reply(p::MsgType type, std::uint16_t seq, const std::uint8_t* payload,
                      std::size_t n) {
  p::Frame f;
  if (p::make_frame(type, seq, payload, n, &f) != Status::kOk) {  // never sends a cut reply
    ++counters_.tx_dropped;
    return;
  }
  std::uint8_t wire[p::kMaxWire];
  std::size_t len = 0;
  if (p::encode_frame(f, wire, sizeof(wire), &len) != Status::kOk) return;
  if (tx_used_ + len > sizeof(tx_)) {
    // Never block the control loop: a frame that does not fit is dropped whole.
    ++counters_.tx_dropped;
    return;
  }
  std::memcpy(tx_ + tx_used_, wire, len);
  tx_used_ += len;
}

template <class Msg>
void FingerApp::reply_msg(p::MsgType type, std::uint16_t seq, const Msg& msg) {
  std::uint8_t payload[p::kMaxPayload];
  p::Writer w(payload, sizeof(payload));
  msg.encode(w);
  if (w.ok()) reply(type, seq, payload, w.size());
}

// A command's answer: Ack with the status (ok or the refusal). Only an applied command moves
// ack_seq.
void FingerApp::ack(const p::Frame& frame, Status s) {
  p::AckMsg a;
  a.command = static_cast<std::uint8_t>(frame.type);
  a.status = static_cast<std::uint8_t>(s);
  if (s == Status::kOk)
    mark_applied(frame.seq);
  else
    ++counters_.rx_rejected;
  reply_msg(p::MsgType::kAck, frame.seq, a);
}

// Seq 0 is the heartbeat's and never marks anything. A seq newer than the newest (within
// half the range) slides the window; an older one inside it sets its bit.
void FingerApp::mark_applied(std::uint16_t seq) {
  ack_seq_ = seq;
  if (seq == 0) return;
  const auto ahead = static_cast<std::uint16_t>(seq - newest_seq_);
  if (applied_window_ == 0 || (ahead != 0 && ahead < 0x8000u)) {
    applied_window_ = (applied_window_ == 0 || ahead >= kSeqWindow) ? 0u : applied_window_ << ahead;
    applied_window_ |= 1u;
    newest_seq_ = seq;
    return;
  }
  const auto behind = static_cast<std::uint16_t>(newest_seq_ - seq);
  if (behind < kSeqWindow) applied_window_ |= 1u << behind;
}

bool FingerApp::applied_before(std::uint16_t seq) const {
  if (seq == 0 || applied_window_ == 0) return false;
  const auto behind = static_cast<std::uint16_t>(newest_seq_ - seq);
  return behind < kSeqWindow && ((applied_window_ >> behind) & 1u) != 0;
}

// A frame that could not be served at all (bad length, unknown type, no session, version).
void FingerApp::error(const p::Frame& frame, Status s, std::uint8_t detail) {
  p::AckMsg a;
  a.command = static_cast<std::uint8_t>(frame.type);
  a.status = static_cast<std::uint8_t>(s);
  a.detail = detail;
  if (s == Status::kBadFrame)
    ++counters_.rx_bad_payload;
  else
    ++counters_.rx_rejected;
  reply_msg(p::MsgType::kError, frame.seq, a);
}

void FingerApp::on_hello(const p::Frame& frame) {
  p::Hello h;
  if (!p::unpack(frame, &h)) return error(frame, Status::kBadFrame);
  heartbeat();
  if (h.protocol_version != p::kProtocolVersion) {
    handshaken_ = false;
    // The detail names this device's version, so the host can say which side is older.
    return error(frame, Status::kVersionMismatch, static_cast<std::uint8_t>(p::kProtocolVersion));
  }
  session_id_ = h.session_id;
  handshaken_ = true;
  // A new session: the last session's seqs mean nothing to this client, whose seqs start
  // again at 1 (a stale ack_seq could pass for one of its commands, an old seq for a repeat).
  ack_seq_ = 0;
  newest_seq_ = 0;
  applied_window_ = 0;
  p::HelloReply r;
  r.firmware_version = kFirmwareVersion;
  r.finger_id = finger_id_;
  r.session_id = session_id_;
  std::size_t count = 0;
  config_fields<float>(&count);
  r.register_count = static_cast<std::uint16_t>(count);
  r.impedance_rate = controller_.config().control.impedance_rate;
  r.config_hash = p::config_hash(controller_.config());
  reply_msg(T::kHelloReply, frame.seq, r);
}

void FingerApp::on_ping(const p::Frame& frame) {
  if (frame.length > p::kMaxPingPayload) return error(frame, Status::kBadFrame);
  heartbeat();
  reply(T::kPong, frame.seq, frame.payload, frame.length);
}

void FingerApp::on_set_idle(const p::Frame& f) { ack(f, set_idle()); }

void FingerApp::on_joint(const p::Frame& frame) {
  p::JointImpedanceMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  JointImpedanceCommand<float> c;
  c.theta_d = vec(m.theta_d);
  c.stiffness = vec(m.stiffness);
  c.damping = vec(m.damping);
  ack(frame, set_joint_impedance(c));
}

void FingerApp::on_motor_currents(const p::Frame& frame) {
  p::MotorCurrentsMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  ack(frame, set_motor_currents(vec(m.i_q)));
}

void FingerApp::on_cartesian(const p::Frame& frame) {
  p::CartesianImpedanceMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  ack(frame, set_cartesian_impedance(cartesian_from(m)));
}

void FingerApp::on_arm_trigger(const p::Frame& frame) {
  p::ArmTriggerMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  StiffnessTrigger<float> t;
  t.displacement = m.displacement;
  t.then = cartesian_from(m.then);
  ack(frame, arm_trigger(t));
}

void FingerApp::on_disarm_trigger(const p::Frame& f) { ack(f, disarm_trigger()); }

void FingerApp::on_clear_faults(const p::Frame& f) { ack(f, clear_faults()); }

void FingerApp::on_set_telemetry(const p::Frame& frame) {
  p::SetTelemetryMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  ack(frame, set_telemetry(m.rate_hz, m.columns, m.layout));
}

// GetParam and SetParam answer with ParamValue (the value the device holds) or, when refused,
// with an Error naming the register's low byte in `detail`.
void FingerApp::on_param(const p::Frame& frame) {
  const bool set = frame.type == T::kSetParam;
  p::ParamMsg m;
  if (set) {
    if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  } else {
    p::GetParamMsg g;
    if (!p::unpack(frame, &g)) return error(frame, Status::kBadFrame);
    m.reg = g.reg;
  }
  const auto detail = static_cast<std::uint8_t>(m.reg & 0xFF);
  const Status s = set ? set_param(m.reg, &m.value) : get_param(m.reg, &m.value);
  if (s != Status::kOk) return error(frame, s, detail);
  if (set) mark_applied(frame.seq);
  reply_msg(T::kParamValue, frame.seq, m);
}

void FingerApp::on_traj_append(const p::Frame& frame) {
  p::TrajSegmentMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  TrajectorySegment<float> seg;
  seg.kind = static_cast<TrajectorySegmentKind>(m.kind);
  seg.duration = m.duration;
  seg.point = vec(m.point);
  seg.radius = m.radius;
  seg.angle0 = m.angle0;
  seg.angle1 = m.angle1;
  ack(frame, trajectory_append(seg));
}

void FingerApp::on_traj_start(const p::Frame& frame) {
  p::TrajStartMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  if (m.loop > 1) return ack(frame, Status::kOutOfRange);
  TrajectoryGains g;
  g.stiffness = vec(m.stiffness);
  g.damping = vec(m.damping);
  g.force_limit = vec(m.force_limit);
  ack(frame, trajectory_start(g, m.loop == 1));
}

void FingerApp::on_traj_clear(const p::Frame& f) { ack(f, trajectory_clear()); }

void FingerApp::on_get_stats(const p::Frame& frame) {
  p::StatsMsg m;
  m.foc_rate = achieved_foc_rate_;
  m.impedance_rate = achieved_impedance_rate();
  m.rx_ok = counters_.rx_ok;
  m.rx_bad = counters_.rx_bad_crc + counters_.rx_bad_frame + counters_.rx_bad_payload;
  m.rx_rejected = counters_.rx_rejected;
  m.rx_duplicate = counters_.rx_duplicate;
  m.commands_applied = counters_.commands_applied;
  m.tx_dropped = counters_.tx_dropped;
  m.telemetry_sent = counters_.telemetry_sent;
  m.watchdog_trips = counters_.watchdog_trips;
  reply_msg(T::kStats, frame.seq, m);
}

void FingerApp::send_telemetry() {
  const std::uint32_t dropped = counters_.tx_dropped;
  reply_msg(p::MsgType::kTelemetry, tx_seq_++, pending_telemetry_);
  if (counters_.tx_dropped == dropped) ++counters_.telemetry_sent;
}

void FingerApp::flush() {
  if (tx_used_ == 0) return;
  const std::size_t n = hal_->serial_write(tx_, tx_used_);
  if (n == 0) return;
  const std::size_t k = n > tx_used_ ? tx_used_ : n;
  std::memmove(tx_, tx_ + k, tx_used_ - k);
  tx_used_ -= k;
}

}  // namespace qdd::firmware
