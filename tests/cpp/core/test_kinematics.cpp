// Planar 2R finger kinematics and the hand frame (docs/hand.md section 3): forward kinematics at known
// poses, the Jacobian against finite differences, the inverse over the whole workspace, limits,
// workspace sampling and the mirrored two-finger hand frame.
#include <vector>

#include "core_testing.hpp"

namespace qdd {
namespace {

using testing::rel_tol;
using testing::str;
using testing::uniform;
using testing::uniform2;

template <class T>
class KinematicsTest : public ::testing::Test {};
TYPED_TEST_SUITE(KinematicsTest, testing::Scalars);

// Position tolerance (m): rounding of a few trigonometric terms of size l1 + l2 ~ 0.1 m.
template <class T>
T pos_tol() {
  return rel_tol<T>() * T(0.1);
}

TYPED_TEST(KinematicsTest, ForwardAtKnownPoses) {
  using T = TypeParam;
  const Finger2R<T> f;  // l1 = 55 mm, l2 = 45 mm
  const T h = kPi<T> / T(2);
  EXPECT_LT((f.forward(Vec2<T>(T(0), T(0))) - Vec2<T>(T(0.1), T(0))).norm(), pos_tol<T>());
  EXPECT_LT((f.forward(Vec2<T>(h, T(0))) - Vec2<T>(T(0), T(0.1))).norm(), pos_tol<T>());
  EXPECT_LT((f.forward(Vec2<T>(T(0), h)) - Vec2<T>(T(0.055), T(0.045))).norm(), pos_tol<T>());
  EXPECT_LT((f.forward(Vec2<T>(h, h)) - Vec2<T>(T(-0.045), T(0.055))).norm(), pos_tol<T>());
  EXPECT_LT((f.elbow(Vec2<T>(h, T(1))) - Vec2<T>(T(0), T(0.055))).norm(), pos_tol<T>());
}

TYPED_TEST(KinematicsTest, JacobianMatchesFiniteDifferences) {
  using T = TypeParam;
  const Finger2R<T> f;
  const Finger2R<double> ref;  // the difference quotient is taken in double in both cases
  const double h = 1e-6;
  for (int i = 0; i < 200; ++i) {
    const Vec2<T> theta = uniform2(T(-3), T(3));
    const Mat2<T> j = f.jacobian(theta);
    const Vec2<double> th = theta.template cast<double>();
    for (int k = 0; k < 2; ++k) {
      Vec2<double> dp = th, dm = th;
      dp[k] += h;
      dm[k] -= h;
      const Vec2<double> col = (ref.forward(dp) - ref.forward(dm)) / (2 * h);
      // Central difference error ~ h^2 (l1 + l2) / 6, far below the scalar's own rounding.
      EXPECT_NEAR(static_cast<double>(j(0, k)), col[0], static_cast<double>(pos_tol<T>()) + 1e-9);
      EXPECT_NEAR(static_cast<double>(j(1, k)), col[1], static_cast<double>(pos_tol<T>()) + 1e-9);
    }
  }
}

// Every pose inside the limits maps to a target that inverse() solves inside the limits and
// that forward() reproduces; targets reached with theta2 > 0 come back on that branch.
TYPED_TEST(KinematicsTest, InverseRoundTripOverTheWholeWorkspace) {
  using T = TypeParam;
  const Finger2R<T> f;
  const JointLimits<T>& lim = f.limits();
  const int n = 61;
  int on_preferred = 0;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      const Vec2<T> theta(lim.lower[0] + (lim.upper[0] - lim.lower[0]) * T(a) / T(n - 1),
                          lim.lower[1] + (lim.upper[1] - lim.lower[1]) * T(b) / T(n - 1));
      const Vec2<T> x = f.forward(theta);
      Vec2<T> sol(T(0), T(0));
      ASSERT_EQ(f.inverse(x, &sol), Status::kOk) << "theta = " << str(theta);
      EXPECT_TRUE(lim.contains(sol)) << "theta = " << str(theta);
      EXPECT_LT((f.forward(sol) - x).norm(), T(4) * pos_tol<T>()) << str(theta);
      // Away from the straight finger (theta2 = 0, where both branches meet and acos loses
      // half its digits) a theta2 > 0 pose must come back unchanged.
      if (theta[1] > T(0.05)) {
        EXPECT_NEAR(sol[0], theta[0], T(100) * rel_tol<T>()) << str(theta);
        EXPECT_NEAR(sol[1], theta[1], T(100) * rel_tol<T>()) << str(theta);
        ++on_preferred;
      }
      if (sol[1] < T(0)) {
        // The theta2 < 0 branch is only chosen when the theta2 > 0 pose violates the limits.
        const T c2 = std::cos(sol[1]);
        const T t2 = -sol[1];
        const T t1 = std::atan2(x[1], x[0]) - std::atan2(f.l2() * std::sin(t2), f.l1() + f.l2() * c2);
        const T slack = Finger2R<T>::limit_slack();
        auto near_limits = [&](T u, T w) {
          return u >= lim.lower[0] - slack && u <= lim.upper[0] + slack &&
                 w >= lim.lower[1] - slack && w <= lim.upper[1] + slack;
        };
        const bool fits = near_limits(t1, t2) || near_limits(t1 + T(2) * kPi<T>, t2) ||
                          near_limits(t1 - T(2) * kPi<T>, t2);
        EXPECT_FALSE(fits) << "preferred branch was available for theta = " << str(theta);
      }
    }
  }
  EXPECT_GT(on_preferred, n * n / 3);
}

