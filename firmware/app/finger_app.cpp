// The finger firmware application: commands, ticks, the report, and the protocol server that
// maps frames onto the commands through one dispatch table (see finger_app.hpp).
#include "finger_app.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace qdd::firmware {

namespace p = qdd::protocol;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

}  // namespace

// ---- Lifecycle ---------------------------------------------------------------------------

Status FingerApp::init(Hal* hal, const HandConfig<float>& config, std::uint8_t finger_id) {
  if (hal == nullptr) return Status::kOutOfRange;
  const Status s = controller_.configure(config, nullptr);
  if (s != Status::kOk) return s;
  hal_ = hal;
  finger_id_ = finger_id;
  trajectory_.clear();
  reader_.reset();
  counters_ = AppCounters{};
  report_ = FingerReport{};
  tx_used_ = 0;
  fw_faults_ = 0;
  safe_state_ = false;
  handshaken_ = false;
  telemetry_rate_ = 0.0f;
  telemetry_columns_ = p::kDefaultTelemetryColumns;
  telemetry_layout_ = 0;
  telemetry_divider_ = 0;
  telemetry_count_ = 0;
  telemetry_due_ = false;
  last_rx_us_ = hal_->micros();
  cal_record_ = CalibrationRecord{};
  cal_report_ = CalibrationReport{};
  if (cal_record_.steps == 0 && !controller_set_nominal_mounting()) return Status::kOutOfRange;
  load_stored_calibration();  // the next boot uses what the last calibration stored
  return Status::kOk;
}

void FingerApp::set_encoder_reference(const std::uint32_t raw_in[2], const Vec2<float>& q) {
  // With a calibration record, the HAL's counts are directed and zeroed first (the joint zero
  // of homing, else the count this pose is taken to read), and the electrical offsets follow
  // (finger_calibration.cpp); without one, the counts as they are (encoders zeroed at q = 0).
  last_hal_raw_[0] = raw_in[0];
  last_hal_raw_[1] = raw_in[1];
  std::uint32_t raw[2] = {raw_in[0], raw_in[1]};
  if (cal_record_.steps != 0) reference_counts(raw_in, q, raw);
  controller_.set_encoder_reference(raw, q);
  last_raw_[0] = raw[0];
  last_raw_[1] = raw[1];
  if (hal_ != nullptr) publish_report();  // the homed pose is reported at once
}

Status FingerApp::reconfigure(const HandConfig<float>& config) {
  // configure() restarts the encoder trackers and the tick counters; keep the multi-turn
  // angle across it. The periods follow the new description from the next tick on.
  const Vec2<float> q = controller_.state().q;
  const Status s = controller_.configure(config, nullptr);
  if (s != Status::kOk) return s;
  controller_.set_encoder_reference(last_raw_, q);
  update_telemetry_divider();
  return Status::kOk;
}

std::uint8_t FingerApp::faults() const {
  return static_cast<std::uint8_t>((controller_.state().faults & 0x0Fu) | fw_faults_);
}

// ---- Commands ----------------------------------------------------------------------------

Status FingerApp::accepted() {
  last_rx_us_ = hal_->micros();
  ++counters_.commands_applied;
  return Status::kOk;
}

void FingerApp::heartbeat() {
  if (hal_ != nullptr) last_rx_us_ = hal_->micros();
}

Status FingerApp::set_idle() {
  if (calibrating()) finish_calibration(CalibrationError::kAborted, -1, 0.0f, 0.0f);
  trajectory_.stop();
  controller_.set_idle();
  safe_state_ = false;  // idle is safer than the damping state
  return accepted();
}

