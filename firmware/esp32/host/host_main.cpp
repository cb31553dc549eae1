// The ESP32 layer on the host: runs the firmware's real setup()/loop() (firmware/esp32/src,
// compiled against SimpleFOC's sources) on the board model over the simulated plant, one
// scenario per process (a process is one power-up), and checks what a first-time builder with a
// bench supply would meet. Usage: esp32_host_check SCENARIO
//   boot_hold        boot, calibrate, align (encoder offsets the board chose), idle at 50 %,
//                    hold a joint impedance pose over the serial protocol, the link watchdog
//                    drops the gates, ClearFaults brings them back
//   reversed         one encoder mounted reversed, a rotor starting 179 deg electrical from the
//                    alignment field: direction and offset still right, the pose still held
//   dead_amplifiers  the shunt amplifiers never power up: boot refuses, gates stay off
//   locked_rotor     rotors blocked: alignment refuses, naming the motor
//   nfault           the DRV8302 pulls nFAULT low while holding: gates off within a tick
//   hang             the loop stops: the timer interrupt drops the gates, the task watchdog
//                    resets the chip
//   overrun          ticks that cost more than the period: the overrun fault drops the gates
//   register         the PC writes a motor.pole_pairs other than alignment measured: gates off
//   duty_cap         the low-side duty cap on a saturated vector
//   alignment        the sweep analysis on synthetic encoder records: each refusal, by name
//   calibrate_store NVS  boot with an empty flash, the PC runs the calibration over the link:
//                    record stored in NVS (the file NVS) without tripping the stall guard
//   stored_boot NVS  the next power-up with that flash, the finger 0.03 rad off its homing
//                    pose: no alignment sweep (only the record's 0.5 V check, which turns no
//                    rotor), the stored joint zero gives the true pose, the pose held
//   corrupt_store NVS  the same flash with one byte of the record flipped: refused by its
//                    CRC, the boot aligns as with an empty flash
//   remounted NVS    the same flash, motor 1's encoder remounted 30 electrical degrees round:
//                    the record's check at power-up sees the rotor turn, the boot aligns
//   remounted_180 NVS  the same, 180 degrees round: the field's step shows it, the boot aligns
#include <Arduino.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "board.hpp"
#include "board_model.hpp"
#include "firmware.hpp"
#include "qdd/protocol.hpp"
#include "qdd/report.hpp"

void setup();
void loop();
Firmware& qdd_firmware();

namespace {

namespace p = qdd::protocol;
using hostboard::Board;
using hostboard::BoardOptions;

constexpr double kPi = 3.141592653589793;
constexpr double kTwoPi = 2.0 * kPi;
const qdd::HandConfig<double> kConfig{};  // the description the firmware boots with
int failures = 0;

void check(bool ok, const std::string& what) {
  std::printf("  %s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++failures;
}

std::string fmt(const char* f, double a, double b = 0.0, double c = 0.0) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), f, a, b, c);
  return buf;
}

double wrap_pi(double a) { return std::remainder(a, kTwoPi); }

Board& model() { return Board::get(); }
Firmware& fw() { return qdd_firmware(); }

std::uint16_t tx_seq = 1;
double last_frame_s = 0.0;  // when the test last sent a frame
template <class Msg>
void send(p::MsgType type, const Msg* msg) {
  last_frame_s = model().now();
  std::uint8_t payload[p::kMaxPayload];
  p::Writer w(payload, sizeof(payload));
  if (msg != nullptr) msg->encode(w);
  p::Frame f;
  p::make_frame(type, tx_seq++, payload, msg != nullptr ? w.size() : 0, &f);
  std::uint8_t wire[p::kMaxWire];
  std::size_t n = 0;
  p::encode_frame(f, wire, sizeof(wire), &n);
  auto& rx = model().serial_rx();
  rx.push_back(0);
  for (std::size_t k = 0; k < n; ++k) rx.push_back(wire[k]);
  rx.push_back(0);
}
void send_empty(p::MsgType type) { send<p::Hello>(type, nullptr); }

//! Runs the loop for `seconds`, pinging every ping_s (0: never); each pass calls watch().
template <class Watch>
void run(double seconds, double ping_s, Watch watch) {
  const double end = model().now() + seconds;
  double next_ping = model().now();
  while (model().now() < end && !model().watchdog_reset()) {
    if (ping_s > 0.0 && model().now() >= next_ping) {
      send_empty(p::MsgType::kPing);
      next_ping += ping_s;
    }
    loop();
    model().idle_pass();
    watch();
  }
}
void run(double seconds, double ping_s = 0.0) {
  run(seconds, ping_s, [] {});
}

