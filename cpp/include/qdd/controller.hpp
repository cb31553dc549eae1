#pragma once
//! The whole control stack of one finger, as the ESP32 runs it and as the simulated plant drives
//! it: encoder tracking, the impedance loop, current limits, thermal protection, the
//! smack-and-snatch trigger, and one FOC loop per motor, scheduled 5:1 (docs/hand.md section 4).
//!
//! The caller calls tick() at the FOC rate with raw sensor readings and applies the duties it
//! returns; every foc_ratio-th tick also runs the impedance loop. Everything is caller-owned and
//! fixed-size: one FingerController is a few hundred bytes.

#include <cstdint>
#include <limits>

#include "qdd/encoder.hpp"
#include "qdd/foc.hpp"
#include "qdd/hand_config.hpp"
#include "qdd/impedance.hpp"
#include "qdd/transmission.hpp"

namespace qdd {

//! What the impedance loop does.
enum class ControlMode : std::uint8_t {
  kIdle = 0,       //!< zero current: the finger is limp (motors coast)
  kJoint = 1,      //!< joint-space impedance
  kCartesian = 2,  //!< Cartesian impedance (with force limit and special case)
  kCurrent = 3,    //!< motor current references held as given (bring-up, identification)
};

//! Latched fault bits (cleared only by clear_faults()). While any is set the current references
//! are zero.
enum FaultBits : std::uint32_t {
  kFaultNone = 0,
  kFaultOverTemperature = 1u << 0,  //!< a winding estimate passed motor.max_temperature
  kFaultSensor = 1u << 1,           //!< a NaN/inf current reading or an encoder jump
};

//! Raw readings for one FOC tick.
template <class T>
struct FingerSensors {
  std::uint32_t encoder_raw[2] = {0, 0};  //!< single-turn counts, [0, counts_per_rev)
  PhaseValues<T> currents[2]{};           //!< measured phase currents (A)
};

//! Duties for one FOC tick (three phases, two motors), each in [0, 1].
template <class T>
struct FingerDuties {
  PhaseValues<T> motor[2]{};
};

//! The smack-and-snatch trigger: while armed, when the fingertip has moved farther than
//! `displacement` (m) from where it was when armed, switch to `then` (a Cartesian command).
template <class T>
struct StiffnessTrigger {
  T displacement = T(0.005);            //!< threshold (m), > 0
  CartesianImpedanceCommand<T> then{};  //!< command applied when it fires
};

//! The finger's state and telemetry after the latest tick (SI units).
template <class T>
struct FingerControlState {
  Vec2<T> q{T(0), T(0)};           //!< motor angles (rad)
  Vec2<T> q_dot{T(0), T(0)};       //!< motor velocities (rad/s)
  Vec2<T> theta{T(0), T(0)};       //!< joint angles (rad)
  Vec2<T> theta_dot{T(0), T(0)};   //!< joint velocities (rad/s)
  Vec2<T> x{T(0), T(0)};           //!< fingertip position, finger frame (m)
  Vec2<T> x_dot{T(0), T(0)};       //!< fingertip velocity (m/s)
  //! Fingertip force the applied joint torques stand for, J^-T tau_joint (N, finger frame):
  //! what proprioception measures, in every mode; NaN at a singular pose.
  Vec2<T> force{T(0), T(0)};
  //! The Cartesian law's output after the force limit (N, finger frame); zero in other modes.
  Vec2<T> force_command{T(0), T(0)};
  Vec2<T> tau_joint_desired{T(0), T(0)};  //!< impedance-law joint torques before limits (N m)
  Vec2<T> tau_joint{T(0), T(0)};   //!< joint torques after the motor limits (N m)
  Vec2<T> tau_motor{T(0), T(0)};   //!< motor torque references after limits (N m)
  Vec2<T> iq_ref{T(0), T(0)};      //!< i_q references (A)
  Vec2<T> i_q{T(0), T(0)};         //!< measured i_q (A)
  Vec2<T> i_d{T(0), T(0)};         //!< measured i_d (A)
  Vec2<T> u_q{T(0), T(0)};         //!< commanded U_q (V)
  Vec2<T> u_d{T(0), T(0)};         //!< commanded U_d (V)
  Vec2<T> temperature{T(25), T(25)};  //!< winding temperature estimates (deg C)
  //! Each motor's current limit now (A): motor.max_current, derated as the winding estimate
  //! nears motor.max_temperature (thermal_current_limit).
  Vec2<T> current_limit{T(8), T(8)};
  //! Thermal budget (s): how long each motor may still carry motor.max_current before its
  //! limit starts to derate (thermal_budget); +inf when that current is sustainable.
  Vec2<T> thermal_budget{T(0), T(0)};
  std::uint32_t faults = kFaultNone;  //!< FaultBits
  std::uint32_t ticks = 0;            //!< FOC ticks since configure()
  std::uint32_t impedance_ticks = 0;  //!< impedance updates since configure()
  ControlMode mode = ControlMode::kIdle;
  bool special_case_active = false;  //!< tau* engaged on the last impedance update
  bool force_limited = false;        //!< the Cartesian force limit clamped
  bool current_limited = false;      //!< a motor current reference hit motor.max_current
  bool trigger_armed = false;        //!< a StiffnessTrigger waits
  bool trigger_fired = false;        //!< the trigger has fired since it was armed
};

//! Temperature band (K) below motor.max_temperature over which the current limit derates:
//! wide enough that the winding, heated at motor.max_current (8 A: ~64 W into 40 J/K, 1.6 K/s
//! with the defaults), is brought down to its holding current within the band.
template <class T>
constexpr T kThermalDerateBand = T(10);

//! The current (A) whose copper loss a winding at temperature temp (deg C) sheds to ambient:
//! 3/2 R I^2 = (temp - T_amb) / R_th, the steady state of the controller's thermal model.
template <class T>
T thermal_hold_current(const HandConfig<T>& c, T temp) {
  const T rise = temp - c.motor.ambient_temperature;
  if (!(rise > T(0))) return T(0);
  return std::sqrt(rise / (T(1.5) * c.motor.phase_resistance * c.motor.thermal_resistance));
}

//! The current limit (A) at winding estimate temp: motor.max_current (bursts above the
//! continuous current are allowed) up to max_temperature - kThermalDerateBand, then falling
//! linearly to the current that holds the winding at max_temperature - 1 K, so the estimate
//! settles below the over-temperature fault instead of tripping it.
template <class T>
T thermal_current_limit(const HandConfig<T>& c, T temp) {
  const T imax = c.motor.max_current;
  const T t_top = c.motor.max_temperature - T(1);
  const T t_start = c.motor.max_temperature - kThermalDerateBand<T>;
  if (temp <= t_start) return imax;
  // A non-finite estimate (a winding current that overflowed it) allows no current at all;
  // update_temperature latches the fault. Found by fuzzing: a NaN limit clamped nothing.
  if (std::isnan(temp)) return T(0);
  T hold = thermal_hold_current(c, t_top);
  if (hold > imax) hold = imax;
  if (!(hold >= T(0))) hold = T(0);
  if (temp >= t_top) return hold;
  const T lim = hold + (imax - hold) * (t_top - temp) / (t_top - t_start);
  return lim >= T(0) ? lim : T(0);
}

//! Thermal budget (s) at winding estimate temp: how long motor.max_current can flow before
//! derating starts, C (T_start - temp) / (3/2 R I_max^2 - (temp - T_amb) / R_th) with the
//! loss held at its present value (a lower bound: the loss grows as it heats); 0 while
//! derating, +inf when max_current is sustainable, NaN for an unknown (NaN) temperature.
template <class T>
T thermal_budget(const HandConfig<T>& c, T temp) {
  if (temp != temp) return temp;  // unknown winding: no budget (a NaN, not +inf)
  const T t_start = c.motor.max_temperature - kThermalDerateBand<T>;
  if (temp >= t_start) return T(0);
  const T i = c.motor.max_current;
  const T net = T(1.5) * c.motor.phase_resistance * i * i -
                (temp - c.motor.ambient_temperature) / c.motor.thermal_resistance;
  if (!(net > T(0))) return std::numeric_limits<T>::infinity();
  return c.motor.thermal_capacitance * (t_start - temp) / net;
}

template <class T>
class FingerController {
 public:
  FingerController() { configure(HandConfig<T>{}, nullptr); }

