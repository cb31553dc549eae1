// The simulated plant: the electrical model against its closed-form solution and its power
// balance, the finger dynamics against energy conservation and the potential's gradient, the
// sensors' resolution, hard stops and determinism (the plant under the firmware app:
// tests/cpp/drive/test_finger_drive.cpp).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "plant/finger_plant.hpp"

namespace qdd::sim {
namespace {

constexpr double kPiD = 3.14159265358979323846;

HandConfig<double> thesis() { return HandConfig<double>{}; }

// A finger with no friction, cogging or electrical braking: what is left must conserve energy.
HandConfig<double> lossless() {
  HandConfig<double> c;
  c.motor.kv = 1e7;  // kt ~ 1e-6 N m/A: back-EMF braking negligible
  c.motor.viscous_friction = 0;
  c.motor.coulomb_friction = 0;
  c.motor.static_friction = 0;
  c.motor.cogging_amplitude = 0;
  c.finger.joint_friction = 0;
  return c;
}

FingerDuties<double> zero_voltage() {
  FingerDuties<double> d;
  for (auto& m : d.motor) m = {0.5, 0.5, 0.5};
  return d;
}

TEST(MotorModel, LockedRotorCurrentFollowsTheExactFirstOrderResponse) {
  const HandConfig<double> c = thesis();
  MotorParams p = MotorParams::from_config(c);
  const double h = 1e-4;
  MotorModel m;
  m.configure(p, h);
  // Duty on phase a only: v = phase_voltages(...) -> alpha voltage 2/3 * 0.2 * 12.
  m.apply({0.6, 0.5, 0.5});
  const double v_alpha = (0.6 - (0.6 + 0.5 + 0.5) / 3.0) * p.bus_voltage;
  const double tau = p.inductance / p.resistance;
  for (int k = 1; k <= 40; ++k) {
    m.step(0.0, 0.0);
    const double expect = v_alpha / p.resistance * (1.0 - std::exp(-k * h / tau));
    const PhaseValues<double> i = m.phase_currents();
    ASSERT_NEAR(i.a, expect, 1e-12 * std::fabs(v_alpha / p.resistance)) << "step " << k;
    ASSERT_NEAR(i.a + i.b + i.c, 0.0, 1e-12);  // star winding: no zero sequence
  }
}

TEST(MotorModel, PowerBalanceAtSpeed) {
  // 3/2 v.i = 3/2 R |i|^2 + d/dt(3/4 L |i|^2) + kt i_q w over one short step.
  MotorParams p = MotorParams::from_config(thesis());
  const double h = 1e-7;  // short: the exponential step is then close to a point derivative
  MotorModel m;
  m.configure(p, h);
  m.set_currents(1.3, -0.7);
  m.apply({0.8, 0.3, 0.45});
  const double q = 0.37, w = 60.0;
  m.step(q, w);  // refreshes the angle the torque uses
  const AlphaBeta<double> i0 = clarke(m.phase_currents());
  const double tq0 = m.electromagnetic_torque();
  const AlphaBeta<double> v = clarke(m.phase_voltage());
  m.step(q + w * h, w);
  const AlphaBeta<double> i1 = clarke(m.phase_currents());
  const double tq1 = m.electromagnetic_torque();
  // Midpoint rule over the step: second order in h.
  const double ia = 0.5 * (i0.alpha + i1.alpha), ib = 0.5 * (i0.beta + i1.beta);
  const double p_in = 1.5 * (v.alpha * ia + v.beta * ib);
  const double p_loss = 1.5 * p.resistance * (ia * ia + ib * ib);
  const double p_mech = 0.5 * (tq0 + tq1) * w;
  const double e0 = 0.75 * p.inductance * (i0.alpha * i0.alpha + i0.beta * i0.beta);
  const double e1 = 0.75 * p.inductance * (i1.alpha * i1.alpha + i1.beta * i1.beta);
  const double p_store = (e1 - e0) / h;
  EXPECT_NEAR(p_in, p_loss + p_store + p_mech, 1e-4 * std::fabs(p_in));
}

TEST(MotorModel, TorqueIsKtTimesIq) {
  MotorParams p = MotorParams::from_config(thesis());
  MotorModel m;
  m.configure(p, 1e-4);
  const double q = 0.81;
  const double th = p.pole_pairs * q;
  // A pure q-axis current of 3 A at that rotor angle.
  m.set_currents(-3.0 * std::sin(th), 3.0 * std::cos(th));
  m.apply({0.5, 0.5, 0.5});
  m.step(q, 0.0);  // with no voltage the current decays by exp(-h R/L) only
  const double decay = std::exp(-1e-4 * p.resistance / p.inductance);
  EXPECT_NEAR(m.i_q(), 3.0 * decay, 1e-12);
  EXPECT_NEAR(m.i_d(), 0.0, 1e-12);
  EXPECT_NEAR(m.electromagnetic_torque(), p.kt * m.i_q(), 1e-15);
  EXPECT_NEAR(p.kt, 60.0 / (2 * kPiD * 360.0), 1e-15);
}

TEST(MotorModel, CoggingRippleHasItsPeriodAndAmplitude) {
  // 84 ripple periods per revolution (lcm of 12 slots, 14 poles), amplitude from the config,
  // whether computed from the electrical angle (fast path) or directly.
  MotorParams p = MotorParams::from_config(thesis());
  p.coulomb = 0;
  p.viscous = 0;
  MotorModel m;
  m.configure(p, 1e-4);
  for (double q = -3.0; q < 3.0; q += 0.0173) {
    m.step(q, 0.0);
    const double fast = m.loss_torque(q, 0.0, 0.01, nullptr);
    ASSERT_NEAR(fast, p.cogging * std::sin(84.0 * q), 1e-12);
    // One ripple period on (not the step's angle, so computed directly): the same torque.
    ASSERT_NEAR(m.loss_torque(q + 2 * kPiD / 84.0, 0.0, 0.01, nullptr), fast, 1e-12);
  }
}

TEST(Sensors, CurrentSenseResolutionAndKirchhoff) {
  const HandConfig<double> c = thesis();
  MotorParams p = MotorParams::from_config(c);
  p.sense_noise = 0;
  p.sense_offset = 0;
  CurrentSensor s;
  s.configure(p);
  Rng rng(1);
  const double lsb = p.adc_range / (std::ldexp(1.0, 12) - 1.0) / p.sense_gain;
  for (double i = -5.0; i <= 5.0; i += 0.0137) {
    const PhaseValues<double> m = s.measure({i, -0.5 * i, -0.5 * i}, rng);
    ASSERT_LE(std::fabs(m.a - i), 0.5 * lsb + 1e-12);
    ASSERT_NEAR(m.a + m.b + m.c, 0.0, 1e-12);
  }
}

TEST(Sensors, EncoderCountsWrapAndResolve) {
  const std::uint32_t cpr = 16384;
  for (double q = -20.0; q < 20.0; q += 0.0123) {
    const std::uint32_t raw = encoder_counts(q, cpr);
    ASSERT_LT(raw, cpr);
    const double back = raw * 2 * kPiD / cpr;
    double diff = std::fmod(q - back, 2 * kPiD);
    if (diff < 0) diff += 2 * kPiD;
    ASSERT_LT(diff, 2 * kPiD / cpr + 1e-9);  // floor: within one count below the truth
  }
}

TEST(LinkDynamics, GravityIsTheGradientOfThePotential) {
  LinkDynamics d;
  const Vec2<double> g(0.3, -9.81);
  auto potential = [&](const Vec2<double>& th) {
    const double lc1 = 0.5 * d.l1, lc2 = 0.5 * d.l2;
    const Vec2<double> p1(lc1 * std::cos(th[0]), lc1 * std::sin(th[0]));
    const Vec2<double> p2(d.l1 * std::cos(th[0]) + lc2 * std::cos(th[0] + th[1]),
                          d.l1 * std::sin(th[0]) + lc2 * std::sin(th[0] + th[1]));
    return -d.m1 * g.dot(p1) - d.m2 * g.dot(p2);
  };
  for (double a = 0.1; a < 3.0; a += 0.7) {
    for (double b = -1.4; b < 2.3; b += 0.6) {
      const Vec2<double> th(a, b);
      const double e = 1e-6;
      const Vec2<double> num((potential(th + Vec2<double>(e, 0)) - potential(th - Vec2<double>(e, 0))) / (2 * e),
                             (potential(th + Vec2<double>(0, e)) - potential(th - Vec2<double>(0, e))) / (2 * e));
      const Vec2<double> ana = d.gravity(th, g);
      EXPECT_NEAR(ana[0], num[0], 1e-8);
      EXPECT_NEAR(ana[1], num[1], 1e-8);
      const Mat2<double> m = d.mass_matrix(th);
      EXPECT_GT(m(0, 0), 0);
      EXPECT_GT(m.determinant(), 0);  // positive definite
    }
  }
}

double finger_energy(const FingerPlant& p, const HandConfig<double>& c, const Vec2<double>& g) {
  LinkDynamics d;
  d.l1 = c.finger.l1;
  d.l2 = c.finger.l2;
  d.m1 = c.finger.link1_mass;
  d.m2 = c.finger.link2_mass;
  const Vec2<double> th = p.theta(), w = p.theta_dot();
  const Mat2<double> m = d.mass_matrix(th) + p.transmission().reflected_inertia(c.motor.rotor_inertia);
  const double lc1 = 0.5 * d.l1, lc2 = 0.5 * d.l2;
  const Vec2<double> p1(lc1 * std::cos(th[0]), lc1 * std::sin(th[0]));
  const Vec2<double> p2(d.l1 * std::cos(th[0]) + lc2 * std::cos(th[0] + th[1]),
                        d.l1 * std::sin(th[0]) + lc2 * std::sin(th[0] + th[1]));
  return 0.5 * w.dot(m * w) - d.m1 * g.dot(p1) - d.m2 * g.dot(p2);
}

TEST(FingerPlant, LosslessFingerConservesEnergy) {
  // A pendulum finger without friction (gravity along +Y so it swings about theta = (pi/2, 0),
  // inside the joint limits): the semi-implicit integrator keeps the energy within a small
  // bounded wobble, which checks that M, C and g belong to one Lagrangian.
  const HandConfig<double> c = lossless();
  PlantOptions o;
  o.gravity_vector = Vec2<double>(0.0, 9.81);
  o.substeps = 4;
  FingerPlant p(c, Side::kLeft, 0, o);
  p.set_joint_angles(Vec2<double>(1.2, 0.5));
  p.apply(zero_voltage());
  const double e0 = finger_energy(p, c, o.gravity_vector);
  double worst = 0.0, fastest = 0.0;
  for (int k = 0; k < 5000; ++k) {  // 1 s
    p.advance(p.foc_period());
    ASSERT_TRUE(p.kinematics().limits().contains(p.theta())) << "hit a stop at step " << k;
    worst = std::fmax(worst, std::fabs(finger_energy(p, c, o.gravity_vector) - e0));
    fastest = std::fmax(fastest, p.theta_dot().norm());
  }
  EXPECT_GT(fastest, 1.0);  // it really swings
  // Energy exchanged between potential and kinetic ~ m g l (1 - cos 0.4) ~ 1e-3 J; allow 1 %.
  const double scale = (c.finger.link1_mass + c.finger.link2_mass) * 9.81 * c.finger.l1 * 0.1;
  EXPECT_LT(worst, 0.01 * scale);
  EXPECT_EQ(p.fault(), PlantFault::kNone);
}

TEST(FingerPlant, HardStopsHoldAFingerPushedPastItsLimits) {
  // A limp finger without cogging or Coulomb friction, pushed down at the tip with 2 N: it
  // falls onto its theta1 = 0 stop and stays there, inside the range to within the stop's
  // compliance (joint torque / stop stiffness), and comes to rest.
  HandConfig<double> c = lossless();
  c.finger.joint_friction = 0.002;  // some damping so that it settles
  PlantOptions o;
  o.gravity = false;
  FingerPlant p(c, Side::kLeft, 3, o);
  p.set_joint_angles(Vec2<double>(0.4, 0.5));
  p.apply(zero_voltage());
  const Vec2<double> f(0.0, -2.0);
  p.set_external_force(f);
  for (int k = 0; k < 15000; ++k) p.advance(p.foc_period());  // 3 s
  const double tau_max = f.norm() * (c.finger.l1 + c.finger.l2);
  const double slack = tau_max / o.limit_stiffness;
  const JointLimits<double>& lim = p.kinematics().limits();
  for (int j = 0; j < 2; ++j) {
    EXPECT_GT(p.theta()[j], lim.lower[j] - slack) << "joint " << j;
    EXPECT_LT(p.theta()[j], lim.upper[j] + slack) << "joint " << j;
  }
  EXPECT_LT(std::fabs(p.theta()[0] - lim.lower[0]), slack);  // resting on the theta1 stop
  EXPECT_LT(p.theta_dot().norm(), 0.05);
}

TEST(FingerPlant, SameSeedSameNoiseDifferentSeedDifferent) {
  const HandConfig<double> c = thesis();
  FingerPlant a(c, Side::kLeft, 7), b(c, Side::kLeft, 7), d(c, Side::kLeft, 8);
  bool differs = false;
  for (int k = 0; k < 100; ++k) {
    const FingerSensors<double> sa = a.sense(), sb = b.sense(), sd = d.sense();
    ASSERT_EQ(sa.currents[0].a, sb.currents[0].a);
    ASSERT_EQ(sa.currents[1].b, sb.currents[1].b);
    differs = differs || sa.currents[0].a != sd.currents[0].a;
  }
  EXPECT_TRUE(differs);
}

TEST(FingerPlant, LockedRotorsDoNotMove) {
  PlantOptions o;
  o.hold = MotorHold::kLocked;
  FingerPlant p(thesis(), Side::kLeft, 0, o);
  const Vec2<double> th0 = p.theta();
  FingerDuties<double> d = zero_voltage();
  d.motor[0] = {0.7, 0.4, 0.4};
  p.apply(d);
  for (int k = 0; k < 500; ++k) p.advance(p.foc_period());
  EXPECT_EQ(p.theta(), th0);
  EXPECT_GT(std::fabs(p.shaft_torque()[0]), 0.01);  // torque reaches the dynamometer
}

}  // namespace
}  // namespace qdd::sim