//! Electrical angle error (deg) of the controller's field angle for motor m (its motor angle
//! from the directed, zeroed encoder counts, times the pole pairs, minus its offset), against
//! the plant's rotor. At rest.
double offset_error_deg(int m) {
  const double pp = kConfig.motor.pole_pairs;
  const double theta_ctrl = pp * static_cast<double>(fw().app().controller().state().q[m]) -
                            static_cast<double>(fw().electrical_offset(m));
  return wrap_pi(theta_ctrl - pp * model().plant().q()[m]) * 180.0 / kPi;
}

bool boot(const BoardOptions& o) {
  model().reset(o);
  setup();
  return fw().running();
}

//! The same, with `before_power_up(board)` run after the board's reset (its flash read back),
//! before setup().
template <class F>
bool boot(const BoardOptions& o, F before_power_up) {
  model().reset(o);
  before_power_up(model());
  setup();
  return fw().running();
}

// Boot checks shared by the scenarios that boot: offsets, alignment, idle duties.
void check_boot(const BoardOptions& o) {
  check(fw().running(), std::string("boot succeeded") + (fw().running() ? "" : fw().why()));
  // Offsets: one ADC code (0.8 mV) plus 4 sigma of the 2000-sample mean of the ADC noise.
  const double tol = 3.3 / 4095.0 + 4.0 * o.adc_noise_volts / std::sqrt(2000.0);
  for (int m = 0; m < 2; ++m)
    for (int ph = 0; ph < 2; ++ph) {
      const double err = fw().hal().offset_volts(m, ph) - model().amp_mid(m, ph);
      check(std::fabs(err) < tol,
            fmt("motor %.0f phase %.0f offset within %.2f mV of the amplifier's mid-rail", m, ph,
                tol * 1e3) + fmt(" (%.3f mV)", err * 1e3));
    }
  // Idle after boot: zero current commanded, so duties at 50 %. A calibration error of
  // delta amperes would settle at |d - 0.5| ~ R delta / V_bus: 0.01 is 0.6 A of phantom current
  // (0.2 ohm, 12 V); uncalibrated amplifiers chase ~34 A and sit at 0.93 / 0.07.
  double worst = 0.0, worst_i = 0.0;
  const std::uint32_t writes0 = model().duty_writes();
  run(0.3, 0.0, [&] {
    for (int m = 0; m < 2; ++m) {
      worst_i = std::fmax(worst_i, std::hypot(model().plant().i_q(m), model().plant().i_d(m)));
      const qdd::PhaseValues<double> d = model().duty(m);
      worst = std::fmax(worst, std::fmax(std::fabs(d.a - 0.5),
                                         std::fmax(std::fabs(d.b - 0.5), std::fabs(d.c - 0.5))));
    }
  });
  check(model().gate(0) && model().gate(1), "gates on in idle");
  check(model().duty_writes() - writes0 > 2000, "the FOC loop writes the duties in idle");
  check(worst < 0.01, fmt("idle duties within 0.5 +- 0.01 over 0.3 s (worst |d - 0.5| = %.4f)", worst));
  check(worst_i < 0.6, fmt("idle winding current below 0.6 A (worst %.3f A)", worst_i));
  // The field angles, now that the controller's pose comes from its encoders (until the first
  // tick it is the pose the boot referenced at).
  for (int m = 0; m < 2; ++m) {
    const qdd::firmware::MotorCalibration& a = fw().app().calibration_record().motor[m];
    check(a.direction == o.encoder_direction[m],
          fmt("motor %.0f direction %+.0f in use (encoder mounted %+.0f)", m, a.direction,
              o.encoder_direction[m]));
    check(std::fabs(a.pole_pairs - kConfig.motor.pole_pairs) < 0.1,
          fmt("motor %.0f pole pairs measured %.3f (motor has %.0f)", m, a.pole_pairs,
              kConfig.motor.pole_pairs));
    const double e = offset_error_deg(m);
    check(std::fabs(e) < 2.0, fmt("motor %.0f electrical offset error %.3f deg (< 2 deg)", m, e));
  }
}

