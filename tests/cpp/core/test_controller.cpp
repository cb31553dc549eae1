// FingerController, the per-finger stack the firmware runs: 5:1 scheduling, the motor current
// limit, latched faults, thermal protection, the stiffness trigger, command validation and
// duties that stay finite and within [0, 1] whatever the sensors say.
#include <limits>
#include <vector>

#include "core_testing.hpp"

namespace qdd {
namespace {

using testing::rel_tol;
using testing::uniform;

template <class T>
class ControllerTest : public ::testing::Test {};
TYPED_TEST_SUITE(ControllerTest, testing::Scalars);

// An ideal finger for the controller to read: joint pose -> raw 14-bit encoder counts.
template <class T>
struct FakeFinger {
  HandConfig<T> config{};
  Transmission<T> tr{};

  std::uint32_t raw(double q) const {
    const double cpr = static_cast<double>(config.encoder.counts_per_rev);
    const double c = std::floor(q / (2.0 * 3.14159265358979323846) * cpr + 0.5);
    return static_cast<std::uint32_t>(c - std::floor(c / cpr) * cpr);
  }
  FingerSensors<T> sensors(const Vec2<T>& theta) const {
    const Vec2<T> q = tr.motor_angles(theta);
    FingerSensors<T> s;
    for (int m = 0; m < 2; ++m) s.encoder_raw[m] = raw(static_cast<double>(q[m]));
    return s;
  }
  // attach() at the pose most tests use, theta = (1.0, 0.6) rad; returns that pose.
  Vec2<T> attach_at_rest(FingerController<T>& c) const {
    const Vec2<T> theta(T(1.0), T(0.6));
    attach(c, theta);
    return theta;
  }
  // Configures c and tells it which motor angles the current readings mean.
  void attach(FingerController<T>& c, const Vec2<T>& theta) const {
    ASSERT_EQ(c.configure(config, nullptr), Status::kOk);
    const FingerSensors<T> s = sensors(theta);
    c.set_encoder_reference(s.encoder_raw, tr.motor_angles(theta));
  }
};

// A joint-impedance command: set point (rad), stiffness (N m/rad), damping (N m s/rad).
template <class T>
JointImpedanceCommand<T> joint_command(const Vec2<T>& theta_d, const Vec2<T>& stiffness,
                                       const Vec2<T>& damping = Vec2<T>(T(0), T(0))) {
  JointImpedanceCommand<T> cmd;
  cmd.theta_d = theta_d;
  cmd.stiffness = stiffness;
  cmd.damping = damping;
  return cmd;
}

// Tolerance on a joint angle read through the 14-bit encoders: one count on each motor,
// through G (entries 1 / (2 n1)), plus the scalar's rounding.
template <class T>
T angle_tol() {
  return T(2) * kPi<T> / T(16384) / T(2.57) + T(64) * rel_tol<T>();
}

TYPED_TEST(ControllerTest, ImpedanceRunsOnceEveryFocRatioTicks) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  finger.attach(c, Vec2<T>(T(1), T(0.5)));
  EXPECT_EQ(c.foc_ratio(), 5u);
  EXPECT_NEAR(c.foc_period(), T(2e-4), rel_tol<T>() * T(2e-4));
  EXPECT_NEAR(c.impedance_period(), T(1e-3), rel_tol<T>() * T(1e-3));
  FingerDuties<T> d;
  for (std::uint32_t k = 0; k < 23; ++k) {
    // The finger moves every tick; the impedance loop samples it only on its own ticks.
    const Vec2<T> theta(T(1) + T(0.001) * T(k), T(0.5));
    c.tick(finger.sensors(theta), &d);
    EXPECT_EQ(c.state().ticks, k + 1);
    EXPECT_EQ(c.state().impedance_ticks, k / 5 + 1) << "after tick " << k;
    const T sampled = T(1) + T(0.001) * T(k - k % 5);
    EXPECT_NEAR(c.state().theta[0], sampled, angle_tol<T>()) << "after tick " << k;
  }
  // The ratio is configurable.
  finger.config.control.foc_ratio = T(3);
  finger.attach(c, Vec2<T>(T(1), T(0.5)));
  for (int k = 0; k < 9; ++k) c.tick(finger.sensors(Vec2<T>(T(1), T(0.5))), &d);
  EXPECT_EQ(c.state().impedance_ticks, 3u);
  EXPECT_NEAR(c.foc_period(), T(1) / T(3000), rel_tol<T>() * T(1e-3));
}

TYPED_TEST(ControllerTest, JointImpedanceBecomesMotorCurrents) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta = finger.attach_at_rest(c);
  const JointImpedanceCommand<T> cmd = joint_command(
      Vec2<T>(T(1.1), T(0.5)), Vec2<T>(T(0.5), T(0.3)), Vec2<T>(T(0.01), T(0.01)));
  ASSERT_EQ(c.set_joint_impedance(cmd), Status::kOk);
  FingerDuties<T> d;
  c.tick(finger.sensors(theta), &d);
  const FingerControlState<T>& st = c.state();
  EXPECT_EQ(st.mode, ControlMode::kJoint);
  EXPECT_NEAR(st.theta[0], theta[0], angle_tol<T>());
  EXPECT_NEAR(st.theta[1], theta[1], angle_tol<T>());
  const Vec2<T> tau = cmd.stiffness.cwiseProduct(cmd.theta_d - st.theta);  // at rest
  EXPECT_LT((st.tau_joint_desired - tau).norm(), T(16) * rel_tol<T>());
  EXPECT_FALSE(st.current_limited);
  EXPECT_LT((st.tau_joint - tau).norm(), T(16) * rel_tol<T>());
  const Vec2<T> iq = finger.tr.motor_torques(tau) / torque_constant(finger.config);
  EXPECT_LT((st.iq_ref - iq).norm(), T(16) * rel_tol<T>() * (iq.norm() + T(1)));
}

