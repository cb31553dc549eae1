#include "plant/finger_plant.hpp"

#include <cmath>

namespace qdd::sim {

const char* plant_fault_text(PlantFault f) {
  switch (f) {
    case PlantFault::kNone: return "no fault";
    case PlantFault::kNotFinite:
      return "the plant state became NaN/inf: likely a contact or stop stiffness too high for "
             "the integration sub-step (contact.stiffness; raise substeps) or an unstable gain "
             "(impedance stiffness/damping too high for the impedance rate)";
    case PlantFault::kRunawaySpeed:
      return "a motor ran away (speed beyond PlantOptions::max_speed, far above the motors' "
             "no-load speed): likely a contact or stop stiffness too high for the integration "
             "sub-step (contact.stiffness; raise substeps), or an external force or torque too "
             "large for the finger";
    case PlantFault::kRunawayCurrent:
      return "a winding current ran away (beyond PlantOptions::max_current): likely unstable "
             "current-loop gains (control.current_kp/ki) or a wrong electrical offset";
  }
  return "unknown plant fault";
}

LinkDynamics LinkDynamics::from_config(const HandConfig<double>& config) {
  LinkDynamics d;
  d.l1 = config.finger.l1;
  d.l2 = config.finger.l2;
  d.m1 = config.finger.link1_mass;
  d.m2 = config.finger.link2_mass;
  return d;
}

Mat2<double> LinkDynamics::mass_matrix(const Vec2<double>& theta) const {
  const double lc1 = link(0).com, lc2 = link(1).com;
  const double i1 = link(0).inertia, i2 = link(1).inertia;
  const double c2 = std::cos(theta[1]);
  Mat2<double> m;
  m(0, 0) = i1 + m1 * lc1 * lc1 + i2 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
  m(0, 1) = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
  m(1, 0) = m(0, 1);
  m(1, 1) = i2 + m2 * lc2 * lc2;
  return m;
}

Vec2<double> LinkDynamics::coriolis(const Vec2<double>& theta,
                                    const Vec2<double>& theta_dot) const {
  const double hh = m2 * l1 * link(1).com * std::sin(theta[1]);
  const double w1 = theta_dot[0], w2 = theta_dot[1];
  return Vec2<double>(-hh * (2.0 * w1 * w2 + w2 * w2), hh * w1 * w1);
}

Vec2<double> LinkDynamics::gravity(const Vec2<double>& theta, const Vec2<double>& g) const {
  const double lc1 = link(0).com, lc2 = link(1).com;
  const double s1 = std::sin(theta[0]), c1 = std::cos(theta[0]);
  const double s12 = std::sin(theta[0] + theta[1]), c12 = std::cos(theta[0] + theta[1]);
  // g(theta) = dV/dtheta with V = -sum m_i g . p_ci (centres of mass at mid-link).
  const Vec2<double> dp1_dt1(-lc1 * s1, lc1 * c1);
  const Vec2<double> dp2_dt2(-lc2 * s12, lc2 * c12);
  const Vec2<double> dp2_dt1 = Vec2<double>(-l1 * s1, l1 * c1) + dp2_dt2;
  return Vec2<double>(-(m1 * g.dot(dp1_dt1) + m2 * g.dot(dp2_dt1)), -m2 * g.dot(dp2_dt2));
}

void MotorPair::configure(const HandConfig<double>& config, std::uint64_t seed, double h,
                          bool sensor_noise, double coulomb_scale, const MotorTruth* truth) {
  MotorParams p = MotorParams::from_config(config);
  p.coulomb *= coulomb_scale;
  p.breakaway *= coulomb_scale;
  nominal_ = true;
  for (int m = 0; m < 2; ++m) {
    truth_[m] = truth ? truth[m] : MotorTruth{};
    nominal_ = nominal_ && truth_[m].nominal();
  }
  for (int m = 0; m < 2; ++m) {
    MotorParams pm = p;
    const MotorTruth& t = truth_[m];
    if (!t.nominal()) {
      pm.kt *= t.kt_scale;
      pm.flux = pm.kt / (1.5 * pm.pole_pairs);
      pm.resistance *= t.resistance_scale;
      pm.inductance *= t.inductance_scale;
      pm.coulomb *= t.coulomb_scale;
      pm.breakaway *= t.coulomb_scale;
      pm.viscous *= t.viscous_scale;
      pm.cogging *= t.cogging_scale;
      pm.cogging_phase = t.cogging_phase;
      pm.rotor_inertia *= t.inertia_scale;
      pm.open_phase = static_cast<int>(t.open_phase);
    }
    motor_[m].configure(pm, h);
    MotorParams sense = pm;
    if (!sensor_noise) {
      sense.sense_noise = 0.0;
      sense.sense_offset = 0.0;
    }
    sensor_[m].configure(sense, t.sense_gain_scale, t.sense_offset_a, t.sense_offset_b);
    sensor_[m].set_raw_offsets(t.sense_offset_a, t.sense_offset_b);
  }
  rng_.seed_with(seed);
  cpr_ = static_cast<std::uint32_t>(config.encoder.counts_per_rev);
  noise_ = sensor_noise;
}

std::uint32_t MotorPair::counts(int m, double q) const {
  if (nominal_) return encoder_counts(q, cpr_);
  const MotorTruth& t = truth_[m];
  if (t.encoder_stuck != 0.0) return cpr_ / 3;  // one constant count, whatever the rotor does
  // Directed angle = q + offset / p (hand_truth.hpp), so the sensor reads d x that.
  const double directed = q + t.electrical_offset / motor_[m].params().pole_pairs;
  return encoder_counts(t.encoder_direction * directed, cpr_);
}

FingerSensors<double> MotorPair::sense(const Vec2<double>& q) {
  FingerSensors<double> s;
  for (int m = 0; m < 2; ++m) {
    s.encoder_raw[m] = counts(m, q[m]);
    const PhaseValues<double> truth = motor_[m].phase_currents();
    if (noise_)
      s.currents[m] = sensor_[m].measure(truth, rng_);
    else
      s.currents[m] = nominal_ ? truth : sensor_[m].ideal(truth);
  }
  return s;
}

void MotorPair::encoder_raw(const Vec2<double>& q, std::uint32_t raw[2]) const {
  for (int m = 0; m < 2; ++m) raw[m] = counts(m, q[m]);
}

void MotorPair::apply(const FingerDuties<double>& duties) {
  for (int m = 0; m < 2; ++m) motor_[m].apply(duties.motor[m]);
}

void MotorPair::step(const Vec2<double>& q, const Vec2<double>& q_dot) {
  for (int m = 0; m < 2; ++m) motor_[m].step(q[m], q_dot[m]);
}

FingerPlant::FingerPlant(const HandConfig<double>& config, Side side, std::uint64_t seed,
                         const PlantOptions& options)
    : FingerPlant(config, side, seed, options, nullptr) {}

FingerPlant::FingerPlant(const HandConfig<double>& config, Side side, std::uint64_t seed,
                         const PlantOptions& options, const MotorTruth truth[2])
    : config_(config), options_(options), side_(side) {
  if (options_.substeps < 1) options_.substeps = 1;
  mech_ratio_ = options_.mechanical_ratio < 1 ? 1 : options_.mechanical_ratio;
  if (mech_ratio_ > options_.substeps) mech_ratio_ = options_.substeps;
  Transmission<double>::create(config.transmission.n1, config.transmission.n2, &transmission_);
  make_finger(config, &finger_);
  links_ = LinkDynamics::from_config(config);
  foc_dt_ = 1.0 / (config.control.impedance_rate * config.control.foc_ratio);
  h_ = foc_dt_ / options_.substeps;
  set_surface(options_.surface);  // normalises its normal
  const double share = options_.finger_attached ? 0.0 : options_.mechanism_friction_share;
  motors_.configure(config, seed, h_, options_.sensor_noise, 1.0 - share, truth);
  const double j0 = motors_.motor(0).params().rotor_inertia;
  const double j1 = motors_.motor(1).params().rotor_inertia;
  if (j0 == j1) {
    armature_ = transmission_.reflected_inertia(j0);
  } else {  // G^-T diag(J0, J1) G^-1
    const Mat2<double>& gi = transmission_.motor_from_joint();
    armature_ = gi.transpose() * Vec2<double>(j0, j1).asDiagonal() * gi;
  }
  set_joint_angles(Vec2<double>(config.hand.home_theta1, config.hand.home_theta2));
}

void FingerPlant::set_joint_angles(const Vec2<double>& theta) {
  theta_ = theta;
  theta_dot_.setZero();
  for (int m = 0; m < 2; ++m) motors_.motor(m).reset();
  const Vec2<double> q = transmission_.motor_angles(theta_);
  motors_.step(q, Vec2<double>::Zero());  // zero currents; refresh the rotor angle
  shaft_torque_.setZero();
  contact_force_.setZero();
  em_sum_.setZero();
  em_count_ = 0;
  mech_elapsed_ = 0.0;
  fault_ = PlantFault::kNone;
  // At rest a rotor sticks (unless it has no stiction to stick with).
  for (int m = 0; m < 2; ++m)
    rotor_[m] = StickSlip{q[m], motors_.motor(m).params().breakaway > 0.0};
  tip_in_contact_ = false;
}

void FingerPlant::set_motor_angles(const Vec2<double>& q) {
  set_joint_angles(transmission_.joint_angles(q));
}

FingerSensors<double> FingerPlant::sense() { return motors_.sense(q()); }
void FingerPlant::encoder_raw(std::uint32_t raw[2]) const { motors_.encoder_raw(q(), raw); }

void FingerPlant::apply(const FingerDuties<double>& duties) { motors_.apply(duties); }

Vec2<double> FingerPlant::q() const { return transmission_.motor_angles(theta_); }
Vec2<double> FingerPlant::q_dot() const { return transmission_.motor_velocities(theta_dot_); }
Vec2<double> FingerPlant::x() const { return finger_.forward(theta_); }
Vec2<double> FingerPlant::x_dot() const { return finger_.jacobian(theta_) * theta_dot_; }

void FingerPlant::set_external_force(const Vec2<double>& f) { f_ext_ = f; }
void FingerPlant::set_external_motor_torque(const Vec2<double>& tau) { tau_motor_ext_ = tau; }
void FingerPlant::set_surface(const Surface& surface) {
  options_.surface = surface;
  const double n = surface.normal.norm();
  if (n > 0.0) {
    options_.surface.normal = surface.normal / n;
  } else {
    options_.surface.enabled = false;  // no direction: no surface
  }
}

Vec2<double> FingerPlant::motor_torque() const {
  return Vec2<double>(motors_.motor(0).electromagnetic_torque(),
                      motors_.motor(1).electromagnetic_torque());
}

void FingerPlant::set_foc_period(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt) || dt == foc_dt_) return;
  foc_dt_ = dt;
  h_ = dt / options_.substeps;
  motors_.set_substep(h_);
}