  //! Validates config and resets everything (mode idle, faults cleared, trackers restarted).
  //! On error nothing changes and *bad_field (if given) names the field.
  Status configure(const HandConfig<T>& config, const char** bad_field) {
    const Status s = validate(config, bad_field);
    if (s != Status::kOk) return s;
    Transmission<T> tr;
    Finger2R<T> finger;
    if (Transmission<T>::create(config.transmission.n1, config.transmission.n2, &tr) !=
            Status::kOk ||
        make_finger(config, &finger) != Status::kOk)
      return Status::kOutOfRange;  // unreachable after validate(); kept for safety
    config_ = config;
    transmission_ = tr;
    finger_ = finger;
    kt_ = qdd::torque_constant(config);
    foc_dt_ = T(1) / (config.control.impedance_rate * config.control.foc_ratio);
    impedance_dt_ = T(1) / config.control.impedance_rate;
    foc_ratio_ = static_cast<std::uint32_t>(config.control.foc_ratio);
    special_.enabled = config.control.special_case != T(0);
    special_.theta2_threshold = config.control.theta2_threshold;
    special_.tau_star = config.control.tau_star;
    for (int m = 0; m < 2; ++m) {
      FocConfig<T>& f = foc_[m];
      f.pole_pairs = config.motor.pole_pairs;
      f.bus_voltage = config.driver.bus_voltage;
      f.id_control = config.control.id_control != T(0);
      const T v_limit = svpwm_linear_limit(config.driver.bus_voltage);
      f.pi_q = {config.control.current_kp, config.control.current_ki, v_limit};
      f.pi_d = f.pi_q;
      foc_state_[m] = FocState<T>{};
      EncoderTracker<T>::create(static_cast<std::uint32_t>(config.encoder.counts_per_rev),
                                T(0), &encoder_[m]);
      velocity_[m] = VelocityEstimator<T>{};
      velocity_[m].set_time_constant(config.control.velocity_filter);
    }
    state_ = FingerControlState<T>{};
    last_q_valid_ = false;  // the trackers restart
    state_.temperature = Vec2<T>(config.motor.ambient_temperature,
                                 config.motor.ambient_temperature);
    state_.current_limit = Vec2<T>(config.motor.max_current, config.motor.max_current);
    for (int m = 0; m < 2; ++m)
      state_.thermal_budget[m] = thermal_budget(config, config.motor.ambient_temperature);
    joint_cmd_ = JointImpedanceCommand<T>{};
    cart_cmd_ = CartesianImpedanceCommand<T>{};
    current_cmd_ = Vec2<T>(T(0), T(0));
    return Status::kOk;
  }