TYPED_TEST(ControllerTest, CurrentLimitClampsAndFlags) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta = finger.attach_at_rest(c);
  // ~50 N m at the joints: far beyond the motors.
  const JointImpedanceCommand<T> cmd =
      joint_command(Vec2<T>(T(2.0), T(-0.4)), Vec2<T>(T(50), T(50)));
  ASSERT_EQ(c.set_joint_impedance(cmd), Status::kOk);
  FingerDuties<T> d;
  c.tick(finger.sensors(theta), &d);
  const FingerControlState<T>& st = c.state();
  const T kt = torque_constant(finger.config);
  const T i_max = finger.config.motor.max_current;
  EXPECT_TRUE(st.current_limited);
  for (int m = 0; m < 2; ++m) {
    EXPECT_LE(std::abs(st.iq_ref[m]), i_max * (T(1) + rel_tol<T>()));
    EXPECT_LE(std::abs(st.tau_motor[m]), kt * i_max * (T(1) + rel_tol<T>()));
  }
  EXPECT_NEAR(st.iq_ref.cwiseAbs().maxCoeff(), i_max, rel_tol<T>() * i_max);
  // What the joints get is what the limited motor torques make, not what was asked.
  EXPECT_LT((st.tau_joint - finger.tr.joint_torques(st.tau_motor)).norm(), T(16) * rel_tol<T>());
  EXPECT_GT(st.tau_joint_desired.norm(), T(10) * st.tau_joint.norm());
}

// Finite gains and set points the validation accepts, whose spring overflows: the law asks
// +inf on both joints, which the differential once mixed into inf - inf = NaN on motor 2 --
// a NaN current reference the FOC step took for a sensor fault (fuzz_firmware_safety).
TYPED_TEST(ControllerTest, AnOverflowingLawSaturatesInsteadOfFaulting) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta = finger.attach_at_rest(c);
  const T big = std::numeric_limits<T>::max();
  ASSERT_EQ(c.set_joint_impedance(joint_command(Vec2<T>(big / T(4), big / T(4)), Vec2<T>(big, big))),
            Status::kOk);
  FingerDuties<T> d;
  for (int k = 0; k < 10; ++k) c.tick(finger.sensors(theta), &d);
  const FingerControlState<T>& st = c.state();
  EXPECT_EQ(st.faults, kFaultNone);
  EXPECT_TRUE(st.current_limited);
  const T i_max = finger.config.motor.max_current;
  for (int m = 0; m < 2; ++m) {
    EXPECT_TRUE(std::isfinite(st.iq_ref[m]));
    EXPECT_LE(std::abs(st.iq_ref[m]), i_max * (T(1) + rel_tol<T>()));
  }
  // Both joints pushed positive: motor 1 (theta1 + theta2) saturates forward.
  EXPECT_NEAR(st.iq_ref[0], i_max, rel_tol<T>() * i_max);
}