void FingerPlant::advance(double dt) {
  if (fault_ != PlantFault::kNone) return;
  long n = std::lround(dt / h_);
  if (n < 1) n = 1;
  for (long k = 0; k < n && fault_ == PlantFault::kNone; ++k) substep_once();
}

double FingerPlant::StickSlip::force(double s, double v, double k, double b,
                                     double kinetic) const {
  if (sticks) return k * (s - anchor) + b * v;
  // Slipping: the anchor trails s (update), so the sign of s - anchor is the slip's direction;
  // the kinetic force is held over the step (explicit: an implicit spring would add drag).
  return s > anchor ? kinetic : -kinetic;
}

void FingerPlant::StickSlip::update(double s, double k, double stick_limit, double slip_limit) {
  const double z = s - anchor;
  if (sticks) {
    if (std::fabs(k * z) <= stick_limit) return;  // holds
    sticks = false;                               // breakaway
  } else if (std::fabs(k * z) < slip_limit) {
    sticks = true;  // it no longer drags the anchor: stopped or turned back
    return;
  }
  anchor = s - (z > 0.0 ? slip_limit : -slip_limit) / k;  // dragged along
}

Vec2<double> FingerPlant::contact(const Vec2<double>& x, const Vec2<double>& x_dot,
                                  Mat2<double>* d, Mat2<double>* kmat, double* f_normal) {
  d->setZero();
  kmat->setZero();
  *f_normal = 0.0;
  const Surface& s = options_.surface;
  const Vec2<double>& n = s.normal;
  const Vec2<double> t(-n[1], n[0]);
  const double depth = s.enabled ? -(x - s.point).dot(n) : 0.0;
  const double k = config_.contact.stiffness, b = config_.contact.damping;
  const double v_n = x_dot.dot(n);
  const double f_n = k * depth - b * v_n;
  if (depth <= 0.0 || f_n <= 0.0) {  // off the surface (it pulls never): the next touch sticks
    tip_in_contact_ = false;
    return Vec2<double>::Zero();
  }
  const double pos_t = (x - s.point).dot(t), v_t = x_dot.dot(t);
  if (!tip_in_contact_) {
    tip_in_contact_ = true;
    tip_.sticks = config_.contact.static_friction > 0.0;  // a touch sticks, if it can
    tip_.anchor = pos_t;
  }
  *f_normal = f_n;
  *d += b * n * n.transpose();
  // Stick-slip friction along the surface (see the header): a spring-damper while it sticks,
  // mu F_n against the slip while it slides.
  const double kt = config_.contact.tangential_stiffness;
  const double f_t = tip_.force(pos_t, v_t, kt, b, config_.contact.friction * f_n);
  if (tip_.sticks) {
    *d += b * t * t.transpose();
    *kmat += kt * t * t.transpose();
  }
  return f_n * n - f_t * t;
}

