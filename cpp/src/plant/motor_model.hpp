#pragma once
//! One BLDC motor with its driver and current sensing, as the simulated plant sees it, with
//! its winding temperature (copper resistance rises with it; the controller only estimates it).
//!
//! Electrical model (stator alpha-beta frame, amplitude-invariant, star winding, no zero
//! sequence):  L di/dt = v - R i - e,  e = w_e lambda (-sin th_e, cos th_e),
//! torque = 3/2 p lambda i_q = kt i_q, so lambda = kt / (3/2 p) (power balance: 3/2 e.i = kt i_q w).
//! Integrated exactly over a sub-step for a constant v (the PWM duties are held, zero-order,
//! over the FOC period) and a back-EMF that rotates at the sub-step's constant speed:
//! with i = i_alpha + j i_beta and e(t) = j w_e lambda exp(j (th_0 + w_e t)),
//!   i(h) = a i(0) + (1 - a)/R v - j w_e lambda (exp(j th_1) - a exp(j th_0)) / (R + j w_e L),
//! a = exp(-R h / L), th_1 = th_0 + w_e h. So it is stable for any sub-step and exact for a
//! rotor turning at constant speed (the only approximation is that the speed is held over the
//! sub-step), and the currents are read in the rotor frame at the sub-step's end angle th_1.
//! Holding e at th_0 instead (an earlier version) lost 12 % of i_d and made a shorted winding
//! at 100 rad/s take 0.86 % more mechanical power than its copper dissipates.

#include <cmath>
#include <cstdint>

#include "qdd/core.hpp"