// Handshake and a joint impedance pose held for 1.5 s; returns the final pose error bound check.
void hold_pose(const qdd::Vec2<double>& offset) {
  p::Hello h;
  h.session_id = 42;
  send(p::MsgType::kHello, &h);
  p::JointImpedanceMsg j;
  const qdd::Vec2<double> target = model().plant().theta() + offset;
  const double k = 1.0, b = 0.03;  // N m/rad, N m s/rad (the HIL checks stay <= 1 N m/rad)
  for (int i = 0; i < 2; ++i) {
    j.theta_d[i] = static_cast<float>(target[i]);
    j.stiffness[i] = static_cast<float>(k);
    j.damping[i] = static_cast<float>(b);
  }
  send(p::MsgType::kJointImpedance, &j);
  run(1.5, 0.05);
  // The static error a spring k leaves: gravity on both links at full reach plus the motors'
  // Coulomb friction and cogging reflected to the joints (G^-T, both motors at their bound).
  const qdd::sim::FingerPlant& pl = model().plant();
  const double gravity = (kConfig.finger.link1_mass + kConfig.finger.link2_mass) * 9.81 *
                         (kConfig.finger.l1 + kConfig.finger.l2);
  const double loss = kConfig.motor.coulomb_friction + kConfig.motor.cogging_amplitude;
  const qdd::Vec2<double> reflected = pl.transmission().joint_torques(qdd::Vec2<double>(loss, loss));
  const double bound = (gravity + std::fabs(reflected[0]) + std::fabs(reflected[1])) / k;
  const qdd::Vec2<double> err = pl.theta() - target;
  check(err.cwiseAbs().maxCoeff() < bound,
        fmt("joint pose held: error (%.4f, %.4f) rad, bound %.4f rad", err[0], err[1], bound));
  check(std::fabs(offset[0]) > bound || std::fabs(offset[1]) > bound ||
            (pl.theta() - (target - offset)).cwiseAbs().maxCoeff() > 0.5 * std::fabs(offset[0]),
        "the finger moved to the new pose (not merely stayed where it was)");
  const LoopRates& r = fw().rates();
  std::printf("  achieved rates: FOC %.1f Hz, impedance %.1f Hz, missed ticks %u (configured "
              "%.0f / %.0f Hz)\n",
              static_cast<double>(r.foc_hz), static_cast<double>(r.impedance_hz),
              static_cast<unsigned>(r.missed_total),
              kConfig.control.impedance_rate * kConfig.control.foc_ratio,
              kConfig.control.impedance_rate);
  const double foc = kConfig.control.impedance_rate * kConfig.control.foc_ratio;
  check(std::fabs(r.foc_hz - foc) < 0.005 * foc && r.missed_total == 0,
        "FOC rate is the configured rate, no tick missed");
  // What the PC reads (GetStats): the app counts its own ticks on the board clock.
  const float app_foc = fw().app().achieved_foc_rate();
  check(std::fabs(app_foc - r.foc_hz) < 0.005 * foc,
        fmt("the app's achieved rate sent in Stats agrees: %.1f Hz FOC, %.1f Hz impedance",
            static_cast<double>(app_foc),
            static_cast<double>(fw().app().achieved_impedance_rate())));
}

// Runs until both gates are off or `limit` seconds pass; returns the time taken (s).
double time_to_gates_off(double limit, bool call_loop) {
  const double t0 = model().now();
  while (model().now() - t0 < limit && (model().gate(0) || model().gate(1))) {
    if (call_loop) {
      loop();
      model().idle_pass();
    } else {
      model().advance(1e-5);
    }
  }
  return model().now() - t0;
}

int scenario_boot_hold() {
  BoardOptions o;
  boot(o);
  check_boot(o);
  if (!fw().running()) return 1;
  hold_pose(qdd::Vec2<double>(0.15, -0.1));
  // The link watchdog: no frame for control.watchdog_timeout while holding -> app fault ->
  // the board drops the gates (not only the references). The app checks at impedance ticks.
  time_to_gates_off(1.0, true);
  const double dt = model().now() - last_frame_s;
  const double timeout = kConfig.control.watchdog_timeout;
  const double tick = 1.0 / kConfig.control.impedance_rate;
  check(dt >= timeout && dt < timeout + 2.0 * tick,
        fmt("link watchdog dropped the gates %.4f s after the last frame (timeout %.3f s)", dt,
            timeout));
  check((fw().app().firmware_faults() & qdd::kFwFaultWatchdog) != 0, "kFwFaultWatchdog latched");
  send_empty(p::MsgType::kClearFaults);
  run(0.005);
  check(model().gate(0) && model().gate(1), "ClearFaults from the host brings the gates back");
  // The amplifiers power up again with EN_GATE: their first readings must not trip anything.
  run(0.1, 0.05);
  check(fw().app().faults() == 0 && fw().hal().faults() == 0 && model().gate(0) && model().gate(1),
        fmt("no fault in the %.1f s after the gates came back (app faults 0x%02x)", 0.1,
            fw().app().faults()));
  return 0;
}