Status FingerApp::set_joint_impedance(const JointImpedanceCommand<float>& cmd) {
  if (motion_blocked()) return Status::kFault;  // a latched fault is named first
  if (calibrating()) return Status::kWrongMode;
  // A target up to kJointLimitMargin past a stop presses the finger into it (homing, a check
  // of the encoder zero); farther, the finger would trip joint_limit if it got there, so such
  // a target is refused, like an unreachable Cartesian target.
  if (is_finite(cmd.theta_d)) {
    JointLimits<float> reach = controller_.kinematics().limits();
    const Vec2<float> m(kJointLimitMargin, kJointLimitMargin);
    reach.lower -= m;
    reach.upper += m;
    if (!reach.contains(cmd.theta_d)) return Status::kJointLimit;
  }
  const Status s = controller_.set_joint_impedance(cmd);
  if (s != Status::kOk) return s;
  trajectory_.stop();
  safe_state_ = false;
  return accepted();
}

Status FingerApp::set_cartesian_impedance(const CartesianImpedanceCommand<float>& cmd) {
  if (motion_blocked()) return Status::kFault;  // a latched fault is named first
  if (calibrating()) return Status::kWrongMode;
  Status s = cmd.check();
  if (s != Status::kOk) return s;
  const Finger2R<float>& f = controller_.kinematics();
  if (cmd.x_d.norm() > f.l1() + f.l2()) return Status::kUnreachable;
  s = controller_.set_cartesian_impedance(cmd);
  if (s != Status::kOk) return s;
  trajectory_.stop();
  safe_state_ = false;
  return accepted();
}

Status FingerApp::set_motor_currents(const Vec2<float>& iq) {
  if (motion_blocked()) return Status::kFault;  // a latched fault is named first
  if (calibrating()) return Status::kWrongMode;
  const Status s = controller_.set_motor_currents(iq);
  if (s != Status::kOk) return s;
  trajectory_.stop();
  safe_state_ = false;
  return accepted();
}

Status FingerApp::arm_trigger(const StiffnessTrigger<float>& trigger) {
  if (motion_blocked()) return Status::kFault;  // a latched fault is named first
  if (calibrating()) return Status::kWrongMode;
  const Finger2R<float>& f = controller_.kinematics();
  if (is_finite(trigger.then.x_d) && trigger.then.x_d.norm() > f.l1() + f.l2())
    return Status::kUnreachable;
  const Status s = controller_.arm_trigger(trigger);
  return s != Status::kOk ? s : accepted();
}

Status FingerApp::disarm_trigger() {
  controller_.disarm_trigger();
  return accepted();
}

Status FingerApp::clear_faults() {
  controller_.clear_faults();
  fw_faults_ = 0;
  return accepted();
}

Status FingerApp::trajectory_append(const TrajectorySegment<float>& segment) {
  const Status s = trajectory_.append(segment);
  return s != Status::kOk ? s : accepted();
}

Status FingerApp::trajectory_start(const TrajectoryGains& gains, bool loop) {
  if (motion_blocked()) return Status::kFault;  // a latched fault is named first
  if (calibrating()) return Status::kWrongMode;
  CartesianImpedanceCommand<float> c;
  c.x_d = controller_.state().x;
  c.stiffness = gains.stiffness;
  c.damping = gains.damping;
  c.force_limit = gains.force_limit;
  Status s = c.check();
  if (s == Status::kOk) s = trajectory_.start(controller_.state().x, loop);
  if (s != Status::kOk) return s;
  trajectory_gains_ = gains;
  controller_.set_cartesian_impedance(c);  // checked above: cannot fail
  safe_state_ = false;
  return accepted();
}

Status FingerApp::trajectory_clear() {
  trajectory_.clear();
  return accepted();
}

Status FingerApp::get_param(std::uint16_t reg, float* value) const {
  std::size_t count = 0;
  const ConfigField<float>* fields = config_fields<float>(&count);
  if (reg >= count) return Status::kUnknownField;
  HandConfig<float> cfg = controller_.config();
  *value = fields[reg].ref(cfg);
  return Status::kOk;
}