// theta1 past pi: the target lies behind the base and below its axis; atan2 alone would put
// theta1 near -3.3 rad, which is the same pose as the in-limit 2.98 rad.
TYPED_TEST(KinematicsTest, InverseFindsThetaOnePastPi) {
  using T = TypeParam;
  const Finger2R<T> f;
  const Vec2<T> theta(T(2.98), T(1.0));
  Vec2<T> sol(T(0), T(0));
  ASSERT_EQ(f.inverse(f.forward(theta), &sol), Status::kOk);
  EXPECT_NEAR(sol[0], theta[0], T(100) * rel_tol<T>());
  EXPECT_NEAR(sol[1], theta[1], T(100) * rel_tol<T>());
}

TYPED_TEST(KinematicsTest, UnreachableTargetsAreReported) {
  using T = TypeParam;
  const Finger2R<T> f;
  Vec2<T> sol(T(7), T(7));
  EXPECT_EQ(f.inverse(Vec2<T>(T(0.1001), T(0)), &sol), Status::kUnreachable);  // beyond l1 + l2
  EXPECT_EQ(f.inverse(Vec2<T>(T(0), T(0.0099)), &sol), Status::kUnreachable);  // inside l1 - l2
  EXPECT_EQ(f.inverse(Vec2<T>(T(0), T(0)), &sol), Status::kUnreachable);
  const T nan = std::numeric_limits<T>::quiet_NaN();
  EXPECT_EQ(f.inverse(Vec2<T>(nan, T(0.05)), &sol), Status::kNotFinite);
  EXPECT_EQ(f.inverse(Vec2<T>(T(0.05), std::numeric_limits<T>::infinity()), &sol),
            Status::kNotFinite);
  EXPECT_EQ(sol, Vec2<T>(T(7), T(7)));  // untouched on these errors
  // The outer boundary itself is reachable: the straight finger along X (theta1 = 0 is a bound).
  ASSERT_EQ(f.inverse(Vec2<T>(T(0.1), T(0)), &sol), Status::kOk);
  EXPECT_NEAR(sol[0], T(0), T(1e-3));
  EXPECT_NEAR(sol[1], T(0), T(2e-3));  // sqrt(eps) of acos near 1 in float
}

// A reachable target whose every solution violates the limits is reported, not wrapped: the
// preferred-branch pose is returned for display, outside the limits, and reaches the target.
TYPED_TEST(KinematicsTest, JointLimitViolationsAreReportedNotWrapped) {
  using T = TypeParam;
  const Finger2R<T> f;
  const Vec2<T> below(T(0), T(-0.09));  // straight down: theta1 ~ -pi/2 on both branches
  Vec2<T> sol(T(0), T(0));
  EXPECT_EQ(f.inverse(below, &sol), Status::kJointLimit);
  EXPECT_FALSE(f.limits().contains(sol));
  EXPECT_GT(sol[1], T(0));
  EXPECT_LT((f.forward(sol) - below).norm(), T(4) * pos_tol<T>());
  // theta2 beyond 3 pi / 4 on both branches: a tip folded back close to the base.
  const Vec2<T> folded = f.forward(Vec2<T>(T(1.5), T(2.6)));
  EXPECT_EQ(f.inverse(folded, &sol), Status::kJointLimit);
}