void FingerPlant::substep_once() {
  // Electrical sub-step at the motor angle extrapolated since the last mechanical step.
  const Vec2<double> q_dot = transmission_.motor_velocities(theta_dot_);
  const Vec2<double> q = transmission_.motor_angles(theta_) + mech_elapsed_ * q_dot;
  motors_.step(q, q_dot);
  // The sub-step's mean torque (its exact impulse), not its end value: a right-hand sample
  // of a current still rising toward a new duty biases the mechanics by the sub-step.
  em_sum_ += Vec2<double>(motors_.motor(0).mean_torque(), motors_.motor(1).mean_torque());
  ++em_count_;
  mech_elapsed_ += h_;
  time_ += h_;
  if (em_count_ >= mech_ratio_) mechanical_step();
  // Divergence detection: stop with a cause rather than integrate garbage.
  const double i0 = motors_.motor(0).current_magnitude(), i1 = motors_.motor(1).current_magnitude();
  if (!is_finite(theta_) || !is_finite(theta_dot_) || !std::isfinite(i0) || !std::isfinite(i1)) {
    fault_ = PlantFault::kNotFinite;
  } else if (i0 > options_.max_current || i1 > options_.max_current) {
    fault_ = PlantFault::kRunawayCurrent;
  } else {
    const Vec2<double> qd = transmission_.motor_velocities(theta_dot_);
    if (std::fabs(qd[0]) > options_.max_speed || std::fabs(qd[1]) > options_.max_speed)
      fault_ = PlantFault::kRunawaySpeed;
  }
}