  //! Calibration: the motor angles (rad) that the given raw encoder readings correspond to, so
  //! that joint angles come out right (on the hand: from a homing pose; in simulation: the truth).
  void set_encoder_reference(const std::uint32_t raw[2], const Vec2<T>& q_true) {
    for (int m = 0; m < 2; ++m) {
      encoder_[m].reset(raw[m], q_true[m]);
      velocity_[m].reset(encoder_[m].angle());
    }
    referenced_ = true;
    last_q_valid_ = false;  // a deliberate re-reference is not a jump
    // A homed finger knows its pose at once (at rest), before the next impedance update.
    state_.q = q_true;
    state_.q_dot = Vec2<T>(T(0), T(0));
    state_.theta = transmission_.joint_angles(q_true);
    state_.theta_dot = Vec2<T>(T(0), T(0));
    state_.x = finger_.forward(state_.theta);
    state_.x_dot = Vec2<T>(T(0), T(0));
  }
  //! Cogging compensation of motor m (from calibration): the i_q feedforward
  //! s sin(P (q + angle_offset)) + c cos(P (q + angle_offset)) (A), P = motor.cogging_periods,
  //! added to the reference in every active mode within the current limit. s = c = 0: off.
  void set_cogging_compensation(int m, T s, T c, T angle_offset) {
    if (m < 0 || m > 1 || !is_finite(s) || !is_finite(c) || !is_finite(angle_offset)) return;
    cog_[m] = CoggingFeedforward{s, c, angle_offset};
  }
  //! The electrical angle at encoder zero for motor m (rad) and the encoder's direction
  //! (+1/-1), from an alignment run.
  Status set_electrical_offset(int m, T offset_rad, T direction) {
    if (m < 0 || m > 1) return Status::kOutOfRange;
    if (!is_finite(offset_rad)) return Status::kNotFinite;
    if (direction != T(1) && direction != T(-1)) return Status::kOutOfRange;
    foc_[m].electrical_offset = offset_rad;
    foc_[m].direction = direction;
    return Status::kOk;
  }
  //! Motor m's electrical offset in use (rad; m is 0 or 1).
  T electrical_offset(int m) const { return foc_[m & 1].electrical_offset; }

