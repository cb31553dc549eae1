#pragma once
//! Field-oriented current control of one BLDC motor (docs/hand.md section 4; thesis section 2.4).
//!
//! phase currents -> Clarke (amplitude-invariant) -> Park with the electrical angle -> PI on
//! i_q (reference tau/kt) and i_d (reference 0) -> inverse Park -> space-vector modulation ->
//! three PWM duties in [0, 1].

#include "qdd/types.hpp"

namespace qdd {

template <class T>
struct PhaseValues {  //!< a, b, c phase quantities (A or V or duty)
  T a = T(0), b = T(0), c = T(0);
};
template <class T>
struct AlphaBeta {  //!< stationary-frame quantities (A or V)
  T alpha = T(0), beta = T(0);
};
template <class T>
struct DirectQuadrature {  //!< rotor-frame quantities (A or V)
  T d = T(0), q = T(0);
};

//! Amplitude-invariant Clarke: i_alpha = 2/3 (a - b/2 - c/2), i_beta = (b - c)/sqrt(3).
//! Balanced currents of amplitude I give |i_alpha + j i_beta| = I (docs/hand.md section 4).
template <class T>
AlphaBeta<T> clarke(const PhaseValues<T>& p) {
  const T inv_sqrt3 = T(0.57735026918962576451);
  return {T(2) / T(3) * (p.a - T(0.5) * p.b - T(0.5) * p.c), inv_sqrt3 * (p.b - p.c)};
}

//! Inverse of the amplitude-invariant Clarke transform (zero-sequence free).
template <class T>
PhaseValues<T> inverse_clarke(const AlphaBeta<T>& v) {
  const T half_sqrt3 = T(0.86602540378443864676);
  return {v.alpha, -T(0.5) * v.alpha + half_sqrt3 * v.beta,
          -T(0.5) * v.alpha - half_sqrt3 * v.beta};
}

//! Park: d = alpha cos(th) + beta sin(th), q = beta cos(th) - alpha sin(th); th electrical (rad).
template <class T>
DirectQuadrature<T> park(const AlphaBeta<T>& v, T theta_e) {
  const T c = std::cos(theta_e), s = std::sin(theta_e);
  return {v.alpha * c + v.beta * s, v.beta * c - v.alpha * s};
}

//! Inverse Park: alpha = d cos(th) - q sin(th), beta = d sin(th) + q cos(th).
template <class T>
AlphaBeta<T> inverse_park(const DirectQuadrature<T>& v, T theta_e) {
  const T c = std::cos(theta_e), s = std::sin(theta_e);
  return {v.d * c - v.q * s, v.d * s + v.q * c};
}

//! The largest voltage-vector magnitude (V) space-vector modulation makes without clipping.
template <class T>
T svpwm_linear_limit(T v_bus) {
  return v_bus * T(0.57735026918962576451);
}

//! Space-vector modulation (min-max common-mode injection): duties in [0, 1] whose
//! phase-to-phase voltages times v_bus equal those of v. A vector beyond
//! svpwm_linear_limit(v_bus) is outside the hexagon's circle; it is scaled onto it, which
//! keeps its angle (the current loop's voltage limit keeps it inside anyway).
//! Returns kNotPositive for v_bus <= 0, kNotFinite for NaN/inf input; duties untouched then.
template <class T>
Status svpwm(const AlphaBeta<T>& v, T v_bus, PhaseValues<T>* duties) {
  const Status s = check_positive(v_bus);
  if (s != Status::kOk) return s;
  if (!is_finite(v.alpha) || !is_finite(v.beta)) return Status::kNotFinite;
  AlphaBeta<T> w = v;
  const T limit = svpwm_linear_limit(v_bus);
  const T mag = std::sqrt(w.alpha * w.alpha + w.beta * w.beta);
  if (mag > limit) {
    w.alpha *= limit / mag;
    w.beta *= limit / mag;
  }
  const PhaseValues<T> p = inverse_clarke(w);
  const T vmax = std::fmax(p.a, std::fmax(p.b, p.c));
  const T vmin = std::fmin(p.a, std::fmin(p.b, p.c));
  const T offset = T(0.5) * (vmax + vmin);
  auto duty = [&](T x) {
    const T d = (x - offset) / v_bus + T(0.5);
    return d < T(0) ? T(0) : (d > T(1) ? T(1) : d);  // rounding guard only
  };
  *duties = {duty(p.a), duty(p.b), duty(p.c)};
  return Status::kOk;
}

//! Phase voltages (V, relative to the bus midpoint's average) that duties apply on a bus.
template <class T>
PhaseValues<T> phase_voltages(const PhaseValues<T>& duties, T v_bus) {
  const T mean = (duties.a + duties.b + duties.c) / T(3);
  return {(duties.a - mean) * v_bus, (duties.b - mean) * v_bus, (duties.c - mean) * v_bus};
}

//! PI controller gains and output limit.
template <class T>
struct PiConfig {
  T kp = T(0);  //!< proportional gain (V/A for the current loops), >= 0
  T ki = T(0);  //!< integral gain (V/(A s)), >= 0
  //! |output| <= limit (V), > 0; the integrator is held inside it (anti-windup).
  T limit = T(1);