Status FingerApp::set_param(std::uint16_t reg, float* value) {
  std::size_t count = 0;
  const ConfigField<float>* fields = config_fields<float>(&count);
  if (reg >= count) return Status::kUnknownField;
  if (controller_.state().mode != ControlMode::kIdle || trajectory_.running() || calibrating())
    return Status::kWrongMode;
  HandConfig<float> cfg = controller_.config();
  fields[reg].ref(cfg) = *value;
  const Status s = reconfigure(cfg);  // validates the whole description; no change on error
  if (s != Status::kOk) return s;
  *value = fields[reg].ref(cfg);
  return accepted();
}

Status FingerApp::set_telemetry_rate(float hz) {
  return set_telemetry(hz, telemetry_columns_, telemetry_layout_);
}

Status FingerApp::set_telemetry(float hz, std::uint32_t columns, std::uint8_t layout) {
  if (!std::isfinite(hz)) return Status::kNotFinite;
  if (hz < 0.0f) return Status::kNegative;
  if (hz > controller_.config().control.impedance_rate) return Status::kOutOfRange;
  if ((columns & ~p::kAllTelemetryColumns) != 0) return Status::kOutOfRange;
  telemetry_rate_ = hz;
  telemetry_columns_ = columns;
  telemetry_layout_ = layout;
  update_telemetry_divider();
  return accepted();
}

void FingerApp::update_telemetry_divider() {
  telemetry_count_ = 0;
  if (telemetry_rate_ <= 0.0f) {
    telemetry_divider_ = 0;
    return;
  }
  // Rounded to the nearest whole number of impedance ticks (at least one).
  const float d = std::nearbyint(controller_.config().control.impedance_rate / telemetry_rate_);
  telemetry_divider_ = d < 1.0f ? 1u : (d > 1e6f ? 1000000u : static_cast<std::uint32_t>(d));
}

// ---- Ticks -------------------------------------------------------------------------------

void FingerApp::foc_tick() {
  if (hal_ == nullptr) return;
  // The achieved rate: FOC ticks per second of the HAL's clock, over windows of >= 1 s.
  const std::uint32_t now = hal_->micros();
  if (rate_window_ticks_ == 0) rate_window_start_us_ = now;
  ++rate_window_ticks_;
  const std::uint32_t span = now - rate_window_start_us_;
  if (span >= 1000000u) {
    achieved_foc_rate_ = static_cast<float>(rate_window_ticks_ - 1) * 1e6f /
                         static_cast<float>(span);
    rate_window_start_us_ = now;
    rate_window_ticks_ = 1;
  }
  FingerSensors<float> sensors;
  hal_->read_sensors(&sensors);
  const FingerSensors<float> raw = sensors;  // what a calibration run measures
  last_hal_raw_[0] = raw.encoder_raw[0];
  last_hal_raw_[1] = raw.encoder_raw[1];
  const bool impedance_tick = controller_.state().ticks % controller_.foc_ratio() == 0;
  // Homing may end here and apply its record: before the readings are corrected with it.
  if (impedance_tick && calibrating()) calibration_impedance_tick();
  correct_sensors(&sensors);
  last_raw_[0] = sensors.encoder_raw[0];
  last_raw_[1] = sensors.encoder_raw[1];
  if (impedance_tick && trajectory_.running()) {
    CartesianImpedanceCommand<float> c = controller_.cartesian_command();
    c.stiffness = trajectory_gains_.stiffness;
    c.damping = trajectory_gains_.damping;
    c.force_limit = trajectory_gains_.force_limit;
    c.x_d = trajectory_.sample(controller_.impedance_period());
    controller_.set_cartesian_impedance(c);  // checked at start: cannot fail
  }
  FingerDuties<float> duties;
  controller_.tick(sensors, &duties);
  if (calibrating()) calibration_foc_tick(raw, &duties);
  hal_->write_duties(duties);
  if (impedance_tick) impedance_tick_checks();
}

