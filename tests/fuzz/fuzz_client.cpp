// libFuzzer target: the host client's side of the link (device -> host bytes).
// Input byte 0 picks the mode:
//   even: the rest is a raw byte stream, as read from the port;
//   odd:  the rest is (type selector, seq lo, seq hi, length, payload...) records, each
//         wrapped into a valid frame of a device -> host type (Telemetry, Ack, Error,
//         HelloReply, ParamValue, Pong; selector % 7 == 6: any type, from the next byte), so
//         arbitrary payloads reach the client's decoders past the CRC.
// The stream goes into FingerLink::ingest (the reader thread's byte path) of a link that was
// never opened, in chunks whose size the input picks, after set_config with the thesis hand
// description (HandConfig<float>{}). Every payload (odd mode) or the input itself (even mode)
// also goes to the pure decoders: Telemetry (+ report_from_telemetry), AckMsg, HelloReply,
// ParamMsg.
//
// Checked (trap on violation), besides ASan/UBSan:
//  - the link's counters agree with one FrameReader over the whole stream: chunking changes
//    nothing; bytes_rx is every byte; a valid frame takes at least 7 bytes and a frame or
//    framing error ends at a delimiter; nothing was sent (the link is closed);
//  - latest() is the last telemetry frame that decoded, rebuilt per docs/protocol.md: carried
//    fields as sent, scaled fields NaN or within +-32767 counts, the setpoint NaN outside its
//    mode, fields telemetry does not carry NaN, theta/x/x_dot finite for finite angles and
//    velocities, |x| <= l1 + l2; device time finite, >= 0 and unwrapped by whole 2^32 us;
//  - each recorded row is one decoded telemetry frame;
//  - decoders: a message that decodes re-encodes to the same bytes; the report's carried
//    fields pack back into the same telemetry.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "qdd/protocol.hpp"
#include "serial/finger_link.hpp"

namespace {

namespace p = qdd::protocol;
using qdd::Status;
using qdd::Vec2;

#define CHECK(cond)                                                                         \
  do {                                                                                      \
    if (!(cond)) {                                                                          \
      std::fprintf(stderr, "fuzz_client: check failed at line %d: %s\n", __LINE__, #cond); \
      __builtin_trap();                                                                     \
    }                                                                                       \
  } while (0)

// How often each checked path was reached (printed at exit; run.sh requires every one from
// the seed corpus).
struct Reach {
  unsigned long telemetry_decoded = 0, acks_decoded = 0, hello_replies_decoded = 0;
  unsigned long params_decoded = 0, link_telemetry = 0, link_bad_frames = 0;
  unsigned long unmatched_replies = 0, clock_wraps = 0, rows_recorded = 0, telemetry_malformed = 0;
};
Reach g_reach;

void print_reach() {
  std::printf(
      "reach: telemetry_decoded=%lu acks_decoded=%lu hello_replies_decoded=%lu "
      "params_decoded=%lu link_telemetry=%lu link_bad_frames=%lu unmatched_replies=%lu "
      "clock_wraps=%lu rows_recorded=%lu telemetry_malformed=%lu\n",
      g_reach.telemetry_decoded, g_reach.acks_decoded, g_reach.hello_replies_decoded,
      g_reach.params_decoded, g_reach.link_telemetry, g_reach.link_bad_frames,
      g_reach.unmatched_replies, g_reach.clock_wraps, g_reach.rows_recorded,
      g_reach.telemetry_malformed);
  std::fflush(stdout);
}

constexpr p::MsgType kDeviceTypes[] = {p::MsgType::kTelemetry,  p::MsgType::kAck,
                                       p::MsgType::kError,      p::MsgType::kHelloReply,
                                       p::MsgType::kParamValue, p::MsgType::kPong};

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }
bool same_or_nan(float a, float b) { return same_bits(a, b) || (std::isnan(a) && std::isnan(b)); }
bool nan2(const Vec2<float>& v) { return std::isnan(v[0]) && std::isnan(v[1]); }
bool finite2(const Vec2<float>& v) { return std::isfinite(v[0]) && std::isfinite(v[1]); }
bool small2(const float* v, float bound) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::fabs(v[0]) <= bound &&
         std::fabs(v[1]) <= bound;
}