int scenario_reversed() {
  BoardOptions o;
  o.encoder_direction[0] = -1;
  o.encoder_offset_rad[0] = 5.0;
  o.encoder_offset_rad[1] = 0.3;
  // Motor 0's rotor 179 deg electrical from the field the sweep starts with (angle 0), where
  // that field has almost no torque on it.
  const double pp = kConfig.motor.pole_pairs;
  qdd::sim::FingerPlant probe(qdd::HandConfig<double>{}, qdd::Side::kLeft, 1);
  const double e0 = pp * probe.q()[0];
  o.start_q_offset = qdd::Vec2<double>(wrap_pi(kPi * 179.0 / 180.0 - e0) / pp, 0.0);
  boot(o);
  std::printf("  motor 0 started %.1f deg electrical from the alignment field\n",
              wrap_pi(pp * (probe.q()[0] + o.start_q_offset[0])) * 180.0 / kPi);
  check_boot(o);
  if (!fw().running()) return 1;
  hold_pose(qdd::Vec2<double>(-0.1, 0.12));
  return 0;
}

int scenario_dead_amplifiers() {
  BoardOptions o;
  o.amps_never_power = true;
  const bool ok = boot(o);
  check(!ok, "boot refused");
  check(std::strstr(fw().why(), "current-sense offset") != nullptr,
        std::string("reason names the offsets: \"") + fw().why() + "\"");
  run(0.2);
  check(!model().gate(0) && !model().gate(1), "gates stay off while the loop runs");
  return 0;
}

int scenario_locked_rotor() {
  BoardOptions o;
  o.plant.hold = qdd::sim::MotorHold::kLocked;
  const bool ok = boot(o);
  check(!ok, "boot refused");
  check(std::strstr(fw().why(), "motor 0 did not move") != nullptr,
        std::string("reason names the motor: \"") + fw().why() + "\"");
  run(0.2);
  check(!model().gate(0) && !model().gate(1), "gates stay off while the loop runs");
  return 0;
}

int scenario_nfault() {
  BoardOptions o;
  if (!boot(o)) {
    check(false, std::string("boot: ") + fw().why());
    return 1;
  }
  p::Hello h;
  send(p::MsgType::kHello, &h);
  run(0.1, 0.05);
  model().set_fault_pin(true);
  const double dt = time_to_gates_off(0.1, true);
  const double period = 1.0 / (kConfig.control.impedance_rate * kConfig.control.foc_ratio);
  check(dt <= period + 1e-5, fmt("nFAULT dropped the gates in %.1f us (one FOC period: %.0f us)",
                                 dt * 1e6, period * 1e6));
  check(std::strstr(fw().why(), "nFAULT") != nullptr, std::string("reason: ") + fw().why());
  return 0;
}

int scenario_hang() {
  BoardOptions o;
  if (!boot(o)) {
    check(false, std::string("boot: ") + fw().why());
    return 1;
  }
  run(0.1);
  // The loop task hangs (no more loop() calls) with the gates on; time and the timer go on.
  const double t_hang = model().now();
  const double dt = time_to_gates_off(0.5, false);
  const double period = 1.0 / (kConfig.control.impedance_rate * kConfig.control.foc_ratio);
  const double bound = (board::kStallTicks + 2) * period;
  check(dt <= bound, fmt("stalled loop: the timer interrupt dropped the gates after %.2f ms "
                         "(bound %.2f ms)", dt * 1e3, bound * 1e3));
  model().advance(1.0);
  const double wdt = model().watchdog_reset_time() - t_hang;
  check(model().watchdog_reset() && std::fabs(wdt - board::kTaskWatchdogMs * 1e-3) < 1e-3,
        fmt("task watchdog reset the chip %.1f ms after the hang (timeout %.0f ms)", wdt * 1e3,
            board::kTaskWatchdogMs));
  return 0;
}

int scenario_overrun() {
  BoardOptions o;
  o.cpu_us_per_duty_write = 120.0;  // two motors: 240 us of work per 200 us tick
  boot(o);
  const double dt = time_to_gates_off(3.0, true);
  check(!model().gate(0) && !model().gate(1),
        fmt("ticks longer than the period: gates dropped %.2f s after boot", dt));
  check(std::strstr(fw().why(), "missed") != nullptr, std::string("reason: ") + fw().why());
  return 0;
}

