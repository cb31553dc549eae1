// libFuzzer target: the firmware's safety paths (FingerApp, firmware/app/finger_app.hpp).
// The input is a program of operations, one opcode byte each followed by its arguments
// (reading past the end yields zeros): valid and invalid commands through the direct command
// API, frames through receive(), heartbeats, FOC ticks with poll(), clock jumps of any size
// (beyond control.watchdog_timeout too), encoder drift and phase-current readings (joint
// limits, sensor and thermal faults), and a HAL whose serial_write takes everything, nothing
// or a few bytes (transmit overflow). tests/fuzz/make_corpus.py writes the seeds.
//
// Checked on every tick and command, trapping on a violation:
//  - duties finite and in [0, 1];
//  - |iq_ref| <= motor.max_current of the configuration in use (the clamp, plus float rounding);
//  - watchdog: at an impedance tick with the finger active and not yet safe, after more than
//    control.watchdog_timeout without any command, frame or heartbeat, kFwFaultWatchdog is
//    latched and the finger is in the safe state (joint mode, zero stiffness, safe_damping,
//    trajectory stopped, trigger disarmed) when that tick returns;
//  - a fault-latched app refuses motion commands (kFault) and changes nothing;
//  - valid commands of an unfaulted app are accepted;
//  - the bytes the HAL accepted are a stream of whole, valid frames (overflow drops whole
//    frames, never cuts one) and the transmit queue never exceeds its buffer.
// How often each path was reached is printed at exit ("reach: ..."); run.sh fails when the
// seed corpus does not reach every one.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "finger_app.hpp"
#include "qdd/protocol.hpp"