// A scaled int16 field decodes to NaN (-32768) or to at most 32767 counts.
void check_scaled(const Vec2<float>& v, float scale) {
  for (int i = 0; i < 2; ++i)
    CHECK(std::isnan(v[i]) || std::fabs(v[i]) <= 32767.0f * scale * (1.0f + 1e-6f));
}

// The report a telemetry frame stands for (docs/protocol.md, docs/state.md).
void check_report(const p::Telemetry& t, const qdd::FingerReport& r, const qdd::HandConfig<float>& cfg) {
  CHECK(r.time_us == t.time_us && static_cast<std::uint8_t>(r.mode) == t.mode &&
        r.flags == t.flags && r.faults == t.faults && r.trajectory_free == t.trajectory_free);
  for (int i = 0; i < 2; ++i) {
    CHECK(same_or_nan(r.q[i], t.q[i]) && same_or_nan(r.q_dot[i], t.q_dot[i]));
    CHECK(same_or_nan(r.i_q[i], t.i_q[i]) && same_or_nan(r.i_d[i], t.i_d[i]));
    CHECK(same_or_nan(r.tau_joint[i], t.tau_joint[i]) &&
          same_or_nan(r.tau_motor[i], t.tau_motor[i]));
    CHECK(same_or_nan(r.temperature[i], t.temperature[i]) &&
          same_or_nan(r.force_command[i], t.force_command[i]));
  }
  check_scaled(r.i_q, p::kCurrentScale);
  check_scaled(r.i_d, p::kCurrentScale);
  check_scaled(r.tau_joint, p::kTorqueScale);
  check_scaled(r.tau_motor, p::kTorqueScale);
  check_scaled(r.temperature, p::kTemperatureScale);
  check_scaled(r.force_command, p::kForceScale);
  // Not carried: NaN, never a stale or made-up value.
  CHECK(nan2(r.iq_ref) && nan2(r.u_q) && nan2(r.u_d) && nan2(r.tau_joint_desired));
  const Vec2<float> desired(t.desired[0], t.desired[1]);
  if (r.mode == qdd::ControlMode::kJoint) {
    CHECK(same_or_nan(r.theta_desired[0], desired[0]) && same_or_nan(r.theta_desired[1], desired[1]));
  } else {
    CHECK(nan2(r.theta_desired));
  }
  if (r.mode == qdd::ControlMode::kCartesian) {
    CHECK(same_or_nan(r.x_desired[0], desired[0]) && same_or_nan(r.x_desired[1], desired[1]));
  } else {
    CHECK(nan2(r.x_desired));
  }
  // Rebuilt with the hand's kinematics: finite motor angles (well below float overflow after
  // the reduction) give finite joint angles and a tip within reach.
  if (small2(t.q, 1e6f)) {
    CHECK(finite2(r.theta) && finite2(r.x));
    CHECK(r.x.norm() <= (cfg.finger.l1 + cfg.finger.l2) * (1.0f + 1e-5f));
    if (small2(t.q_dot, 1e6f)) CHECK(finite2(r.theta_dot) && finite2(r.x_dot));
  }
}

// Pure decoders on one payload: a message that decodes re-encodes to the same bytes.
template <class Msg>
bool roundtrip(const std::uint8_t* payload, std::size_t n, Msg* m) {
  p::Frame f;
  if (p::make_frame(p::MsgType::kAck, 0, payload, n, &f) != Status::kOk) return false;
  if (!p::unpack(f, m)) return false;
  std::uint8_t back[p::kMaxPayload];
  p::Writer w(back, sizeof(back));
  m->encode(w);
  CHECK(w.ok() && w.size() == n && std::memcmp(back, payload, n) == 0);
  return true;
}