int scenario_register() {
  BoardOptions o;
  if (!boot(o)) {
    check(false, std::string("boot: ") + fw().why());
    return 1;
  }
  p::Hello h;
  send(p::MsgType::kHello, &h);
  std::size_t count = 0;
  const qdd::ConfigField<float>* fields = qdd::config_fields<float>(&count);
  p::ParamMsg m;
  for (std::size_t k = 0; k < count; ++k)
    if (std::strcmp(fields[k].name, "motor.pole_pairs") == 0) m.reg = static_cast<std::uint16_t>(k);
  m.value = 6.0f;
  std::uint8_t payload[p::kMaxPayload];
  p::Writer w(payload, sizeof(payload));
  m.encode(w);  // SetParam: {reg, value}
  p::Frame f;
  p::make_frame(p::MsgType::kSetParam, tx_seq++, payload, w.size(), &f);
  std::uint8_t wire[p::kMaxWire];
  std::size_t n = 0;
  p::encode_frame(f, wire, sizeof(wire), &n);
  model().serial_rx().push_back(0);
  for (std::size_t k = 0; k < n; ++k) model().serial_rx().push_back(wire[k]);
  model().serial_rx().push_back(0);
  const double dt = time_to_gates_off(0.1, true);
  check(fw().app().config().motor.pole_pairs == 6.0f, "the app accepted the register (idle)");
  check(!model().gate(0) && !model().gate(1),
        fmt("gates dropped %.2f ms after motor.pole_pairs = 6 arrived", dt * 1e3));
  check(std::strstr(fw().why(), "pole_pairs") != nullptr, std::string("reason: ") + fw().why());
  return 0;
}

int scenario_duty_cap() {
  // The cap of the low-side window at the boot PWM frequency, on a saturated vector.
  const float cap = 1.0f - board::kLowSideWindowS * static_cast<float>(kConfig.driver.pwm_frequency);
  const qdd::PhaseValues<float> in{0.97f, 0.31f, 0.02f};
  const qdd::PhaseValues<float> out = Esp32Hal::cap_duties(in, cap);
  const double hi = std::fmax(out.a, std::fmax(out.b, out.c));
  check(std::fabs(hi - cap) < 1e-6, fmt("highest duty %.4f = cap %.4f", hi, cap));
  const double window_us = (1.0 - hi) / kConfig.driver.pwm_frequency * 1e6;
  check(window_us >= board::kLowSideWindowS * 1e6 - 1e-3,
        fmt("low-side window %.2f us (>= %.1f us)", window_us, board::kLowSideWindowS * 1e6));
  // Same direction: the (a - 0.5) : (b - 0.5) : (c - 0.5) ratios are kept.
  const double k = (out.a - 0.5) / (in.a - 0.5);
  check(std::fabs((out.b - 0.5) - k * (in.b - 0.5)) < 1e-6 &&
            std::fabs((out.c - 0.5) - k * (in.c - 0.5)) < 1e-6 && k < 1.0,
        fmt("vector scaled by %.4f about 0.5, direction kept", k));
  const qdd::PhaseValues<float> small{0.6f, 0.45f, 0.45f};
  const qdd::PhaseValues<float> same = Esp32Hal::cap_duties(small, cap);
  check(same.a == small.a && same.b == small.b && same.c == small.c,
        "duties inside the cap pass unchanged");
  return 0;
}

// A synthetic sweep record: the rotor follows the field theta_e at `pp_true` pole pairs in
// direction `dir` with a lag of `lag` electrical rad, the back sweep scaled by `back_scale`,
// `jitter` rad electrical of alternating error added.
struct SyntheticSweep {
  float theta[130];
  std::uint32_t counts[130];
  int n = 0, n_forward = 0;
};
SyntheticSweep make_sweep(double pp_true, int dir, double lag, double back_scale, double jitter) {
  SyntheticSweep w;
  const double offset = 0.7;  // sensor angle (mech) at electrical zero
  const int per_way = 65;
  for (int k = 0; k < 2 * per_way; ++k) {
    const bool fwd = k < per_way;
    const double th = fwd ? kTwoPi + k * kTwoPi / 32.0 : kTwoPi + (2 * per_way - 2 - k) * kTwoPi / 32.0;
    const double e = th + (fwd ? -lag : lag) + ((k & 1) ? jitter : -jitter);
    const double top = 3.0 * kTwoPi;  // the field's angle at the turn (2 pi + two turns)
    const double q = fwd ? e / pp_true : (top - back_scale * (top - e)) / pp_true;
    const double sensor = dir * q + offset;
    const double turns = sensor / kTwoPi - std::floor(sensor / kTwoPi);
    w.theta[k] = static_cast<float>(th);
    w.counts[k] = static_cast<std::uint32_t>(turns * 16384.0) % 16384u;
  }
  w.n = 2 * per_way;
  w.n_forward = per_way;
  return w;
}