TYPED_TEST(KinematicsTest, LimitsContainAndCheck) {
  using T = TypeParam;
  JointLimits<T> lim;
  EXPECT_EQ(lim.check(), Status::kOk);
  EXPECT_EQ(lim.lower, Vec2<T>(T(0), -kPi<T> / T(2)));
  EXPECT_EQ(lim.upper, Vec2<T>(T(3), T(3) * kPi<T> / T(4)));
  EXPECT_TRUE(lim.contains(lim.lower));
  EXPECT_TRUE(lim.contains(lim.upper));
  EXPECT_FALSE(lim.contains(Vec2<T>(std::nextafter(T(0), T(-1)), T(0))));
  EXPECT_FALSE(lim.contains(Vec2<T>(T(1), std::nextafter(lim.upper[1], T(10)))));
  EXPECT_FALSE(lim.contains(Vec2<T>(std::numeric_limits<T>::quiet_NaN(), T(0))));
  JointLimits<T> bad = lim;
  bad.upper[0] = bad.lower[0];
  EXPECT_EQ(bad.check(), Status::kOutOfRange);
  bad = lim;
  bad.lower[1] = std::numeric_limits<T>::quiet_NaN();
  EXPECT_EQ(bad.check(), Status::kNotFinite);
}

TYPED_TEST(KinematicsTest, CreateValidatesAndLeavesOutputUntouched) {
  using T = TypeParam;
  Finger2R<T> f;
  JointLimits<T> lim;
  ASSERT_EQ(Finger2R<T>::create(T(0.06), T(0.04), lim, &f), Status::kOk);
  EXPECT_EQ(Finger2R<T>::create(T(0), T(0.04), lim, &f), Status::kNotPositive);
  EXPECT_EQ(Finger2R<T>::create(T(0.05), T(-0.04), lim, &f), Status::kNotPositive);
  EXPECT_EQ(Finger2R<T>::create(std::numeric_limits<T>::quiet_NaN(), T(0.04), lim, &f),
            Status::kNotFinite);
  JointLimits<T> bad = lim;
  bad.lower[0] = T(4);
  EXPECT_EQ(Finger2R<T>::create(T(0.05), T(0.04), bad, &f), Status::kOutOfRange);
  EXPECT_EQ(f.l1(), T(0.06));
  EXPECT_EQ(f.l2(), T(0.04));
}

TYPED_TEST(KinematicsTest, WorkspaceSamplingCoversTheLimitGrid) {
  using T = TypeParam;
  const Finger2R<T> f;
  const std::size_t n1 = 7, n2 = 5;
  std::vector<Vec2<T>> pts(n1 * n2);
  ASSERT_EQ(f.sample_workspace(n1, n2, pts.data(), pts.size()), Status::kOk);
  const JointLimits<T>& lim = f.limits();
  // Row-major in theta1: the four corners are the limit corners.
  EXPECT_LT((pts.front() - f.forward(lim.lower)).norm(), pos_tol<T>());
  EXPECT_LT((pts.back() - f.forward(lim.upper)).norm(), pos_tol<T>());
  EXPECT_LT((pts[n2 - 1] - f.forward(Vec2<T>(lim.lower[0], lim.upper[1]))).norm(), pos_tol<T>());
  EXPECT_LT((pts[(n1 - 1) * n2] - f.forward(Vec2<T>(lim.upper[0], lim.lower[1]))).norm(),
            pos_tol<T>());
  for (const Vec2<T>& p : pts) {
    EXPECT_LE(p.norm(), f.l1() + f.l2() + pos_tol<T>());
    EXPECT_GE(p.norm(), std::abs(f.l1() - f.l2()) - pos_tol<T>());
    Vec2<T> sol(T(0), T(0));
    EXPECT_EQ(f.inverse(p, &sol), Status::kOk);  // every sample is a valid target
  }
  EXPECT_EQ(f.sample_workspace(n1, n2, pts.data(), pts.size() - 1), Status::kBufferTooSmall);
  EXPECT_EQ(f.sample_workspace(1, n2, pts.data(), pts.size()), Status::kOutOfRange);
}

