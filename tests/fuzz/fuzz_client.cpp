// libFuzzer target: the host client's side of the link (device -> host bytes).
// Input byte 0 picks the mode, bytes 1..4 a telemetry column mask M (little-endian, masked to
// the columns that exist):
//   even: the rest is a raw byte stream, as read from the port;
//   odd:  the rest is (type selector, seq lo, seq hi, length, payload...) records, each
//         wrapped into a valid frame of a device -> host type (Telemetry, Ack, Error,
//         HelloReply, ParamValue, Pong; selector % 7 == 6: any type, from the next byte), so
//         arbitrary payloads reach the client's decoders past the CRC.
// The stream goes into FingerLink::ingest (the reader thread's byte path) of a link that was
// never opened, in chunks whose size the input picks, after set_config with the thesis hand
// description (HandConfig<float>{}) and three subscriptions: layout 1 = the default columns,
// 2 = every column, 3 = M (set_telemetry on the closed link registers each layout's columns
// before its request fails: the columns of a tag are known before the request leaves). Frames
// of any other layout tag are the client's "unknown layout". Every payload (odd mode) or the
// input itself (even mode) also goes to the pure decoders: Telemetry with each of the three
// column sets (+ report_from_telemetry), AckMsg, HelloReply, GetParamMsg, ParamMsg.
//
// Checked (trap on violation), besides ASan/UBSan:
//  - the link's counters agree with one FrameReader over the whole stream: chunking changes
//    nothing; bytes_rx is every byte; a valid frame takes at least 7 bytes and a frame or
//    framing error ends at a delimiter; frames of a layout never asked for are counted as
//    such, never decoded; nothing was sent (the link is closed);
//  - latest() is the last telemetry frame that decoded, with its layout's columns, rebuilt per
//    docs/protocol.md: carried columns as sent, scaled columns NaN or within +-32767 counts,
//    counters whole numbers, the setpoint NaN outside its mode, every column not carried NaN,
//    and every field rebuilt from a column not carried NaN (theta/x: q; theta_dot: q_dot;
//    x_dot: q and q_dot; force: q and tau_joint; the setpoints: desired; thermal_budget:
//    temperature); theta/x/x_dot finite for finite angles and velocities, |x| <= l1 + l2;
//    device time finite, >= 0 and unwrapped by whole 2^32 us;
//  - each recorded row is one decoded telemetry frame;
//  - decoders: a telemetry payload decodes with a column set exactly when its length is
//    telemetry_payload_size(columns), and re-encodes to the same bytes; the report rebuilt
//    from it packs back (telemetry_from_report) into the same bytes; every other message
//    that decodes re-encodes to the same bytes.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "qdd/controller.hpp"
#include "qdd/protocol.hpp"
#include "serial/finger_link.hpp"

namespace {

namespace p = qdd::protocol;
using qdd::Status;
using qdd::Vec2;
using TC = p::TelemetryColumn;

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
  unsigned long telemetry_decoded = 0, telemetry_partial = 0, acks_decoded = 0;
  unsigned long hello_replies_decoded = 0, params_decoded = 0, link_telemetry = 0;
  unsigned long link_bad_frames = 0, unknown_layouts = 0, unmatched_replies = 0;
  unsigned long clock_wraps = 0, rows_recorded = 0, telemetry_malformed = 0;
};
Reach g_reach;

void print_reach() {
  std::printf(
      "reach: telemetry_decoded=%lu telemetry_partial=%lu acks_decoded=%lu "
      "hello_replies_decoded=%lu params_decoded=%lu link_telemetry=%lu link_bad_frames=%lu "
      "unknown_layouts=%lu unmatched_replies=%lu clock_wraps=%lu rows_recorded=%lu "
      "telemetry_malformed=%lu\n",
      g_reach.telemetry_decoded, g_reach.telemetry_partial, g_reach.acks_decoded,
      g_reach.hello_replies_decoded, g_reach.params_decoded, g_reach.link_telemetry,
      g_reach.link_bad_frames, g_reach.unknown_layouts, g_reach.unmatched_replies,
      g_reach.clock_wraps, g_reach.rows_recorded, g_reach.telemetry_malformed);
  std::fflush(stdout);
}