int scenario_alignment() {
  const AlignmentSettings st;
  const int pp = static_cast<int>(kConfig.motor.pole_pairs);
  {
    const SyntheticSweep w = make_sweep(pp, -1, 0.05, 1.0, 0.0);
    const AlignmentResult r = analyse_alignment(1, w.theta, w.counts, w.n, w.n_forward, pp, st);
    // Direction -1: the offset is pp x (directed angle) - theta_e = pp x (-0.7 mech) wrapped.
    const double want = wrap_pi(pp * (-0.7));
    check(r.ok && r.direction == -1 && std::fabs(wrap_pi(r.offset_rad - want)) < 0.002,
          fmt("reversed sensor, 0.05 rad lag: accepted, offset error %.4f rad, %.3f pole pairs",
              wrap_pi(r.offset_rad - want), r.pole_pairs));
  }
  {
    const SyntheticSweep w = make_sweep(6.0, 1, 0.0, 1.0, 0.0);
    const AlignmentResult r = analyse_alignment(0, w.theta, w.counts, w.n, w.n_forward, pp, st);
    check(!r.ok && std::strstr(r.reason, "motor 0 moved as if it had 6.00 pole pairs") != nullptr,
          std::string("6-pole-pair motion refused: \"") + r.reason + "\"");
  }
  {
    const SyntheticSweep w = make_sweep(pp, 1, 0.0, 0.5, 0.0);  // stuck half way back
    const AlignmentResult r = analyse_alignment(1, w.theta, w.counts, w.n, w.n_forward, pp, st);
    check(!r.ok && std::strstr(r.reason, "motor 1 did not come back") != nullptr,
          std::string("half-way return refused: \"") + r.reason + "\"");
  }
  {
    const SyntheticSweep w = make_sweep(pp, 1, 0.0, 1.0, 0.8);  // jumping about the field
    const AlignmentResult r = analyse_alignment(0, w.theta, w.counts, w.n, w.n_forward, pp, st);
    check(!r.ok && std::strstr(r.reason, "motor 0 did not follow the field") != nullptr,
          std::string("erratic rotor refused: \"") + r.reason + "\"");
  }
  return 0;
}

// ---- The calibration record in NVS: one board, three power-ups -----------------------------

using qdd::firmware::CalibrationReport;
using qdd::firmware::CalibrationState;

//! The board of the NVS scenarios: motor 0's encoder mounted reversed, both at odd offsets
//! (the same hardware at every power-up), its flash in the file nvs.
BoardOptions nvs_board(const char* nvs) {
  BoardOptions o;
  o.encoder_direction[0] = -1;
  o.encoder_offset_rad[0] = 5.0;
  o.encoder_offset_rad[1] = 0.3;
  o.nvs_path = nvs;
  return o;
}

//! Joint angle error (rad) of the firmware's pose against the plant's, the larger joint's.
double joint_error() {
  const qdd::Vec2<float>& th = fw().app().controller().state().theta;
  const qdd::Vec2<double> e(static_cast<double>(th[0]) - model().plant().theta()[0],
                            static_cast<double>(th[1]) - model().plant().theta()[1]);
  return e.cwiseAbs().maxCoeff();
}

int scenario_calibrate_store(const char* nvs) {
  std::remove(nvs);  // a new board: nothing in its flash
  const BoardOptions o = nvs_board(nvs);
  boot(o);
  check_boot(o);
  if (!fw().running()) return 1;
  check(!fw().from_store() && model().nvs_writes() == 0,
        "empty flash: the boot aligned and wrote nothing to NVS");
  // The PC's calibration run over the link, as `qddhand calibrate` sends it, pinging meanwhile.
  p::Hello h;
  h.session_id = 7;
  send(p::MsgType::kHello, &h);
  p::CalibrateMsg c;
  c.steps = qdd::firmware::kCalAll;
  send(p::MsgType::kCalibrate, &c);
  const double t0 = model().now();
  run(0.05, 0.05);
  while (fw().app().calibrating() && model().now() - t0 < 40.0) run(0.1, 0.05);
  const CalibrationReport& r = fw().app().calibration();
  check(r.state == CalibrationState::kDone && r.record.steps == qdd::firmware::kCalAll,
        fmt("calibration over the link done in %.1f s (state %.0f, steps %.0f of 15)",
            model().now() - t0, static_cast<double>(r.state), r.record.steps));
  const std::vector<std::uint8_t>& stored =
      model().nvs()[std::string(board::kNvsNamespace) + "/" + board::kNvsKey];
  check(r.stored && model().nvs_writes() == 1 &&
            stored.size() == qdd::firmware::kCalibrationRecordBytes,
        fmt("record stored in NVS: %.0f B in %.0f write(s)", static_cast<double>(stored.size()),
            model().nvs_writes()));
  // The write held the loop for nvs_write_s = 30 ms (150 FOC periods), past the 10-tick
  // stall guard: without the pause the interrupt would latch kBoardFaultStall here.
  run(0.1, 0.05);
  check(fw().hal().faults() == 0 && fw().app().faults() == 0 && model().gate(0) &&
            model().gate(1) && fw().rates().missed_total == 0,
        fmt("the %.0f ms flash write tripped nothing: gates on, no fault, no tick counted missed",
            o.nvs_write_s * 1e3));
  for (int m = 0; m < 2; ++m) {
    check(r.record.motor[m].direction == o.encoder_direction[m],
          fmt("motor %.0f direction %+.0f found (mounted %+.0f)", m, r.record.motor[m].direction,
              o.encoder_direction[m]));
    const double e = offset_error_deg(m);
    check(std::fabs(e) < 2.0, fmt("motor %.0f field angle error after the run %.3f deg (< 2)", m, e));
  }
  // Homing rests the finger on its lower stops and takes that as the joint zero; the stops
  // give under the 0.05 N m push (the plant's stop stiffness), so the zero is that far off.
  const double je = joint_error();
  check(je < 2e-3, fmt("joint angles after homing within 2 mrad of the plant's (%.2f mrad)", je * 1e3));
  hold_pose(qdd::Vec2<double>(0.12, 0.1));
  return 0;
}

