// Boot sequence and loop of the ESP32 finger firmware (see firmware.hpp and README.md).
#include "firmware.hpp"

#include <Arduino.h>

#include <cmath>
#include <cstdio>

#include "board.hpp"
#include "platform.hpp"

namespace {
constexpr float kTwoPi = 6.28318530718f;
constexpr std::uint32_t kCpr = 16384;

long count_delta(std::uint32_t a, std::uint32_t b) {
  long d = static_cast<long>(b) - static_cast<long>(a);
  if (d >= static_cast<long>(kCpr / 2)) d -= kCpr;
  if (d < -static_cast<long>(kCpr / 2)) d += kCpr;
  return d;
}

std::uint32_t period_us_of(float seconds) {
  return static_cast<std::uint32_t>(seconds * 1e6f + 0.5f);
}
}  // namespace

bool Firmware::refuse(const char* reason) {
  char line[160];
  std::snprintf(line, sizeof(line), "qdd: REFUSED, gates off: %s", reason);
  platform::log(line);
  return false;
}

bool Firmware::stored_record_holds(const qdd::firmware::CalibrationRecord& rec) {
  // The field on each motor's d axis as the record places it; see board::kVerifyVolts.
  std::uint32_t start[2] = {0, 0}, end[2] = {0, 0};
  float theta_e[2] = {0.0f, 0.0f};
  std::snprintf(stale_why_, sizeof(stale_why_),
                "qdd: stored calibration NOT used: no encoder frame; aligning");
  for (int m = 0; m < 2; ++m) {
    if (!hal_.sensor_counts(m, &start[m])) return false;
    const std::uint32_t d = rec.motor[m].direction > 0.0f ? start[m] : (kCpr - start[m]) % kCpr;
    theta_e[m] = pole_pairs_ * kTwoPi * static_cast<float>(d) / static_cast<float>(kCpr) -
                 rec.motor[m].electrical_offset;
  }
  const int ramp_steps = 10;
  for (int k = 1; k <= ramp_steps; ++k) {
    for (int m = 0; m < 2; ++m)
      hal_.apply_voltage(m, board::kVerifyVolts * static_cast<float>(k) / ramp_steps, theta_e[m]);
    delay(board::kVerifyRampMs / ramp_steps);
  }
  delay(board::kVerifyHoldMs);
  bool read = true;
  for (int m = 0; m < 2; ++m) read = hal_.sensor_counts(m, &end[m]) && read;
  // Then a step forward: the rotor must follow it, in the record's direction.
  std::uint32_t stepped[2] = {0, 0};
  for (int m = 0; m < 2; ++m)
    hal_.apply_voltage(m, board::kVerifyVolts, theta_e[m] + board::kVerifyStepRad);
  delay(board::kVerifyHoldMs);
  for (int m = 0; m < 2; ++m) read = hal_.sensor_counts(m, &stepped[m]) && read;
  for (int m = 0; m < 2; ++m) hal_.apply_voltage(m, board::kVerifyVolts, theta_e[m]);
  delay(board::kVerifyHoldMs);  // back where it was
  for (int m = 0; m < 2; ++m) hal_.apply_voltage(m, 0.0f, 0.0f);
  delay(board::kVerifyRampMs);  // the current decays, the rotor settles
  const float want = board::kVerifyStepRad / pole_pairs_ * static_cast<float>(kCpr) / kTwoPi;
  for (int m = 0; read && m < 2; ++m) {
    moved_[m] = count_delta(start[m], end[m]);
    followed_[m] = static_cast<long>(rec.motor[m].direction) * count_delta(end[m], stepped[m]);
    if (std::labs(moved_[m]) > board::kVerifyCounts) {
      std::snprintf(stale_why_, sizeof(stale_why_),
                    "qdd: stored calibration NOT used: motor %d turned %ld counts toward the "
                    "field it placed (at most %ld): remounted? aligning",
                    m, moved_[m], board::kVerifyCounts);
      return false;
    }
    if (std::fabs(static_cast<float>(followed_[m]) - want) > board::kVerifyFollowShare * want) {
      std::snprintf(stale_why_, sizeof(stale_why_),
                    "qdd: stored calibration NOT used: motor %d followed the field's step by %ld "
                    "counts, expected %.0f: remounted? aligning",
                    m, followed_[m], static_cast<double>(want));
      return false;
    }
  }
  return read;
}