void decoders(const std::uint8_t* payload, std::size_t n, const qdd::Transmission<float>& tr,
              const qdd::Finger2R<float>& finger, const qdd::HandConfig<float>& cfg) {
  if (n > p::kMaxPayload) n = p::kMaxPayload;
  p::Telemetry t;
  if (roundtrip(payload, n, &t)) {
    CHECK(n == p::kTelemetrySize && t.mode <= static_cast<std::uint8_t>(qdd::ControlMode::kCurrent));
    ++g_reach.telemetry_decoded;
    qdd::FingerReport r;
    p::report_from_telemetry(t, tr, finger, &r);
    check_report(t, r, cfg);
    // The carried fields pack back as they came.
    p::Telemetry again;
    p::telemetry_from_report(r, t.ack_seq, &again);
    CHECK(again.time_us == t.time_us && again.mode == t.mode && again.flags == t.flags &&
          again.faults == t.faults && again.trajectory_free == t.trajectory_free);
    for (int i = 0; i < 2; ++i) {
      CHECK(same_or_nan(again.q[i], t.q[i]) && same_or_nan(again.q_dot[i], t.q_dot[i]));
      CHECK(same_or_nan(again.i_q[i], t.i_q[i]) && same_or_nan(again.i_d[i], t.i_d[i]));
      CHECK(same_or_nan(again.temperature[i], t.temperature[i]));
      // Idle and current mode carry no set point: it decodes to NaN there.
      if (t.mode == 1 || t.mode == 2) CHECK(same_or_nan(again.desired[i], t.desired[i]));
    }
  }
  p::AckMsg a;
  if (roundtrip(payload, n, &a)) {
    CHECK(n == p::kAckSize);
    ++g_reach.acks_decoded;
  }
  p::HelloReply h;
  if (roundtrip(payload, n, &h)) {
    CHECK(n == p::kHelloReplySize);
    ++g_reach.hello_replies_decoded;
  }
  // ParamMsg has two layouts (GetParam: reg; ParamValue/SetParam: reg and value).
  for (bool with_value : {false, true}) {
    p::ParamMsg m;
    p::Reader r(payload, n);
    if (m.decode(r, with_value) && r.done()) {
      CHECK(n == (with_value ? p::kParamSize : p::kGetParamSize));
      std::uint8_t back[p::kParamSize];
      p::Writer w(back, sizeof(back));
      m.encode(w, with_value);
      CHECK(w.size() == n && std::memcmp(back, payload, n) == 0);
      ++g_reach.params_decoded;
    }
  }
}

// What one FrameReader over the whole stream sees.
struct Expected {
  std::uint64_t frames = 0, errors = 0, telemetry = 0, telemetry_bad = 0, pongs = 0;
  std::uint64_t zeros = 0;
  bool have_telemetry = false;
  p::Telemetry last{};
  std::uint16_t last_seq = 0;
  std::uint64_t wraps = 0;
};