TYPED_TEST(ControllerTest, SensorFaultLatchesAndZeroesTheCurrents) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta = finger.attach_at_rest(c);
  const JointImpedanceCommand<T> cmd =
      joint_command(Vec2<T>(T(1.2), T(0.7)), Vec2<T>(T(0.5), T(0.5)));
  ASSERT_EQ(c.set_joint_impedance(cmd), Status::kOk);
  FingerSensors<T> s = finger.sensors(theta);
  s.currents[0].b = std::numeric_limits<T>::quiet_NaN();
  FingerDuties<T> d;
  c.tick(s, &d);
  EXPECT_NE(c.state().faults & kFaultSensor, 0u);
  for (int m = 0; m < 2; ++m) {  // zero voltage on both motors
    EXPECT_EQ(d.motor[m].a, T(0.5));
    EXPECT_EQ(d.motor[m].b, T(0.5));
    EXPECT_EQ(d.motor[m].c, T(0.5));
  }
  // Good readings again: the fault stays latched and the references stay zero.
  s = finger.sensors(theta);
  for (int k = 0; k < 20; ++k) {
    c.tick(s, &d);
    for (int m = 0; m < 2; ++m) {
      EXPECT_NEAR(d.motor[m].a, T(0.5), rel_tol<T>());
      EXPECT_NEAR(d.motor[m].b, T(0.5), rel_tol<T>());
    }
  }
  EXPECT_NE(c.state().faults & kFaultSensor, 0u);
  EXPECT_EQ(c.state().iq_ref, Vec2<T>(T(0), T(0)));
  EXPECT_EQ(c.state().tau_motor, Vec2<T>(T(0), T(0)));
  c.clear_faults();
  for (int k = 0; k < 5; ++k) c.tick(s, &d);
  EXPECT_EQ(c.state().faults, 0u);
  EXPECT_GT(c.state().iq_ref.norm(), T(0.1));  // the command is back
}

// A single-turn reading that moves more than an eighth of a turn between two ticks is a glitch
// (an SPI error, a loose magnet), not motion: it latches the sensor fault. Fast real motion and
// a deliberate re-reference do not.
TYPED_TEST(ControllerTest, EncoderJumpLatchesSensorFault) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta = finger.attach_at_rest(c);
  FingerDuties<T> d;
  FingerSensors<T> s = finger.sensors(theta);
  // The motors' no-load speed, 72 rev/s, is 236 counts per 5 kHz tick: sweep at 300 counts.
  for (int k = 0; k < 200; ++k) {
    s.encoder_raw[0] = (s.encoder_raw[0] + 300u) % 16384u;
    c.tick(s, &d);
  }
  EXPECT_EQ(c.state().faults, 0u);
  const std::uint32_t raw[2] = {5u, 9000u};  // re-homing elsewhere is not a jump
  c.set_encoder_reference(raw, Vec2<T>(T(3), T(-1)));
  s.encoder_raw[0] = raw[0];
  s.encoder_raw[1] = raw[1];
  c.tick(s, &d);
  EXPECT_EQ(c.state().faults, 0u);
  s.encoder_raw[1] = (raw[1] + 16384u / 4u) % 16384u;  // a quarter turn in one tick
  c.tick(s, &d);
  EXPECT_NE(c.state().faults & kFaultSensor, 0u);
  for (int k = 0; k < 10; ++k) c.tick(s, &d);
  EXPECT_EQ(c.state().iq_ref, Vec2<T>(T(0), T(0)));  // latched: the currents stay zero
}