// long: one semi-implicit step; M, C, g, stops and contact share its sines and implicit terms
void FingerPlant::mechanical_step() {
  const double hm = mech_elapsed_;  // the electrical sub-steps since the last one
  const Vec2<double> em = em_sum_ / static_cast<double>(em_count_);
  em_sum_.setZero();
  em_count_ = 0;
  mech_elapsed_ = 0.0;
  const Vec2<double> q = transmission_.motor_angles(theta_);
  const Vec2<double> q_dot = transmission_.motor_velocities(theta_dot_);
  Vec2<double> tau_m, slope, stiff;
  const double kb = options_.presliding_stiffness, bb = options_.presliding_damping;
  for (int m = 0; m < 2; ++m) {
    const MotorModel& mm = motors_.motor(m);
    const MotorParams& mp = mm.params();
    const double friction = rotor_[m].force(q[m], q_dot[m], kb, bb, mp.coulomb);
    tau_m[m] = em[m] - mm.cogging_torque(q[m]) - mp.viscous * q_dot[m] - friction;
    slope[m] = mp.viscous + (rotor_[m].sticks ? bb : 0.0);
    stiff[m] = rotor_[m].sticks ? kb : 0.0;
  }
  shaft_torque_ = tau_m;
  if (options_.hold == MotorHold::kLocked) {
    theta_dot_.setZero();
    contact_force_.setZero();
  } else {
    const Mat2<double>& g_inv = transmission_.motor_from_joint();
    Vec2<double> tau = g_inv.transpose() * (tau_m + tau_motor_ext_);
    Mat2<double> d = g_inv.transpose() * slope.asDiagonal() * g_inv;
    Mat2<double> kmat = g_inv.transpose() * stiff.asDiagonal() * g_inv;
    Mat2<double> mass = armature_;
    contact_force_.setZero();
    double f_normal = 0.0;  // the surface's normal force this step (N)
    if (options_.finger_attached) {
      // One set of sines and cosines serves M, C, g, the tip position and the Jacobian.
      const double s1 = std::sin(theta_[0]), c1 = std::cos(theta_[0]);
      const double s2 = std::sin(theta_[1]), c2 = std::cos(theta_[1]);
      const double s12 = s1 * c2 + c1 * s2, c12 = c1 * c2 - s1 * s2;
      const double l1 = links_.l1, l2 = links_.l2, m1 = links_.m1, m2 = links_.m2;
      const double lc1 = links_.link(0).com, lc2 = links_.link(1).com;
      const double i1 = links_.link(0).inertia, i2 = links_.link(1).inertia;
      mass(0, 0) += i1 + m1 * lc1 * lc1 + i2 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
      mass(0, 1) += i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
      mass(1, 0) = mass(0, 1);
      mass(1, 1) += i2 + m2 * lc2 * lc2;
      const double hh = m2 * l1 * lc2 * s2;
      const double w1 = theta_dot_[0], w2 = theta_dot_[1];
      tau[0] += hh * (2.0 * w1 * w2 + w2 * w2);  // -C theta_dot
      tau[1] -= hh * w1 * w1;
      if (options_.gravity) {
        const Vec2<double>& g = options_.gravity_vector;
        const Vec2<double> dp1(-lc1 * s1, lc1 * c1), dp22(-lc2 * s12, lc2 * c12);
        const Vec2<double> dp21 = Vec2<double>(-l1 * s1, l1 * c1) + dp22;
        tau[0] += m1 * g.dot(dp1) + m2 * g.dot(dp21);  // -g(theta)
        tau[1] += m2 * g.dot(dp22);
      }
      const double bj = config_.finger.joint_friction;
      tau -= bj * theta_dot_;
      d(0, 0) += bj;
      d(1, 1) += bj;
      // Hard stops: stiff one-sided spring-dampers that only push back into the range.
      const JointLimits<double>& lim = finger_.limits();
      for (int j = 0; j < 2; ++j) {
        double pen = 0.0;
        if (theta_[j] > lim.upper[j]) pen = theta_[j] - lim.upper[j];
        if (theta_[j] < lim.lower[j]) pen = theta_[j] - lim.lower[j];
        if (pen == 0.0) continue;
        double f = -options_.limit_stiffness * pen - options_.limit_damping * theta_dot_[j];
        if (f * pen > 0.0) continue;  // a stop never pulls
        tau[j] += f;
        d(j, j) += options_.limit_damping;
      }
      if (options_.surface.enabled || f_ext_[0] != 0.0 || f_ext_[1] != 0.0) {
        Mat2<double> jac;
        jac << -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12;
        const Vec2<double> xt(l1 * c1 + l2 * c12, l1 * s1 + l2 * s12);
        const Vec2<double> xd = jac * theta_dot_;
        Mat2<double> dc, kc;
        contact_force_ = contact(xt, xd, &dc, &kc, &f_normal);
        tau += jac.transpose() * (f_ext_ + contact_force_);
        d += jac.transpose() * dc * jac;
        kmat += jac.transpose() * kc * jac;
      } else {
        tip_in_contact_ = false;
      }
    }
    // Semi-implicit Euler with the velocity-dependent forces and the stick springs K
    // linearised implicitly (tau(theta+) = tau(theta) - h K w+):
    // (M + h D + h^2 K) w+ = M w + h (tau + D w),  theta+ = theta + h w+.
    const Mat2<double> lhs = mass + hm * d + hm * hm * kmat;
    const Vec2<double> rhs = mass * theta_dot_ + hm * (tau + d * theta_dot_);
    const double det = lhs(0, 0) * lhs(1, 1) - lhs(0, 1) * lhs(1, 0);
    theta_dot_ = Vec2<double>(lhs(1, 1) * rhs[0] - lhs(0, 1) * rhs[1],
                              lhs(0, 0) * rhs[1] - lhs(1, 0) * rhs[0]) / det;
    theta_ += hm * theta_dot_;
    // Stick or slip from here on, at the new rotor angles and tip position.
    const Vec2<double> q1 = transmission_.motor_angles(theta_);
    for (int m = 0; m < 2; ++m) {
      const MotorParams& mp = motors_.motor(m).params();
      rotor_[m].update(q1[m], kb, mp.breakaway, mp.coulomb);
    }
    if (tip_in_contact_) {
      const Surface& s = options_.surface;
      const Vec2<double> t(-s.normal[1], s.normal[0]);
      const double mu_s = config_.contact.static_friction, mu_k = config_.contact.friction;
      tip_.update((finger_.forward(theta_) - s.point).dot(t), config_.contact.tangential_stiffness,
                  mu_s * f_normal, mu_k * f_normal);
    }
  }
}

}  // namespace qdd::sim