namespace {

namespace p = qdd::protocol;
using qdd::Status;
using qdd::Vec2;
using qdd::firmware::FingerApp;

#define CHECK(cond)                                                                  \
  do {                                                                               \
    if (!(cond)) {                                                                   \
      std::fprintf(stderr, "fuzz_firmware_safety: check failed at line %d: %s\n",   \
                   __LINE__, #cond);                                                 \
      __builtin_trap();                                                              \
    }                                                                                \
  } while (0)

// How often each checked path was reached (over the whole run).
struct Reach {
  unsigned long watchdog_checked = 0;   // ticks where the watchdog property applied
  unsigned long watchdog_trips = 0;     // app's watchdog trips
  unsigned long joint_limit_trips = 0;  // safe states entered by the joint-limit check
  unsigned long fault_refusals = 0;     // motion commands refused by a latched fault
  unsigned long current_limited = 0;    // impedance ticks with the current clamp active
  unsigned long tx_dropped = 0;         // frames dropped by a full transmit buffer
  unsigned long partial_writes = 0;     // serial_write calls accepting less than offered
  unsigned long sensor_faults = 0;      // inputs ending with kFaultSensor latched
  unsigned long frames_out = 0;         // frames the HAL carried out
};
Reach g_reach;

void print_reach() {
  std::printf(
      "reach: watchdog_checked=%lu watchdog_trips=%lu joint_limit_trips=%lu "
      "fault_refusals=%lu current_limited=%lu tx_dropped=%lu partial_writes=%lu "
      "sensor_faults=%lu frames_out=%lu\n",
      g_reach.watchdog_checked, g_reach.watchdog_trips, g_reach.joint_limit_trips,
      g_reach.fault_refusals, g_reach.current_limited, g_reach.tx_dropped,
      g_reach.partial_writes, g_reach.sensor_faults, g_reach.frames_out);
  std::fflush(stdout);
}

// Reads the input; past its end every read is zero.
class Cursor {
 public:
  Cursor(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  bool more() const { return i_ < n_; }
  std::uint8_t u8() { return i_ < n_ ? d_[i_++] : 0; }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
  std::uint32_t u32() { return u16() | (static_cast<std::uint32_t>(u16()) << 16); }
  float raw_f32() {  // any bit pattern: NaN, inf, denormals, negatives
    const std::uint32_t b = u32();
    float f;
    std::memcpy(&f, &b, sizeof(f));
    return f;
  }
  float unit() { return static_cast<float>(u16()) / 65535.0f; }  // [0, 1]
  float range(float lo, float hi) { return lo + (hi - lo) * unit(); }
  const std::uint8_t* take(std::size_t* n) {  // up to *n bytes in place
    const std::size_t k = *n < n_ - i_ ? *n : n_ - i_;
    const std::uint8_t* at = d_ + i_;
    i_ += k;
    *n = k;
    return at;
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t i_ = 0;
};

// A motionless-unless-told finger: encoder counts drift by a per-tick velocity the input sets,
// phase currents are whatever the input says. Everything written goes through a FrameReader.
class FuzzHal : public qdd::firmware::Hal {
 public:
  std::uint64_t now = 0;  // us, the true clock (micros() wraps it as the MCU's does)
  std::uint32_t raw[2] = {0, 0};
  std::uint32_t cpr = 16384;  // the configuration's encoder.counts_per_rev (raw < cpr)
  std::int32_t velocity[2] = {0, 0};  // counts per FOC tick
  qdd::PhaseValues<float> currents[2]{};
  enum class Write { kAll, kNone, kSome } write_mode = Write::kAll;
  std::size_t write_some = 1;
  p::FrameReader out_reader;
  unsigned long frames_out = 0;
  unsigned long telemetry_out = 0;
  // The distinct telemetry column sets the app held at a tick (past kStreamed of them the
  // frames' lengths are no longer checked).
  static constexpr std::size_t kStreamed = 256;
  std::uint32_t streamed[kStreamed] = {};
  std::size_t streamed_n = 0;
  bool streamed_full = false;
  void streaming(std::uint32_t columns) {
    for (std::size_t c = 0; c < streamed_n; ++c)
      if (streamed[c] == columns) return;
    if (streamed_n < kStreamed)
      streamed[streamed_n++] = columns;
    else
      streamed_full = true;
  }

  std::uint32_t micros() override { return static_cast<std::uint32_t>(now); }
  void read_sensors(qdd::FingerSensors<float>* s) override {
    for (int m = 0; m < 2; ++m) {
      const std::int64_t c = (static_cast<std::int64_t>(raw[m]) + velocity[m]) % cpr;
      raw[m] = static_cast<std::uint32_t>(c < 0 ? c + cpr : c);
      s->encoder_raw[m] = raw[m];
      s->currents[m] = currents[m];
    }
  }
  void write_duties(const qdd::FingerDuties<float>& d) override {
    for (const auto& m : d.motor)
      CHECK(m.a >= 0.0f && m.a <= 1.0f && m.b >= 0.0f && m.b <= 1.0f && m.c >= 0.0f &&
            m.c <= 1.0f);  // also false for NaN
  }
  std::size_t serial_read(std::uint8_t*, std::size_t) override { return 0; }
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override {
    std::size_t k = n;
    if (write_mode == Write::kNone) k = 0;
    if (write_mode == Write::kSome && write_some < n) k = write_some;
    if (k < n) ++g_reach.partial_writes;
    p::Frame f;
    Status e = Status::kOk;
    for (std::size_t i = 0; i < k; ++i) {
      const auto r = out_reader.push(buf[i], &f, &e);
      CHECK(r != p::FrameReader::Result::kError);  // never a cut or corrupt frame
      if (r == p::FrameReader::Result::kFrame) {
        ++frames_out;
        if (f.type == p::MsgType::kTelemetry) {
          ++telemetry_out;
          // A telemetry frame holds exactly the columns the app streamed at some tick, and
          // decodes with them.
          bool fits = streamed_full;
          for (std::size_t c = 0; c < streamed_n && !fits; ++c) {
            p::Telemetry t;
            t.columns = streamed[c];
            fits = f.length == p::telemetry_payload_size(streamed[c]) && p::unpack(f, &t);
          }
          CHECK(fits);
        }
      }
    }
    return k;
  }
};

// Everything a refused command must leave as it was.
struct Snapshot {
  qdd::ControlMode mode;
  bool running, armed, safe;
  qdd::JointImpedanceCommand<float> joint;
  qdd::CartesianImpedanceCommand<float> cart;
};

Snapshot snapshot(const FingerApp& app) {
  const auto& st = app.controller().state();
  return {st.mode, app.trajectory().running(), st.trigger_armed, app.in_safe_state(),
          app.controller().joint_command(), app.controller().cartesian_command()};
}

bool same_bits(const Vec2<float>& a, const Vec2<float>& b) {
  return std::memcmp(&a[0], &b[0], sizeof(float)) == 0 &&
         std::memcmp(&a[1], &b[1], sizeof(float)) == 0;
}

bool unchanged(const Snapshot& a, const Snapshot& b) {
  return a.mode == b.mode && a.running == b.running && a.armed == b.armed &&
         a.safe == b.safe && same_bits(a.joint.theta_d, b.joint.theta_d) &&
         same_bits(a.joint.stiffness, b.joint.stiffness) &&
         same_bits(a.joint.damping, b.joint.damping) && same_bits(a.cart.x_d, b.cart.x_d) &&
         same_bits(a.cart.stiffness, b.cart.stiffness) &&
         same_bits(a.cart.damping, b.cart.damping) &&
         same_bits(a.cart.force_limit, b.cart.force_limit);
}

class Program {
 public:
  Program(const std::uint8_t* d, std::size_t n) : in_(d, n) {}

  void run() {
    CHECK(app_.init(&hal_, qdd::HandConfig<float>{}, 0) == Status::kOk);
    place(1.0f, 0.8f);  // homed inside the joint limits
    last_input_ = hal_.now;
    for (int ops = 0; in_.more() && ops < 4096; ++ops) step();
    if (app_.counters().tx_dropped > 0) g_reach.tx_dropped += app_.counters().tx_dropped;
    if (app_.controller().state().faults & qdd::kFaultSensor) ++g_reach.sensor_faults;
    g_reach.frames_out += hal_.frames_out;
    CHECK(hal_.telemetry_out <= app_.counters().telemetry_sent);
  }

 private:
  // Homes the encoders at joint angles (t1, t2): q = G^-1 theta (theta1 = (q1 - q2)/(2 n1),
  // theta2 = (q1 + q2)/(2 n1)), counts consistent with q.
  void place(float t1, float t2) {
    const float n1 = app_.config().transmission.n1;
    const Vec2<float> q(n1 * (t1 + t2), n1 * (t2 - t1));
    const float turn = 2.0f * qdd::kPi<float>;
    const float cpr = app_.config().encoder.counts_per_rev;
    for (int m = 0; m < 2; ++m) {
      const float single = q[m] - turn * std::floor(q[m] / turn);
      hal_.raw[m] = static_cast<std::uint32_t>(std::lround(single / turn * cpr)) %
                    static_cast<std::uint32_t>(cpr);
      hal_.velocity[m] = 0;
    }
    app_.set_encoder_reference(hal_.raw, q);
  }

  void fed() { last_input_ = hal_.now; }  // any input that may feed the watchdog

  Vec2<float> pair(float lo, float hi) { return Vec2<float>(in_.range(lo, hi), in_.range(lo, hi)); }
  Vec2<float> raw_pair() { return Vec2<float>(in_.raw_f32(), in_.raw_f32()); }

  qdd::CartesianImpedanceCommand<float> cartesian(bool valid) {
    qdd::CartesianImpedanceCommand<float> c;
    if (!valid) {
      c.x_d = raw_pair();
      c.stiffness = raw_pair();
      c.damping = raw_pair();
      c.force_limit = raw_pair();
      return c;
    }
    const auto& k = app_.controller().kinematics();
    const float r = (k.l1() + k.l2()) * 0.999f * in_.unit();  // reachable: |x_d| < l1 + l2
    const float a = in_.range(-qdd::kPi<float>, qdd::kPi<float>);
    c.x_d = Vec2<float>(r * std::cos(a), r * std::sin(a));
    c.stiffness = pair(0.0f, 3000.0f);  // N/m: enough to saturate the current clamp
    c.damping = pair(0.0f, 30.0f);
    const std::uint8_t lim = in_.u8();
    const float inf = std::numeric_limits<float>::infinity();
    c.force_limit = (lim & 1) ? pair(0.0f, 30.0f) : Vec2<float>(inf, inf);
    return c;
  }

  // A motion command: refused with kFault, changing nothing, whenever a fault is latched.
  template <class F>
  Status motion(F&& command, bool valid_if_unfaulted) {
    const bool faulted = app_.faults() != 0;
    const Snapshot before = snapshot(app_);
    fed();
    const Status s = command();
    if (faulted) {
      CHECK(s == Status::kFault);
      CHECK(unchanged(before, snapshot(app_)));
      ++g_reach.fault_refusals;
    } else if (valid_if_unfaulted && !app_.calibrating()) {  // a run refuses motion
      CHECK(s == Status::kOk);
    }
    if (s != Status::kOk) CHECK(unchanged(before, snapshot(app_)));
    return s;
  }

  // One FOC tick (and a poll, as the main loop does), with the per-tick checks.
  void tick() {
    const std::uint32_t ratio = app_.foc_ratio();
    const bool impedance_tick = app_.controller().state().ticks % ratio == 0;
    const bool was_safe = app_.in_safe_state();
    hal_.cpr = static_cast<std::uint32_t>(app_.config().encoder.counts_per_rev);
    const std::uint32_t trips = app_.counters().watchdog_trips;
    const std::uint8_t fw_before = app_.firmware_faults();
    hal_.streaming(app_.telemetry_columns());  // what a snapshot of this tick would carry
    app_.foc_tick();
    const auto& st = app_.controller().state();
    const auto& cfg = app_.config();
    // The current clamp: |tau_m| <= kt max_current, iq_ref = tau_m / kt (float rounding).
    const float i_max = cfg.motor.max_current * (1.0f + 8.0f * std::numeric_limits<float>::epsilon());
    CHECK(std::fabs(st.iq_ref[0]) <= i_max && std::fabs(st.iq_ref[1]) <= i_max);
    if (impedance_tick) {
      if (st.current_limited) ++g_reach.current_limited;
      const bool active = st.mode != qdd::ControlMode::kIdle || app_.trajectory().running();
      const std::uint64_t silent = hal_.now - last_input_;
      // The app measures silence as a u32 microsecond difference (float seconds), so only
      // silences below 2^31 us (35 min) are judged: a control.watchdog_timeout beyond 2^32 us
      // (which validation accepts) can never trip -- reported, see issue 11's notes.
      const double timeout_us = static_cast<double>(cfg.control.watchdog_timeout) * 1e6;
      if (active && !was_safe && silent < (1ull << 31) &&
          static_cast<double>(silent) > timeout_us * (1.0 + 1e-6) + 1.0) {
        ++g_reach.watchdog_checked;
        CHECK((app_.firmware_faults() & qdd::kFwFaultWatchdog) != 0);
        CHECK(app_.in_safe_state());
      }
      if (app_.counters().watchdog_trips != trips) ++g_reach.watchdog_trips;
      if ((app_.firmware_faults() & ~fw_before & qdd::kFwFaultJointLimit) != 0)
        ++g_reach.joint_limit_trips;
      if (app_.in_safe_state() && !was_safe) {
        // The safe state: damping only, nothing playing, nothing armed.
        const auto& j = app_.controller().joint_command();
        CHECK(st.mode == qdd::ControlMode::kJoint);
        CHECK(j.stiffness[0] == 0.0f && j.stiffness[1] == 0.0f);
        CHECK(j.damping[0] == cfg.control.safe_damping && j.damping[1] == cfg.control.safe_damping);
        CHECK(!app_.trajectory().running() && !st.trigger_armed);
        CHECK(app_.firmware_faults() != 0);
      }
      // A latched fault or the safe state shows in the report.
      CHECK(app_.report().faults == app_.faults());
      CHECK(((app_.report().flags & qdd::kReportSafeState) != 0) == app_.in_safe_state());
    }
    app_.poll();
    CHECK(app_.tx_pending() <= qdd::firmware::kTxBufferSize);
  }

  void send_frame(p::MsgType type, std::uint16_t seq, const std::uint8_t* payload, std::size_t n) {
    p::Frame f;
    CHECK(p::make_frame(type, seq, payload, n > p::kMaxPayload ? p::kMaxPayload : n, &f) ==
          Status::kOk);
    std::uint8_t wire[p::kMaxWire];
    std::size_t len = 0;
    CHECK(p::encode_frame(f, wire, sizeof(wire), &len) == Status::kOk);
    fed();
    app_.receive(wire, len);
  }
  template <class Msg>
  void send_msg(p::MsgType type, const Msg& m) {
    std::uint8_t payload[p::kMaxPayload];
    p::Writer w(payload, sizeof(payload));
    m.encode(w);
    send_frame(type, seq_++, payload, w.size());
  }

  void step() {
    const std::uint8_t op = in_.u8();
    const bool valid = (op & 0x80) == 0;  // high bit: the raw (any bits) variant
    switch (op & 0x7F) {
      case 0:  // idle
        fed();
        CHECK(app_.set_idle() == Status::kOk);
        CHECK(!app_.in_safe_state());
        break;
      case 1: {  // joint impedance
        qdd::JointImpedanceCommand<float> c;
        if (valid) {
          // Valid targets: the joint limits and up to kJointLimitMargin past them (farther is
          // refused as joint_limit: the finger would trip there).
          const auto& fl = app_.config().finger;
          const float m = 0.99f * qdd::kJointLimitMargin;
          c.theta_d = Vec2<float>(in_.range(fl.theta1_min - m, fl.theta1_max + m),
                                  in_.range(fl.theta2_min - m, fl.theta2_max + m));
          c.stiffness = pair(0.0f, 20.0f);  // N m/rad: 1 rad off saturates the clamp
          c.damping = pair(0.0f, 0.5f);
        } else {
          c.theta_d = raw_pair();
          c.stiffness = raw_pair();
          c.damping = raw_pair();
        }
        motion([&] { return app_.set_joint_impedance(c); }, valid);
        break;
      }
      case 2: {  // Cartesian impedance
        const auto c = cartesian(valid);
        motion([&] { return app_.set_cartesian_impedance(c); }, valid);
        break;
      }
      case 3: {  // stiffness trigger
        qdd::StiffnessTrigger<float> t;
        t.displacement = valid ? in_.range(1e-4f, 0.02f) : in_.raw_f32();
        t.then = cartesian(valid);
        motion([&] { return app_.arm_trigger(t); }, valid);
        break;
      }
      case 4:
        fed();
        CHECK(app_.disarm_trigger() == Status::kOk);
        CHECK(!app_.controller().state().trigger_armed);
        break;
      case 5:
        fed();
        CHECK(app_.clear_faults() == Status::kOk);
        CHECK(app_.firmware_faults() == 0);
        break;
      case 6: {  // trajectory segment
        qdd::TrajectorySegment<float> s;
        s.kind = static_cast<qdd::TrajectorySegmentKind>(valid ? in_.u8() % 3 : in_.u8());
        s.duration = valid ? in_.range(1e-3f, 0.3f) : in_.raw_f32();
        s.point = valid ? pair(-0.08f, 0.08f) : raw_pair();
        s.radius = valid ? in_.range(1e-3f, 0.03f) : in_.raw_f32();
        s.angle0 = valid ? in_.range(-7.0f, 7.0f) : in_.raw_f32();
        s.angle1 = valid ? in_.range(-7.0f, 7.0f) : in_.raw_f32();
        fed();
        (void)app_.trajectory_append(s);
        break;
      }
      case 7: {  // trajectory start
        qdd::firmware::TrajectoryGains g;
        const auto c = cartesian(valid);
        g.stiffness = c.stiffness;
        g.damping = c.damping;
        g.force_limit = c.force_limit;
        const bool loop = in_.u8() & 1;
        const bool empty = app_.trajectory().size() == 0;
        motion([&] { return app_.trajectory_start(g, loop); }, valid && !empty);
        break;
      }
      case 8:
        fed();
        CHECK(app_.trajectory_clear() == Status::kOk);
        break;
      case 9: {  // parameter register (anything, or a value near the current one)
        std::size_t count = 0;
        const auto* fields = qdd::config_fields<float>(&count);
        const std::uint16_t reg = valid ? static_cast<std::uint16_t>(in_.u8() % count) : in_.u16();
        float v = in_.raw_f32();
        if (valid && reg < count) {
          qdd::HandConfig<float> cfg = app_.config();
          v = fields[reg].ref(cfg) * in_.range(0.5f, 2.0f);
        }
        const bool was_idle = app_.controller().state().mode == qdd::ControlMode::kIdle &&
                              !app_.trajectory().running();
        fed();
        const Status s = app_.set_param(reg, &v);
        if (!was_idle && reg < count) CHECK(s == Status::kWrongMode);
        break;
      }
      case 10: {
        float v = 0;
        (void)app_.get_param(in_.u16(), &v);
        break;
      }
      case 11: {  // telemetry rate and columns (any bits in the raw variant)
        const float hz = valid ? in_.range(0.0f, app_.config().control.impedance_rate) : in_.raw_f32();
        const std::uint32_t bits = in_.u32();
        const std::uint32_t columns = valid ? bits & p::kAllTelemetryColumns : bits;
        const std::uint8_t layout = in_.u8();
        const std::uint32_t before = app_.telemetry_columns();
        fed();
        const Status s = app_.set_telemetry(hz, columns, layout);
        if (valid) CHECK(s == Status::kOk);
        // Columns beyond the table are refused, and a refusal changes nothing.
        if ((columns & ~p::kAllTelemetryColumns) != 0) CHECK(s != Status::kOk);
        CHECK(app_.telemetry_columns() == (s == Status::kOk ? columns : before));
        break;
      }
      case 12:
        fed();
        app_.heartbeat();
        break;
      case 13: {  // run FOC ticks, the clock advancing one FOC period each
        const int n = 1 + in_.u8() * (valid ? 1 : 8);
        for (int i = 0; i < n; ++i) {
          double dt_us = static_cast<double>(app_.foc_period()) * 1e6;
          if (!(dt_us >= 1.0)) dt_us = 1.0;
          if (dt_us > 1e6) dt_us = 1e6;  // at most a second per tick (a wild impedance_rate)
          hal_.now += static_cast<std::uint64_t>(dt_us);
          tick();
        }
        break;
      }
      case 14:  // the clock jumps (a stalled loop, a host gone quiet), up to ~35 min
        hal_.now += valid ? in_.u16() * 16ull : (in_.u32() & 0x7FFFFFFFu);
        break;
      case 15:  // encoder drift (counts per FOC tick) or a jump
        if (valid) {
          hal_.velocity[0] = static_cast<std::int8_t>(in_.u8()) / 8;
          hal_.velocity[1] = static_cast<std::int8_t>(in_.u8()) / 8;
        } else {
          hal_.raw[0] = in_.u16() % hal_.cpr;
          hal_.raw[1] = in_.u16() % hal_.cpr;
        }
        break;
      case 16:  // phase currents (A), any bits in the raw variant
        for (auto& c : hal_.currents) {
          if (valid) {
            const float a = in_.range(-20.0f, 20.0f), b = in_.range(-20.0f, 20.0f);
            c = {a, b, -a - b};
          } else {
            c = {in_.raw_f32(), in_.raw_f32(), in_.raw_f32()};
          }
        }
        break;
      case 17: {  // the link's state: takes all, none, or a few bytes per write
        const std::uint8_t m = in_.u8();
        hal_.write_mode = m % 3 == 0 ? FuzzHal::Write::kAll
                          : m % 3 == 1 ? FuzzHal::Write::kNone : FuzzHal::Write::kSome;
        hal_.write_some = 1 + m / 3;
        break;
      }
      case 18: {  // Hello (a session), any version in the raw variant
        p::Hello h;
        h.session_id = in_.u32();
        if (!valid) h.protocol_version = in_.u16();
        send_msg(p::MsgType::kHello, h);
        break;
      }
      case 19: {  // any frame: type, seq, payload
        const auto type = static_cast<p::MsgType>(in_.u8());
        const std::uint16_t seq = in_.u16();
        std::size_t n = in_.u8() % (p::kMaxPayload + 1);
        const std::uint8_t* payload = in_.take(&n);
        send_frame(type, seq, payload, n);
        break;
      }
      case 20: {  // raw bytes on the line
        std::size_t n = in_.u8();
        const std::uint8_t* bytes = in_.take(&n);
        fed();
        app_.receive(bytes, n);
        break;
      }
      case 21: {  // a valid joint command as a frame (the server's path to the same API)
        p::JointImpedanceMsg m;
        for (int i = 0; i < 2; ++i) {
          m.theta_d[i] = in_.range(-0.5f, 3.0f);
          m.stiffness[i] = in_.range(0.0f, 20.0f);
          m.damping[i] = in_.range(0.0f, 0.5f);
        }
        const bool faulted = app_.faults() != 0;
        const Snapshot before = snapshot(app_);
        send_msg(p::MsgType::kJointImpedance, m);
        if (faulted) CHECK(unchanged(before, snapshot(app_)));
        break;
      }
      case 22:  // re-home (a new pose within or beyond the limits)
        place(in_.range(-0.5f, 3.5f), in_.range(-2.0f, 2.8f));
        break;
      case 23: {  // motor currents: within motor.max_current (valid) or any bits (raw)
        const float lim = app_.config().motor.max_current;
        const Vec2<float> iq = valid ? Vec2<float>(in_.range(-lim, lim), in_.range(-lim, lim))
                                     : raw_pair();
        const bool faulted = app_.faults() != 0;
        const Snapshot before = snapshot(app_);
        fed();
        const Status s = app_.set_motor_currents(iq);
        if (faulted) {
          CHECK(s == Status::kFault && unchanged(before, snapshot(app_)));
        } else if (valid && !app_.calibrating()) {
          CHECK(s == Status::kOk);
        }
        if (s != Status::kOk) CHECK(unchanged(before, snapshot(app_)));
        break;
      }
      default: break;
    }
  }

  Cursor in_;
  FuzzHal hal_;
  FingerApp app_;
  std::uint64_t last_input_ = 0;
  std::uint16_t seq_ = 1;
};

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(print_reach);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Program prog(data, size);
  prog.run();
  return 0;
}