// long: the power-up sequence in its order (pins, SPI, driver, gates, current-sense offsets,
// the stored record's check or the alignment, the timer), each step refusing to go on
bool Firmware::setup(std::uint8_t finger_id, void (*timer_isr)()) {
  const qdd::HandConfig<float> defaults;  // the PC uploads its registers after the handshake
  bool ok = hal_.begin(defaults.driver.bus_voltage, defaults.driver.pwm_frequency);
  if (ok && app_.init(&hal_, defaults, finger_id) != qdd::Status::kOk) {
    hal_.trip(kBoardFaultInit, "FingerApp::init refused the hand description");
    ok = false;
  }
  // The pose at power-up is the homing pose: read the encoders before anything moves.
  std::uint32_t home[2] = {0, 0};
  for (int m = 0; ok && m < 2; ++m) {
    if (!hal_.sensor_counts(m, &home[m])) {
      hal_.trip(kBoardFaultEncoder, m == 0 ? "motor 0 encoder: no good frame at boot"
                                           : "motor 1 encoder: no good frame at boot");
      ok = false;
    } else if (std::labs(count_delta(home[m], hal_.simplefoc_counts(m))) > 4) {
      hal_.trip(kBoardFaultEncoder, m == 0 ? "motor 0 encoder: fast and SimpleFOC reads differ"
                                           : "motor 1 encoder: fast and SimpleFOC reads differ");
      ok = false;
    }
  }
  ok = ok && hal_.enable_and_calibrate();
  if (ok) {
    char line[160];
    std::snprintf(line, sizeof(line), "qdd: current-sense offsets %.3f %.3f | %.3f %.3f V",
                  static_cast<double>(hal_.offset_volts(0, 0)),
                  static_cast<double>(hal_.offset_volts(0, 1)),
                  static_cast<double>(hal_.offset_volts(1, 0)),
                  static_cast<double>(hal_.offset_volts(1, 1)));
    platform::log(line);
  }
  pole_pairs_ = app_.config().motor.pole_pairs;
  pwm_frequency_ = defaults.driver.pwm_frequency;
  // A record a calibration run stored in NVS (FingerApp::init loaded it, checked against this
  // encoder and pole-pair count) that holds the alignment is trusted: no sweep moves the
  // rotors. Without one, each motor's sweep finds direction and offset now (not stored: only
  // a calibration run the PC asks for writes the flash).
  qdd::firmware::CalibrationRecord rec = app_.calibration_record();
  from_store_ = ok && (rec.steps & qdd::firmware::kCalAlign) != 0;
  if (from_store_ && !stored_record_holds(rec)) {
    platform::log(stale_why_);
    from_store_ = false;
    app_.drop_loaded_calibration();  // the PC sees no record loaded, and may calibrate again
    rec = qdd::firmware::CalibrationRecord{};  // the sweep finds everything again
  }
  if (ok && !from_store_) {
    rec.counts_per_rev = kCpr;
    rec.pole_pairs = static_cast<std::uint8_t>(pole_pairs_);
    for (int m = 0; ok && m < 2; ++m) {
      alignment_[m] = align_motor(hal_, m, static_cast<int>(pole_pairs_), AlignmentSettings{});
      if (!alignment_[m].ok) {
        hal_.trip(kBoardFaultAlignment, alignment_[m].reason);
        ok = false;
        break;
      }
      qdd::firmware::MotorCalibration& mc = rec.motor[m];
      // A stored joint zero counted the other way round is no joint zero for this direction.
      if (mc.direction != static_cast<float>(alignment_[m].direction))
        rec.steps &= static_cast<std::uint8_t>(~(qdd::firmware::kCalHome | qdd::firmware::kCalCogging));
      mc.direction = static_cast<float>(alignment_[m].direction);
      mc.electrical_offset = alignment_[m].offset_rad;
      mc.pole_pairs = alignment_[m].pole_pairs;
      mc.spread = alignment_[m].spread_rad;
    }
    rec.steps |= qdd::firmware::kCalAlign;
  }
  if (ok) {
    // The pose at power-up is the homing pose, q0 = G^-1 theta_home; the sweeps end near, not
    // exactly at, it: the pose now is q0 plus what the encoders moved since (directed). With a
    // stored joint zero (homing), q only picks the motor turn.
    const qdd::Vec2<float> q0 = app_.controller().transmission().motor_angles(
        qdd::Vec2<float>(defaults.hand.home_theta1, defaults.hand.home_theta2));
    std::uint32_t raw_now[2] = {home[0], home[1]};
    qdd::Vec2<float> q_now = q0;
    for (int m = 0; ok && m < 2; ++m) {
      if (!hal_.sensor_counts(m, &raw_now[m])) {
        hal_.trip(kBoardFaultEncoder, "encoder: no good frame after alignment");
        ok = false;
      }
      q_now[m] = q0[m] + rec.motor[m].direction *
                             static_cast<float>(count_delta(home[m], raw_now[m])) *
                             (kTwoPi / static_cast<float>(kCpr));
    }
    if (ok && app_.use_calibration(rec, raw_now, q_now) != qdd::Status::kOk) {
      hal_.trip(kBoardFaultInit, "FingerApp refused the alignment record");
      ok = false;
    }
    for (int m = 0; ok && m < 2; ++m) {
      char line[160];
      if (from_store_)
        std::snprintf(line, sizeof(line),
                      "qdd: motor %d from the stored calibration: direction %+d, offset %.4f rad",
                      m, static_cast<int>(rec.motor[m].direction),
                      static_cast<double>(electrical_offset(m)));
      else
        std::snprintf(line, sizeof(line),
                      "qdd: motor %d aligned: direction %+d, %.2f pole pairs, offset %.4f rad",
                      m, alignment_[m].direction, static_cast<double>(alignment_[m].pole_pairs),
                      static_cast<double>(electrical_offset(m)));
      platform::log(line);
    }
    if (ok && from_store_) {
      char line[120];
      std::snprintf(line, sizeof(line), "qdd: calibration from NVS (steps 0x%02x): no alignment sweep",
                    static_cast<unsigned>(rec.steps));
      platform::log(line);
    }
  }
  // The loop runs even after a refusal (gates off, currents reported NaN), so the PC's
  // handshake succeeds and its telemetry shows the fault.
  period_us_ = period_us_of(app_.foc_period());
  window_start_us_ = ::micros();
  platform::start_tick_timer(period_us_, timer_isr);
  platform::start_task_watchdog(board::kTaskWatchdogMs);
  running_ = ok;
  if (!ok) return refuse(hal_.why());
  platform::log("qdd: ready (idle, gates on at 50 % duty)");
  return true;
}

