// The link protocol's framing (COBS + CRC-16) and message layouts; see qdd/protocol.hpp.
#include "qdd/protocol.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace qdd::protocol {

std::uint16_t crc16(const std::uint8_t* data, std::size_t n, std::uint16_t crc) {
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint16_t>(data[i]) << 8));
    for (int b = 0; b < 8; ++b)
      crc = (crc & 0x8000u) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021u)
                            : static_cast<std::uint16_t>(crc << 1);
  }
  return crc;
}

Status cobs_encode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap,
                   std::size_t* out_n) {
  // Worst case n + n/254 + 1 bytes; checked as we go so that nothing writes past cap.
  if (cap < 1) return Status::kBufferTooSmall;
  std::size_t code_at = 0, o = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      if (o >= cap) return Status::kBufferTooSmall;
      code_at = o++;
      code = 1;
    } else {
      if (o >= cap) return Status::kBufferTooSmall;
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        if (o >= cap) return Status::kBufferTooSmall;
        code_at = o++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  *out_n = o;
  return Status::kOk;
}

Status cobs_decode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap,
                   std::size_t* out_n) {
  std::size_t i = 0, o = 0;
  while (i < n) {
    const std::uint8_t code = in[i++];
    if (code == 0) return Status::kBadFrame;
    if (i + code - 1 > n) return Status::kBadFrame;
    for (std::uint8_t k = 1; k < code; ++k) {
      if (in[i] == 0) return Status::kBadFrame;
      if (o >= cap) return Status::kBufferTooSmall;
      out[o++] = in[i++];
    }
    // A code below 0xFF stands for a zero byte, except at the very end of the block.
    if (code != 0xFF && i < n) {
      if (o >= cap) return Status::kBufferTooSmall;
      out[o++] = 0;
    }
  }
  *out_n = o;
  return Status::kOk;
}

Status encode_frame(const Frame& frame, std::uint8_t* out, std::size_t cap, std::size_t* out_n) {
  if (frame.length > kMaxPayload) return Status::kBufferTooSmall;
  std::uint8_t raw[kMaxRaw];
  raw[0] = static_cast<std::uint8_t>(frame.type);
  raw[1] = static_cast<std::uint8_t>(frame.seq & 0xFF);
  raw[2] = static_cast<std::uint8_t>(frame.seq >> 8);
  std::memcpy(raw + kHeaderSize, frame.payload, frame.length);
  const std::size_t body = kHeaderSize + frame.length;
  const std::uint16_t crc = crc16(raw, body);
  raw[body] = static_cast<std::uint8_t>(crc & 0xFF);
  raw[body + 1] = static_cast<std::uint8_t>(crc >> 8);
  // A delimiter before and after: noise on the line ends at the first one, so it costs at
  // most the garbled bytes, never the frame that follows.
  std::size_t n = 0;
  if (cap < 2) return Status::kBufferTooSmall;
  out[0] = 0;
  const Status s = cobs_encode(raw, body + kCrcSize, out + 1, cap - 2, &n);
  if (s != Status::kOk) return s;
  out[1 + n] = 0;
  *out_n = n + 2;
  return Status::kOk;
}

Status make_frame(MsgType type, std::uint16_t seq, const std::uint8_t* payload, std::size_t n,
                  Frame* out) {
  if (n > kMaxPayload) return Status::kBufferTooSmall;
  out->type = type;
  out->seq = seq;
  out->length = static_cast<std::uint8_t>(n);
  if (n > 0) std::memcpy(out->payload, payload, n);
  return Status::kOk;
}

Status decode_frame(const std::uint8_t* wire, std::size_t n, Frame* frame) {
  std::uint8_t raw[kMaxRaw];
  std::size_t len = 0;
  if (n > kMaxWire) return Status::kBadFrame;
  const Status s = cobs_decode(wire, n, raw, sizeof(raw), &len);
  if (s != Status::kOk) return Status::kBadFrame;
  if (len < kHeaderSize + kCrcSize) return Status::kBadFrame;
  const std::size_t body = len - kCrcSize;
  const std::uint16_t crc =
      static_cast<std::uint16_t>(raw[body] | (static_cast<std::uint16_t>(raw[body + 1]) << 8));
  if (crc16(raw, body) != crc) return Status::kCrcMismatch;
  frame->type = static_cast<MsgType>(raw[0]);
  frame->seq = static_cast<std::uint16_t>(raw[1] | (static_cast<std::uint16_t>(raw[2]) << 8));
  frame->length = static_cast<std::uint8_t>(body - kHeaderSize);
  std::memcpy(frame->payload, raw + kHeaderSize, frame->length);
  return Status::kOk;
}

