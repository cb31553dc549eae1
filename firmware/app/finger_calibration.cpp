// The finger's calibration run, its record and its persistence (see calibration.hpp and
// docs/calibration.md): FingerApp members kept apart from the command and protocol code.
#include <cmath>

#include "finger_app.hpp"

namespace qdd::firmware {

namespace p = qdd::protocol;

namespace {
constexpr float kTwoPi = 6.28318530718f;
constexpr std::uint32_t kRecordMagic = 0x31434451u;  // "QDC1"
constexpr std::uint8_t kRecordVersion = 2;  // 2: the cogging coefficients

std::uint32_t ticks_of(float seconds, float dt) {
  const float n = seconds / dt + 0.5f;
  return n < 1.0f ? 1u : static_cast<std::uint32_t>(n);
}

std::uint32_t flip(std::uint32_t raw, std::uint32_t cpr) { return (cpr - raw % cpr) % cpr; }
}  // namespace

// ---- The record on a store ------------------------------------------------------------------

std::size_t serialise_calibration(const CalibrationRecord& r, std::uint8_t* out,
                                  std::size_t cap) {
  if (out == nullptr || cap < kCalibrationRecordBytes) return 0;
  p::Writer w(out, cap);
  w.u32(kRecordMagic);
  w.u8(kRecordVersion);
  w.u8(r.steps);
  w.u32(r.counts_per_rev);
  w.u8(r.pole_pairs);
  for (const MotorCalibration& m : r.motor) m.encode(w);
  w.u16(p::crc16(out, w.size()));
  return w.ok() && w.size() == kCalibrationRecordBytes ? w.size() : 0;
}

bool deserialise_calibration(const std::uint8_t* in, std::size_t n, CalibrationRecord* out) {
  if (in == nullptr || out == nullptr || n != kCalibrationRecordBytes) return false;
  p::Reader crc_reader(in + n - 2, 2);
  if (crc_reader.u16() != p::crc16(in, n - 2)) return false;
  p::Reader rd(in, n - 2);
  if (rd.u32() != kRecordMagic || rd.u8() != kRecordVersion) return false;
  CalibrationRecord r;
  r.steps = rd.u8();
  r.counts_per_rev = rd.u32();
  r.pole_pairs = rd.u8();
  for (MotorCalibration& m : r.motor) m.decode(rd);
  if (!rd.done() || !valid_record(r)) return false;
  *out = r;
  return true;
}

bool valid_record(const CalibrationRecord& r) {
  if ((r.steps & ~kCalAll) != 0 || r.counts_per_rev == 0) return false;
  for (const MotorCalibration& m : r.motor)
    if ((m.direction != 1.0f && m.direction != -1.0f) || !std::isfinite(m.electrical_offset) ||
        !std::isfinite(m.current_offset_a) || !std::isfinite(m.current_offset_b) ||
        !std::isfinite(m.cog_sin) || !std::isfinite(m.cog_cos) ||
        m.zero_count >= r.counts_per_rev)
      return false;
  return true;
}

bool FingerApp::record_fits(const CalibrationRecord& r) const {
  // A record measured with another encoder or pole-pair count describes another motor.
  const HandConfig<float>& c = controller_.config();
  return valid_record(r) && static_cast<float>(r.counts_per_rev) == c.encoder.counts_per_rev &&
         static_cast<float>(r.pole_pairs) == c.motor.pole_pairs;
}

void FingerApp::load_stored_calibration() {
  std::uint8_t buf[kCalibrationRecordBytes];
  const std::size_t n = hal_->load_calibration(buf, sizeof(buf));
  CalibrationRecord r;
  if (n == 0 || !deserialise_calibration(buf, n, &r) || !record_fits(r)) return;
  cal_record_ = r;
  cal_report_.state = CalibrationState::kLoaded;
  cal_report_.record = r;
  cal_report_.stored = true;
}

void FingerApp::drop_loaded_calibration() {
  if (cal_report_.state != CalibrationState::kLoaded) return;
  cal_report_ = CalibrationReport{};
  adopt_record(CalibrationRecord{}, last_hal_raw_, controller_.state().q);
}

Status FingerApp::use_calibration(const CalibrationRecord& r, const std::uint32_t raw[2],
                                  const Vec2<float>& q) {
  if (calibrating() || controller_.state().mode != ControlMode::kIdle) return Status::kWrongMode;
  if (!record_fits(r) || !std::isfinite(q[0]) || !std::isfinite(q[1])) return Status::kOutOfRange;
  adopt_record(r, raw, q);
  return Status::kOk;
}

// ---- Applying a record ----------------------------------------------------------------------

bool FingerApp::controller_set_nominal_mounting() {
  controller_.set_cogging_compensation(0, 0.0f, 0.0f, 0.0f);
  controller_.set_cogging_compensation(1, 0.0f, 0.0f, 0.0f);
  return controller_.set_electrical_offset(0, 0.0f, 1.0f) == Status::kOk &&
         controller_.set_electrical_offset(1, 0.0f, 1.0f) == Status::kOk;
}

std::uint32_t FingerApp::directed(int m, std::uint32_t raw) const {
  if ((cal_record_.steps & kCalAlign) == 0 || cal_record_.motor[m].direction > 0.0f) return raw;
  return flip(raw, cal_record_.counts_per_rev);
}

void FingerApp::correct_sensors(FingerSensors<float>* s) const {
  if (cal_record_.steps == 0) return;  // nominal: the readings as they are
  const std::uint32_t cpr = cal_record_.counts_per_rev;
  for (int m = 0; m < 2; ++m) {
    s->encoder_raw[m] = (directed(m, s->encoder_raw[m]) % cpr + cpr - zero_[m]) % cpr;
    if ((cal_record_.steps & kCalSenseOffset) != 0) {
      PhaseValues<float>& i = s->currents[m];
      i.a -= cal_record_.motor[m].current_offset_a;
      i.b -= cal_record_.motor[m].current_offset_b;
      i.c = -(i.a + i.b);  // the firmware reconstructs c from a and b
    }
  }
}

void FingerApp::reference_counts(const std::uint32_t hal_raw[2], const Vec2<float>& q,
                                 std::uint32_t out[2]) {
  const CalibrationRecord& r = cal_record_;
  const std::uint32_t cpr = r.counts_per_rev;
  const float pp = controller_.config().motor.pole_pairs;
  for (int m = 0; m < 2; ++m) {
    const std::uint32_t d = directed(m, hal_raw[m]) % cpr;
    if ((r.steps & kCalHome) != 0) {
      zero_[m] = r.motor[m].zero_count;  // the joint zero homing found; q only picks the turn
    } else {
      // No joint zero: the pose is taken as given (the homing pose at boot, the truth in a
      // teleport), so the count read now stands for q.
      const float turns = q[m] / kTwoPi;
      const float frac = turns - std::floor(turns);
      const std::uint32_t at =
          static_cast<std::uint32_t>(frac * static_cast<float>(cpr) + 0.5f) % cpr;
      zero_[m] = (d + cpr - at) % cpr;
    }
    out[m] = (d + cpr - zero_[m]) % cpr;
    if ((r.steps & kCalAlign) != 0) {
      // theta_e = p angle(directed count) - offset, and angle(directed) = q + angle(zero)
      // (mod a turn), so the controller's offset is offset - p angle(zero).
      const float zero_angle = static_cast<float>(zero_[m]) * (kTwoPi / static_cast<float>(cpr));
      controller_.set_electrical_offset(
          m, wrap_pi(r.motor[m].electrical_offset - wrap_pi(pp * wrap_pi(zero_angle))), 1.0f);
    }
    // The cogging feedforward in the controller's angle: a = q + angle(zero).
    const float zero_angle = static_cast<float>(zero_[m]) * (kTwoPi / static_cast<float>(cpr));
    if ((r.steps & kCalCogging) != 0)
      controller_.set_cogging_compensation(m, r.motor[m].cog_sin, r.motor[m].cog_cos, zero_angle);
    else
      controller_.set_cogging_compensation(m, 0.0f, 0.0f, 0.0f);
  }
}

void FingerApp::apply_record(const CalibrationRecord& r, const Vec2<float>* q_now) {
  // Referenced again with the new record where the finger is now (or at *q_now).
  const std::uint32_t hal_raw[2] = {last_hal_raw_[0], last_hal_raw_[1]};
  adopt_record(r, hal_raw, q_now != nullptr ? *q_now : controller_.state().q);
}

void FingerApp::adopt_record(const CalibrationRecord& r, const std::uint32_t hal_raw[2],
                             const Vec2<float>& q) {
  cal_record_ = r;
  if (r.steps == 0) {  // nominal mounting, no cogging feedforward
    controller_set_nominal_mounting();
    zero_[0] = zero_[1] = 0;
  }
  set_encoder_reference(hal_raw, q);
}

// ---- The run ----------------------------------------------------------------------------------

Status FingerApp::start_calibration(const CalibrationSettings& st) {
  if (hal_ == nullptr || calibrating()) return Status::kWrongMode;
  if (faults() != 0) return Status::kFault;
  if (controller_.state().mode != ControlMode::kIdle || trajectory_.running())
    return Status::kWrongMode;
  const AlignmentSettings& a = st.align;
  const int n_way = static_cast<int>(a.turns * static_cast<float>(a.samples_per_turn) + 0.5f);
  const HandConfig<float>& c = controller_.config();
  // Bounded: the sweep's current V / R within motor.max_current, a sweep that fits the buffer.
  if (st.steps == 0 || (st.steps & ~kCalAll) != 0 || !(a.voltage > 0.0f) ||
      a.voltage / c.motor.phase_resistance > c.motor.max_current || a.samples_per_turn < 8 ||
      n_way < 4 || 2 * (n_way + 1) > kMaxAlignmentSamples || !(a.turns_per_s > 0.0f) ||
      !(st.sense_time_s > 0.0f) || !(st.homing_torque > 0.0f) || !(st.homing_timeout_s > 0.0f))
    return Status::kOutOfRange;
  // Homing and the cogging sweep need the field where the record (or this run) puts it.
  if ((st.steps & (kCalHome | kCalCogging)) != 0 && (st.steps & kCalAlign) == 0 &&
      (cal_record_.steps & kCalAlign) == 0)
    return Status::kWrongMode;
  cal_settings_ = st;
  cal_backup_ = cal_record_;
  cal_report_ = CalibrationReport{};
  cal_report_.state = CalibrationState::kRunning;
  cal_report_.record = cal_record_;
  cal_report_.record.counts_per_rev = static_cast<std::uint32_t>(c.encoder.counts_per_rev);
  cal_report_.record.pole_pairs = static_cast<std::uint8_t>(c.motor.pole_pairs);
  run_ = CalibrationRun{};
  cal_report_.phase = (st.steps & kCalSenseOffset) != 0 ? CalibrationPhase::kSenseOffset
                      : (st.steps & kCalAlign) != 0     ? CalibrationPhase::kAlignMotor0
                      : (st.steps & kCalCogging) != 0   ? CalibrationPhase::kCoggingMotor0
                                                        : CalibrationPhase::kHoming;
  if (cal_report_.phase == CalibrationPhase::kHoming) apply_record(cal_report_.record);
  trajectory_.stop();
  controller_.set_idle();
  safe_state_ = false;
  return accepted();
}

void FingerApp::finish_calibration(CalibrationError e, int motor, float value, float reference) {
  controller_.set_idle();
  CalibrationReport& rep = cal_report_;
  if (e == CalibrationError::kNone) {
    rep.state = CalibrationState::kDone;
    rep.phase = CalibrationPhase::kIdle;
    apply_record(rep.record, run_.at_stops ? &run_.q_stop : nullptr);
    std::uint8_t buf[kCalibrationRecordBytes];
    const std::size_t n = serialise_calibration(rep.record, buf, sizeof(buf));
    rep.stored = n != 0 && hal_->store_calibration(buf, n);
  } else {
    rep.state = CalibrationState::kFailed;  // never applied: the record before the run stays
    rep.error = e;
    rep.motor = static_cast<std::int8_t>(motor);
    rep.value = value;
    rep.reference = reference;
    apply_record(cal_backup_);
  }
}

void FingerApp::calibration_impedance_tick() {
  if (cal_report_.phase != CalibrationPhase::kHoming) return;
  const FingerControlState<float>& st = controller_.state();
  const CalibrationSettings& cs = cal_settings_;
  const float dt = controller_.impedance_period();
  ++run_.homing_ticks;
  // A constant push toward the lower stops, damped: a spring of 1 N m/rad whose set point
  // trails the joints by homing_torque, so tau = -homing_torque - b theta_dot (speed bounded
  // by homing_torque / b plus gravity's share).
  const float k = 1.0f, push = cs.homing_torque / k;
  JointImpedanceCommand<float> cmd;
  cmd.theta_d = st.theta - Vec2<float>(push, push);
  cmd.stiffness = Vec2<float>(k, k);
  cmd.damping = Vec2<float>(cs.homing_damping, cs.homing_damping);
  controller_.set_joint_impedance(cmd);  // finite, non-negative: cannot fail
  const float elapsed = static_cast<float>(run_.homing_ticks) * dt;
  const bool rest = std::fabs(st.theta_dot[0]) < cs.rest_speed &&
                    std::fabs(st.theta_dot[1]) < cs.rest_speed && elapsed > cs.min_homing_s;
  run_.rest_ticks = rest ? run_.rest_ticks + 1 : 0;
  if (static_cast<float>(run_.rest_ticks) * dt >= cs.rest_time_s) {
    // Against both lower stops: the joint zero is each motor's directed count at q = 0.
    const HandConfig<float>& c = controller_.config();
    const Vec2<float> q_stop = controller_.transmission().motor_angles(
        Vec2<float>(c.finger.theta1_min, c.finger.theta2_min));
    const std::uint32_t cpr = cal_report_.record.counts_per_rev;
    for (int m = 0; m < 2; ++m) {
      const float turns = q_stop[m] / kTwoPi;
      const float frac = turns - std::floor(turns);
      const std::uint32_t at = static_cast<std::uint32_t>(frac * static_cast<float>(cpr) + 0.5f) % cpr;
      cal_report_.record.motor[m].zero_count = (directed(m, last_hal_raw_[m]) % cpr + cpr - at) % cpr;
    }
    cal_report_.record.steps |= kCalHome;
    run_.at_stops = true;  // the stops are the pose now: referenced there
    run_.q_stop = q_stop;
    finish_calibration(CalibrationError::kNone, -1, 0.0f, 0.0f);
    return;
  }
  if (elapsed > cs.homing_timeout_s) {
    const float w = std::fmax(std::fabs(st.theta_dot[0]), std::fabs(st.theta_dot[1]));
    finish_calibration(CalibrationError::kHomingTimeout, -1, w, cs.rest_speed);
  }
}

// long: the calibration run's state machine, one case per phase (sense offsets, alignment
// sweep, homing, cogging), each a few lines on the run's shared working state
void FingerApp::calibration_foc_tick(const FingerSensors<float>& raw, FingerDuties<float>* duties) {
  CalibrationReport& rep = cal_report_;
  CalibrationRecord& rec = rep.record;
  const CalibrationSettings& cs = cal_settings_;
  if (controller_.state().faults != kFaultNone) {
    finish_calibration(CalibrationError::kFault, -1, static_cast<float>(controller_.state().faults),
                       0.0f);
    return;
  }
  if (rep.phase == CalibrationPhase::kHoming) return;  // the controller drives (joint mode)
  const float dt = controller_.foc_period();
  const PhaseValues<float> zero{0.5f, 0.5f, 0.5f};
  duties->motor[0] = zero;
  duties->motor[1] = zero;
  CalibrationRun& r = run_;
  ++r.tick;
  if (rep.phase == CalibrationPhase::kSenseOffset) {
    // Zero voltage on both bridges: no current flows, the readings are the offsets.
    if (r.tick <= ticks_of(cs.sense_settle_s, dt)) return;
    for (int m = 0; m < 2; ++m) {
      r.sum_a[m] += raw.currents[m].a;
      r.sum_b[m] += raw.currents[m].b;
    }
    if (++r.samples < ticks_of(cs.sense_time_s, dt)) return;
    for (int m = 0; m < 2; ++m) {
      const float a = r.sum_a[m] / static_cast<float>(r.samples);
      const float b = r.sum_b[m] / static_cast<float>(r.samples);
      const float worst = std::fmax(std::fabs(a), std::fabs(b));
      if (worst > cs.max_sense_offset)
        return finish_calibration(CalibrationError::kSenseOffset, m, worst, cs.max_sense_offset);
      rec.motor[m].current_offset_a = a;
      rec.motor[m].current_offset_b = b;
    }
    rec.steps |= kCalSenseOffset;
    r = CalibrationRun{};
    if ((cs.steps & kCalAlign) != 0) {
      rep.phase = CalibrationPhase::kAlignMotor0;
      return;
    }
    return after_alignment();
  }
  if (rep.phase == CalibrationPhase::kCoggingMotor0 ||
      rep.phase == CalibrationPhase::kCoggingMotor1)
    return cogging_tick(raw, duties);
  // Alignment of one motor (the other at zero voltage): ramp at angle 0, one unsampled turn
  // (wherever the rotor started, it then follows the field), n_way samples forward and back,
  // a settle at zero voltage; each sample at the end of its dwell.
  const int m = rep.phase == CalibrationPhase::kAlignMotor0 ? 0 : 1;
  const AlignmentSettings& a = cs.align;
  const HandConfig<float>& c = controller_.config();
  const std::uint32_t ramp = ticks_of(a.ramp_s, dt);
  const std::uint32_t dwell =
      ticks_of(1.0f / (a.turns_per_s * static_cast<float>(a.samples_per_turn)), dt);
  const int per_turn = a.samples_per_turn;
  const int n_way = static_cast<int>(a.turns * static_cast<float>(per_turn) + 0.5f);
  const float step = kTwoPi / static_cast<float>(per_turn);
  const int sampled = 2 * (n_way + 1);
  float volts = a.voltage;
  if (r.tick <= ramp) {
    volts = a.voltage * static_cast<float>(r.tick) / static_cast<float>(ramp);
    r.angle = 0.0f;
  } else {
    const std::uint32_t t = r.tick - ramp - 1;
    const int k = static_cast<int>(t / dwell);
    const bool end_of_dwell = t % dwell == dwell - 1;
    if (k < per_turn) {
      r.angle = static_cast<float>(k + 1) * step;
    } else if (k < per_turn + sampled) {
      const int j = k - per_turn;
      const float top = static_cast<float>(per_turn + n_way) * step;
      r.angle = j <= n_way ? static_cast<float>(per_turn + j) * step
                           : top - static_cast<float>(j - (n_way + 1)) * step;
      if (end_of_dwell && r.n < kMaxAlignmentSamples) {
        r.theta_e[r.n] = r.angle;
        r.counts[r.n] = raw.encoder_raw[m];
        ++r.n;
        // |i| with this run's offsets (or the record's): an open winding carries far less.
        const float ia = raw.currents[m].a - rec.motor[m].current_offset_a;
        const float ib = raw.currents[m].b - rec.motor[m].current_offset_b;
        const AlphaBeta<float> ab{ia, (ia + 2.0f * ib) * 0.57735026919f};
        r.current_sum += std::sqrt(ab.alpha * ab.alpha + ab.beta * ab.beta);
        ++r.current_n;
      }
    } else {
      volts = 0.0f;  // settle: the current and the rotor come to rest
      const std::uint32_t settle_end = static_cast<std::uint32_t>(per_turn + sampled) * dwell +
                                       ticks_of(a.settle_s, dt);
      if (t >= settle_end) {
        const float mean_i = r.current_n ? r.current_sum / static_cast<float>(r.current_n) : 0.0f;
        const float expected_i = a.voltage / c.motor.phase_resistance;
        rec.motor[m].current = mean_i;
        if (mean_i < cs.min_current_share * expected_i)
          return finish_calibration(CalibrationError::kNoCurrent, m, mean_i, expected_i);
        const int pp = static_cast<int>(c.motor.pole_pairs);
        const AlignmentResult res = analyse_alignment(r.theta_e, r.counts, r.n, n_way + 1, pp,
                                                      rec.counts_per_rev, a);
        if (!res.ok) {
          float v = res.moved_rad, ref = res.expected_rad;
          if (res.error == CalibrationError::kPolePairs) {
            v = res.pole_pairs;
            ref = static_cast<float>(pp);
          } else if (res.error == CalibrationError::kDidNotReturn) {
            ref = res.back_rad;
          } else if (res.error == CalibrationError::kNotSmooth) {
            v = res.spread_rad;
            ref = a.max_spread_rad;
          }
          return finish_calibration(res.error, m, v, ref);
        }
        MotorCalibration& mc = rec.motor[m];
        if (mc.direction != static_cast<float>(res.direction)) rec.steps &= ~kCalHome;
        mc.direction = static_cast<float>(res.direction);
        mc.electrical_offset = res.offset_rad;
        mc.pole_pairs = res.pole_pairs;
        mc.spread = res.spread_rad;
        r = CalibrationRun{};
        if (m == 0) {
          rep.phase = CalibrationPhase::kAlignMotor1;
          return;
        }
        rec.steps |= kCalAlign;
        return after_alignment();
      }
    }
  }
  const DirectQuadrature<float> v{volts, 0.0f};
  svpwm(inverse_park(v, r.angle), c.driver.bus_voltage, &duties->motor[m]);
}

void FingerApp::after_alignment() {
  CalibrationReport& rep = cal_report_;
  run_ = CalibrationRun{};
  if ((cal_settings_.steps & kCalCogging) != 0) {
    rep.phase = CalibrationPhase::kCoggingMotor0;
    return;
  }
  if ((cal_settings_.steps & kCalHome) == 0)
    return finish_calibration(CalibrationError::kNone, -1, 0.0f, 0.0f);
  rep.phase = CalibrationPhase::kHoming;
  apply_record(rep.record);  // tentatively, for homing; restored if homing fails
}

// long: one sweep tick: field angle, sampling, the Fourier sums and the turn at each end
// The cogging sweep of one motor: the d-axis field, started where the aligned rotor is,
// turns slowly forward and back; the rotor lags it by the load, so i_q in the rotor's frame
// (the alignment's angle) is the current whose torque balances cogging, friction and gravity.
// Friction flips sign between the ways and gravity barely changes over 1/7 of a motor turn,
// so the ripple at cogging_periods per turn is their Fourier coefficient over whole periods.
void FingerApp::cogging_tick(const FingerSensors<float>& raw, FingerDuties<float>* duties) {
  CalibrationReport& rep = cal_report_;
  CalibrationRecord& rec = rep.record;
  const CalibrationSettings& cs = cal_settings_;
  const HandConfig<float>& c = controller_.config();
  CalibrationRun& r = run_;
  const int m = rep.phase == CalibrationPhase::kCoggingMotor0 ? 0 : 1;
  const float dt = controller_.foc_period();
  const float pp = c.motor.pole_pairs;
  const MotorCalibration& mc = rec.motor[m];
  const float cpr = static_cast<float>(rec.counts_per_rev);
  const std::uint32_t raw_c = raw.encoder_raw[m] % rec.counts_per_rev;
  const float d = mc.direction > 0.0f ? static_cast<float>(raw_c)
                                      : std::fmod(cpr - static_cast<float>(raw_c), cpr);
  const float a = d * (kTwoPi / cpr);                    // directed encoder angle (rad)
  const float rotor_e = pp * a - mc.electrical_offset;   // the rotor's electrical angle
  const std::uint32_t ramp = ticks_of(cs.align.ramp_s, dt);
  const std::uint32_t way = ticks_of(cs.cogging_turns / cs.cogging_turns_per_s, dt);
  const std::uint32_t settle = ticks_of(cs.align.settle_s, dt);
  ++r.tick;
  float volts = cs.align.voltage;
  if (r.tick == 1) r.angle = wrap_pi(rotor_e);  // the field starts on the rotor: no jerk
  if (r.tick <= ramp) {
    volts *= static_cast<float>(r.tick) / static_cast<float>(ramp);
  } else if (r.tick <= ramp + 2 * way) {
    const bool forward = r.tick <= ramp + way;
    r.angle += (forward ? 1.0f : -1.0f) * kTwoPi * cs.cogging_turns_per_s * dt;
    // Sampled after a quarter of each way (the rotor has caught up with the moving field).
    const std::uint32_t into = forward ? r.tick - ramp : r.tick - ramp - way;
    if (into > way / 4) {
      const float ia = raw.currents[m].a - mc.current_offset_a;
      const float ib = raw.currents[m].b - mc.current_offset_b;
      const float beta = (ia + 2.0f * ib) * 0.57735026919f;
      const float iq = beta * std::cos(rotor_e) - ia * std::sin(rotor_e);
      const float ph = c.motor.cogging_periods * a;
      r.cog_s += iq * std::sin(ph);
      r.cog_c += iq * std::cos(ph);
      r.cog_mean += iq;
      ++r.cog_n;
    }
  } else {
    volts = 0.0f;
    if (r.tick >= ramp + 2 * way + settle) {
      // sum iq sin(P a) over whole ripple periods is (n / 2) times the sine coefficient.
      const float n = static_cast<float>(r.cog_n > 0 ? r.cog_n : 1);
      rec.motor[m].cog_sin = 2.0f * r.cog_s / n;
      rec.motor[m].cog_cos = 2.0f * r.cog_c / n;
      r = CalibrationRun{};
      if (m == 0) {
        rep.phase = CalibrationPhase::kCoggingMotor1;
        return;
      }
      rec.steps |= kCalCogging;
      if ((cs.steps & kCalHome) == 0)
        return finish_calibration(CalibrationError::kNone, -1, 0.0f, 0.0f);
      rep.phase = CalibrationPhase::kHoming;
      apply_record(rec);  // tentatively, for homing; restored if homing fails
      return;
    }
  }
  const DirectQuadrature<float> v{volts, 0.0f};
  svpwm(inverse_park(v, r.angle), c.driver.bus_voltage, &duties->motor[m]);
}

// ---- Protocol -------------------------------------------------------------------------------

void FingerApp::on_calibrate(const p::Frame& frame) {
  p::CalibrateMsg m;
  if (!p::unpack(frame, &m)) return error(frame, Status::kBadFrame);
  CalibrationSettings st;
  st.steps = m.steps;
  ack(frame, start_calibration(st));
}

void FingerApp::on_get_calibration(const p::Frame& frame) {
  const CalibrationReport& r = cal_report_;
  p::CalibrationResultMsg msg;
  msg.state = static_cast<std::uint8_t>(r.state);
  msg.phase = static_cast<std::uint8_t>(r.phase);
  msg.error = static_cast<std::uint8_t>(r.error);
  msg.motor = r.motor;
  msg.stored = r.stored ? 1 : 0;
  msg.steps = r.record.steps;
  msg.applied_steps = cal_record_.steps;
  msg.value = r.value;
  msg.reference = r.reference;
  msg.motors[0] = r.record.motor[0];
  msg.motors[1] = r.record.motor[1];
  std::uint8_t payload[p::kCalibrationResultSize];
  p::Writer w(payload, sizeof(payload));
  msg.encode(w);
  if (w.ok()) reply(p::MsgType::kCalibrationResult, frame.seq, payload, w.size());
}

}  // namespace qdd::firmware