int scenario_stored_boot(const char* nvs) {
  BoardOptions o = nvs_board(nvs);
  // Put back to its homing pose by hand after the power cycle, not exactly: -0.03 and 0.03
  // rad of motor angle off (a pose where the model's unpowered finger stays put: from others
  // its belts pull the rotors back towards the links within the first milliseconds). The
  // stored joint zero (homing) gives the true pose; the homing-pose assumption of a boot
  // without it would be off by what the check below prints.
  o.start_q_offset = qdd::Vec2<double>(-0.03, 0.03);
  qdd::Vec2<double> q_start(0.0, 0.0);
  boot(o, [&](Board& b) { q_start = b.plant().q(); });
  const double t_boot = model().now();
  check(fw().running() && fw().from_store(),
        std::string("booted from the calibration stored in NVS") + (fw().running() ? "" : fw().why()));
  if (!fw().running()) return 1;
  const double count = kTwoPi / 16384.0;
  const double moved = (model().plant().q() - q_start).cwiseAbs().maxCoeff();
  // The only voltage: the record's check, 0.5 V on each d axis where the record puts it (line
  // voltage sqrt(3) x 0.5 V over the 12 V bus: a duty spread of 0.072; a sweep's 1 V: 0.144).
  // The field's 45 degree step: 45 / 7 mechanical degrees, 293 counts.
  const double step = board::kVerifyStepRad / kConfig.motor.pole_pairs / count;
  const double check_spread = std::sqrt(3.0) * board::kVerifyVolts / kConfig.driver.bus_voltage;
  check(model().peak_duty_spread() < check_spread + 1e-3 && moved < 0.3 * step,
        fmt("boot's only voltage the record's check (peak duty spread %.3f, at most %.3f); "
            "rotors %.0f counts from where they stood", model().peak_duty_spread(), check_spread,
            moved / count) + fmt(" (its step: %.0f; a sweep turns them two electrical turns "
                                 "each way)", step));
  check(std::labs(fw().verify_moved(0)) <= 2 && std::labs(fw().verify_moved(1)) <= 2,
        fmt("the right record's field turned the rotors %.0f and %.0f counts (stale beyond 20)",
            static_cast<double>(fw().verify_moved(0)), static_cast<double>(fw().verify_moved(1))));
  for (int m = 0; m < 2; ++m)
    check(std::fabs(fw().verify_followed(m) - step) < board::kVerifyFollowShare * step,
          fmt("motor %.0f followed the check's field step by %.0f counts (the step: %.0f)", m,
              static_cast<double>(fw().verify_followed(m)), step));
  // Before the sweeps the boot spends SimpleFOC's offset calibration (2 x 2000 samples, 1 ms
  // apart) and the 50 ms amplifier settle, then the record's check (0.55 s: ramp, three holds,
  // decay); the two sweeps would add 2 x 2.8 s (ramp, a turn, 2 x 65 dwells, settle).
  check(t_boot < 4.05 + 0.55 + 0.1,
        fmt("boot took %.3f s of board time: the offsets' 4.05 s and the check's 0.55 s, no "
            "sweeps (5.7 s)", t_boot));
  const CalibrationReport& r = fw().app().calibration();
  check(r.state == CalibrationState::kLoaded &&
            fw().app().calibration_record().steps == qdd::firmware::kCalAll,
        fmt("the app reports the stored record loaded (state %.0f, steps %.0f of 15 in use)",
            static_cast<double>(r.state), fw().app().calibration_record().steps));
  check_boot(o);  // directions, field angles within 2 deg, idle duties at 0.5
  const qdd::Vec2<double> home(kConfig.hand.home_theta1, kConfig.hand.home_theta2);
  const double assumed = (home - model().plant().theta()).cwiseAbs().maxCoeff();
  const double je = joint_error();
  check(je < 2e-3, fmt("joint angles within 2 mrad of the plant's (%.2f mrad; taking the homing "
                       "pose as given would be %.1f mrad off)", je * 1e3, assumed * 1e3));
  hold_pose(qdd::Vec2<double>(-0.1, 0.12));
  return 0;
}