void FingerApp::impedance_tick_checks() {
  const FingerControlState<float>& st = controller_.state();
  const HandConfig<float>& cfg = controller_.config();
  // A calibration run bounds its own currents, speeds and time, and moves the joints to their
  // stops before their zero is known: neither the watchdog nor the limit check applies.
  const bool active = (st.mode != ControlMode::kIdle || trajectory_.running()) && !calibrating();
  if (active && !safe_state_) {
    const float silent = static_cast<float>(hal_->micros() - last_rx_us_) * 1e-6f;
    if (silent > cfg.control.watchdog_timeout) {
      ++counters_.watchdog_trips;
      enter_safe_state(kFwFaultWatchdog);
    }
  }
  if (st.mode != ControlMode::kIdle && !safe_state_ && !calibrating()) {
    const bool outside =
        st.theta[0] < cfg.finger.theta1_min - kJointLimitMargin ||
        st.theta[0] > cfg.finger.theta1_max + kJointLimitMargin ||
        st.theta[1] < cfg.finger.theta2_min - kJointLimitMargin ||
        st.theta[1] > cfg.finger.theta2_max + kJointLimitMargin;
    if (outside) enter_safe_state(kFwFaultJointLimit);
  }
  publish_report();
  if (telemetry_divider_ != 0 && ++telemetry_count_ >= telemetry_divider_) {
    // Snapshot now, queue in poll() after the replies of this period: a reply never waits
    // behind the telemetry frame of its own period (0.6 ms at 921600 baud).
    telemetry_count_ = 0;
    fill_telemetry(&pending_telemetry_);
    telemetry_due_ = true;
  }
}

void FingerApp::publish_report() {
  const FingerControlState<float>& st = controller_.state();
  FingerReport& r = report_;
  r.time_us = hal_->micros();
  r.tick = st.impedance_ticks;
  r.mode = st.mode;
  r.faults = faults();
  std::uint8_t flags = 0;
  if (st.special_case_active) flags |= kReportSpecialCase;
  if (st.force_limited) flags |= kReportForceLimited;
  if (st.current_limited) flags |= kReportCurrentLimited;
  if (st.trigger_armed) flags |= kReportTriggerArmed;
  if (st.trigger_fired) flags |= kReportTriggerFired;
  if (trajectory_.running()) flags |= kReportTrajectory;
  if (safe_state_) flags |= kReportSafeState;
  r.flags = flags;
  r.trajectory_free = static_cast<std::uint8_t>(trajectory_.free());
  r.q = st.q;
  r.q_dot = st.q_dot;
  r.theta = st.theta;
  r.theta_dot = st.theta_dot;
  r.x = st.x;
  r.x_dot = st.x_dot;
  r.i_q = st.i_q;
  r.i_d = st.i_d;
  r.iq_ref = st.iq_ref;
  r.u_q = st.u_q;
  r.u_d = st.u_d;
  r.tau_joint_desired = st.tau_joint_desired;
  r.tau_joint = st.tau_joint;
  r.tau_motor = st.tau_motor;
  r.temperature = st.temperature;
  r.thermal_budget = st.thermal_budget;
  r.force = st.force;
  r.force_command = st.force_command;
  const Vec2<float> none(kNaN, kNaN);
  r.x_desired = st.mode == ControlMode::kCartesian ? controller_.cartesian_command().x_d : none;
  r.theta_desired = st.mode == ControlMode::kJoint ? controller_.joint_command().theta_d : none;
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

void FingerApp::fill_telemetry(p::Telemetry* t) const {
  p::telemetry_from_report(report_, ack_seq_, t);
  t->columns = telemetry_columns_;
  t->layout = telemetry_layout_;
  float* link = t->at(p::TelemetryColumn::kLink);
  link[0] = static_cast<float>(static_cast<std::uint16_t>(counters_.rx_ok));
  link[1] = static_cast<float>(static_cast<std::uint16_t>(
      counters_.rx_bad_crc + counters_.rx_bad_frame + counters_.rx_bad_payload));
}

}  // namespace qdd::firmware