  Status check() const {
    Status s = check_non_negative(kp);
    if (s != Status::kOk) return s;
    s = check_non_negative(ki);
    return s != Status::kOk ? s : check_positive(limit);
  }
};

//! PI controller state: the integral term (in output units).
template <class T>
struct PiState {
  T integral = T(0);
};

//! One PI step with conditional-integration anti-windup: the integrator only moves when doing
//! so does not push a saturated output further, and is always held within +-limit, so the
//! controller leaves saturation as soon as the error changes sign. `limit` overrides
//! config.limit when smaller (the q-axis gets what the d-axis leaves of the voltage circle).
template <class T>
T pi_step(const PiConfig<T>& config, PiState<T>& state, T error, T dt, T limit) {
  const T lim = limit < config.limit ? limit : config.limit;
  const T p = config.kp * error;
  const T unsat = p + state.integral;
  const bool saturated_high = unsat > lim && error > T(0);
  const bool saturated_low = unsat < -lim && error < T(0);
  if (!saturated_high && !saturated_low) state.integral += config.ki * error * dt;
  state.integral = clamp_symmetric(state.integral, lim);
  return clamp_symmetric(p + state.integral, lim);
}

//! The FOC configuration of one motor.
template <class T>
struct FocConfig {
  T pole_pairs = T(7);            //!< electrical revolutions per mechanical revolution
  T electrical_offset = T(0);     //!< electrical angle at encoder zero (rad), from calibration
  T direction = T(1);             //!< +1 or -1: encoder direction relative to the phase order
  T bus_voltage = T(12);          //!< DC bus (V)
  PiConfig<T> pi_q{T(2), T(600), T(6.9)};  //!< i_q loop (V/A, V/(A s), V)
  PiConfig<T> pi_d{T(2), T(600), T(6.9)};  //!< i_d loop (V/A, V/(A s), V)
  bool id_control = true;          //!< false: U_d = 0 (the thesis's comparison, R2)

  Status check() const {
    Status s = check_positive(pole_pairs);
    if (s != Status::kOk) return s;
    if (!is_finite(electrical_offset)) return Status::kNotFinite;
    if (direction != T(1) && direction != T(-1)) return Status::kOutOfRange;
    s = check_positive(bus_voltage);
    if (s != Status::kOk) return s;
    s = pi_q.check();
    return s != Status::kOk ? s : pi_d.check();
  }
  //! Electrical angle (rad) of a mechanical motor angle (rad).
  T electrical_angle(T mechanical) const {
    return wrap_two_pi(direction * pole_pairs * mechanical - electrical_offset);
  }
};

//! The FOC loop state of one motor (also its telemetry).
template <class T>
struct FocState {
  PiState<T> pi_q{};
  PiState<T> pi_d{};
  DirectQuadrature<T> current{};  //!< last measured (i_d, i_q) (A)
  DirectQuadrature<T> voltage{};  //!< last commanded (U_d, U_q) (V)
  T iq_ref = T(0);                //!< last i_q reference (A)
};

//! One current-loop step: measured phase currents (A) and mechanical motor angle (rad) in,
//! PWM duties out. The voltage vector is limited to the SVPWM circle: U_d first, U_q gets what
//! is left. Returns kNotFinite for NaN/inf measurements or reference (duties then 0.5, i.e. zero
//! voltage, never a NaN on a motor) and kNotPositive for dt <= 0.
template <class T>
Status foc_step(const FocConfig<T>& config, FocState<T>& state, const PhaseValues<T>& currents,
                T theta_mech, T iq_ref, T dt, PhaseValues<T>* duties) {
  *duties = {T(0.5), T(0.5), T(0.5)};
  if (!is_finite(currents.a) || !is_finite(currents.b) || !is_finite(currents.c) ||
      !is_finite(theta_mech) || !is_finite(iq_ref))
    return Status::kNotFinite;
  const Status s = check_positive(dt);
  if (s != Status::kOk) return s;
  const T theta_e = config.electrical_angle(theta_mech);
  state.current = park(clarke(currents), theta_e);
  state.iq_ref = iq_ref;
  const T v_limit = svpwm_linear_limit(config.bus_voltage);
  T ud = T(0);
  if (config.id_control) {
    ud = pi_step(config.pi_d, state.pi_d, -state.current.d, dt, v_limit);
  } else {
    state.pi_d.integral = T(0);
  }
  const T q_room = std::sqrt(std::fmax(v_limit * v_limit - ud * ud, T(0)));
  const T uq = pi_step(config.pi_q, state.pi_q, iq_ref - state.current.q, dt, q_room);
  state.voltage = {ud, uq};
  return svpwm(inverse_park(state.voltage, theta_e), config.bus_voltage, duties);
}

}  // namespace qdd
