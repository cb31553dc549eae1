// The belt + bevel differential (docs/hand.md section 3): the gear matrix, its inverse, round trips,
// and the power balance tau_q^T q_dot = tau_theta^T theta_dot that the thesis's printed torque
// map breaks.
#include "core_testing.hpp"

namespace qdd {
namespace {

using testing::rel_tol;
using testing::uniform;
using testing::uniform2;

template <class T>
class TransmissionTest : public ::testing::Test {};
TYPED_TEST_SUITE(TransmissionTest, testing::Scalars);

TYPED_TEST(TransmissionTest, GearMatrixIsTheSpecFormula) {
  using T = TypeParam;
  Transmission<T> tr;
  ASSERT_EQ(Transmission<T>::create(T(2.57), T(1.5), &tr), Status::kOk);
  const T n1 = T(2.57), n2 = T(1.5);
  const Mat2<T>& g = tr.joint_from_motor();
  const T tol = rel_tol<T>();
  EXPECT_NEAR(g(0, 0), T(1) / (T(2) * n1), tol);
  EXPECT_NEAR(g(0, 1), -T(1) / (T(2) * n1), tol);
  EXPECT_NEAR(g(1, 0), T(1) / (T(2) * n1 * n2), tol);
  EXPECT_NEAR(g(1, 1), T(1) / (T(2) * n1 * n2), tol);
  const Mat2<T> eye = g * tr.motor_from_joint();
  EXPECT_NEAR(eye(0, 0), T(1), tol);
  EXPECT_NEAR(eye(1, 1), T(1), tol);
  EXPECT_NEAR(eye(0, 1), T(0), tol);
  EXPECT_NEAR(eye(1, 0), T(0), tol);
}

TYPED_TEST(TransmissionTest, DefaultIsTheThesisTransmission) {
  using T = TypeParam;
  const Transmission<T> tr;
  EXPECT_EQ(tr.n1(), T(2.57));
  EXPECT_EQ(tr.n2(), T(1));
}

TYPED_TEST(TransmissionTest, AnglesAndVelocitiesRoundTrip) {
  using T = TypeParam;
  Transmission<T> tr;
  for (int i = 0; i < 200; ++i) {
    ASSERT_EQ(Transmission<T>::create(uniform(T(0.5), T(10)), uniform(T(0.5), T(3)), &tr),
              Status::kOk);
    const Vec2<T> theta = uniform2(T(-3), T(3));
    const Vec2<T> q = tr.motor_angles(theta);
    const T scale = q.cwiseAbs().maxCoeff() + T(1);
    EXPECT_LT((tr.joint_angles(q) - theta).norm(), rel_tol<T>() * scale);
    const Vec2<T> q_dot = uniform2(T(-50), T(50));
    EXPECT_LT((tr.motor_velocities(tr.joint_velocities(q_dot)) - q_dot).norm(),
              rel_tol<T>() * T(50));
    const Vec2<T> tau = uniform2(T(-1), T(1));
    EXPECT_LT((tr.joint_torques(tr.motor_torques(tau)) - tau).norm(), rel_tol<T>());
  }
}

// Virtual work: the motors' power equals the joints' power for any torques and velocities.
TYPED_TEST(TransmissionTest, PowerBalanceOnRandomDraws) {
  using T = TypeParam;
  Transmission<T> tr;
  for (int i = 0; i < 500; ++i) {
    ASSERT_EQ(Transmission<T>::create(uniform(T(0.5), T(10)), uniform(T(0.5), T(3)), &tr),
              Status::kOk);
    const Vec2<T> tau_joint = uniform2(T(-2), T(2));
    const Vec2<T> q_dot = uniform2(T(-100), T(100));
    const T p_motor = tr.motor_torques(tau_joint).dot(q_dot);
    const T p_joint = tau_joint.dot(tr.joint_velocities(q_dot));
    // |p| is bounded by |tau||q_dot| times the largest gear entry (<= 1), hence the scale.
    EXPECT_NEAR(p_motor, p_joint, rel_tol<T>() * tau_joint.norm() * q_dot.norm());
    const Vec2<T> tau_motor = uniform2(T(-0.2), T(0.2));
    const Vec2<T> theta_dot = uniform2(T(-5), T(5));
    EXPECT_NEAR(tau_motor.dot(tr.motor_velocities(theta_dot)),
                tr.joint_torques(tau_motor).dot(theta_dot),
                rel_tol<T>() * tau_motor.norm() * theta_dot.norm() * T(60));
  }
}

// The differential's physics: motors turning together drive joint 2 only, motors turning
// against each other drive joint 1 only, each through the full reduction of both motors.
TYPED_TEST(TransmissionTest, CommonAndDifferentialModes) {
  using T = TypeParam;
  Transmission<T> tr;
  const T n1 = T(2.57), n2 = T(1.2), tau = T(0.1);
  ASSERT_EQ(Transmission<T>::create(n1, n2, &tr), Status::kOk);
  const Vec2<T> common = tr.joint_torques(Vec2<T>(tau, tau));
  EXPECT_NEAR(common[0], T(0), rel_tol<T>());
  EXPECT_NEAR(common[1], T(2) * n1 * n2 * tau, rel_tol<T>());
  const Vec2<T> diff = tr.joint_torques(Vec2<T>(tau, -tau));
  EXPECT_NEAR(diff[0], T(2) * n1 * tau, rel_tol<T>());
  EXPECT_NEAR(diff[1], T(0), rel_tol<T>());
  // The thesis's printed map (1/n1)[[1,1],[-1,1]] tau_theta = 2 G^T tau_theta would ask for
  // twice these motor torques; the power-consistent map asks for half of that.
  const Vec2<T> tau_q = tr.motor_torques(Vec2<T>(T(1), T(0)));
  EXPECT_NEAR(tau_q[0], T(1) / (T(2) * n1), rel_tol<T>());
  EXPECT_NEAR(tau_q[1], -T(1) / (T(2) * n1), rel_tol<T>());
}

TYPED_TEST(TransmissionTest, ReflectedInertiaIsDiagonal) {
  using T = TypeParam;
  Transmission<T> tr;
  const T n1 = T(2.57), n2 = T(1.3), j = T(3e-5);
  ASSERT_EQ(Transmission<T>::create(n1, n2, &tr), Status::kOk);
  const Mat2<T> m = tr.reflected_inertia(j);
  EXPECT_NEAR(m(0, 0), T(2) * n1 * n1 * j, rel_tol<T>() * m(0, 0));
  EXPECT_NEAR(m(1, 1), T(2) * n1 * n1 * n2 * n2 * j, rel_tol<T>() * m(1, 1));
  EXPECT_NEAR(m(0, 1), T(0), rel_tol<T>() * m(0, 0));
  EXPECT_NEAR(m(1, 0), T(0), rel_tol<T>() * m(0, 0));
}

TYPED_TEST(TransmissionTest, CreateRejectsBadRatiosAndLeavesOutputUntouched) {
  using T = TypeParam;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  Transmission<T> tr;
  ASSERT_EQ(Transmission<T>::create(T(3), T(2), &tr), Status::kOk);
  EXPECT_EQ(Transmission<T>::create(nan, T(1), &tr), Status::kNotFinite);
  EXPECT_EQ(Transmission<T>::create(T(1), inf, &tr), Status::kNotFinite);
  EXPECT_EQ(Transmission<T>::create(T(0), T(1), &tr), Status::kNotPositive);
  EXPECT_EQ(Transmission<T>::create(T(1), T(-2), &tr), Status::kNotPositive);
  EXPECT_EQ(tr.n1(), T(3));
  EXPECT_EQ(tr.n2(), T(2));
}

}  // namespace
}  // namespace qdd