FrameReader::Result FrameReader::push(std::uint8_t byte, Frame* frame, Status* error) {
  if (byte != 0) {
    if (used_ < sizeof(buf_))
      buf_[used_++] = byte;
    else
      overflow_ = true;
    return Result::kNone;
  }
  const std::size_t n = used_;
  const bool overflow = overflow_;
  reset();
  if (n == 0) return Result::kNone;  // back-to-back delimiters are allowed (resync idiom)
  if (overflow) {
    *error = Status::kBadFrame;
    return Result::kError;
  }
  const Status s = decode_frame(buf_, n, frame);
  if (s != Status::kOk) {
    *error = s;
    return Result::kError;
  }
  return Result::kFrame;
}

void Writer::u8(std::uint8_t v) {
  if (used_ + 1 > cap_) {
    ok_ = false;
    return;
  }
  buf_[used_++] = v;
}
void Writer::u16(std::uint16_t v) {
  u8(static_cast<std::uint8_t>(v & 0xFF));
  u8(static_cast<std::uint8_t>(v >> 8));
}
void Writer::u32(std::uint32_t v) {
  u16(static_cast<std::uint16_t>(v & 0xFFFF));
  u16(static_cast<std::uint16_t>(v >> 16));
}
void Writer::f32(float v) {
  std::uint32_t bits;
  static_assert(sizeof(bits) == sizeof(v), "binary32");
  std::memcpy(&bits, &v, sizeof(bits));
  u32(bits);
}
void Writer::scaled(float v, float scale) {
  if (std::isnan(v)) {
    i16(INT16_MIN);
    return;
  }
  const float c = v / scale;
  const float lim = 32767.0f;
  i16(static_cast<std::int16_t>(c > lim ? lim : (c < -lim ? -lim : std::nearbyint(c))));
}

std::uint8_t Reader::u8() {
  if (used_ + 1 > n_) {
    ok_ = false;
    return 0;
  }
  return buf_[used_++];
}
std::uint16_t Reader::u16() {
  const std::uint16_t lo = u8();
  const std::uint16_t hi = u8();
  return static_cast<std::uint16_t>(lo | (hi << 8));
}
std::uint32_t Reader::u32() {
  const std::uint32_t lo = u16();
  const std::uint32_t hi = u16();
  return lo | (hi << 16);
}
float Reader::f32() {
  const std::uint32_t bits = u32();
  float v;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}
float Reader::scaled(float scale) {
  const std::int16_t c = i16();
  return c == INT16_MIN ? NAN : static_cast<float>(c) * scale;
}

namespace {
void put2(Writer& w, const float* v) {
  w.f32(v[0]);
  w.f32(v[1]);
}
void get2(Reader& r, float* v) {
  v[0] = r.f32();
  v[1] = r.f32();
}
void put2s(Writer& w, const float* v, float scale) {
  w.scaled(v[0], scale);
  w.scaled(v[1], scale);
}
void get2s(Reader& r, float* v, float scale) {
  v[0] = r.scaled(scale);
  v[1] = r.scaled(scale);
}
}  // namespace

void Hello::encode(Writer& w) const {
  w.u16(protocol_version);
  w.u32(session_id);
}
bool Hello::decode(Reader& r) {
  protocol_version = r.u16();
  session_id = r.u32();
  return r.ok();
}

std::uint32_t config_hash(const HandConfig<float>& config) {
  std::size_t n = 0;
  const ConfigField<float>* fields = config_fields<float>(&n);
  HandConfig<float>& c = const_cast<HandConfig<float>&>(config);  // read only
  std::uint32_t h = 2166136261u;
  for (std::size_t i = 0; i < n; ++i) {
    const float v = fields[i].ref(c);
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof(bits));
    for (int b = 0; b < 4; ++b) {
      h ^= (bits >> (8 * b)) & 0xFFu;
      h *= 16777619u;
    }
  }
  return h;
}

void HelloReply::encode(Writer& w) const {
  w.u16(protocol_version);
  w.u32(firmware_version);
  w.u8(finger_id);
  w.u32(session_id);
  w.u16(register_count);
  w.f32(impedance_rate);
  w.u32(config_hash);
}
bool HelloReply::decode(Reader& r) {
  protocol_version = r.u16();
  firmware_version = r.u32();
  finger_id = r.u8();
  session_id = r.u32();
  register_count = r.u16();
  impedance_rate = r.f32();
  config_hash = r.u32();
  return r.ok();
}