// The winding estimate follows C dT/dt = 3/2 R |i|^2 - (T - T_amb) / R_th and latches the
// over-temperature fault where the analytic curve crosses max_temperature.
TYPED_TEST(ControllerTest, ThermalEstimateAndOverTemperatureFault) {
  using T = TypeParam;
  FakeFinger<T> finger;
  finger.config.motor.thermal_capacitance = T(0.1);  // a fast winding so the test is short
  FingerController<T> c;
  const Vec2<T> theta(T(1.0), T(0.6));
  finger.attach(c, theta);
  FingerSensors<T> s = finger.sensors(theta);
  const T amp = T(6);  // balanced currents of 6 A: |i_dq| = 6 A at any rotor angle
  const T k = T(2) * kPi<T> / T(3);
  for (int m = 0; m < 2; ++m)
    s.currents[m] = {amp * std::cos(T(0.4)), amp * std::cos(T(0.4) - k), amp * std::cos(T(0.4) + k)};
  const HandConfig<T>& cfg = finger.config;
  const double p = 1.5 * double(cfg.motor.phase_resistance) * double(amp) * double(amp);
  const double rth = double(cfg.motor.thermal_resistance);
  const double tau = rth * double(cfg.motor.thermal_capacitance);
  const double rise = double(cfg.motor.max_temperature) - double(cfg.motor.ambient_temperature);
  const double t_cross = -tau * std::log(1.0 - rise / (p * rth));
  const double dt = double(c.foc_period());
  FingerDuties<T> d;
  const int n = static_cast<int>(t_cross / dt);
  for (int i = 1; i <= n + 10; ++i) {
    c.tick(s, &d);
    const double t = i * dt;
    const double want = double(cfg.motor.ambient_temperature) + p * rth * (1.0 - std::exp(-t / tau));
    // Forward Euler at dt << tau: relative error ~ dt / tau on the rise; float keeps ~1e-5.
    ASSERT_NEAR(double(c.state().temperature[0]), want, 2e-3 * (want - 25.0) + 1e-3) << t;
    if (i < n - 10) {
      ASSERT_EQ(c.state().faults & kFaultOverTemperature, 0u) << t;
    }
  }
  EXPECT_NE(c.state().faults & kFaultOverTemperature, 0u);
  c.clear_faults();  // still hot: it latches again on the next tick
  c.tick(s, &d);
  EXPECT_NE(c.state().faults & kFaultOverTemperature, 0u);
}

// Moves the fingertip along a straight line from where the trigger was armed; it must fire
// once the displacement passes its threshold and not before.
template <class T>
void sweep_until_fired(FingerController<T>& c, const FakeFinger<T>& finger, const Vec2<T>& x0,
                       T threshold, bool* fired_early, T* fired_at) {
  const Vec2<T> dir = Vec2<T>(T(0.6), T(-0.8));
  FingerDuties<T> d;
  *fired_early = false;
  *fired_at = T(-1);
  for (int step = 0; step < 200 && *fired_at < T(0); ++step) {
    const T s = T(5e-5) * T(step);  // 0.05 mm per impedance period
    Vec2<T> theta(T(0), T(0));
    ASSERT_EQ(c.kinematics().inverse(x0 + s * dir, &theta), Status::kOk);
    for (std::uint32_t k = 0; k < c.foc_ratio(); ++k) c.tick(finger.sensors(theta), &d);
    if (c.state().trigger_fired) {
      *fired_at = s;
      if (s < threshold - T(3e-5)) *fired_early = true;
    }
  }
}

TYPED_TEST(ControllerTest, TriggerFiresPastItsDisplacement) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta0(T(1.2), T(0.8));
  finger.attach(c, theta0);
  CartesianImpedanceCommand<T> limp;
  limp.x_d = c.kinematics().forward(theta0);  // K = 0: the finger yields until contact
  ASSERT_EQ(c.set_cartesian_impedance(limp), Status::kOk);
  FingerDuties<T> d;
  for (int k = 0; k < 5; ++k) c.tick(finger.sensors(theta0), &d);
  StiffnessTrigger<T> trig;
  trig.displacement = T(0.005);
  trig.then.x_d = c.state().x;
  trig.then.stiffness = Vec2<T>(T(300), T(300));
  trig.then.damping = Vec2<T>(T(2), T(2));
  ASSERT_EQ(c.arm_trigger(trig), Status::kOk);
  EXPECT_TRUE(c.state().trigger_armed);
  bool early = false;
  T at = T(0);
  sweep_until_fired(c, finger, c.kinematics().forward(theta0), trig.displacement, &early, &at);
  // The tip position is read through 14-bit encoders (~15 um at the tip, at the origin and
  // now); the sweep moves 50 um per impedance period.
  EXPECT_FALSE(early);
  EXPECT_GE(at, trig.displacement - T(3e-5));
  EXPECT_LE(at, trig.displacement + T(1e-4));
  EXPECT_TRUE(c.state().trigger_fired);
  EXPECT_FALSE(c.state().trigger_armed);
  EXPECT_EQ(c.state().mode, ControlMode::kCartesian);
  EXPECT_EQ(c.cartesian_command().stiffness, trig.then.stiffness);
}

