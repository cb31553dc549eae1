// Joint-space and Cartesian impedance (docs/hand.md section 4): torques for known states, the tau*
// special case exactly at its threshold, the per-axis force limit, and command validation.
#include "core_testing.hpp"

namespace qdd {
namespace {

using testing::rel_tol;
using testing::uniform;
using testing::uniform2;

template <class T>
class ImpedanceTest : public ::testing::Test {};
TYPED_TEST_SUITE(ImpedanceTest, testing::Scalars);

TYPED_TEST(ImpedanceTest, JointTorqueForAKnownState) {
  using T = TypeParam;
  JointImpedanceCommand<T> cmd;
  cmd.theta_d = Vec2<T>(T(1.0), T(0.5));
  cmd.stiffness = Vec2<T>(T(2), T(3));
  cmd.damping = Vec2<T>(T(0.1), T(0.2));
  ASSERT_EQ(cmd.check(), Status::kOk);
  const Vec2<T> tau =
      joint_impedance_torque(cmd, Vec2<T>(T(0.8), T(0.7)), Vec2<T>(T(0.5), T(-1)));
  // 2 (1.0 - 0.8) - 0.1 (0.5) = 0.35;  3 (0.5 - 0.7) - 0.2 (-1) = -0.4
  EXPECT_NEAR(tau[0], T(0.35), rel_tol<T>());
  EXPECT_NEAR(tau[1], T(-0.4), rel_tol<T>());
  // At the set point and at rest a spring-damper exerts nothing.
  EXPECT_EQ(joint_impedance_torque(cmd, cmd.theta_d, Vec2<T>(T(0), T(0))), Vec2<T>(T(0), T(0)));
}

// tau = J^T (Kx (x_d - x) - Bx x_dot) with the Jacobian written out for this pose.
TYPED_TEST(ImpedanceTest, CartesianTorqueForAKnownState) {
  using T = TypeParam;
  const Finger2R<T> f;
  const T l1 = T(0.055), l2 = T(0.045);
  const Vec2<T> theta(T(0.9), T(0.8));
  const Vec2<T> theta_dot(T(0.3), T(-0.2));
  CartesianImpedanceCommand<T> cmd;
  cmd.x_d = f.forward(theta) + Vec2<T>(T(0.01), T(-0.02));
  cmd.stiffness = Vec2<T>(T(100), T(200));
  cmd.damping = Vec2<T>(T(2), T(3));
  SpecialCase<T> special;
  ASSERT_EQ(cmd.check(), Status::kOk);
  const CartesianOutput<T> out = cartesian_impedance_torque(f, cmd, special, theta, theta_dot);
  const T s1 = std::sin(theta[0]), c1 = std::cos(theta[0]);
  const T s12 = std::sin(theta[0] + theta[1]), c12 = std::cos(theta[0] + theta[1]);
  const T xd = (-l1 * s1 - l2 * s12) * theta_dot[0] - l2 * s12 * theta_dot[1];
  const T yd = (l1 * c1 + l2 * c12) * theta_dot[0] + l2 * c12 * theta_dot[1];
  const T fx = T(100) * T(0.01) - T(2) * xd;
  const T fy = T(200) * T(-0.02) - T(3) * yd;
  EXPECT_NEAR(out.force[0], fx, T(4) * rel_tol<T>());
  EXPECT_NEAR(out.force[1], fy, T(4) * rel_tol<T>());
  EXPECT_NEAR(out.tau_joint[0], (-l1 * s1 - l2 * s12) * fx + (l1 * c1 + l2 * c12) * fy,
              rel_tol<T>());
  EXPECT_NEAR(out.tau_joint[1], -l2 * s12 * fx + l2 * c12 * fy, rel_tol<T>());
  EXPECT_FALSE(out.special_case_active);
  EXPECT_FALSE(out.force_limited);
}

// The pressing-a-scale situation of R3: a tip held below its set point by dy pushes with
// ky * dy along Y whatever the pose.
TYPED_TEST(ImpedanceTest, CartesianSpringForceIsStiffnessTimesDisplacement) {
  using T = TypeParam;
  const Finger2R<T> f;
  SpecialCase<T> special;
  special.enabled = false;
  for (int i = 0; i < 100; ++i) {
    const Vec2<T> theta(uniform(T(0.3), T(2.5)), uniform(T(0.2), T(2.0)));
    CartesianImpedanceCommand<T> cmd;
    const Vec2<T> d = uniform2(T(-0.03), T(0.03));
    cmd.x_d = f.forward(theta) + d;
    cmd.stiffness = uniform2(T(0), T(500));
    const CartesianOutput<T> out =
        cartesian_impedance_torque(f, cmd, special, theta, Vec2<T>(T(0), T(0)));
    EXPECT_NEAR(out.force[0], cmd.stiffness[0] * d[0], T(8) * rel_tol<T>() * T(500) * T(0.03));
    EXPECT_NEAR(out.force[1], cmd.stiffness[1] * d[1], T(8) * rel_tol<T>() * T(500) * T(0.03));
  }
}

TYPED_TEST(ImpedanceTest, SpecialCaseEngagesExactlyBelowItsThreshold) {
  using T = TypeParam;
  const Finger2R<T> f;
  CartesianImpedanceCommand<T> cmd;
  cmd.x_d = Vec2<T>(T(0.02), T(0.08));
  cmd.stiffness = Vec2<T>(T(200), T(200));
  SpecialCase<T> special;  // threshold 0.05 rad, tau* = 0.03 N m
  ASSERT_EQ(special.check(), Status::kOk);
  const Vec2<T> rest(T(0), T(0));
  const Vec2<T> at(T(1.0), special.theta2_threshold);
  const Vec2<T> below(T(1.0), std::nextafter(special.theta2_threshold, T(-1)));
  const CartesianOutput<T> o_at = cartesian_impedance_torque(f, cmd, special, at, rest);
  const CartesianOutput<T> o_below = cartesian_impedance_torque(f, cmd, special, below, rest);
  EXPECT_FALSE(o_at.special_case_active);
  EXPECT_NE(o_at.tau_joint[1], special.tau_star);
  EXPECT_TRUE(o_below.special_case_active);
  EXPECT_EQ(o_below.tau_joint[1], special.tau_star);
  // Joint 1 keeps its impedance torque (the special case only replaces joint 2).
  EXPECT_NEAR(o_below.tau_joint[0], o_at.tau_joint[0], T(1e-3) * std::abs(o_at.tau_joint[0]));
  // Deep in the wrong branch the same constant torque applies; disabled, the law is untouched.
  const Vec2<T> wrong(T(1.0), T(-0.8));
  EXPECT_EQ(cartesian_impedance_torque(f, cmd, special, wrong, rest).tau_joint[1],
            special.tau_star);
  special.enabled = false;
  const CartesianOutput<T> off = cartesian_impedance_torque(f, cmd, special, wrong, rest);
  EXPECT_FALSE(off.special_case_active);
  EXPECT_NEAR(off.tau_joint[1], (f.jacobian(wrong).transpose() * off.force)[1], rel_tol<T>());
}

TYPED_TEST(ImpedanceTest, ForceLimitIsNeverExceeded) {
  using T = TypeParam;
  const Finger2R<T> f;
  SpecialCase<T> special;
  special.enabled = false;
  int n_limited = 0, n_free = 0;
  for (int i = 0; i < 2000; ++i) {
    CartesianImpedanceCommand<T> cmd;
    cmd.x_d = uniform2(T(-0.1), T(0.1));
    cmd.stiffness = uniform2(T(0), T(300));
    cmd.damping = uniform2(T(0), T(5));
    cmd.force_limit = uniform2(T(0), T(20));
    if (i % 10 == 0) cmd.force_limit[i % 20 == 0 ? 0 : 1] = T(0);
    ASSERT_EQ(cmd.check(), Status::kOk);
    const Vec2<T> theta = uniform2(T(-3), T(3));
    const Vec2<T> theta_dot = uniform2(T(-10), T(10));
    const CartesianOutput<T> out = cartesian_impedance_torque(f, cmd, special, theta, theta_dot);
    const Vec2<T> x_dot = f.jacobian(theta) * theta_dot;
    const Vec2<T> spring = cmd.stiffness.cwiseProduct(cmd.x_d - f.forward(theta));
    const Vec2<T> damper = cmd.damping.cwiseProduct(x_dot);
    const Vec2<T> raw = spring - damper;
    bool any = false;
    for (int k = 0; k < 2; ++k) {
      const T lim = cmd.force_limit[k];
      EXPECT_LE(std::abs(out.force[k]), lim);
      if (std::abs(spring[k]) <= lim && std::abs(raw[k]) <= lim) {
        EXPECT_NEAR(out.force[k], raw[k], T(16) * rel_tol<T>() * (std::abs(raw[k]) + T(1)));
      } else {
        any = true;  // the spring is capped first, then the spring-damper sum
        const T capped = std::max(-lim, std::min(lim, spring[k]));
        const T want = std::max(-lim, std::min(lim, capped - damper[k]));
        EXPECT_NEAR(out.force[k], want, T(16) * rel_tol<T>() * (std::abs(want) + T(1)));
      }
    }
    EXPECT_EQ(out.force_limited, any);
    (any ? n_limited : n_free) += 1;
    // The torque is the transpose-Jacobian map of the limited force.
    EXPECT_LT((out.tau_joint - f.jacobian(theta).transpose() * out.force).norm(),
              T(16) * rel_tol<T>() * (out.force.norm() + T(1)) * T(0.1));
  }
  EXPECT_GT(n_limited, 100);  // both regimes were exercised
  EXPECT_GT(n_free, 100);
}

// A force-limited finger closing on an object: the spring saturates at the limit, but the
// damping still brakes it (F = limit - b v while it moves toward x_d), and the sum never
// exceeds the limit when it moves the other way.
TYPED_TEST(ImpedanceTest, DampingStillActsWhileTheSpringIsAtTheLimit) {
  using T = TypeParam;
  const Finger2R<T> f;
  SpecialCase<T> special;
  special.enabled = false;
  const Vec2<T> theta(T(1.2), T(1.0));
  const Vec2<T> x = f.forward(theta);
  CartesianImpedanceCommand<T> cmd;
  cmd.x_d = x + Vec2<T>(T(0.03), T(0));  // 30 mm ahead in X: 400 N/m x 0.03 m = 12 N >> 1.5 N
  cmd.stiffness = Vec2<T>(T(400), T(0));
  cmd.damping = Vec2<T>(T(20), T(0));
  cmd.force_limit = Vec2<T>(T(1.5), std::numeric_limits<T>::infinity());
  ASSERT_EQ(cmd.check(), Status::kOk);
  const Mat2<T> j = f.jacobian(theta);
  for (T v : {T(0), T(0.02), T(0.05), T(-0.05)}) {  // fingertip X speed (m/s)
    const T det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);  // theta_dot = J^-1 (v, 0)
    const Vec2<T> theta_dot = Vec2<T>(j(1, 1) * v, -j(1, 0) * v) / det;
    const CartesianOutput<T> out = cartesian_impedance_torque(f, cmd, special, theta, theta_dot);
    const T want = std::min(T(1.5), T(1.5) - T(20) * v);  // braking, or capped
    EXPECT_NEAR(out.force[0], want, T(1e-3)) << "v " << v;
    EXPECT_TRUE(out.force_limited);
  }
}

TYPED_TEST(ImpedanceTest, InfiniteForceLimitMeansNone) {
  using T = TypeParam;
  const Finger2R<T> f;
  CartesianImpedanceCommand<T> cmd;  // default limit: +inf on both axes
  cmd.x_d = Vec2<T>(T(0.5), T(-0.5));
  cmd.stiffness = Vec2<T>(T(1e4), T(1e4));
  ASSERT_EQ(cmd.check(), Status::kOk);
  const CartesianOutput<T> out = cartesian_impedance_torque(
      f, cmd, SpecialCase<T>{}, Vec2<T>(T(1), T(1)), Vec2<T>(T(0), T(0)));
  EXPECT_FALSE(out.force_limited);
  EXPECT_GT(std::abs(out.force[0]), T(1000));
}

TYPED_TEST(ImpedanceTest, CommandsValidateGainsAndTargets) {
  using T = TypeParam;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  JointImpedanceCommand<T> j;
  EXPECT_EQ(j.check(), Status::kOk);
  j.stiffness[1] = T(-1);
  EXPECT_EQ(j.check(), Status::kNegative);
  j.stiffness[1] = inf;
  EXPECT_EQ(j.check(), Status::kNotFinite);
  j.stiffness[1] = T(1);
  j.damping[0] = nan;
  EXPECT_EQ(j.check(), Status::kNotFinite);
  j.damping[0] = T(-1e-9);
  EXPECT_EQ(j.check(), Status::kNegative);
  j.damping[0] = T(0);
  j.theta_d[0] = inf;
  EXPECT_EQ(j.check(), Status::kNotFinite);

  CartesianImpedanceCommand<T> c;
  EXPECT_EQ(c.check(), Status::kOk);
  c.x_d[1] = nan;
  EXPECT_EQ(c.check(), Status::kNotFinite);
  c.x_d[1] = T(0.06);
  c.stiffness[0] = T(-100);
  EXPECT_EQ(c.check(), Status::kNegative);
  c.stiffness[0] = T(100);
  c.damping[1] = inf;
  EXPECT_EQ(c.check(), Status::kNotFinite);
  c.damping[1] = T(1);
  c.force_limit[0] = nan;
  EXPECT_EQ(c.check(), Status::kNotFinite);
  c.force_limit[0] = T(-1);
  EXPECT_EQ(c.check(), Status::kNegative);
  c.force_limit[0] = T(0);  // zero force: allowed (the finger just yields)
  EXPECT_EQ(c.check(), Status::kOk);

  SpecialCase<T> s;
  EXPECT_EQ(s.check(), Status::kOk);
  s.tau_star = T(-0.01);
  EXPECT_EQ(s.check(), Status::kNegative);
  s.tau_star = T(0.01);
  s.theta2_threshold = nan;
  EXPECT_EQ(s.check(), Status::kNotFinite);
}

}  // namespace
}  // namespace qdd