Expected expect(const std::vector<std::uint8_t>& stream) {
  Expected e;
  p::FrameReader reader;
  p::Frame f;
  Status err = Status::kOk;
  std::uint32_t last_time = 0;
  for (std::uint8_t b : stream) {
    if (b == 0) ++e.zeros;
    const auto res = reader.push(b, &f, &err);
    if (res == p::FrameReader::Result::kError) ++e.errors;
    if (res != p::FrameReader::Result::kFrame) continue;
    ++e.frames;
    if (f.type == p::MsgType::kPong) ++e.pongs;
    if (f.type != p::MsgType::kTelemetry) continue;
    p::Telemetry t;
    if (!p::unpack(f, &t)) {
      ++e.telemetry_bad;
      continue;
    }
    if (e.have_telemetry && t.time_us < last_time && last_time - t.time_us > 0x80000000u)
      ++e.wraps;
    last_time = t.time_us;
    ++e.telemetry;
    e.have_telemetry = true;
    e.last = t;
    e.last_seq = f.seq;
  }
  return e;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(print_reach);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const qdd::HandConfig<float> config{};  // the thesis hand description
  static qdd::Transmission<float> tr;
  static qdd::Finger2R<float> finger;
  static const bool ready =
      qdd::Transmission<float>::create(config.transmission.n1, config.transmission.n2, &tr) ==
          Status::kOk &&
      qdd::make_finger(config, &finger) == Status::kOk;
  CHECK(ready);

  const std::uint8_t mode = data[0];
  ++data;
  --size;
  std::vector<std::uint8_t> stream;
  if ((mode & 1) == 0) {
    stream.assign(data, data + size);
    decoders(data, size, tr, finger, config);
  } else {
    std::size_t i = 0;
    while (i + 4 <= size) {
      const std::uint8_t sel = data[i] % 7;
      const std::uint16_t seq = static_cast<std::uint16_t>(data[i + 1] | (data[i + 2] << 8));
      std::size_t n = data[i + 3] % (p::kMaxPayload + 1);
      i += 4;
      p::MsgType type = kDeviceTypes[sel < 6 ? sel : 0];
      if (sel == 6 && i < size) type = static_cast<p::MsgType>(data[i++]);
      if (n > size - i) n = size - i;
      decoders(data + i, n, tr, finger, config);
      p::Frame f;
      CHECK(p::make_frame(type, seq, data + i, n, &f) == Status::kOk);
      std::uint8_t wire[p::kMaxWire];
      std::size_t len = 0;
      CHECK(p::encode_frame(f, wire, sizeof(wire), &len) == Status::kOk);
      stream.insert(stream.end(), wire, wire + len);
      i += n;
    }
  }

  qdd::serial::FingerLink link;
  CHECK(link.set_config(config) == Status::kOk);
  const bool record = (mode & 2) != 0;
  if (record) link.start_recording();
  // Chunks as reads would cut them: 1..64 bytes, picked by the mode byte.
  const std::size_t chunk = 1 + (mode >> 2) % 64;
  for (std::size_t i = 0; i < stream.size(); i += chunk)
    link.ingest(stream.data() + i, stream.size() - i < chunk ? stream.size() - i : chunk);

  const Expected e = expect(stream);
  const qdd::serial::LinkStats s = link.stats();
  CHECK(s.bytes_rx == stream.size());
  CHECK(s.frames_rx == e.frames && s.frames_rx * 7 <= stream.size());
  CHECK(s.frames_rx + s.bad_frames <= e.zeros + e.telemetry_bad);  // a frame ends at a 0x00
  CHECK(s.bad_frames == e.errors + e.telemetry_bad);
  CHECK(s.telemetry == e.telemetry && s.telemetry <= s.frames_rx);
  // Nobody waits on a closed link and no append is in flight: every reply but a heartbeat's
  // Pong is unmatched, and none is the feeder's.
  const std::uint64_t replies = e.frames - e.telemetry - e.telemetry_bad;
  CHECK(s.unmatched_replies == replies - e.pongs);
  CHECK(s.feed_refused == 0);
  CHECK(s.bytes_tx == 0 && s.commands == 0 && s.resends == 0 && s.feed_sent == 0 &&
        s.feed_underruns == 0);
  CHECK(link.feed_queued() == 0);
  g_reach.link_telemetry += s.telemetry;
  g_reach.link_bad_frames += s.bad_frames;
  g_reach.unmatched_replies += s.unmatched_replies;
  g_reach.clock_wraps += e.wraps;
  g_reach.telemetry_malformed += e.telemetry_bad;

  qdd::serial::FingerSample sample;
  CHECK(link.latest(&sample) == e.have_telemetry);
  if (e.have_telemetry) {
    check_report(e.last, sample.report, config);
    CHECK(sample.seq == e.last_seq && sample.ack_seq == e.last.ack_seq &&
          sample.rx_ok == e.last.rx_ok && sample.rx_bad == e.last.rx_bad);
    CHECK(std::isfinite(sample.device_time) && sample.device_time >= 0.0);
    CHECK(sample.device_time ==
          (static_cast<double>(e.wraps) * 4294967296.0 + e.last.time_us) * 1e-6);
    CHECK(std::isfinite(sample.host_time));
  }
  if (record) {
    const qdd::record::FingerRecorder rec = link.stop_recording();
    CHECK(rec.rows() == s.telemetry);
    g_reach.rows_recorded += rec.rows();
    for (double t : rec.time()) CHECK(std::isfinite(t) && t >= 0.0);
  }
  return 0;
}