// Armed before the first tick (e.g. right after configure()), the trigger measures from the
// first measured fingertip position, not from the origin of the finger frame.
TYPED_TEST(ControllerTest, TriggerArmedBeforeTheFirstTickStartsFromTheFirstMeasurement) {
  using T = TypeParam;
  FakeFinger<T> finger;
  FingerController<T> c;
  const Vec2<T> theta0(T(1.2), T(0.8));
  finger.attach(c, theta0);
  StiffnessTrigger<T> trig;
  trig.then.stiffness = Vec2<T>(T(300), T(300));
  ASSERT_EQ(c.arm_trigger(trig), Status::kOk);
  bool early = false;
  T at = T(0);
  sweep_until_fired(c, finger, c.kinematics().forward(theta0), trig.displacement, &early, &at);
  EXPECT_FALSE(early);
  EXPECT_GE(at, trig.displacement - T(3e-5));
}

TYPED_TEST(ControllerTest, BadCommandsAreRejectedAndNotApplied) {
  using T = TypeParam;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  FakeFinger<T> finger;
  FingerController<T> c;
  finger.attach(c, Vec2<T>(T(1), T(0.5)));
  JointImpedanceCommand<T> good;
  good.stiffness = Vec2<T>(T(0.2), T(0.2));
  ASSERT_EQ(c.set_joint_impedance(good), Status::kOk);
  JointImpedanceCommand<T> bad = good;
  bad.stiffness[1] = nan;
  EXPECT_EQ(c.set_joint_impedance(bad), Status::kNotFinite);
  bad = good;
  bad.damping[0] = T(-1);
  EXPECT_EQ(c.set_joint_impedance(bad), Status::kNegative);
  EXPECT_EQ(c.joint_command().stiffness, good.stiffness);
  EXPECT_EQ(c.joint_command().damping, good.damping);
  CartesianImpedanceCommand<T> cart;
  cart.damping[1] = T(-2);
  EXPECT_EQ(c.set_cartesian_impedance(cart), Status::kNegative);
  cart.damping[1] = T(1);
  cart.force_limit[0] = nan;
  EXPECT_EQ(c.set_cartesian_impedance(cart), Status::kNotFinite);
  EXPECT_EQ(c.state().mode, ControlMode::kJoint);  // the good joint command still rules
  StiffnessTrigger<T> trig;
  trig.displacement = T(0);
  EXPECT_EQ(c.arm_trigger(trig), Status::kNotPositive);
  trig.displacement = nan;
  EXPECT_EQ(c.arm_trigger(trig), Status::kNotFinite);
  trig.displacement = T(0.01);
  trig.then.stiffness[0] = T(-5);
  EXPECT_EQ(c.arm_trigger(trig), Status::kNegative);
  EXPECT_FALSE(c.state().trigger_armed);
  SpecialCase<T> sc;
  sc.tau_star = T(-1);
  EXPECT_EQ(c.set_special_case(sc), Status::kNegative);
  EXPECT_EQ(c.special_case().tau_star, finger.config.control.tau_star);
  EXPECT_EQ(c.set_electrical_offset(2, T(0), T(1)), Status::kOutOfRange);
  EXPECT_EQ(c.set_electrical_offset(0, nan, T(1)), Status::kNotFinite);
  EXPECT_EQ(c.set_electrical_offset(0, T(0), T(0.5)), Status::kOutOfRange);
  HandConfig<T> cfg = finger.config;
  cfg.motor.kv = T(-360);
  const char* field = nullptr;
  EXPECT_EQ(c.configure(cfg, &field), Status::kNotPositive);
  EXPECT_STREQ(field, "motor.kv");
  EXPECT_EQ(c.config().motor.kv, T(360));
  EXPECT_EQ(c.state().mode, ControlMode::kJoint);  // a rejected configure() changes nothing
}