  //! Joint impedance; the command is validated first and not applied on error.
  Status set_joint_impedance(const JointImpedanceCommand<T>& cmd) {
    const Status s = cmd.check();
    if (s != Status::kOk) return s;
    joint_cmd_ = cmd;
    state_.mode = ControlMode::kJoint;
    return Status::kOk;
  }
  //! Cartesian impedance; validated first, not applied on error.
  Status set_cartesian_impedance(const CartesianImpedanceCommand<T>& cmd) {
    const Status s = cmd.check();
    if (s != Status::kOk) return s;
    cart_cmd_ = cmd;
    state_.mode = ControlMode::kCartesian;
    return Status::kOk;
  }
  //! Motor current mode: both motors' i_q references (A), held until the next command. Each
  //! must be finite (kNotFinite) and within motor.max_current (kOutOfRange: refused, never
  //! clamped, so the motor gets exactly what was asked for or nothing new).
  Status set_motor_currents(const Vec2<T>& iq) {
    if (!is_finite(iq)) return Status::kNotFinite;
    const T limit = config_.motor.max_current;
    if (std::abs(iq[0]) > limit || std::abs(iq[1]) > limit) return Status::kOutOfRange;
    current_cmd_ = iq;
    state_.mode = ControlMode::kCurrent;
    return Status::kOk;
  }
  //! Zero current references.
  void set_idle() { state_.mode = ControlMode::kIdle; }
  //! Arms a stiffness trigger relative to the current fingertip position; validated first.
  Status arm_trigger(const StiffnessTrigger<T>& trigger) {
    Status s = check_positive(trigger.displacement);
    if (s != Status::kOk) return s;
    s = trigger.then.check();
    if (s != Status::kOk) return s;
    trigger_ = trigger;
    trigger_origin_ = state_.x;
    // Before the first impedance update state_.x is not a measurement yet (it reads (0, 0)):
    // the origin is then the first measured position, or the trigger would fire at once.
    trigger_origin_pending_ = state_.impedance_ticks == 0;
    state_.trigger_armed = true;
    state_.trigger_fired = false;
    return Status::kOk;
  }
  //! Disarms a waiting trigger.
  void disarm_trigger() { state_.trigger_armed = false; }
  //! Replaces the tau* special-case settings; validated first.
  Status set_special_case(const SpecialCase<T>& special) {
    const Status s = special.check();
    if (s == Status::kOk) special_ = special;
    return s;
  }
  //! Clears latched faults (a persisting cause latches them again on the next tick).
  void clear_faults() { state_.faults = kFaultNone; }

