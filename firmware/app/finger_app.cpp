// The finger firmware: scheduler, protocol server, watchdog and limits (see finger_app.hpp).
#include "finger_app.hpp"

#include <cmath>
#include <cstring>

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

void put(const Vec2<float>& v, float* out) {
  out[0] = v[0];
  out[1] = v[1];
}

}  // namespace

Status FingerApp::init(Hal* hal, const HandConfig<float>& config, std::uint8_t finger_id) {
  if (hal == nullptr) return Status::kOutOfRange;
  const Status s = controller_.configure(config, nullptr);
  if (s != Status::kOk) return s;
  hal_ = hal;
  finger_id_ = finger_id;
  trajectory_.clear();
  reader_.reset();
  counters_ = AppCounters{};
  tx_used_ = 0;
  fw_faults_ = 0;
  safe_state_ = false;
  handshaken_ = false;
  telemetry_divider_ = 0;
  telemetry_count_ = 0;
  telemetry_due_ = false;
  last_rx_us_ = hal_->micros();
  return Status::kOk;
}

void FingerApp::set_encoder_reference(const std::uint32_t raw[2], const Vec2<float>& q) {
  controller_.set_encoder_reference(raw, q);
  last_raw_[0] = raw[0];
  last_raw_[1] = raw[1];
}

Status FingerApp::reconfigure(const HandConfig<float>& config) {
  // configure() restarts the encoder trackers; keep the multi-turn angle across it.
  const Vec2<float> q = controller_.state().q;
  const Status s = controller_.configure(config, nullptr);
  if (s != Status::kOk) return s;
  controller_.set_encoder_reference(last_raw_, q);
  return Status::kOk;
}

void FingerApp::foc_tick() {
  if (hal_ == nullptr) return;
  FingerSensors<float> sensors;
  hal_->read_sensors(&sensors);
  last_raw_[0] = sensors.encoder_raw[0];
  last_raw_[1] = sensors.encoder_raw[1];
  const bool impedance_tick = controller_.state().ticks % controller_.foc_ratio() == 0;
  if (impedance_tick && trajectory_.running()) {
    CartesianImpedanceCommand<float> c = trajectory_gains_;
    c.x_d = trajectory_.sample(controller_.impedance_period());
    controller_.set_cartesian_impedance(c);  // checked at start: cannot fail
  }
  FingerDuties<float> duties;
  controller_.tick(sensors, &duties);
  hal_->write_duties(duties);
  if (impedance_tick) impedance_tick_checks();
}

void FingerApp::impedance_tick_checks() {
  const FingerControlState<float>& st = controller_.state();
  const HandConfig<float>& cfg = controller_.config();
  const bool active = st.mode != ControlMode::kIdle || trajectory_.running();
  if (active && !safe_state_) {
    const std::uint32_t now = hal_->micros();
    const float silent = static_cast<float>(now - last_rx_us_) * 1e-6f;
    if (silent > cfg.control.watchdog_timeout) {
      ++counters_.watchdog_trips;
      enter_safe_state(p::kFwFaultWatchdog);
    }
  }
  if (st.mode != ControlMode::kIdle && !safe_state_) {
    const bool outside =
        st.theta[0] < cfg.finger.theta1_min - kJointLimitMargin ||
        st.theta[0] > cfg.finger.theta1_max + kJointLimitMargin ||
        st.theta[1] < cfg.finger.theta2_min - kJointLimitMargin ||
        st.theta[1] > cfg.finger.theta2_max + kJointLimitMargin;
    if (outside) enter_safe_state(p::kFwFaultJointLimit);
  }
  if (telemetry_divider_ != 0 && ++telemetry_count_ >= telemetry_divider_) {
    // Snapshot now, queue in poll() after the replies of this period: a reply never waits
    // behind the telemetry frame of its own period (0.77 ms at 921600 baud).
    telemetry_count_ = 0;
    fill_telemetry(&pending_telemetry_);
    telemetry_due_ = true;
  }
}

void FingerApp::enter_safe_state(std::uint8_t fault) {
  fw_faults_ |= fault;
  safe_state_ = true;
  trajectory_.stop();
  controller_.disarm_trigger();
  JointImpedanceCommand<float> safe;
  safe.theta_d = controller_.state().theta;
  safe.stiffness = Vec2<float>(0.0f, 0.0f);
  const float b = controller_.config().control.safe_damping;
  safe.damping = Vec2<float>(b, b);
  controller_.set_joint_impedance(safe);  // finite, non-negative: cannot fail
}