void IRAM_ATTR Firmware::on_timer_tick() {
  issued_ = issued_ + 1;
  // The loop has not served a mark for kStallTicks periods: it hangs. Drop the gates here,
  // long before the task watchdog's reset.
  if (!stalled_ && !hal_.flash_paused() && issued_ - served_ > board::kStallTicks) {
    stalled_ = true;
    hal_.stall_from_isr();
  }
}

void Firmware::loop() {
  platform::feed_task_watchdog();
  const std::uint32_t issued = issued_;
  const std::uint32_t pending = issued - served_;
  if (pending == 0) {
    app_.poll();
    return;
  }
  if (pending > 1) {  // marks the loop could not serve in time: counted, never caught up
    window_missed_ += pending - 1;
    rates_.missed_total += pending - 1;
  }
  served_ = issued;
  hal_.check_fault_pins();
  const bool impedance_tick = app_.controller().state().ticks % app_.foc_ratio() == 0;
  app_.foc_tick();
  if (hal_.flash_paused()) {
    // The tick stored a calibration record: the loop stood still for the flash write on
    // purpose. Its marks are neither missed ticks nor a stall; the rate window starts again.
    served_ = issued_;
    window_start_us_ = ::micros();
    window_foc_ = window_imp_ = window_missed_ = 0;
    hal_.end_flash_pause();
  }
  hal_.follow_app_faults(app_.faults());
  if (impedance_tick) {
    // The registers may change after the handshake: the timer follows the FOC period, and a
    // pole-pair count other than the one alignment measured would misplace the field.
    const std::uint32_t p = period_us_of(app_.foc_period());
    if (p != period_us_) {
      period_us_ = p;
      platform::set_tick_period(p);
    }
    if (running_ && app_.config().motor.pole_pairs != pole_pairs_)
      hal_.trip(kBoardFaultConfig, "motor.pole_pairs changed from the value the motors were aligned with");
    // SimpleFOC configures the PWM (and the duty cap follows from it) once, at boot.
    if (running_ && app_.config().driver.pwm_frequency != pwm_frequency_)
      hal_.trip(kBoardFaultConfig, "driver.pwm_frequency changed: the PWM is set up at boot only");
  }
  measure_rates(::micros(), impedance_tick);
  app_.poll();
}

void Firmware::measure_rates(std::uint32_t now_us, bool impedance_tick) {
  ++window_foc_;
  if (impedance_tick) ++window_imp_;
  const std::uint32_t elapsed = now_us - window_start_us_;
  if (elapsed < 1000000u) return;
  const float s = static_cast<float>(elapsed) * 1e-6f;
  rates_.foc_hz = static_cast<float>(window_foc_) / s;
  rates_.impedance_hz = static_cast<float>(window_imp_) / s;
  rates_.missed = window_missed_;
  if (!app_.handshaken()) {
    // Until the PC connects, a serial monitor shows what the loop achieves (the telemetry
    // frame has no field for it yet).
    char line[120];
    std::snprintf(line, sizeof(line), "qdd: loop FOC %.1f Hz, impedance %.1f Hz, missed %u",
                  static_cast<double>(rates_.foc_hz), static_cast<double>(rates_.impedance_hz),
                  static_cast<unsigned>(window_missed_));
    platform::log(line);
  }
  const float expected = s / app_.foc_period();
  if (running_ && static_cast<float>(window_missed_) > board::kMaxMissedTickShare * expected)
    hal_.trip(kBoardFaultOverrun, "the loop missed more than 1 % of its FOC ticks");
  window_start_us_ = now_us;
  window_foc_ = window_imp_ = window_missed_ = 0;
}
