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

Mat2<double> LinkDynamics::mass_matrix(const Vec2<double>& theta) const {
  const double lc1 = 0.5 * l1, lc2 = 0.5 * l2;
  const double i1 = m1 * l1 * l1 / 12.0, i2 = m2 * l2 * l2 / 12.0;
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
  const double hh = m2 * l1 * 0.5 * l2 * std::sin(theta[1]);
  const double w1 = theta_dot[0], w2 = theta_dot[1];
  return Vec2<double>(-hh * (2.0 * w1 * w2 + w2 * w2), hh * w1 * w1);
}

Vec2<double> LinkDynamics::gravity(const Vec2<double>& theta, const Vec2<double>& g) const {
  const double lc1 = 0.5 * l1, lc2 = 0.5 * l2;
  const double s1 = std::sin(theta[0]), c1 = std::cos(theta[0]);
  const double s12 = std::sin(theta[0] + theta[1]), c12 = std::cos(theta[0] + theta[1]);
  // g(theta) = dV/dtheta with V = -sum m_i g . p_ci (centres of mass at mid-link).
  const Vec2<double> dp1_dt1(-lc1 * s1, lc1 * c1);
  const Vec2<double> dp2_dt2(-lc2 * s12, lc2 * c12);
  const Vec2<double> dp2_dt1 = Vec2<double>(-l1 * s1, l1 * c1) + dp2_dt2;
  return Vec2<double>(-(m1 * g.dot(dp1_dt1) + m2 * g.dot(dp2_dt1)), -m2 * g.dot(dp2_dt2));
}

void MotorPair::configure(const HandConfig<double>& config, std::uint64_t seed, double h,
                          bool sensor_noise, double coulomb_scale) {
  MotorParams p = MotorParams::from_config(config);
  p.coulomb *= coulomb_scale;
  for (auto& m : motor_) m.configure(p, h);
  MotorParams sense = p;
  if (!sensor_noise) {
    sense.sense_noise = 0.0;
    sense.sense_offset = 0.0;
  }
  sensor_.configure(sense);
  rng_.seed_with(seed);
  cpr_ = static_cast<std::uint32_t>(config.encoder.counts_per_rev);
  noise_ = sensor_noise;
}

FingerSensors<double> MotorPair::sense(const Vec2<double>& q) {
  FingerSensors<double> s;
  for (int m = 0; m < 2; ++m) {
    s.encoder_raw[m] = encoder_counts(q[m], cpr_);
    const PhaseValues<double> truth = motor_[m].phase_currents();
    s.currents[m] = noise_ ? sensor_.measure(truth, rng_) : truth;
  }
  return s;
}

void MotorPair::encoder_raw(const Vec2<double>& q, std::uint32_t raw[2]) const {
  for (int m = 0; m < 2; ++m) raw[m] = encoder_counts(q[m], cpr_);
}

void MotorPair::apply(const FingerDuties<double>& duties) {
  for (int m = 0; m < 2; ++m) motor_[m].apply(duties.motor[m]);
}

void MotorPair::step(const Vec2<double>& q, const Vec2<double>& q_dot) {
  for (int m = 0; m < 2; ++m) motor_[m].step(q[m], q_dot[m]);
}