constexpr p::MsgType kDeviceTypes[] = {p::MsgType::kTelemetry,  p::MsgType::kAck,
                                       p::MsgType::kError,      p::MsgType::kHelloReply,
                                       p::MsgType::kParamValue, p::MsgType::kPong};


// The subscriptions the link is given: layout tag k (1..3) has kLayouts[k - 1].
struct Layouts {
  std::uint32_t columns[3];
  // The columns of a layout tag; false for a tag never asked for.
  bool find(std::uint8_t tag, std::uint32_t* out) const {
    if (tag < 1 || tag > 3) return false;
    *out = columns[tag - 1];
    return true;
  }
};

bool has(std::uint32_t columns, TC c) { return (columns & p::column_bit(c)) != 0; }
bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }
bool same_or_nan(float a, float b) { return same_bits(a, b) || (std::isnan(a) && std::isnan(b)); }
bool nan2(const Vec2<float>& v) { return std::isnan(v[0]) && std::isnan(v[1]); }
bool finite2(const Vec2<float>& v) { return std::isfinite(v[0]) && std::isfinite(v[1]); }
bool small2(const float* v, float bound) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::fabs(v[0]) <= bound &&
         std::fabs(v[1]) <= bound;
}

// A column's value as its wire type allows: int16 counts (or NaN), u16 counters, any f32.
void check_wire(const p::TelemetryColumnInfo& info, const float* v) {
  for (int i = 0; i < 2; ++i) {
    switch (info.wire) {
      case p::Wire::kF32: break;
      case p::Wire::kI16:
        CHECK(std::isnan(v[i]) || std::fabs(v[i]) <= 32767.0f * info.scale * (1.0f + 1e-6f));
        break;
      case p::Wire::kU16:
        CHECK(v[i] >= 0.0f && v[i] <= 65535.0f && v[i] == std::floor(v[i]));
        break;
    }
  }
}

