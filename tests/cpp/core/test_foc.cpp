// FOC maths (docs/hand.md section 4): Clarke/Park and their inverses, balanced currents in the rotor
// frame, space-vector modulation, the PI with anti-windup, and one closed current loop.
#include "core_testing.hpp"

namespace qdd {
namespace {

using testing::rel_tol;
using testing::uniform;

template <class T>
class FocTest : public ::testing::Test {};
TYPED_TEST_SUITE(FocTest, testing::Scalars);

template <class T>
PhaseValues<T> balanced(T amplitude, T angle) {
  const T k = T(2) * kPi<T> / T(3);
  return {amplitude * std::cos(angle), amplitude * std::cos(angle - k),
          amplitude * std::cos(angle + k)};
}

TYPED_TEST(FocTest, ClarkeAndParkInvertEachOther) {
  using T = TypeParam;
  const T tol = T(8) * rel_tol<T>() * T(10);
  for (int i = 0; i < 500; ++i) {
    const T a = uniform(T(-10), T(10)), b = uniform(T(-10), T(10));
    const PhaseValues<T> p{a, b, -a - b};  // phase currents of a star winding sum to zero
    const PhaseValues<T> back = inverse_clarke(clarke(p));
    EXPECT_NEAR(back.a, p.a, tol);
    EXPECT_NEAR(back.b, p.b, tol);
    EXPECT_NEAR(back.c, p.c, tol);
    const AlphaBeta<T> v{uniform(T(-10), T(10)), uniform(T(-10), T(10))};
    const AlphaBeta<T> v2 = clarke(inverse_clarke(v));
    EXPECT_NEAR(v2.alpha, v.alpha, tol);
    EXPECT_NEAR(v2.beta, v.beta, tol);
    const T th = uniform(T(-20), T(20));
    const AlphaBeta<T> v3 = inverse_park(park(v, th), th);
    EXPECT_NEAR(v3.alpha, v.alpha, tol);
    EXPECT_NEAR(v3.beta, v.beta, tol);
    const DirectQuadrature<T> dq{v.alpha, v.beta};
    const DirectQuadrature<T> dq2 = park(inverse_park(dq, th), th);
    EXPECT_NEAR(dq2.d, dq.d, tol);
    EXPECT_NEAR(dq2.q, dq.q, tol);
  }
}

// Balanced currents of amplitude I, leading the rotor by phi, are the constant vector
// (I cos phi, I sin phi) in the rotor frame, whatever the rotor angle (amplitude-invariant form).
TYPED_TEST(FocTest, BalancedCurrentsGiveConstantDq) {
  using T = TypeParam;
  const T amplitude = T(3.5), phi = T(0.7);
  for (int i = 0; i <= 360; ++i) {
    const T th = T(4) * kPi<T> * T(i) / T(360) - T(1);
    const AlphaBeta<T> ab = clarke(balanced(amplitude, th + phi));
    EXPECT_NEAR(std::hypot(ab.alpha, ab.beta), amplitude, T(16) * rel_tol<T>() * amplitude);
    const DirectQuadrature<T> dq = park(ab, th);
    EXPECT_NEAR(dq.d, amplitude * std::cos(phi), T(64) * rel_tol<T>() * amplitude);
    EXPECT_NEAR(dq.q, amplitude * std::sin(phi), T(64) * rel_tol<T>() * amplitude);
  }
}

// SVPWM: duties within [0, 1] whose line-to-line voltages are those of the requested vector;
// a vector beyond the hexagon's circle is scaled onto it with its angle kept.
TYPED_TEST(FocTest, SvpwmDutiesReproduceLineToLineVoltages) {
  using T = TypeParam;
  const T v_bus = T(12);
  const T limit = svpwm_linear_limit(v_bus);
  EXPECT_NEAR(limit, v_bus / std::sqrt(T(3)), rel_tol<T>() * v_bus);
  const T tol = T(16) * rel_tol<T>() * v_bus;
  for (int i = 0; i < 2000; ++i) {
    const T ang = uniform(-kPi<T>, kPi<T>);
    const T mag = i < 1000 ? uniform(T(0), limit) : uniform(limit, T(3) * limit);
    const AlphaBeta<T> v{mag * std::cos(ang), mag * std::sin(ang)};
    PhaseValues<T> d;
    ASSERT_EQ(svpwm(v, v_bus, &d), Status::kOk);
    for (T x : {d.a, d.b, d.c}) {
      EXPECT_GE(x, T(0));
      EXPECT_LE(x, T(1));
    }
    const T scale = mag > limit ? limit / mag : T(1);
    const PhaseValues<T> want = inverse_clarke(AlphaBeta<T>{v.alpha * scale, v.beta * scale});
    EXPECT_NEAR((d.a - d.b) * v_bus, want.a - want.b, tol);
    EXPECT_NEAR((d.b - d.c) * v_bus, want.b - want.c, tol);
    EXPECT_NEAR((d.c - d.a) * v_bus, want.c - want.a, tol);
    // And what the bridge applies, seen back in the stationary frame, is the (scaled) vector.
    const AlphaBeta<T> applied = clarke(phase_voltages(d, v_bus));
    EXPECT_NEAR(applied.alpha, v.alpha * scale, tol);
    EXPECT_NEAR(applied.beta, v.beta * scale, tol);
  }
  // Zero voltage is all phases at half duty; the circle's edge uses the whole bus.
  PhaseValues<T> d;
  ASSERT_EQ(svpwm(AlphaBeta<T>{T(0), T(0)}, v_bus, &d), Status::kOk);
  EXPECT_NEAR(d.a, T(0.5), rel_tol<T>());
  EXPECT_NEAR(d.b, T(0.5), rel_tol<T>());
  ASSERT_EQ(svpwm(AlphaBeta<T>{limit * std::cos(kPi<T> / T(6)), limit * std::sin(kPi<T> / T(6))},
                  v_bus, &d),
            Status::kOk);
  EXPECT_NEAR(std::fmax(d.a, std::fmax(d.b, d.c)) - std::fmin(d.a, std::fmin(d.b, d.c)), T(1),
              T(16) * rel_tol<T>());
}

TYPED_TEST(FocTest, SvpwmRejectsBadInputAndLeavesDutiesUntouched) {
  using T = TypeParam;
  PhaseValues<T> d{T(0.1), T(0.2), T(0.3)};
  EXPECT_EQ(svpwm(AlphaBeta<T>{T(1), T(0)}, T(0), &d), Status::kNotPositive);
  EXPECT_EQ(svpwm(AlphaBeta<T>{T(1), T(0)}, std::numeric_limits<T>::quiet_NaN(), &d),
            Status::kNotFinite);
  EXPECT_EQ(svpwm(AlphaBeta<T>{std::numeric_limits<T>::infinity(), T(0)}, T(12), &d),
            Status::kNotFinite);
  EXPECT_EQ(d.a, T(0.1));
  EXPECT_EQ(d.b, T(0.2));
  EXPECT_EQ(d.c, T(0.3));
}

TYPED_TEST(FocTest, PiIsExactInItsLinearRange) {
  using T = TypeParam;
  const PiConfig<T> cfg{T(0.5), T(20), T(100)};
  ASSERT_EQ(cfg.check(), Status::kOk);
  PiState<T> st;
  const T dt = T(1e-3);
  T integral = T(0);
  for (int i = 0; i < 50; ++i) {
    const T e = std::sin(T(0.3) * T(i));
    integral += T(20) * e * dt;
    EXPECT_NEAR(pi_step(cfg, st, e, dt, cfg.limit), T(0.5) * e + integral, T(64) * rel_tol<T>());
  }
}

// A long positive error saturates the output at the limit without winding the integrator past
// it; when the error turns negative the output leaves the limit on the very next step.
TYPED_TEST(FocTest, PiSaturatesAndRecoversWithoutWindup) {
  using T = TypeParam;
  const PiConfig<T> cfg{T(0.2), T(400), T(6)};
  PiState<T> st;
  const T dt = T(2e-4);
  T out = T(0);
  for (int i = 0; i < 5000; ++i) out = pi_step(cfg, st, T(10), dt, cfg.limit);  // 1 s of +10 A
  EXPECT_EQ(out, T(6));
  EXPECT_LE(st.integral, T(6));  // an unguarded integrator would hold 400 * 10 * 1 = 4000 V
  out = pi_step(cfg, st, T(-0.5), dt, cfg.limit);
  EXPECT_LT(out, T(6));
  // A smaller dynamic limit (what the d axis leaves to q) also bounds output and integrator.
  for (int i = 0; i < 100; ++i) out = pi_step(cfg, st, T(10), dt, T(2));
  EXPECT_EQ(out, T(2));
  EXPECT_LE(std::abs(st.integral), T(2));
  for (int i = 0; i < 100; ++i) out = pi_step(cfg, st, T(-10), dt, cfg.limit);
  EXPECT_EQ(out, T(-6));
  EXPECT_GE(st.integral, T(-6));
}

TYPED_TEST(FocTest, PiConfigIsValidated) {
  using T = TypeParam;
  EXPECT_EQ((PiConfig<T>{T(-1), T(0), T(1)}.check()), Status::kNegative);
  EXPECT_EQ((PiConfig<T>{T(1), std::numeric_limits<T>::quiet_NaN(), T(1)}.check()),
            Status::kNotFinite);
  EXPECT_EQ((PiConfig<T>{T(1), T(1), T(0)}.check()), Status::kNotPositive);
  FocConfig<T> f;
  EXPECT_EQ(f.check(), Status::kOk);
  f.direction = T(0.5);
  EXPECT_EQ(f.check(), Status::kOutOfRange);
  f.direction = T(-1);
  f.pole_pairs = T(0);
  EXPECT_EQ(f.check(), Status::kNotPositive);
}

TYPED_TEST(FocTest, ElectricalAngleFollowsPolePairsAndDirection) {
  using T = TypeParam;
  FocConfig<T> f;  // 7 pole pairs
  f.electrical_offset = T(0.3);
  const T mech = T(0.1);
  EXPECT_NEAR(f.electrical_angle(mech), T(0.7) - T(0.3), T(8) * rel_tol<T>());
  f.direction = T(-1);
  EXPECT_NEAR(f.electrical_angle(mech), T(2) * kPi<T> - T(1.0), T(8) * rel_tol<T>());
  const T e = f.electrical_angle(T(123.4));
  EXPECT_GE(e, T(0));
  EXPECT_LT(e, T(2) * kPi<T>);
}

// Closes one current loop on a standing motor: a star-connected R-L winding fed by the phase
// voltages the duties make. The PI must bring i_q to its reference and hold i_d at zero.
TYPED_TEST(FocTest, CurrentLoopTracksOnAnRlWinding) {
  using T = TypeParam;
  const T r = T(0.2), l = T(80e-6), dt = T(2e-4);
  FocConfig<T> cfg;
  cfg.pi_q = {T(0.15), T(400), svpwm_linear_limit(cfg.bus_voltage)};
  cfg.pi_d = cfg.pi_q;
  FocState<T> st;
  const T theta_mech = T(0.37);
  const T theta_e = cfg.electrical_angle(theta_mech);
  const T iq_ref = T(4);
  AlphaBeta<T> i{T(0), T(0)};  // winding current, stationary frame (A)
  for (int k = 0; k < 200; ++k) {  // 40 ms = 100 time constants L/R
    PhaseValues<T> d;
    ASSERT_EQ(foc_step(cfg, st, inverse_clarke(i), theta_mech, iq_ref, dt, &d), Status::kOk);
    const AlphaBeta<T> v = clarke(phase_voltages(d, cfg.bus_voltage));
    const int sub = 40;  // the winding integrates finely between two PWM updates
    for (int s = 0; s < sub; ++s) {
      i.alpha += (dt / T(sub)) * (v.alpha - r * i.alpha) / l;
      i.beta += (dt / T(sub)) * (v.beta - r * i.beta) / l;
    }
  }
  const DirectQuadrature<T> dq = park(i, theta_e);
  EXPECT_NEAR(dq.q, iq_ref, T(0.02) * iq_ref);  // a PI leaves no steady-state error
  EXPECT_NEAR(dq.d, T(0), T(0.02) * iq_ref);
  EXPECT_NEAR(st.voltage.q, r * iq_ref, T(0.05));  // at rest the winding only needs R i
}

TYPED_TEST(FocTest, FocStepRejectsNonFiniteInputWithZeroVoltage) {
  using T = TypeParam;
  FocConfig<T> cfg;
  FocState<T> st;
  PhaseValues<T> d{T(0), T(1), T(0)};
  const T nan = std::numeric_limits<T>::quiet_NaN();
  EXPECT_EQ(foc_step(cfg, st, PhaseValues<T>{nan, T(0), T(0)}, T(0), T(1), T(2e-4), &d),
            Status::kNotFinite);
  EXPECT_EQ(d.a, T(0.5));
  EXPECT_EQ(d.b, T(0.5));
  EXPECT_EQ(d.c, T(0.5));
  EXPECT_EQ(foc_step(cfg, st, PhaseValues<T>{}, std::numeric_limits<T>::infinity(), T(1), T(2e-4),
                     &d),
            Status::kNotFinite);
  EXPECT_EQ(foc_step(cfg, st, PhaseValues<T>{}, T(0), nan, T(2e-4), &d), Status::kNotFinite);
  EXPECT_EQ(foc_step(cfg, st, PhaseValues<T>{}, T(0), T(1), T(0), &d), Status::kNotPositive);
  EXPECT_EQ(d.a, T(0.5));
  EXPECT_EQ(st.pi_q.integral, T(0));  // nothing integrated from a rejected step
}

TYPED_TEST(FocTest, WithoutIdControlUdIsZero) {
  using T = TypeParam;
  FocConfig<T> cfg;
  cfg.id_control = false;
  FocState<T> st;
  PhaseValues<T> d;
  const PhaseValues<T> currents = balanced(T(2), T(1.0));  // a current with a d component
  ASSERT_EQ(foc_step(cfg, st, currents, T(0.2), T(1), T(2e-4), &d), Status::kOk);
  EXPECT_EQ(st.voltage.d, T(0));
  cfg.id_control = true;
  ASSERT_EQ(foc_step(cfg, st, currents, T(0.2), T(1), T(2e-4), &d), Status::kOk);
  EXPECT_NE(st.voltage.d, T(0));
  EXPECT_LE(std::hypot(st.voltage.d, st.voltage.q),
            svpwm_linear_limit(cfg.bus_voltage) * (T(1) + rel_tol<T>()));
}

}  // namespace
}  // namespace qdd