  //! One FOC tick: sensors in, duties out (always finite, in [0, 1]). Every foc_ratio-th tick
  //! (the first included) also runs the impedance loop before the current loops.
  void tick(const FingerSensors<T>& sensors, FingerDuties<T>* duties) {
    Vec2<T> q;
    for (int m = 0; m < 2; ++m) q[m] = encoder_[m].update(sensors.encoder_raw[m]);
    // An encoder jump: more than an eighth of a motor turn in one tick is a glitch, not motion
    // (the model's no-load speed at 12 V, 62 rev/s with kt = 60 / (2 pi kv), docs/hand.md
    // section 5 -- at most 72 rev/s for kv x bus -- moves a motor under 0.015 turn per 5 kHz
    // tick).
    const T jump = T(2) * kPi<T> / T(8);
    if (last_q_valid_ &&
        (std::abs(q[0] - last_q_[0]) > jump || std::abs(q[1] - last_q_[1]) > jump))
      state_.faults |= kFaultSensor;
    last_q_ = q;
    last_q_valid_ = true;
    if (!referenced_) {
      for (int m = 0; m < 2; ++m) velocity_[m].reset(q[m]);
      referenced_ = true;
    }
    if (state_.ticks % foc_ratio_ == 0) update_impedance(q);
    for (int m = 0; m < 2; ++m) {
      T iq_ref = state_.faults != kFaultNone ? T(0) : state_.iq_ref[m];
      const CoggingFeedforward& cf = cog_[m];
      if ((cf.s != T(0) || cf.c != T(0)) && state_.mode != ControlMode::kIdle &&
          state_.faults == kFaultNone) {
        // The ripple's phase from the encoder angle: one sine and cosine per motor and tick.
        const T ph = config_.motor.cogging_periods * (q[m] + cf.angle_offset);
        const T lim = state_.current_limit[m];
        iq_ref = clamp_symmetric(iq_ref + cf.s * std::sin(ph) + cf.c * std::cos(ph), lim);
      }
      const Status s = foc_step(foc_[m], foc_state_[m], sensors.currents[m], q[m], iq_ref,
                                foc_dt_, &duties->motor[m]);
      if (s != Status::kOk) state_.faults |= kFaultSensor;
      state_.i_q[m] = foc_state_[m].current.q;
      state_.i_d[m] = foc_state_[m].current.d;
      state_.u_q[m] = foc_state_[m].voltage.q;
      state_.u_d[m] = foc_state_[m].voltage.d;
      update_temperature(m);
    }
    ++state_.ticks;
  }

  const FingerControlState<T>& state() const { return state_; }  //!< latest state
  const HandConfig<T>& config() const { return config_; }        //!< active configuration
  const Transmission<T>& transmission() const { return transmission_; }  //!< differential
  const Finger2R<T>& kinematics() const { return finger_; }     //!< link geometry
  const JointImpedanceCommand<T>& joint_command() const { return joint_cmd_; }  //!< active
  const CartesianImpedanceCommand<T>& cartesian_command() const { return cart_cmd_; }  //!< active
  const Vec2<T>& current_command() const { return current_cmd_; }  //!< i_q (A), current mode
  const SpecialCase<T>& special_case() const { return special_; }  //!< tau* settings
  T torque_constant() const { return kt_; }     //!< kt (N m/A)
  T foc_period() const { return foc_dt_; }       //!< FOC tick (s)
  T impedance_period() const { return impedance_dt_; }  //!< impedance tick (s)
  std::uint32_t foc_ratio() const { return foc_ratio_; }  //!< FOC ticks per impedance tick