void FingerApp::poll() {
  if (hal_ == nullptr) return;
  std::uint8_t buf[64];
  for (int guard = 0; guard < 64; ++guard) {  // bounded work per call
    const std::size_t n = hal_->serial_read(buf, sizeof(buf));
    if (n == 0) break;
    receive(buf, n);
  }
  if (telemetry_due_) {
    telemetry_due_ = false;
    send_telemetry();
  }
  flush();
}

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

void FingerApp::ack(const p::Frame& frame, Status s, std::uint8_t detail) {
  p::AckMsg a;
  a.command = static_cast<std::uint8_t>(frame.type);
  a.status = static_cast<std::uint8_t>(s);
  a.detail = detail;
  if (s == Status::kOk) {
    ack_seq_ = frame.seq;
    ++counters_.commands_applied;
  } else {
    ++counters_.rx_rejected;
  }
  reply_msg(p::MsgType::kAck, frame.seq, a);
}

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

void FingerApp::handle_frame(const p::Frame& frame) {
  using T = p::MsgType;
  const bool motion_blocked =
      fw_faults_ != 0 || controller_.state().faults != kFaultNone;
  switch (frame.type) {
    case T::kHello: {
      p::Hello h;
      if (!p::unpack(frame, &h)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      if (h.protocol_version != p::kProtocolVersion) {
        handshaken_ = false;
        return error(frame, Status::kVersionMismatch);
      }
      session_id_ = h.session_id;
      handshaken_ = true;
      p::HelloReply r;
      r.firmware_version = kFirmwareVersion;
      r.finger_id = finger_id_;
      r.session_id = session_id_;
      std::size_t count = 0;
      config_fields<float>(&count);
      r.register_count = static_cast<std::uint16_t>(count);
      r.impedance_rate = controller_.config().control.impedance_rate;
      return reply_msg(T::kHelloReply, frame.seq, r);
    }
    case T::kPing:
      if (frame.length > 16) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      return reply(T::kPong, frame.seq, frame.payload, frame.length);
    default: break;
  }
  // Everything below needs a session (a client that skipped the handshake is refused).
  const bool known = frame.type == T::kSetIdle || frame.type == T::kJointImpedance ||
                     frame.type == T::kCartesianImpedance || frame.type == T::kArmTrigger ||
                     frame.type == T::kDisarmTrigger || frame.type == T::kClearFaults ||
                     frame.type == T::kSetTelemetry || frame.type == T::kGetParam ||
                     frame.type == T::kSetParam || frame.type == T::kTrajAppend ||
                     frame.type == T::kTrajStart || frame.type == T::kTrajClear;
  if (!known) return error(frame, Status::kBadFrame);
  if (!handshaken_) return error(frame, Status::kWrongMode);
  const auto empty_ok = [&]() { return frame.length == 0; };

  switch (frame.type) {
    case T::kSetIdle:
      if (!empty_ok()) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      trajectory_.stop();
      controller_.set_idle();
      safe_state_ = false;  // idle is safer than the damping state
      return ack(frame, Status::kOk);
    case T::kJointImpedance: {
      p::JointImpedanceMsg m;
      if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      if (motion_blocked) return ack(frame, Status::kFault);
      JointImpedanceCommand<float> c;
      c.theta_d = vec(m.theta_d);
      c.stiffness = vec(m.stiffness);
      c.damping = vec(m.damping);
      const Status s = controller_.set_joint_impedance(c);
      if (s == Status::kOk) {
        trajectory_.stop();
        safe_state_ = false;
      }
      return ack(frame, s);
    }
    case T::kCartesianImpedance: {
      p::CartesianImpedanceMsg m;
      if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      if (motion_blocked) return ack(frame, Status::kFault);
      const Status s = controller_.set_cartesian_impedance(cartesian_from(m));
      if (s == Status::kOk) {
        trajectory_.stop();
        safe_state_ = false;
      }
      return ack(frame, s);
    }
    case T::kArmTrigger: {
      p::ArmTriggerMsg m;
      if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      if (motion_blocked) return ack(frame, Status::kFault);
      StiffnessTrigger<float> t;
      t.displacement = m.displacement;
      t.then = cartesian_from(m.then);
      return ack(frame, controller_.arm_trigger(t));
    }
    case T::kDisarmTrigger:
      if (!empty_ok()) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      controller_.disarm_trigger();
      return ack(frame, Status::kOk);
    case T::kClearFaults:
      if (!empty_ok()) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      controller_.clear_faults();
      fw_faults_ = 0;
      return ack(frame, Status::kOk);
    case T::kSetTelemetry: {
      p::SetTelemetryMsg m;
      if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      const float rate = controller_.config().control.impedance_rate;
      if (!std::isfinite(m.rate_hz)) return ack(frame, Status::kNotFinite);
      if (m.rate_hz < 0.0f) return ack(frame, Status::kNegative);
      if (m.rate_hz > rate) return ack(frame, Status::kOutOfRange);
      if (m.rate_hz == 0.0f) {
        telemetry_divider_ = 0;
      } else {
        const float d = std::nearbyint(rate / m.rate_hz);
        telemetry_divider_ = d < 1.0f ? 1u : (d > 1e6f ? 1000000u : static_cast<std::uint32_t>(d));
      }
      telemetry_count_ = 0;
      return ack(frame, Status::kOk);
    }
    case T::kGetParam:
    case T::kSetParam: {
      const bool set = frame.type == T::kSetParam;
      p::ParamMsg m;
      p::Reader r(frame.payload, frame.length);
      if (!m.decode(r, set) || !r.done()) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      std::size_t count = 0;
      const ConfigField<float>* fields = config_fields<float>(&count);
      if (m.reg >= count)
        return error(frame, Status::kUnknownField, static_cast<std::uint8_t>(m.reg & 0xFF));
      HandConfig<float> cfg = controller_.config();
      if (set) {
        if (controller_.state().mode != ControlMode::kIdle || trajectory_.running())
          return error(frame, Status::kWrongMode, static_cast<std::uint8_t>(m.reg));
        fields[m.reg].ref(cfg) = m.value;
        const Status s = reconfigure(cfg);  // validates the whole config; no change on error
        if (s != Status::kOk) return error(frame, s, static_cast<std::uint8_t>(m.reg));
        ++counters_.commands_applied;
        ack_seq_ = frame.seq;
      }
      m.value = fields[m.reg].ref(cfg);
      std::uint8_t payload[p::kParamSize];
      p::Writer w(payload, sizeof(payload));
      m.encode(w, true);
      return reply(T::kParamValue, frame.seq, payload, w.size());
    }
    case T::kTrajAppend: {
      p::TrajSegmentMsg m;
      if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      TrajectorySegment<float> seg;
      seg.kind = static_cast<TrajectorySegmentKind>(m.kind);
      seg.duration = m.duration;
      seg.point = vec(m.point);
      seg.radius = m.radius;
      seg.angle0 = m.angle0;
      seg.angle1 = m.angle1;
      return ack(frame, trajectory_.append(seg));
    }
    case T::kTrajStart: {
      p::TrajStartMsg m;
      if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      if (motion_blocked) return ack(frame, Status::kFault);
      if (m.loop > 1) return ack(frame, Status::kOutOfRange);
      CartesianImpedanceCommand<float> c;
      c.x_d = controller_.state().x;
      c.stiffness = vec(m.stiffness);
      c.damping = vec(m.damping);
      c.force_limit = vec(m.force_limit);
      Status s = c.check();
      if (s == Status::kOk) s = trajectory_.start(controller_.state().x, m.loop == 1);
      if (s == Status::kOk) {
        trajectory_gains_ = c;
        controller_.set_cartesian_impedance(c);
        safe_state_ = false;
      }
      return ack(frame, s);
    }
    case T::kTrajClear:
      if (!empty_ok()) return error(frame, Status::kBadFrame);
      last_rx_us_ = hal_->micros();
      trajectory_.clear();
      return ack(frame, Status::kOk);
    default: return error(frame, Status::kBadFrame);
  }
}

void FingerApp::fill_telemetry(p::Telemetry* t) const {
  const FingerControlState<float>& st = controller_.state();
  t->time_us = hal_ != nullptr ? hal_->micros() : 0u;
  t->ack_seq = ack_seq_;
  put(st.q, t->q);
  put(st.q_dot, t->q_dot);
  put(st.theta, t->theta);
  put(st.x, t->x);
  put(st.i_q, t->i_q);
  put(st.i_d, t->i_d);
  put(st.tau_joint, t->tau_joint);
  put(st.tau_motor, t->tau_motor);
  put(st.temperature, t->temperature);
  t->faults = static_cast<std::uint8_t>((st.faults & 0x0Fu) | fw_faults_);
  std::uint8_t flags = static_cast<std::uint8_t>(static_cast<std::uint8_t>(st.mode) & 0x03u);
  if (st.special_case_active) flags |= p::kFlagSpecialCase;
  if (st.force_limited) flags |= p::kFlagForceLimited;
  if (st.current_limited) flags |= p::kFlagCurrentLimited;
  if (st.trigger_armed) flags |= p::kFlagTriggerArmed;
  if (st.trigger_fired) flags |= p::kFlagTriggerFired;
  if (trajectory_.running()) flags |= p::kFlagTrajectory;
  t->flags = flags;
  t->rx_ok = static_cast<std::uint16_t>(counters_.rx_ok);
  t->rx_bad = static_cast<std::uint16_t>(counters_.rx_bad_crc + counters_.rx_bad_frame +
                                         counters_.rx_bad_payload);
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