TYPED_TEST(KinematicsTest, HandFrameMirrorsTheFingers) {
  using T = TypeParam;
  const T s = T(0.08), z = T(0.03);
  for (bool out : {true, false}) {
    HandFrame<T> h;
    ASSERT_EQ(HandFrame<T>::create(s, z, out, &h), Status::kOk);
    EXPECT_EQ(h.elbows_out(), out);
    EXPECT_EQ(h.base(Side::kLeft), Vec2<T>(-s / T(2), z));
    EXPECT_EQ(h.base(Side::kRight), Vec2<T>(s / T(2), z));
    // elbows_out: each finger's +X points away from the other finger (a step along finger X
    // moves the left tip left); otherwise toward it. Finger Y is hand Y for both.
    const T away = out ? T(1) : T(-1);
    const Vec2<T> step(T(0.01), T(0.02));
    EXPECT_LT((h.to_hand(Side::kLeft, step) - h.base(Side::kLeft) -
               Vec2<T>(-away * T(0.01), T(0.02))).norm(), pos_tol<T>());
    EXPECT_LT((h.to_hand(Side::kRight, step) - h.base(Side::kRight) -
               Vec2<T>(away * T(0.01), T(0.02))).norm(), pos_tol<T>());
    EXPECT_EQ(h.vector_to_hand(Side::kRight, Vec2<T>(T(1), T(2))), Vec2<T>(away, T(2)));
    EXPECT_EQ(h.mirror(Side::kLeft), -h.mirror(Side::kRight));
    // Both fingers reaching s/2 toward each other meet at the palm centre line.
    const Vec2<T> inward(-away * s / T(2), T(0.05));
    EXPECT_NEAR(h.to_hand(Side::kLeft, inward)[0], T(0), pos_tol<T>());
    EXPECT_NEAR(h.to_hand(Side::kRight, inward)[0], T(0), pos_tol<T>());
    const Finger2R<T> f;
    for (int i = 0; i < 100; ++i) {
      const Vec2<T> theta = uniform2(T(0), T(2));
      const Vec2<T> l = h.to_hand(Side::kLeft, f.forward(theta));
      const Vec2<T> r = h.to_hand(Side::kRight, f.forward(theta));
      EXPECT_NEAR(l[0], -r[0], pos_tol<T>());  // the same pose on both sides is a mirror image
      EXPECT_NEAR(l[1], r[1], pos_tol<T>());
      const Vec2<T> p = uniform2(T(-0.2), T(0.2));
      for (Side side : {Side::kLeft, Side::kRight}) {
        EXPECT_LT((h.to_finger(side, h.to_hand(side, p)) - p).norm(), pos_tol<T>());
        EXPECT_LT((h.to_hand(side, h.to_finger(side, p)) - p).norm(), pos_tol<T>());
        EXPECT_EQ(h.vector_to_hand(side, h.vector_to_hand(side, p)), p);
      }
    }
  }
}

// Why elbows_out is the default: on the preferred theta2 > 0 branch the elbow lies farther from
// the hand's centre line than the fingertip (a pinch), so both tips can meet close above the
// palm; with X toward the other finger the same branch puts the elbow between the tips.
TYPED_TEST(KinematicsTest, PreferredBranchBendsTheElbowsOutward) {
  using T = TypeParam;
  const Finger2R<T> f;
  for (bool out : {true, false}) {
    HandFrame<T> h;
    ASSERT_EQ(HandFrame<T>::create(T(0.08), T(0.03), out, &h), Status::kOk);
    for (T y : {T(0.05), T(0.07), T(0.09)}) {
      for (Side side : {Side::kLeft, Side::kRight}) {
        const Vec2<T> tip_hand(h.base(side)[0] * T(0.1), y);  // near the centre line
        Vec2<T> theta;
        const Status st = f.inverse(h.to_finger(side, tip_hand), &theta);
        if (out) {
          ASSERT_EQ(st, Status::kOk) << "y " << y;
          EXPECT_GT(theta[1], T(0));
          const Vec2<T> elbow = h.to_hand(side, f.elbow(theta));
          EXPECT_GT(std::abs(elbow[0]), std::abs(tip_hand[0]) + T(0.01)) << "y " << y;
        } else if (st == Status::kOk) {  // reachable: the elbow sits past the centre line
          EXPECT_LT(h.to_hand(side, f.elbow(theta))[0] * h.base(side)[0], T(0)) << "y " << y;
        } else {  // or theta2 would have to pass its limit
          EXPECT_EQ(st, Status::kJointLimit) << "y " << y;
        }
      }
    }
  }
}

TYPED_TEST(KinematicsTest, HandFrameCreateValidates) {
  using T = TypeParam;
  HandFrame<T> h;
  const HandConfig<T> defaults;  // the default frame is the default hand's
  EXPECT_EQ(h.spacing(), defaults.hand.base_spacing);
  EXPECT_EQ(h.base_height(), defaults.hand.base_height);
  EXPECT_EQ(h.elbows_out(), defaults.hand.elbows_out == T(1));
  ASSERT_EQ(HandFrame<T>::create(T(0.1), T(0.02), false, &h), Status::kOk);
  EXPECT_EQ(HandFrame<T>::create(T(0), T(0.02), true, &h), Status::kNotPositive);
  EXPECT_EQ(HandFrame<T>::create(T(0.1), std::numeric_limits<T>::quiet_NaN(), true, &h),
            Status::kNotFinite);
  EXPECT_EQ(h.spacing(), T(0.1));
  EXPECT_EQ(h.base_height(), T(0.02));
  EXPECT_FALSE(h.elbows_out());
}

}  // namespace
}  // namespace qdd