 private:
  // long: one impedance tick in its order (estimate, trigger, law, limits, torque map, references),
  // each step feeding the next; split, the parts would pass the tick's state between them
  void update_impedance(const Vec2<T>& q) {
    FingerControlState<T>& st = state_;
    for (int m = 0; m < 2; ++m) st.q_dot[m] = velocity_[m].update(q[m], impedance_dt_);
    st.q = q;
    st.theta = transmission_.joint_angles(q);
    st.theta_dot = transmission_.joint_velocities(st.q_dot);
    st.x = finger_.forward(st.theta);
    st.x_dot = finger_.jacobian(st.theta) * st.theta_dot;
    if (trigger_origin_pending_) {
      trigger_origin_ = st.x;
      trigger_origin_pending_ = false;
    }
    if (st.trigger_armed && (st.x - trigger_origin_).norm() > trigger_.displacement) {
      cart_cmd_ = trigger_.then;
      st.mode = ControlMode::kCartesian;
      st.trigger_armed = false;
      st.trigger_fired = true;
    }
    st.special_case_active = false;
    st.force_limited = false;
    Vec2<T> tau(T(0), T(0));
    switch (st.mode) {
      case ControlMode::kIdle: st.force_command = Vec2<T>(T(0), T(0)); break;
      case ControlMode::kJoint:
        tau = joint_impedance_torque(joint_cmd_, st.theta, st.theta_dot);
        st.force_command = Vec2<T>(T(0), T(0));
        break;
      case ControlMode::kCartesian: {
        const CartesianOutput<T> out =
            cartesian_impedance_torque(finger_, cart_cmd_, special_, st.theta, st.theta_dot);
        tau = out.tau_joint;
        st.force_command = out.force;
        st.special_case_active = out.special_case_active;
        st.force_limited = out.force_limited;
        break;
      }
      case ControlMode::kCurrent:  // the joint torques the requested motor torques stand for
        tau = transmission_.joint_torques(current_cmd_ * kt_);
        st.force_command = Vec2<T>(T(0), T(0));
        break;
    }
    st.tau_joint_desired = tau;
    // Motor current limit (documented clamp): each motor's torque is capped at kt * max_current.
    const T tau_max = kt_ * config_.motor.max_current;
    // A law that overflows (finite but absurd gains and set points, K = 1e28 N m/rad) asks for
    // more than any limit: +-inf mixes as a torque far beyond the clamp, and a NaN (inf - inf,
    // here or in the differential) as none -- never a NaN reference, which the FOC step would
    // take for a sensor fault (found by fuzzing).
    for (int j = 0; j < 2; ++j)
      if (!is_finite(tau[j]))
        tau[j] = std::isnan(tau[j]) ? T(0) : (tau[j] > T(0) ? T(1e6) : T(-1e6)) * tau_max;
    // Current mode asks for motor torques directly (not through the differential and back).
    Vec2<T> tau_m = st.mode == ControlMode::kCurrent ? Vec2<T>(current_cmd_ * kt_)
                                                     : transmission_.motor_torques(tau);
    st.current_limited = false;
    for (int m = 0; m < 2; ++m) {
      // The thermal derating: the limit falls as the winding estimate nears the fault.
      st.current_limit[m] = thermal_current_limit(config_, st.temperature[m]);
      st.thermal_budget[m] = thermal_budget(config_, st.temperature[m]);
      const T lim = st.current_limit[m] == config_.motor.max_current ? tau_max
                                                                     : kt_ * st.current_limit[m];
      const T c = std::isnan(tau_m[m]) ? T(0) : clamp_symmetric(tau_m[m], lim);
      if (c != tau_m[m]) st.current_limited = true;
      tau_m[m] = c;
    }
    if (st.faults != kFaultNone) tau_m = Vec2<T>(T(0), T(0));
    st.tau_motor = tau_m;
    st.tau_joint = transmission_.joint_torques(tau_m);
    st.iq_ref = tau_m / kt_;
    finger_.tip_force(st.theta, st.tau_joint, &st.force);  // NaN at a singular pose
    ++st.impedance_ticks;
  }

  // Winding temperature from measured current: C dT/dt = 3/2 R |i|^2 - (T - T_amb)/R_th
  // (amplitude-invariant d-q currents carry 3/2 of the phase power).
  void update_temperature(int m) {
    const T i2 = state_.i_q[m] * state_.i_q[m] + state_.i_d[m] * state_.i_d[m];
    const T power = T(1.5) * config_.motor.phase_resistance * i2;
    const T loss = (state_.temperature[m] - config_.motor.ambient_temperature) /
                   config_.motor.thermal_resistance;
    state_.temperature[m] += foc_dt_ * (power - loss) / config_.motor.thermal_capacitance;
    if (!(state_.temperature[m] <= config_.motor.max_temperature))  // NaN latches it too
      state_.faults |= kFaultOverTemperature;
  }

  struct CoggingFeedforward {
    T s = T(0), c = T(0), angle_offset = T(0);
  };
  CoggingFeedforward cog_[2]{};  // per motor, from calibration (zero: off)
  HandConfig<T> config_{};
  Transmission<T> transmission_{};
  Finger2R<T> finger_{};
  SpecialCase<T> special_{};
  FocConfig<T> foc_[2]{};
  FocState<T> foc_state_[2]{};
  EncoderTracker<T> encoder_[2]{};
  VelocityEstimator<T> velocity_[2]{};
  JointImpedanceCommand<T> joint_cmd_{};
  CartesianImpedanceCommand<T> cart_cmd_{};
  Vec2<T> current_cmd_{T(0), T(0)};
  StiffnessTrigger<T> trigger_{};
  Vec2<T> trigger_origin_{T(0), T(0)};
  bool trigger_origin_pending_ = false;
  FingerControlState<T> state_{};
  T kt_ = T(0.0265);
  T foc_dt_ = T(2e-4);
  T impedance_dt_ = T(1e-3);
  std::uint32_t foc_ratio_ = 5;
  bool referenced_ = false;
  Vec2<T> last_q_{T(0), T(0)};  // previous tick's motor angles, for the jump check
  bool last_q_valid_ = false;
};

}  // namespace qdd