void JointImpedanceMsg::encode(Writer& w) const {
  put2(w, theta_d);
  put2(w, stiffness);
  put2(w, damping);
}
bool JointImpedanceMsg::decode(Reader& r) {
  get2(r, theta_d);
  get2(r, stiffness);
  get2(r, damping);
  return r.ok();
}

void MotorCurrentsMsg::encode(Writer& w) const { put2(w, i_q); }
bool MotorCurrentsMsg::decode(Reader& r) {
  get2(r, i_q);
  return r.ok();
}

void CartesianImpedanceMsg::encode(Writer& w) const {
  put2(w, x_d);
  put2(w, stiffness);
  put2(w, damping);
  put2(w, force_limit);
}
bool CartesianImpedanceMsg::decode(Reader& r) {
  get2(r, x_d);
  get2(r, stiffness);
  get2(r, damping);
  get2(r, force_limit);
  return r.ok();
}

void ArmTriggerMsg::encode(Writer& w) const {
  w.f32(displacement);
  then.encode(w);
}
bool ArmTriggerMsg::decode(Reader& r) {
  displacement = r.f32();
  return then.decode(r);
}

void SetTelemetryMsg::encode(Writer& w) const { w.f32(rate_hz); }
bool SetTelemetryMsg::decode(Reader& r) {
  rate_hz = r.f32();
  return r.ok();
}

void ParamMsg::encode(Writer& w, bool with_value) const {
  w.u16(reg);
  if (with_value) w.f32(value);
}
bool ParamMsg::decode(Reader& r, bool with_value) {
  reg = r.u16();
  if (with_value) value = r.f32();
  return r.ok();
}

void TrajSegmentMsg::encode(Writer& w) const {
  w.u8(kind);
  w.f32(duration);
  put2(w, point);
  w.f32(radius);
  w.f32(angle0);
  w.f32(angle1);
}
bool TrajSegmentMsg::decode(Reader& r) {
  kind = r.u8();
  duration = r.f32();
  get2(r, point);
  radius = r.f32();
  angle0 = r.f32();
  angle1 = r.f32();
  return r.ok();
}

void TrajStartMsg::encode(Writer& w) const {
  put2(w, stiffness);
  put2(w, damping);
  put2(w, force_limit);
  w.u8(loop);
}
bool TrajStartMsg::decode(Reader& r) {
  get2(r, stiffness);
  get2(r, damping);
  get2(r, force_limit);
  loop = r.u8();
  return r.ok();
}

void StatsMsg::encode(Writer& w) const {
  w.f32(foc_rate);
  w.f32(impedance_rate);
  w.u32(rx_ok);
  w.u32(rx_bad);
  w.u32(rx_rejected);
  w.u32(rx_duplicate);
  w.u32(commands_applied);
  w.u32(tx_dropped);
  w.u32(telemetry_sent);
  w.u32(watchdog_trips);
}
bool StatsMsg::decode(Reader& r) {
  foc_rate = r.f32();
  impedance_rate = r.f32();
  rx_ok = r.u32();
  rx_bad = r.u32();
  rx_rejected = r.u32();
  rx_duplicate = r.u32();
  commands_applied = r.u32();
  tx_dropped = r.u32();
  telemetry_sent = r.u32();
  watchdog_trips = r.u32();
  return r.ok();
}

void CalibrateMsg::encode(Writer& w) const { w.u8(steps); }
bool CalibrateMsg::decode(Reader& r) {
  steps = r.u8();
  return r.ok();
}

void MotorCalibration::encode(Writer& w) const {
  w.f32(direction);
  w.f32(electrical_offset);
  w.f32(pole_pairs);
  w.f32(spread);
  w.f32(current_offset_a);
  w.f32(current_offset_b);
  w.f32(current);
  w.u32(zero_count);
  w.f32(cog_sin);
  w.f32(cog_cos);
}
bool MotorCalibration::decode(Reader& r) {
  direction = r.f32();
  electrical_offset = r.f32();
  pole_pairs = r.f32();
  spread = r.f32();
  current_offset_a = r.f32();
  current_offset_b = r.f32();
  current = r.f32();
  zero_count = r.u32();
  cog_sin = r.f32();
  cog_cos = r.f32();
  return r.ok();
}

void CalibrationResultMsg::encode(Writer& w) const {
  w.u8(state);
  w.u8(phase);
  w.u8(error);
  w.u8(static_cast<std::uint8_t>(motor));
  w.u8(stored);
  w.u8(steps);
  w.f32(value);
  w.f32(reference);
  for (const MotorCalibration& m : motors) m.encode(w);
}
bool CalibrationResultMsg::decode(Reader& r) {
  state = r.u8();
  phase = r.u8();
  error = r.u8();
  motor = static_cast<std::int8_t>(r.u8());
  stored = r.u8();
  steps = r.u8();
  value = r.f32();
  reference = r.f32();
  for (MotorCalibration& m : motors) m.decode(r);
  return r.ok();
}