namespace qdd::sim {

//! A small deterministic generator (splitmix64 seeding xoshiro256+), identical on every
//! platform, with polar-method normals: the plant's noise depends only on the seed.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { seed_with(seed); }
  //! Restarts the sequence from a seed.
  void seed_with(std::uint64_t seed) {
    std::uint64_t z = seed;
    for (auto& s : s_) s = splitmix(z);
    has_spare_ = false;
  }
  //! Uniform in (0, 1).
  double uniform() {
    const std::uint64_t r = next();
    return (static_cast<double>(r >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
  //! Standard normal (Marsaglia's polar method: no trigonometry, two per accepted pair).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  static std::uint64_t splitmix(std::uint64_t& z) {
    z += 0x9E3779B97F4A7C15ull;
    std::uint64_t x = z;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  }
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() {
    const std::uint64_t result = s_[0] + s_[3];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  std::uint64_t s_[4] = {0, 0, 0, 0};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

//! Parameters of one motor and its driver channel, taken from the hand description.
struct MotorParams {
  //! Torque constant (N m/A), 60/(2 pi KV): with the d-q model above this motor's no-load speed
  //! at 12 V is 391.8 rad/s, sqrt(3)/2 of KV x 12 V (docs/hand.md section 5, the KV rating).
  double kt = 0.0265;
  double pole_pairs = 7;       //!< electrical/mechanical angle ratio
  double flux = 0.0;           //!< permanent-magnet flux linkage lambda (Wb) = kt/(1.5 p)
  double resistance = 0.2;     //!< phase resistance (ohm)
  double inductance = 80e-6;   //!< phase inductance (H), L_d = L_q
  double rotor_inertia = 3e-5;  //!< (kg m^2)
  double viscous = 1e-5;       //!< bearing drag (N m s/rad)
  double coulomb = 2e-3;       //!< Coulomb friction while slipping (N m)
  double breakaway = 2.4e-3;   //!< static friction: the most a rotor at rest holds (N m)
  double cogging = 4e-3;       //!< cogging ripple amplitude (N m)
  double cogging_periods = 84;  //!< ripple periods per mechanical revolution
  double cogging_phase = 0;    //!< ripple phase (rad of the ripple; hidden truth)
  //! 0: all phases connected; 1-3: phase a, b or c open, so the current vector is confined to
  //! the line where that phase's current is zero (hidden truth, docs/calibration.md).
  int open_phase = 0;
  double bus_voltage = 12;     //!< DC bus (V)
  double sense_gain = 0.04;    //!< shunt x amplifier (V/A)
  double sense_offset = 0.02;  //!< residual offset after calibration (A)
  double sense_noise = 0.05;   //!< noise standard deviation (A)
  double adc_bits = 12;        //!< ADC resolution (bits)
  double adc_range = 3.3;      //!< ADC full scale (V)
  double thermal_resistance = 6;    //!< winding to ambient (K/W)
  double thermal_capacitance = 40;  //!< winding + stator (J/K)
  double ambient = 25;              //!< ambient and start temperature (deg C)
  //! Copper's resistance rise per kelvin above ambient (1/K); physical constant 0.00393.
  double resistance_tempco = 0.00393;

  //! From a hand description (docs/hand.md section 5 and the documented assumptions in hand_config.hpp).
  static MotorParams from_config(const HandConfig<double>& c) {
    MotorParams p;
    p.kt = torque_constant(c);
    p.pole_pairs = c.motor.pole_pairs;
    p.flux = p.kt / (1.5 * p.pole_pairs);
    p.resistance = c.motor.phase_resistance;
    p.inductance = c.motor.phase_inductance;
    p.rotor_inertia = c.motor.rotor_inertia;
    p.viscous = c.motor.viscous_friction;
    p.coulomb = c.motor.coulomb_friction;
    p.breakaway = c.motor.static_friction;
    p.cogging = c.motor.cogging_amplitude;
    p.cogging_periods = c.motor.cogging_periods;
    p.bus_voltage = c.driver.bus_voltage;
    p.sense_gain = c.driver.current_sense_gain;
    p.sense_offset = c.driver.current_offset;
    p.sense_noise = c.driver.current_noise;
    p.adc_bits = c.driver.adc_bits;
    p.adc_range = c.driver.adc_range;
    p.thermal_resistance = c.motor.thermal_resistance;
    p.thermal_capacitance = c.motor.thermal_capacitance;
    p.ambient = c.motor.ambient_temperature;
    return p;
  }
};

//! Electrical state and torque of one motor; the mechanical angle comes from outside.
class MotorModel {
 public:
  MotorModel() = default;
  //! Sets parameters and the sub-step h (s) the exponential integrator is prepared for.
  void configure(const MotorParams& p, double h) {
    p_ = p;
    h_ = h;
    temperature_ = p.ambient;
    set_resistance(p.resistance);
    const double ratio = p.cogging_periods / p.pole_pairs;
    cog_multiple_ = (ratio == std::floor(ratio) && ratio >= 1.0 && ratio <= 64.0)
                        ? static_cast<int>(ratio) : 0;
    cog_phase_c_ = std::cos(p.cogging_phase);
    cog_phase_s_ = std::sin(p.cogging_phase);
    if (p.open_phase >= 1 && p.open_phase <= 3) {
      // The allowed current direction: normal to the open phase's axis (a at 0, b at 120, c
      // at 240 degrees in the amplitude-invariant alpha-beta plane).
      const double axis = (p.open_phase - 1) * 2.0 * kPi<double> / 3.0;
      open_u_[0] = -std::sin(axis);
      open_u_[1] = std::cos(axis);
    }
    reset();
  }
  //! Zero currents and voltages.
  void reset() {
    i_alpha_ = i_beta_ = 0.0;
    mean_iq_ = mean_id_ = 0.0;
    v_ = PhaseValues<double>{};
    temperature_ = p_.ambient;
    set_resistance(p_.resistance);
  }
  //! Holds PWM duties (averaged over the PWM period) until the next call.
  void apply(const PhaseValues<double>& duties) {
    const auto clamp01 = [](double d) { return d < 0.0 ? 0.0 : (d > 1.0 ? 1.0 : d); };
    const PhaseValues<double> d{clamp01(duties.a), clamp01(duties.b), clamp01(duties.c)};
    v_ = phase_voltages(d, p_.bus_voltage);  // duties saturate at the rails: voltage limit
  }
  //! Advances the currents by one sub-step of h from mechanical angle q (rad) at the sub-step's
  //! start, turning at constant speed w (rad/s): the closed form in the header comment.
  void step(double q, double w) {
    const double th = p_.pole_pairs * q;
    const double s0 = std::sin(th), c0 = std::cos(th);
    const double we = p_.pole_pairs * w;
    if (we != rot_we_ || r_ != rot_r_) prepare_rotation(we);
    const double s1 = s0 * rot_c_ + c0 * rot_s_, c1 = c0 * rot_c_ - s0 * rot_s_;  // th + we h
    const AlphaBeta<double> v = clarke(v_);
    // j w_e lambda (exp(j th_1) - a exp(j th_0)) / (R + j w_e L), as (re, im).
    const double nr = c1 - decay_ * c0, ni = s1 - decay_ * s0;
    const double jr = -we * p_.flux * ni, ji = we * p_.flux * nr;  // times j w_e lambda
    const double emf_alpha = (jr * r_ + ji * rot_x_) * rot_inv_;       // over (R + j X)
    const double emf_beta = (ji * r_ - jr * rot_x_) * rot_inv_;
    const double ia0 = i_alpha_, ib0 = i_beta_;
    i_alpha_ = decay_ * i_alpha_ + gain_ * v.alpha - emf_alpha;
    i_beta_ = decay_ * i_beta_ + gain_ * v.beta - emf_beta;
    if (p_.open_phase != 0) {  // an open phase: only the current along open_u_ can flow
      const double along = i_alpha_ * open_u_[0] + i_beta_ * open_u_[1];
      i_alpha_ = along * open_u_[0];
      i_beta_ = along * open_u_[1];
    }
    // The sub-step's mean rotor-frame current, exactly: in the rotor frame
    // L di_r/dt = v exp(-j th) - (R + j w_e L) i_r - j w_e lambda, so
    // int_0^h i_r dt = [L (i_r(0) - i_r(h)) + int_0^h (v exp(-j th) - j w_e lambda) dt] / (R + j X),
    // int_0^h v exp(-j th) dt = v exp(-j th_0) (exp(-j w_e h) - 1) / (-j w_e) (v h at rest).
    const double L = p_.inductance;
    const double r0 = ia0 * c0 + ib0 * s0, i0 = ib0 * c0 - ia0 * s0;  // i_r(0) = (d, q)
    const double r1 = i_alpha_ * c1 + i_beta_ * s1, i1 = i_beta_ * c1 - i_alpha_ * s1;
    const double vr = v.alpha * c0 + v.beta * s0, vi = v.beta * c0 - v.alpha * s0;  // v exp(-j th_0)
    double gr = h_, gi = 0.0;  // (1 - exp(-j phi)) / (j w_e), phi = w_e h
    if (we != 0.0) {
      gr = rot_s_ / we;
      gi = (rot_c_ - 1.0) / we;
    }
    const double nr2 = L * (r0 - r1) + vr * gr - vi * gi;
    const double ni2 = L * (i0 - i1) + vr * gi + vi * gr - we * p_.flux * h_;
    mean_id_ = (nr2 * r_ + ni2 * rot_x_) * rot_inv_ / h_;  // over (R + j X), per h
    mean_iq_ = (ni2 * r_ - nr2 * rot_x_) * rot_inv_ / h_;
    if (p_.open_phase != 0) {  // the open phase's fault model: the step's end current
      mean_id_ = i_alpha_ * c1 + i_beta_ * s1;
      mean_iq_ = i_beta_ * c1 - i_alpha_ * s1;
    }
    start_sin_ = s0;
    start_cos_ = c0;
    sin_ = s1;
    cos_ = c1;
    q_ = q;
    // Winding temperature: C dT/dt = 3/2 R(T) |i|^2 - (T - T_amb)/R_th (time constant ~4 min,
    // explicit Euler is exact enough); R(T) follows copper. The integrator's coefficients are
    // refreshed only when R has moved by 0.1 %, so the exponential is rarely recomputed.
    const double i2 = i_alpha_ * i_alpha_ + i_beta_ * i_beta_;
    temperature_ += h_ * (1.5 * r_ * i2 - (temperature_ - p_.ambient) / p_.thermal_resistance) /
                    p_.thermal_capacitance;
    const double r = p_.resistance * (1.0 + p_.resistance_tempco * (temperature_ - p_.ambient));
    if (std::fabs(r - r_) > 1e-3 * p_.resistance) set_resistance(r);
  }
  //! A new sub-step h (s) for the integrator; the state carries on.
  void set_substep(double h) {
    h_ = h;
    set_resistance(r_);
  }
  //! True winding temperature (deg C).
  double temperature() const { return temperature_; }
  //! Phase resistance now (ohm), at the winding temperature.
  double resistance() const { return r_; }
  //! Electromagnetic torque (N m) at the end of the last step: kt i_q.
  double electromagnetic_torque() const { return p_.kt * i_q(); }
  //! Mean electromagnetic torque (N m) over the last step, kt times the mean i_q: the torque
  //! whose impulse the mechanics receives (exact for the step's constant speed and voltage).
  double mean_torque() const { return p_.kt * mean_iq_; }
  //! Mean i_q and i_d (A) over the last step, in the rotor frame.
  double mean_i_q() const { return mean_iq_; }
  double mean_i_d() const { return mean_id_; }  //!< see mean_i_q
  //! i_q (A) in the true rotor frame at the end of the last step.
  double i_q() const { return i_beta_ * cos_ - i_alpha_ * sin_; }
  //! i_d (A) in the true rotor frame.
  double i_d() const { return i_alpha_ * cos_ + i_beta_ * sin_; }
  //! Cogging plus friction torque (N m) opposing the rotor at angle q, speed w; w_s is the
  //! Coulomb regularisation speed (rad/s). *slope receives d(loss)/dw for implicit damping.
  double loss_torque(double q, double w, double w_s, double* slope) const {
    double d = 0.0;
    const double sgn = smooth_sign(w / w_s, &d);
    if (slope) *slope = p_.viscous + p_.coulomb * d / w_s;
    return p_.cogging * cogging_sine(q) + p_.viscous * w + p_.coulomb * sgn;
  }
  //! Viscous plus regularised Coulomb friction (N m) at speed w (rad/s); w_s as above.
  double friction_torque(double w, double w_s) const {
    double d = 0.0;
    return p_.viscous * w + p_.coulomb * smooth_sign(w / w_s, &d);
  }
  //! Cogging torque (N m) at mechanical angle q (rad).
  double cogging_torque(double q) const { return p_.cogging * cogging_sine(q); }
  //! sin(cogging_periods q). When the ripple count is a multiple of the pole pairs (84 = 12 x 7
  //! here) and q is the start angle of the last step, it is the imaginary part of
  //! (cos + j sin)^m of the electrical angle already computed there: a few multiplications
  //! instead of a sine.
  double cogging_sine(double q) const {
    if (cog_multiple_ > 0 && q == q_) {
      double re = 1.0, im = 0.0, br = start_cos_, bi = start_sin_;
      for (int m = cog_multiple_; m > 0; m >>= 1) {  // binary powering
        if (m & 1) {
          const double t = re * br - im * bi;
          im = re * bi + im * br;
          re = t;
        }
        const double t = br * br - bi * bi;
        bi = 2.0 * br * bi;
        br = t;
      }
      return p_.cogging_phase == 0.0 ? im : im * cog_phase_c_ + re * cog_phase_s_;
    }
    return std::sin(p_.cogging_periods * q + p_.cogging_phase);
  }
  //! The regularised sign u / sqrt(1 + u^2) (as smooth as tanh, a third of its cost);
  //! *derivative receives its slope (1 + u^2)^(-3/2).
  static double smooth_sign(double u, double* derivative) {
    const double r = 1.0 / std::sqrt(1.0 + u * u);
    *derivative = r * r * r;
    return u * r;
  }
  //! True phase currents (A).
  PhaseValues<double> phase_currents() const {
    return inverse_clarke(AlphaBeta<double>{i_alpha_, i_beta_});
  }
  //! Sets the stator currents directly (tests).
  void set_currents(double i_alpha, double i_beta) {
    i_alpha_ = i_alpha;
    i_beta_ = i_beta;
  }
  //! Phase voltages (V) now applied.
  const PhaseValues<double>& phase_voltage() const { return v_; }
  const MotorParams& params() const { return p_; }  //!< parameters in use
  //! |i| (A) of the stator current vector.
  double current_magnitude() const { return std::sqrt(i_alpha_ * i_alpha_ + i_beta_ * i_beta_); }

 private:
  void set_resistance(double r) {
    r_ = r;
    decay_ = std::exp(-r * h_ / p_.inductance);
    gain_ = (1.0 - decay_) / r;
    rot_r_ = -1.0;  // the rotation terms depend on R and h too
  }
  // The speed-dependent part of the closed form, kept while the speed and R stay the same
  // (the mechanics holds the speed over its step, so consecutive sub-steps share it).
  void prepare_rotation(double we) {
    rot_we_ = we;
    rot_r_ = r_;
    rot_s_ = std::sin(we * h_);
    rot_c_ = std::cos(we * h_);
    rot_x_ = we * p_.inductance;
    rot_inv_ = 1.0 / (r_ * r_ + rot_x_ * rot_x_);
  }

  MotorParams p_{};
  double h_ = 4e-5;
  double r_ = 0.2;
  double temperature_ = 25.0;
  double decay_ = 0.0;
  double gain_ = 0.0;
  double i_alpha_ = 0.0, i_beta_ = 0.0;
  double mean_iq_ = 0.0, mean_id_ = 0.0;  // rotor-frame means over the last step (A)
  double sin_ = 0.0, cos_ = 1.0;              // electrical angle at the last step's end
  double start_sin_ = 0.0, start_cos_ = 1.0;  // and at its start (the cogging fast path)
  double q_ = 0.0;        // mechanical angle at the start of the last step (rad)
  double rot_we_ = 0.0, rot_r_ = -1.0;         // speed and R prepare_rotation was run for
  double rot_s_ = 0.0, rot_c_ = 1.0, rot_x_ = 0.0, rot_inv_ = 0.0;
  int cog_multiple_ = 0;  // cogging_periods / pole_pairs when whole, else 0
  double cog_phase_c_ = 1.0, cog_phase_s_ = 0.0;  // cos, sin of the ripple's phase
  double open_u_[2] = {1.0, 0.0};  // allowed current direction with an open phase
  PhaseValues<double> v_{};
};

//! The DRV8302's two shunt amplifiers into a 12-bit ADC: phases a and b are measured with
//! offset, Gaussian noise and quantisation; c = -(a + b) as the firmware reconstructs it.
class CurrentSensor {
 public:
  //! Sets parameters; per-phase offsets are +offset on a and -offset on b (a residual error
  //! after calibration whose sign differs between amplifiers).
  //! gain_scale: measured over true current; raw_a/raw_b: offsets (A) before calibration,
  //! added to the residual ones (hidden truth).
  void configure(const MotorParams& p, double gain_scale = 1.0, double raw_a = 0.0,
                 double raw_b = 0.0) {
    gain_ = p.sense_gain;
    range_ = p.adc_range;
    levels_ = std::ldexp(1.0, static_cast<int>(p.adc_bits)) - 1.0;
    offset_a_ = p.sense_offset + raw_a;
    offset_b_ = -p.sense_offset + raw_b;
    noise_ = p.sense_noise;
    scale_ = gain_scale;
  }
  //! One reading of the true currents.
  PhaseValues<double> measure(const PhaseValues<double>& truth, Rng& rng) const {
    const double ta = scale_ == 1.0 ? truth.a : scale_ * truth.a;
    const double tb = scale_ == 1.0 ? truth.b : scale_ * truth.b;
    const double a = quantise(ta + offset_a_ + noise_ * rng.normal());
    const double b = quantise(tb + offset_b_ + noise_ * rng.normal());
    return {a, b, -(a + b)};
  }
  //! One reading without noise or quantisation (sensor_noise off), with the gain error and
  //! the raw offsets of a hidden truth.
  PhaseValues<double> ideal(const PhaseValues<double>& truth) const {
    const double a = scale_ * truth.a + raw_a_, b = scale_ * truth.b + raw_b_;
    return {a, b, -(a + b)};
  }
  //! Raw offsets for the ideal reading (A).
  void set_raw_offsets(double a, double b) {
    raw_a_ = a;
    raw_b_ = b;
  }
  //! One ADC conversion of a current (A) around mid-scale, back to amperes.
  double quantise(double i) const {
    const double v = gain_ * i + 0.5 * range_;
    double code = std::nearbyint(v / range_ * levels_);
    code = code < 0.0 ? 0.0 : (code > levels_ ? levels_ : code);
    return (code / levels_ * range_ - 0.5 * range_) / gain_;
  }

 private:
  double gain_ = 0.04, range_ = 3.3, levels_ = 4095.0;
  double offset_a_ = 0.0, offset_b_ = 0.0, noise_ = 0.0, scale_ = 1.0;
  double raw_a_ = 0.0, raw_b_ = 0.0;
};

//! The AS5048-class encoder: single-turn raw counts of the true angle, mounted with its zero at
//! the electrical zero (the controller's default electrical offset 0, direction +1). A hidden
//! truth (hand_truth.hpp) mounts it elsewhere: encoder_counts(d (q + offset / p)).
inline std::uint32_t encoder_counts(double q, std::uint32_t cpr) {
  const double turns = q / (2.0 * kPi<double>);
  const double frac = turns - std::floor(turns);
  std::uint32_t raw = static_cast<std::uint32_t>(frac * static_cast<double>(cpr));
  return raw >= cpr ? raw - cpr : raw;
}

}  // namespace qdd::sim