FingerPlant::FingerPlant(const HandConfig<double>& config, Side side, std::uint64_t seed,
                         const PlantOptions& options)
    : config_(config), options_(options), side_(side) {
  if (options_.substeps < 1) options_.substeps = 1;
  mech_ratio_ = options_.mechanical_ratio < 1 ? 1 : options_.mechanical_ratio;
  if (mech_ratio_ > options_.substeps) mech_ratio_ = options_.substeps;
  Transmission<double>::create(config.transmission.n1, config.transmission.n2, &transmission_);
  make_finger(config, &finger_);
  links_.l1 = config.finger.l1;
  links_.l2 = config.finger.l2;
  links_.m1 = config.finger.link1_mass;
  links_.m2 = config.finger.link2_mass;
  foc_dt_ = 1.0 / (config.control.impedance_rate * config.control.foc_ratio);
  h_ = foc_dt_ / options_.substeps;
  armature_ = transmission_.reflected_inertia(config.motor.rotor_inertia);
  set_surface(options_.surface);  // normalises its normal
  const double share = options_.finger_attached ? 0.0 : options_.mechanism_friction_share;
  motors_.configure(config, seed, h_, options_.sensor_noise, 1.0 - share);
  set_joint_angles(Vec2<double>(0.5 * kPi<double>, 0.25 * kPi<double>));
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

void FingerPlant::advance(double dt) {
  if (fault_ != PlantFault::kNone) return;
  long n = std::lround(dt / h_);
  if (n < 1) n = 1;
  for (long k = 0; k < n && fault_ == PlantFault::kNone; ++k) substep_once();
}

Vec2<double> FingerPlant::contact(const Vec2<double>& x, const Vec2<double>& x_dot,
                                  Mat2<double>* d) const {
  d->setZero();
  const Surface& s = options_.surface;
  if (!s.enabled) return Vec2<double>::Zero();
  const Vec2<double>& n = s.normal;
  const double depth = -(x - s.point).dot(n);
  if (depth <= 0.0) return Vec2<double>::Zero();
  const double k = config_.contact.stiffness, b = config_.contact.damping;
  const double v_n = x_dot.dot(n);
  double f_n = k * depth - b * v_n;
  if (f_n <= 0.0) return Vec2<double>::Zero();  // the surface pulls never
  *d += b * n * n.transpose();
  // Coulomb friction along the surface, regularised: F_t = -mu F_n sgn_s(v_t / v_s).
  const Vec2<double> t(-n[1], n[0]);
  const double v_t = x_dot.dot(t);
  double slope = 0.0;
  const double th = MotorModel::smooth_sign(v_t / options_.tangential_speed, &slope);
  const double mu = config_.contact.friction;
  *d += (mu * f_n * slope / options_.tangential_speed) * t * t.transpose();
  return f_n * n - mu * f_n * th * t;
}

void FingerPlant::substep_once() {
  // Electrical sub-step at the motor angle extrapolated since the last mechanical step.
  const Vec2<double> q_dot = transmission_.motor_velocities(theta_dot_);
  const Vec2<double> q = transmission_.motor_angles(theta_) + mech_elapsed_ * q_dot;
  motors_.step(q, q_dot);
  em_sum_ += motor_torque();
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

void FingerPlant::mechanical_step() {
  const double hm = mech_elapsed_;  // the electrical sub-steps since the last one
  const Vec2<double> em = em_sum_ / static_cast<double>(em_count_);
  em_sum_.setZero();
  em_count_ = 0;
  mech_elapsed_ = 0.0;
  const Vec2<double> q = transmission_.motor_angles(theta_);
  const Vec2<double> q_dot = transmission_.motor_velocities(theta_dot_);
  Vec2<double> tau_m, slope;
  for (int m = 0; m < 2; ++m) {
    double sl = 0.0;
    const double loss = motors_.motor(m).loss_torque(q[m], q_dot[m], options_.coulomb_speed, &sl);
    tau_m[m] = em[m] - loss;
    slope[m] = sl;
  }
  shaft_torque_ = tau_m;
  if (options_.hold == MotorHold::kLocked) {
    theta_dot_.setZero();
    contact_force_.setZero();
  } else {
    const Mat2<double>& g_inv = transmission_.motor_from_joint();
    Vec2<double> tau = g_inv.transpose() * (tau_m + tau_motor_ext_);
    Mat2<double> d = g_inv.transpose() * slope.asDiagonal() * g_inv;
    Mat2<double> mass = armature_;
    contact_force_.setZero();
    if (options_.finger_attached) {
      // One set of sines and cosines serves M, C, g, the tip position and the Jacobian.
      const double s1 = std::sin(theta_[0]), c1 = std::cos(theta_[0]);
      const double s2 = std::sin(theta_[1]), c2 = std::cos(theta_[1]);
      const double s12 = s1 * c2 + c1 * s2, c12 = c1 * c2 - s1 * s2;
      const double l1 = links_.l1, l2 = links_.l2, m1 = links_.m1, m2 = links_.m2;
      const double lc1 = 0.5 * l1, lc2 = 0.5 * l2;
      const double i1 = m1 * l1 * l1 / 12.0, i2 = m2 * l2 * l2 / 12.0;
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
        Mat2<double> dc;
        contact_force_ = contact(xt, xd, &dc);
        tau += jac.transpose() * (f_ext_ + contact_force_);
        d += jac.transpose() * dc * jac;
      }
    }
    // Semi-implicit Euler with the velocity-dependent forces linearised implicitly:
    // (M + h D) w+ = M w + h (tau + D w),  theta+ = theta + h w+.
    const Mat2<double> lhs = mass + hm * d;
    const Vec2<double> rhs = mass * theta_dot_ + hm * (tau + d * theta_dot_);
    const double det = lhs(0, 0) * lhs(1, 1) - lhs(0, 1) * lhs(1, 0);
    theta_dot_ = Vec2<double>(lhs(1, 1) * rhs[0] - lhs(0, 1) * rhs[1],
                              lhs(0, 0) * rhs[1] - lhs(1, 0) * rhs[0]) / det;
    theta_ += hm * theta_dot_;
  }
}

FingerDrive::FingerDrive(const HandConfig<double>& config, Side side, std::uint64_t seed)
    : config_(config), side_(side) {
  controller_.configure(config, nullptr);  // precondition: config passed validate()
  h_ = controller_.foc_period() / substeps_;
  motors_.configure(config, seed, h_, true);
}

void FingerDrive::set_joint_angles(const Vec2<double>& theta) {
  const Vec2<double> q = controller_.transmission().motor_angles(theta);
  for (int m = 0; m < 2; ++m) motors_.motor(m).reset();
  motors_.step(q, Vec2<double>::Zero());
  std::uint32_t raw[2];
  motors_.encoder_raw(q, raw);
  controller_.set_encoder_reference(raw, q);
  referenced_ = true;
}

Vec2<double> FingerDrive::advance(const Vec2<double>& theta, const Vec2<double>& theta_dot,
                                  double dt) {
  const Transmission<double>& tr = controller_.transmission();
  const Vec2<double> q0 = tr.motor_angles(theta);
  const Vec2<double> q_dot = tr.motor_velocities(theta_dot);
  if (!referenced_) {
    std::uint32_t raw[2];
    motors_.encoder_raw(q0, raw);
    controller_.set_encoder_reference(raw, q0);
    referenced_ = true;
  }
  const double foc_dt = controller_.foc_period();
  long ticks = std::lround(dt / foc_dt);
  if (ticks < 1) ticks = 1;
  Vec2<double> sum(0.0, 0.0);
  double t_local = 0.0;
  FingerDuties<double> duties;
  for (long k = 0; k < ticks; ++k) {
    const FingerSensors<double> s = motors_.sense(q0 + t_local * q_dot);
    controller_.tick(s, &duties);
    motors_.apply(duties);
    for (int i = 0; i < substeps_; ++i) {
      const Vec2<double> q = q0 + t_local * q_dot;
      motors_.step(q, q_dot);
      for (int m = 0; m < 2; ++m)
        sum[m] += motors_.motor(m).electromagnetic_torque() - motors_.motor(m).cogging_torque(q[m]);
      t_local += h_;
    }
  }
  time_ += t_local;
  Vec2<double> mean = sum / static_cast<double>(ticks * substeps_);
  // Friction, applied by a world that integrates explicitly over t_local: capped at the torque
  // that stops the rotor within the step (J_r |w| / dt), so that the stiff regularised Coulomb
  // law can slow a rotor to rest but never flip its velocity back and forth (chatter).
  const double j_r = config_.motor.rotor_inertia;
  for (int m = 0; m < 2; ++m) {
    double f = motors_.motor(m).friction_torque(q_dot[m], coulomb_speed_);
    const double cap = j_r * std::fabs(q_dot[m]) / t_local;
    if (std::fabs(f) > cap) f = f > 0.0 ? cap : -cap;
    mean[m] -= f;
  }
  return tr.joint_torques(mean);
}

}  // namespace qdd::sim