// The report a telemetry frame stands for (docs/protocol.md, docs/state.md). from_link: the
// client's sample, whose thermal budget is rebuilt from the temperature.
void check_report(const p::Telemetry& t, const qdd::FingerReport& r,
                  const qdd::HandConfig<float>& cfg, bool from_link) {
  const std::uint32_t cols = t.columns;
  CHECK(r.time_us == t.time_us && static_cast<std::uint8_t>(r.mode) == t.mode &&
        r.flags == t.flags && r.faults == t.faults && r.trajectory_free == t.trajectory_free);
  for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
    const bool carried = ((cols >> c) & 1u) != 0;
    // A column not carried decodes as NaN, never a stale or made-up value.
    if (!carried) CHECK(std::isnan(t.value[c][0]) && std::isnan(t.value[c][1]));
    if (carried) check_wire(p::kTelemetryColumns[c], t.value[c]);
    if (p::report_field(static_cast<TC>(c)) == nullptr) continue;
    const Vec2<float>& v = r.*p::report_field(static_cast<TC>(c));
    CHECK(same_or_nan(v[0], t.value[c][0]) && same_or_nan(v[1], t.value[c][1]));
  }
  // Rebuilt from columns not carried: NaN.
  if (!has(cols, TC::kQ)) CHECK(nan2(r.theta) && nan2(r.x) && nan2(r.x_dot) && nan2(r.force));
  if (!has(cols, TC::kQDot)) CHECK(nan2(r.theta_dot) && nan2(r.x_dot));
  if (!has(cols, TC::kTauJoint)) CHECK(nan2(r.force));
  if (!has(cols, TC::kDesired)) CHECK(nan2(r.theta_desired) && nan2(r.x_desired));
  if (!from_link) {
    CHECK(nan2(r.thermal_budget));  // the host fills it from its description
  } else {
    // Rebuilt from the temperature: NaN where it is unknown (not carried, or sent as NaN;
    // qdd::thermal_budget once gave +inf there, found by this target).
    for (int m = 0; m < 2; ++m) {
      CHECK(std::isnan(r.thermal_budget[m]) == std::isnan(r.temperature[m]));
      CHECK(same_or_nan(r.thermal_budget[m], qdd::thermal_budget(cfg, r.temperature[m])));
    }
  }
  const float* desired = t.at(TC::kDesired);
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
  const float* q = t.at(TC::kQ);
  const float* q_dot = t.at(TC::kQDot);
  if (has(cols, TC::kQ) && small2(q, 1e6f)) {
    CHECK(finite2(r.theta) && finite2(r.x));
    CHECK(r.x.norm() <= (cfg.finger.l1 + cfg.finger.l2) * (1.0f + 1e-5f));
    if (has(cols, TC::kQDot) && small2(q_dot, 1e6f)) CHECK(finite2(r.theta_dot) && finite2(r.x_dot));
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

// One telemetry payload read with one column set.
void telemetry_decoder(const std::uint8_t* payload, std::size_t n, std::uint32_t columns,
                       const qdd::Transmission<float>& tr, const qdd::Finger2R<float>& finger,
                       const qdd::HandConfig<float>& cfg) {
  p::Telemetry t;
  t.columns = columns;
  const bool ok = roundtrip(payload, n, &t);
  // The length decides: any header mode of at most kCurrent decodes at the exact size.
  const bool mode_ok = n > 4 + 2 && payload[6] <= static_cast<std::uint8_t>(qdd::ControlMode::kCurrent);
  CHECK(ok == (n == p::telemetry_payload_size(columns) && mode_ok));
  if (!ok) return;
  ++g_reach.telemetry_decoded;
  if (columns != p::kAllTelemetryColumns) ++g_reach.telemetry_partial;
  CHECK(t.columns == columns && t.layout == payload[10]);
  qdd::FingerReport r;
  p::report_from_telemetry(t, tr, finger, &r);
  check_report(t, r, cfg, false);
  // The rebuilt report packs back into the same bytes. Not in the report: the layout tag, the
  // link counters, and the setpoint column outside joint and Cartesian mode (NaN there).
  p::Telemetry again;
  p::telemetry_from_report(r, t.ack_seq, &again);
  again.columns = columns;
  again.layout = t.layout;
  for (int k = 0; k < 2; ++k) again.at(TC::kLink)[k] = t.at(TC::kLink)[k];
  if (t.mode != 1 && t.mode != 2)
    for (int k = 0; k < 2; ++k) again.at(TC::kDesired)[k] = t.at(TC::kDesired)[k];
  std::uint8_t back[p::kMaxPayload];
  p::Writer w(back, sizeof(back));
  again.encode(w);
  CHECK(w.ok() && w.size() == n && std::memcmp(back, payload, n) == 0);
}

void decoders(const std::uint8_t* payload, std::size_t n, const Layouts& layouts,
              const qdd::Transmission<float>& tr, const qdd::Finger2R<float>& finger,
              const qdd::HandConfig<float>& cfg) {
  if (n > p::kMaxPayload) n = p::kMaxPayload;
  for (std::uint32_t columns : layouts.columns)
    telemetry_decoder(payload, n, columns, tr, finger, cfg);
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
  // GetParam's payload (reg) and ParamValue/SetParam's (reg and value).
  p::GetParamMsg g;
  if (roundtrip(payload, n, &g)) {
    CHECK(n == p::kGetParamSize);
    ++g_reach.params_decoded;
  }
  p::ParamMsg m;
  if (roundtrip(payload, n, &m)) {
    CHECK(n == p::kParamSize);
    ++g_reach.params_decoded;
  }
}

// What one FrameReader over the whole stream sees.
struct Expected {
  std::uint64_t frames = 0, errors = 0, telemetry = 0, telemetry_bad = 0, unknown = 0;
  std::uint64_t pongs = 0, zeros = 0;
  bool have_telemetry = false;
  p::Telemetry last{};
  std::uint16_t last_seq = 0;
  std::uint64_t wraps = 0;
};

Expected expect(const std::vector<std::uint8_t>& stream, const Layouts& layouts) {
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
    // The layout tag (payload offset 10) names the columns; 0 if the frame is too short.
    if (!layouts.find(f.length > 10 ? f.payload[10] : 0, &t.columns)) {
      ++e.unknown;
      continue;
    }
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

std::uint32_t le32(const std::uint8_t* d) {
  return static_cast<std::uint32_t>(d[0]) | (static_cast<std::uint32_t>(d[1]) << 8) |
         (static_cast<std::uint32_t>(d[2]) << 16) | (static_cast<std::uint32_t>(d[3]) << 24);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(print_reach);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 5) return 0;
  static const qdd::HandConfig<float> config{};  // the thesis hand description
  static qdd::Transmission<float> tr;
  static qdd::Finger2R<float> finger;
  static const bool ready =
      qdd::Transmission<float>::create(config.transmission.n1, config.transmission.n2, &tr) ==
          Status::kOk &&
      qdd::make_finger(config, &finger) == Status::kOk;
  CHECK(ready);

  const std::uint8_t mode = data[0];
  const Layouts layouts{{p::kDefaultTelemetryColumns, p::kAllTelemetryColumns,
                         le32(data + 1) & p::kAllTelemetryColumns}};
  data += 5;
  size -= 5;
  std::vector<std::uint8_t> stream;
  if ((mode & 1) == 0) {
    stream.assign(data, data + size);
    decoders(data, size, layouts, tr, finger, config);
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
      decoders(data + i, n, layouts, tr, finger, config);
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
  // The three subscriptions: on a closed link each request fails (nothing is sent), but its
  // layout tag (1, 2, 3 in order) already stands for its columns.
  for (std::uint32_t columns : layouts.columns) {
    Status device = Status::kOk;
    std::string why;
    CHECK(link.set_telemetry(0.0, columns, &device, &why) == qdd::serial::LinkStatus::kDisconnected);
  }
  const bool record = (mode & 2) != 0;
  if (record) link.start_recording();
  // Chunks as reads would cut them: 1..64 bytes, picked by the mode byte.
  const std::size_t chunk = 1 + (mode >> 2) % 64;
  for (std::size_t i = 0; i < stream.size(); i += chunk)
    link.ingest(stream.data() + i, stream.size() - i < chunk ? stream.size() - i : chunk);

  const Expected e = expect(stream, layouts);
  const qdd::serial::LinkStats s = link.stats();
  CHECK(s.bytes_rx == stream.size());
  CHECK(s.frames_rx == e.frames && s.frames_rx * 7 <= stream.size());
  CHECK(s.frames_rx + s.bad_frames <= e.zeros + e.telemetry_bad);  // a frame ends at a 0x00
  CHECK(s.bad_frames == e.errors + e.telemetry_bad);
  CHECK(s.telemetry == e.telemetry && s.telemetry <= s.frames_rx);
  CHECK(s.telemetry_unknown_layout == e.unknown);
  // Nobody waits on a closed link and no append is in flight: every reply but a heartbeat's
  // Pong is unmatched, and none is the feeder's.
  const std::uint64_t replies = e.frames - e.telemetry - e.telemetry_bad - e.unknown;
  CHECK(s.unmatched_replies == replies - e.pongs);
  CHECK(s.feed_refused == 0);
  CHECK(s.bytes_tx == 0 && s.commands == 0 && s.resends == 0 && s.feed_sent == 0 &&
        s.feed_underruns == 0);
  CHECK(link.feed_queued() == 0);
  g_reach.link_telemetry += s.telemetry;
  g_reach.link_bad_frames += s.bad_frames;
  g_reach.unknown_layouts += s.telemetry_unknown_layout;
  g_reach.unmatched_replies += s.unmatched_replies;
  g_reach.clock_wraps += e.wraps;
  g_reach.telemetry_malformed += e.telemetry_bad;

  qdd::serial::FingerSample sample;
  CHECK(link.latest(&sample) == e.have_telemetry);
  if (e.have_telemetry) {
    check_report(e.last, sample.report, config, true);
    CHECK(sample.columns == e.last.columns);
    const float* counters = e.last.at(TC::kLink);
    // The device's counters when the frame carries them, else 0.
    const bool link_col = has(e.last.columns, TC::kLink);
    CHECK(sample.seq == e.last_seq && sample.ack_seq == e.last.ack_seq &&
          sample.rx_ok == (link_col ? static_cast<std::uint16_t>(counters[0]) : 0) &&
          sample.rx_bad == (link_col ? static_cast<std::uint16_t>(counters[1]) : 0));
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