void AckMsg::encode(Writer& w) const {
  w.u8(command);
  w.u8(status);
  w.u8(detail);
}
bool AckMsg::decode(Reader& r) {
  command = r.u8();
  status = r.u8();
  detail = r.u8();
  return r.ok();
}

void Telemetry::encode(Writer& w) const {
  w.u32(time_us);
  w.u16(ack_seq);
  w.u8(mode);
  w.u8(flags);
  w.u8(faults);
  w.u8(trajectory_free);
  put2(w, q);
  put2(w, q_dot);
  put2(w, desired);
  put2s(w, i_q, kCurrentScale);
  put2s(w, i_d, kCurrentScale);
  put2s(w, tau_joint, kTorqueScale);
  put2s(w, tau_motor, kTorqueScale);
  put2s(w, temperature, kTemperatureScale);
  put2s(w, force_command, kForceScale);
  w.u16(rx_ok);
  w.u16(rx_bad);
}
bool Telemetry::decode(Reader& r) {
  time_us = r.u32();
  ack_seq = r.u16();
  mode = r.u8();
  flags = r.u8();
  faults = r.u8();
  trajectory_free = r.u8();
  get2(r, q);
  get2(r, q_dot);
  get2(r, desired);
  get2s(r, i_q, kCurrentScale);
  get2s(r, i_d, kCurrentScale);
  get2s(r, tau_joint, kTorqueScale);
  get2s(r, tau_motor, kTorqueScale);
  get2s(r, temperature, kTemperatureScale);
  get2s(r, force_command, kForceScale);
  rx_ok = r.u16();
  rx_bad = r.u16();
  return r.ok() && mode <= static_cast<std::uint8_t>(ControlMode::kCurrent);
}

namespace {
void put_vec(const Vec2<float>& v, float* out) {
  out[0] = v[0];
  out[1] = v[1];
}
Vec2<float> get_vec(const float* v) { return Vec2<float>(v[0], v[1]); }
}  // namespace

void telemetry_from_report(const FingerReport& rep, std::uint16_t ack_seq, Telemetry* t) {
  t->time_us = rep.time_us;
  t->ack_seq = ack_seq;
  t->mode = static_cast<std::uint8_t>(rep.mode);
  t->flags = rep.flags;
  t->faults = rep.faults;
  t->trajectory_free = rep.trajectory_free;
  put_vec(rep.q, t->q);
  put_vec(rep.q_dot, t->q_dot);
  put_vec(rep.mode == ControlMode::kJoint ? rep.theta_desired : rep.x_desired, t->desired);
  put_vec(rep.i_q, t->i_q);
  put_vec(rep.i_d, t->i_d);
  put_vec(rep.tau_joint, t->tau_joint);
  put_vec(rep.tau_motor, t->tau_motor);
  put_vec(rep.temperature, t->temperature);
  put_vec(rep.force_command, t->force_command);
}

void report_from_telemetry(const Telemetry& t, const Transmission<float>& tr,
                           const Finger2R<float>& finger, FingerReport* rep) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Vec2<float> none(nan, nan);
  rep->time_us = t.time_us;
  rep->mode = static_cast<ControlMode>(t.mode);
  rep->flags = t.flags;
  rep->faults = t.faults;
  rep->trajectory_free = t.trajectory_free;
  rep->q = get_vec(t.q);
  rep->q_dot = get_vec(t.q_dot);
  rep->theta = tr.joint_angles(rep->q);
  rep->theta_dot = tr.joint_velocities(rep->q_dot);
  rep->x = finger.forward(rep->theta);
  rep->x_dot = finger.jacobian(rep->theta) * rep->theta_dot;
  rep->i_q = get_vec(t.i_q);
  rep->i_d = get_vec(t.i_d);
  rep->tau_joint = get_vec(t.tau_joint);
  rep->tau_motor = get_vec(t.tau_motor);
  rep->temperature = get_vec(t.temperature);
  rep->force_command = get_vec(t.force_command);
  finger.tip_force(rep->theta, rep->tau_joint, &rep->force);
  rep->theta_desired = rep->mode == ControlMode::kJoint ? get_vec(t.desired) : none;
  rep->x_desired = rep->mode == ControlMode::kCartesian ? get_vec(t.desired) : none;
  rep->iq_ref = none;
  rep->u_q = none;
  rep->u_d = none;
  rep->tau_joint_desired = none;
}

}  // namespace qdd::protocol
