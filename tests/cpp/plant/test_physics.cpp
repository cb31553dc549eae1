// The plant against closed forms: the shorted winding of a motor turning at constant speed (its
// steady d-q currents and its power balance), and stick-slip friction at a rotor and at the
// fingertip (a load below breakaway holds, one above it slips against the kinetic friction).
// tests/cpp/plant/test_plant.cpp has the locked-rotor RL step, the co-energy torque and the
// lossless swing; tests/python/backends/test_physics.py compares the plant with
// the MuJoCo world.
#include <gtest/gtest.h>

#include <cmath>

#include "plant/finger_plant.hpp"

namespace qdd::sim {
namespace {

// The steady currents of a shorted star winding at electrical speed we (rad/s), in the rotor
// frame: 0 = R i_d - we L i_q, 0 = R i_q + we L i_d + we lambda.
struct ShortedWinding {
  double i_d, i_q;
};
ShortedWinding shorted_closed_form(const MotorParams& p, double w) {
  const double r = p.resistance, x = p.pole_pairs * w * p.inductance;
  const double e = p.pole_pairs * w * p.flux;
  return {-e * x / (r * r + x * x), -e * r / (r * r + x * x)};
}

// Round-off bound of the exact integrator: a few thousand steps of O(1) arithmetic in double.
constexpr double kRoundOff = 1e-9;

TEST(Electrics, ShortedWindingAtConstantSpeedMatchesTheDqClosedForm) {
  MotorParams p = MotorParams::from_config(HandConfig<double>{});
  p.resistance_tempco = 0.0;  // hold R: the closed form is for one resistance
  const double h = 1e-4;      // the plant's sub-step at 5 kHz FOC, 2 sub-steps
  for (double w : {10.0, 100.0, 300.0}) {
    MotorModel m;
    m.configure(p, h);
    m.apply({0.5, 0.5, 0.5});  // equal duties: all three phases at one potential (shorted)
    // 2000 sub-steps = 0.2 s = 500 L/R: the transient has decayed to exp(-500).
    double q = 0.3;
    for (int k = 0; k < 2000; ++k) {
      m.step(q, w);
      q += w * h;
    }
    const ShortedWinding cf = shorted_closed_form(p, w);
    // The back-EMF's rotation within a sub-step is integrated exactly and the currents are
    // read at the sub-step's end angle, so only round-off remains (the spec asks for 1 %).
    EXPECT_NEAR(m.i_d(), cf.i_d, kRoundOff * std::fabs(cf.i_q)) << "w = " << w;
    EXPECT_NEAR(m.i_q(), cf.i_q, kRoundOff * std::fabs(cf.i_q)) << "w = " << w;
    // Power balance: the mechanical power the braking torque takes equals the copper loss
    // 3/2 R |i|^2 (the stored 3/4 L |i|^2 is constant in the steady state). Spec: 0.1 %.
    const double p_mech = -m.electromagnetic_torque() * w;
    const double p_copper = 1.5 * p.resistance * (m.i_d() * m.i_d() + m.i_q() * m.i_q());
    EXPECT_NEAR(p_mech, p_copper, kRoundOff * p_copper) << "w = " << w;
  }
}

TEST(Electrics, SubStepDoesNotMatterForARotatingBackEmf) {
  // The same shorted winding at 100 rad/s integrated with sub-steps from 10 us to 400 us
  // (a whole L/R): exact for every one, so they agree to round-off.
  MotorParams p = MotorParams::from_config(HandConfig<double>{});
  p.resistance_tempco = 0.0;
  const ShortedWinding cf = shorted_closed_form(p, 100.0);
  for (double h : {1e-5, 1e-4, 4e-4}) {
    MotorModel m;
    m.configure(p, h);
    m.apply({0.5, 0.5, 0.5});
    const int n = static_cast<int>(std::lround(0.2 / h));
    for (int k = 0; k < n; ++k) m.step(0.1 + 100.0 * h * k, 100.0);
    EXPECT_NEAR(m.i_d(), cf.i_d, kRoundOff * std::fabs(cf.i_q)) << "h = " << h;
    EXPECT_NEAR(m.i_q(), cf.i_q, kRoundOff * std::fabs(cf.i_q)) << "h = " << h;
  }
}


TEST(Electrics, MeanTorqueIsTheSubStepsExactImpulse) {
  // A driven, turning motor from rest: the closed-form mean i_q over one 100 us sub-step
  // against the average of 1000 sub-steps of 0.1 us over the same interval (a right-hand sum
  // whose error is half a fine step of the current's change: 5e-4 of it).
  MotorParams p = MotorParams::from_config(HandConfig<double>{});
  p.resistance_tempco = 0.0;
  const double h = 1e-4, w = 150.0, q0 = 0.4;
  MotorModel coarse, fine;
  coarse.configure(p, h);
  fine.configure(p, h / 1000);
  for (MotorModel* m : {&coarse, &fine}) {
    m->set_currents(1.0, -2.0);
    m->apply({0.8, 0.35, 0.5});
  }
  for (int step = 0; step < 3; ++step) {
    const double start = q0 + w * h * step;
    coarse.step(start, w);
    double sum = 0.0, first = 0.0, last = 0.0;
    for (int k = 0; k < 1000; ++k) {
      fine.step(start + w * h / 1000 * k, w);
      sum += fine.i_q();
      if (k == 0) first = fine.i_q();
      last = fine.i_q();
    }
    const double tol = 5e-4 * std::fabs(last - first) + 1e-9;
    EXPECT_NEAR(coarse.mean_i_q(), sum / 1000 - 0.5 * (last - first) / 1000, tol) << step;
    EXPECT_NEAR(coarse.mean_torque(), p.kt * coarse.mean_i_q(), 1e-15);
    EXPECT_NEAR(coarse.i_q(), fine.i_q(), 1e-9) << step;  // both exact at the step's end
  }
}

// A finger whose motors neither brake electrically nor cog: friction is what is left.
HandConfig<double> friction_only() {
  HandConfig<double> c;
  c.motor.kv = 1e7;  // kt ~ 1e-6 N m/A: back-EMF braking negligible
  c.motor.cogging_amplitude = 0;
  c.motor.viscous_friction = 0;
  return c;
}

FingerDuties<double> zero_voltage() {
  FingerDuties<double> d;
  for (auto& m : d.motor) m = {0.5, 0.5, 0.5};
  return d;
}

// Rotor 1 of a detached finger (the rotors are then independent: G^-T diag(J_r) G^-1 seen from
// the motors is diag(J_r)) under an external torque of `load` x its breakaway, for `seconds`.
struct RotorRun {
  double travel, speed, breakaway, coulomb, inertia;
  double broke_at;  // time the rotor broke away (s); seconds when it never did
  bool sticks;
};
RotorRun load_rotor(double load, double seconds) {
  PlantOptions o;
  o.finger_attached = false;
  o.gravity = false;
  o.sensor_noise = false;
  FingerPlant p(friction_only(), Side::kLeft, 0, o);
  p.apply(zero_voltage());
  const MotorParams& mp = p.motors().motor(0).params();
  const double q0 = p.q()[0];
  p.set_external_motor_torque(Vec2<double>(load * mp.breakaway, 0.0));
  double broke_at = seconds;
  const int n = static_cast<int>(std::lround(seconds / p.substep()));
  for (int k = 0; k < n; ++k) {
    p.advance(p.substep());
    if (broke_at == seconds && !p.rotor_sticks(0)) broke_at = p.time();
  }
  return {p.q()[0] - q0, p.q_dot()[0], mp.breakaway, mp.coulomb, mp.rotor_inertia, broke_at,
          p.rotor_sticks(0)};
}

TEST(StickSlip, RotorBelowBreakawayStaysAtRest) {
  // 90 % of the breakaway torque (1.08 x the kinetic friction) for 1 s: the rotor holds. It
  // moves only the stick spring's deflection, load / presliding_stiffness (< 4.8e-5 rad, an
  // eighth of an encoder count); the regularised Coulomb law before had no breakaway, so this
  // load, above its Coulomb level, spun the rotor up.
  const RotorRun r = load_rotor(0.9, 1.0);
  const double deflection = 0.9 * r.breakaway / PlantOptions{}.presliding_stiffness;
  EXPECT_TRUE(r.sticks);
  EXPECT_LT(std::fabs(r.travel), 1.05 * deflection);  // 5 %: the damped stick's settling
  EXPECT_LT(std::fabs(r.speed), 1e-6);
  // The stick spring's deflection at breakaway stays below a quarter encoder count, so the
  // controller cannot tell it from a rigid stick.
  EXPECT_LT(r.breakaway / PlantOptions{}.presliding_stiffness, 0.25 * 2.0 * kPi<double> / 16384.0);
}

TEST(StickSlip, RotorAboveBreakawaySlipsAgainstTheKineticFriction) {
  // 120 % of breakaway: the stick spring loads to breakaway (critically damped: 3 ms),
  // then the rotor slips and accelerates at (T - F_c) / J_r from then on, the closed form of a
  // constant net torque on the rotor inertia (no cogging, viscous drag or braking here).
  const double t = 0.2;
  const RotorRun r = load_rotor(1.2, t);
  EXPECT_FALSE(r.sticks);
  EXPECT_GT(r.broke_at, 0.0);
  EXPECT_LT(r.broke_at, 0.01);
  const double accel = (1.2 * r.breakaway - r.coulomb) / r.inertia;
  const double slipping = t - r.broke_at;
  // 0.5 %: the breakaway instant is known to one mechanical step (200 us of 0.2 s = 0.1 %),
  // the travel also holds the stick spring's deflection (5e-5 rad of 0.3 rad).
  EXPECT_NEAR(r.speed, accel * slipping, 0.005 * accel * slipping);
  EXPECT_NEAR(r.travel, 0.5 * accel * slipping * slipping, 0.005 * 0.5 * accel * t * t);
}

// The fingertip pressed onto a surface (normal +Y) by an external tip force (side, -F_n),
// with frictionless, non-cogging, non-braking motors: the surface's friction is what holds it.
struct TipRun {
  double slide, f_normal;
  bool sticks;
};
TipRun press_tip(double side_over_static, double seconds) {
  HandConfig<double> c = friction_only();
  c.motor.coulomb_friction = 0;
  c.motor.static_friction = 0;
  PlantOptions o;
  o.gravity = false;
  o.sensor_noise = false;
  o.surface.enabled = true;
  o.surface.point = Vec2<double>(0.0, 0.07);
  FingerPlant p(c, Side::kLeft, 0, o);
  Vec2<double> theta;
  EXPECT_EQ(p.kinematics().inverse(Vec2<double>(0.0, 0.0702), &theta), Status::kOk);
  p.set_joint_angles(theta);
  p.apply(zero_voltage());
  const double f_n = 2.0;
  p.set_external_force(Vec2<double>(0.0, -f_n));
  p.advance(0.3);  // lands and settles on the surface (joint damping 0.002 N m s/rad)
  const double x0 = p.x()[0];
  // The side load rises over 0.5 s (quasi-static: a load stepped onto the pad's underdamped
  // stick spring would overshoot it by a third) and is then held for `seconds`.
  const double side = side_over_static * c.contact.static_friction * f_n;
  for (int k = 1; k <= 500; ++k) {
    p.set_external_force(Vec2<double>(side * k / 500.0, -f_n));
    p.advance(1e-3);
  }
  p.advance(seconds);
  return {p.x()[0] - x0, p.contact_force()[1], p.tip_sticks()};
}

TEST(StickSlip, TipLoadedBelowStaticFrictionDoesNotSlide) {
  // A side load ramped to 0.9 mu_s F_n -- above the kinetic mu F_n (0.6 / 0.7 = 0.86 mu_s F_n),
  // so only stiction holds it -- then held for 1 s: the tip moves only the pad's shear deflection
  // F_t / contact.tangential_stiffness (63 um at 1.26 N and 2e4 N/m).
  const HandConfig<double> c;
  const TipRun r = press_tip(0.9, 1.0);
  EXPECT_NEAR(r.f_normal, 2.0, 0.02);  // at rest on the surface: F_n (1 %: its settling)
  EXPECT_TRUE(r.sticks);
  const double deflection = 0.9 * c.contact.static_friction * 2.0 / c.contact.tangential_stiffness;
  EXPECT_LT(std::fabs(r.slide), 1.1 * deflection);  // 10 %: the linkage's settling overshoot
}

TEST(StickSlip, TipLoadedAboveStaticFrictionSlides) {
  // 1.1 mu_s F_n: it breaks away and slides on (against mu F_n < the load), centimetres in 0.3 s.
  const TipRun r = press_tip(1.1, 0.3);
  EXPECT_FALSE(r.sticks);
  EXPECT_GT(r.slide, 5e-3);
}


// Total mechanical energy of the finger (links + reflected rotor inertia + gravity).
double swing_energy(const FingerPlant& p, const Vec2<double>& g, double* kinetic) {
  const LinkDynamics d = LinkDynamics::from_config(p.config());
  const Vec2<double> th = p.theta(), w = p.theta_dot();
  const Mat2<double> m =
      d.mass_matrix(th) + p.transmission().reflected_inertia(p.config().motor.rotor_inertia);
  const double lc1 = d.link(0).com, lc2 = d.link(1).com;
  const Vec2<double> p1(lc1 * std::cos(th[0]), lc1 * std::sin(th[0]));
  const Vec2<double> p2(d.l1 * std::cos(th[0]) + lc2 * std::cos(th[0] + th[1]),
                        d.l1 * std::sin(th[0]) + lc2 * std::sin(th[0] + th[1]));
  *kinetic = 0.5 * w.dot(m * w);
  return *kinetic - d.m1 * g.dot(p1) - d.m2 * g.dot(p2);
}

TEST(FreeSwing, FrictionlessSwingKeepsItsEnergyWithinTheIntegratorsBound) {
  // A limp, lossless finger swinging under gravity (along +Y, so it hangs inside its limits)
  // for 2 s, at the default steps (mechanics every 200 us). Semi-implicit Euler conserves a
  // nearby energy: the true one wobbles by about omega h / 2 of what is exchanged (omega ~
  // 6 rad/s for m g l_c ~ 0.016 N m on ~5e-4 kg m^2), ~1e-3 here; the bound is 0.5 % of the
  // largest kinetic energy, and the drift over 2 s stays inside it.
  HandConfig<double> c = friction_only();
  c.motor.coulomb_friction = 0;
  c.motor.static_friction = 0;
  c.finger.joint_friction = 0;
  PlantOptions o;
  o.gravity_vector = Vec2<double>(0.0, 9.81);
  o.sensor_noise = false;
  FingerPlant p(c, Side::kLeft, 0, o);
  p.set_joint_angles(Vec2<double>(1.2, 0.5));
  p.apply(zero_voltage());
  double k = 0.0;
  const double e0 = swing_energy(p, o.gravity_vector, &k);
  double worst = 0.0, k_max = 0.0;
  for (int i = 0; i < 10000; ++i) {
    p.advance(p.foc_period());
    ASSERT_TRUE(p.kinematics().limits().contains(p.theta())) << i;
    worst = std::fmax(worst, std::fabs(swing_energy(p, o.gravity_vector, &k) - e0));
    k_max = std::fmax(k_max, k);
  }
  EXPECT_GT(k_max, 1e-4);  // J: it really swings
  EXPECT_LT(worst, 0.005 * k_max) << "worst " << worst << " of " << k_max;
}

}  // namespace
}  // namespace qdd::sim