// Whatever the sensors deliver (noise, huge values, NaN, inf, random encoder jumps) and
// whatever valid command is active, the duties are finite and within [0, 1].
TYPED_TEST(ControllerTest, DutiesAlwaysFiniteAndInRange) {
  using T = TypeParam;
  FingerController<T> c;
  std::mt19937& rng = testing::rng();
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  const T big = std::numeric_limits<T>::max();
  auto current = [&]() -> T {
    switch (rng() % 8) {
      case 0: return nan;
      case 1: return rng() % 2 ? inf : -inf;
      case 2: return rng() % 2 ? big : -big;
      case 3: return uniform(T(-1e6), T(1e6));
      default: return uniform(T(-10), T(10));
    }
  };
  FingerDuties<T> d;
  for (int i = 0; i < 20000; ++i) {
    if (i % 500 == 0) {
      c.clear_faults();
      CartesianImpedanceCommand<T> cart;
      cart.x_d = Vec2<T>(uniform(T(-0.1), T(0.1)), uniform(T(-0.1), T(0.1)));
      cart.stiffness = Vec2<T>(uniform(T(0), T(5000)), uniform(T(0), T(5000)));
      cart.damping = Vec2<T>(uniform(T(0), T(100)), uniform(T(0), T(100)));
      JointImpedanceCommand<T> joint;
      joint.theta_d = Vec2<T>(uniform(T(-10), T(10)), uniform(T(-10), T(10)));
      joint.stiffness = Vec2<T>(uniform(T(0), T(100)), uniform(T(0), T(100)));
      const int pick = static_cast<int>(rng() % 3);
      if (pick == 0) {
        ASSERT_EQ(c.set_cartesian_impedance(cart), Status::kOk);
      } else if (pick == 1) {
        ASSERT_EQ(c.set_joint_impedance(joint), Status::kOk);
      } else {
        c.set_idle();
      }
    }
    FingerSensors<T> s;
    const bool clean = (i / 250) % 2 == 0;  // alternate clean stretches and garbage
    for (int m = 0; m < 2; ++m) {
      s.encoder_raw[m] = clean ? static_cast<std::uint32_t>(i * 7 + m) % 16384u
                             : static_cast<std::uint32_t>(rng());
      s.currents[m] = clean ? PhaseValues<T>{uniform(T(-5), T(5)), uniform(T(-5), T(5)),
                                             uniform(T(-5), T(5))}
                            : PhaseValues<T>{current(), current(), current()};
    }
    c.tick(s, &d);
    for (int m = 0; m < 2; ++m) {
      for (T x : {d.motor[m].a, d.motor[m].b, d.motor[m].c}) {
        ASSERT_TRUE(std::isfinite(x)) << "tick " << i;
        ASSERT_GE(x, T(0)) << "tick " << i;
        ASSERT_LE(x, T(1)) << "tick " << i;
      }
    }
  }
}

TEST(Thermal, ANonFiniteEstimateAllowsNoCurrent) {
  // Found by fuzzing: a winding estimate overflowed to NaN made the derated limit NaN, and a
  // NaN limit clamped nothing (a -157 A reference). The limit is 0 there; it never goes below.
  const HandConfig<float> c{};
  EXPECT_EQ(thermal_current_limit(c, std::numeric_limits<float>::quiet_NaN()), 0.0f);
  EXPECT_EQ(thermal_current_limit(c, std::numeric_limits<float>::infinity()),
            thermal_current_limit(c, c.motor.max_temperature));
  EXPECT_EQ(thermal_current_limit(c, c.motor.ambient_temperature), c.motor.max_current);
  for (float t = c.motor.ambient_temperature; t < c.motor.max_temperature + 20.0f; t += 0.5f) {
    const float lim = thermal_current_limit(c, t);
    EXPECT_GE(lim, 0.0f);
    EXPECT_LE(lim, c.motor.max_current);
  }
}

TEST(Thermal, AnUnknownTemperatureHasNoBudget) {
  // Found by fuzzing the client: a telemetry frame carrying the temperature column as NaN (the
  // i16 "unknown" count) gave a budget of +inf, "sustainable forever", for an unknown winding.
  const HandConfig<float> c{};
  EXPECT_TRUE(std::isnan(thermal_budget(c, std::numeric_limits<float>::quiet_NaN())));
  EXPECT_EQ(thermal_budget(c, c.motor.max_temperature), 0.0f);  // derating: none left
  const float cool = thermal_budget(c, c.motor.ambient_temperature);
  EXPECT_TRUE(std::isfinite(cool) && cool > 0.0f);  // the thesis motor cannot hold I_max
  EXPECT_GT(cool, thermal_budget(c, c.motor.ambient_temperature + 20.0f));  // warmer: less
}

}  // namespace
}  // namespace qdd