int scenario_remounted(const char* nvs, double degrees) {
  BoardOptions o = nvs_board(nvs);
  // Motor 1's encoder remounted `degrees` electrical round from where it was calibrated: 30
  // loses a sixth of the torque; 180 reverses it, and its field first sits where it has no
  // torque on the rotor (so only the check's step shows it).
  const double shift = degrees * kPi / 180.0 / kConfig.motor.pole_pairs;
  o.encoder_offset_rad[1] += shift;
  boot(o);
  const double want = shift * 16384.0 / kTwoPi;  // the rotor turns by the error, mechanical
  check(fw().running() && !fw().from_store() && fw().alignment(0).ok && fw().alignment(1).ok,
        "a record that no longer fits is not used: the boot aligned both motors");
  check(fw().app().calibration().state == CalibrationState::kNone,
        "the app reports no record loaded (the PC sees it should calibrate again)");
  if (degrees < 90.0)
    check(std::labs(fw().verify_moved(0)) <= 2 &&
              std::fabs(std::fabs(static_cast<double>(fw().verify_moved(1))) - want) < 0.3 * want,
          fmt("the record's field turned motor 0 by %.0f counts and motor 1 by %.0f (its error: "
              "%.0f)", static_cast<double>(fw().verify_moved(0)),
              static_cast<double>(fw().verify_moved(1)), want));
  else
    std::printf("  the record's field turned motor 1 by %ld counts, its step by %ld (the step: "
                "293)\n", fw().verify_moved(1), fw().verify_followed(1));
  check_boot(o);  // the sweep's offsets right for the new mounting
  return 0;
}

int scenario_corrupt_store(const char* nvs) {
  const BoardOptions o = nvs_board(nvs);
  std::size_t size = 0;
  boot(o, [&](Board& b) {
    std::vector<std::uint8_t>& rec = b.nvs()[std::string(board::kNvsNamespace) + "/" + board::kNvsKey];
    size = rec.size();
    if (size > 20) rec[20] ^= 0x04;  // one bit of motor 0's electrical offset
  });
  check(size == qdd::firmware::kCalibrationRecordBytes, "the flash held the stored record");
  check(fw().running() && !fw().from_store() && fw().alignment(0).ok && fw().alignment(1).ok,
        "a record failing its CRC is not trusted: the boot aligned both motors");
  check(fw().app().calibration().state == CalibrationState::kNone,
        "the app reports no record loaded");
  check_boot(o);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string s = argc >= 2 ? argv[1] : "";
  const bool nvs = s == "calibrate_store" || s == "stored_boot" || s == "corrupt_store" ||
                   s == "remounted" || s == "remounted_180";
  if (argc != (nvs ? 3 : 2)) {
    std::fprintf(stderr, "usage: %s boot_hold|reversed|dead_amplifiers|locked_rotor|nfault|hang|"
                 "overrun|register|duty_cap|alignment\n"
                 "       %s calibrate_store|stored_boot|corrupt_store|remounted|remounted_180 NVS_FILE\n", argv[0], argv[0]);
    return 2;
  }
  std::printf("== %s\n", s.c_str());
  int r = 0;
  if (s == "boot_hold") r = scenario_boot_hold();
  else if (s == "reversed") r = scenario_reversed();
  else if (s == "dead_amplifiers") r = scenario_dead_amplifiers();
  else if (s == "locked_rotor") r = scenario_locked_rotor();
  else if (s == "nfault") r = scenario_nfault();
  else if (s == "hang") r = scenario_hang();
  else if (s == "overrun") r = scenario_overrun();
  else if (s == "register") r = scenario_register();
  else if (s == "duty_cap") r = scenario_duty_cap();
  else if (s == "alignment") r = scenario_alignment();
  else if (s == "calibrate_store") r = scenario_calibrate_store(argv[2]);
  else if (s == "stored_boot") r = scenario_stored_boot(argv[2]);
  else if (s == "corrupt_store") r = scenario_corrupt_store(argv[2]);
  else if (s == "remounted") r = scenario_remounted(argv[2], 30.0);
  else if (s == "remounted_180") r = scenario_remounted(argv[2], 180.0);
  else {
    std::fprintf(stderr, "unknown scenario '%s'\n", s.c_str());
    return 2;
  }
  std::printf("  simulated %.2f s\n", model().now());
  return (r != 0 || failures != 0) ? 1 : 0;
}
