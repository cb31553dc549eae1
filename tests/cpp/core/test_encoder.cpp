// Multi-turn tracking of the 14-bit single-turn encoder and the filtered velocity estimate.
#include "core_testing.hpp"

namespace qdd {
namespace {

using testing::rel_tol;

template <class T>
class EncoderTest : public ::testing::Test {};
TYPED_TEST_SUITE(EncoderTest, testing::Scalars);

constexpr std::uint32_t kCpr = 16384;

// Relative error of a difference quotient of angles ~1 rad over dt = 1 ms: one ulp of the angle
// divided by the angle step, with margin.
template <class T>
T diff_tol() {
  return T(1e4) * std::numeric_limits<T>::epsilon();
}

// The raw reading an ideal encoder gives at motor angle q (rad).
template <class T>
std::uint32_t raw_at(T q) {
  const double turns = static_cast<double>(q) / (2.0 * 3.14159265358979323846);
  const double counts = std::floor(turns * kCpr + 0.5);
  const double wrapped = counts - std::floor(counts / kCpr) * kCpr;
  return static_cast<std::uint32_t>(wrapped) % kCpr;
}

TYPED_TEST(EncoderTest, TracksSeveralTurnsBothWays) {
  using T = TypeParam;
  EncoderTracker<T> enc;
  ASSERT_EQ(EncoderTracker<T>::create(kCpr, T(0), &enc), Status::kOk);
  const T count = T(2) * kPi<T> / T(kCpr);  // one count (rad)
  // The motors turn about 2 n1 theta: a 3 rad joint sweep is ~15 rad, over two turns.
  enc.reset(raw_at(T(0)), T(0));
  for (int i = 0; i <= 4000; ++i) {
    const T t = T(i) / T(4000);
    const T q = T(16) * std::sin(T(2) * kPi<T> * t) - T(3) * t;  // forward, back, past zero
    const T got = enc.update(raw_at(q));
    // Half a count of quantisation plus the angle's own rounding at up to ~20 rad.
    ASSERT_NEAR(got, q, T(0.5) * count + T(16) * std::numeric_limits<T>::epsilon() * T(20))
        << "i = " << i;
  }
}

TYPED_TEST(EncoderTest, ResetPicksTheTurnNearestTheHint) {
  using T = TypeParam;
  EncoderTracker<T> enc;
  ASSERT_EQ(EncoderTracker<T>::create(kCpr, T(0), &enc), Status::kOk);
  const T q = T(-9.0);  // one and a half turns backwards
  enc.reset(raw_at(q), T(-8.5));
  EXPECT_NEAR(enc.angle(), q, T(2) * kPi<T> / T(kCpr));
  enc.reset(raw_at(q), T(-9.0) + T(2) * kPi<T>);
  EXPECT_NEAR(enc.angle(), q + T(2) * kPi<T>, T(2) * kPi<T> / T(kCpr));
}

TYPED_TEST(EncoderTest, OffsetIsSubtractedAndRawIsReducedModuloCpr) {
  using T = TypeParam;
  EncoderTracker<T> enc;
  ASSERT_EQ(EncoderTracker<T>::create(kCpr, T(0.25), &enc), Status::kOk);
  enc.reset(kCpr / 4, T(0));  // a quarter turn read, minus the offset
  EXPECT_NEAR(enc.angle(), kPi<T> / T(2) - T(0.25), T(8) * rel_tol<T>());
  EXPECT_NEAR(enc.update(kCpr / 4 + kCpr), kPi<T> / T(2) - T(0.25), T(8) * rel_tol<T>());
  EXPECT_EQ(enc.counts_per_rev(), kCpr);
}

TYPED_TEST(EncoderTest, CreateValidates) {
  using T = TypeParam;
  EncoderTracker<T> enc;
  EXPECT_EQ(EncoderTracker<T>::create(3, T(0), &enc), Status::kOutOfRange);
  EXPECT_EQ(EncoderTracker<T>::create(kCpr, std::numeric_limits<T>::quiet_NaN(), &enc),
            Status::kNotFinite);
}

// A first-order low-pass of the backward difference: after n samples of a ramp at rate w from
// rest, v_n = w (1 - (1 - a)^n) with a = dt / (tau + dt).
TYPED_TEST(EncoderTest, VelocityIsALowPassedDifference) {
  using T = TypeParam;
  VelocityEstimator<T> vel;
  const T tau = T(0.002), dt = T(1e-3), w = T(5);
  ASSERT_EQ(vel.set_time_constant(tau), Status::kOk);
  vel.reset(T(1));
  const T a = dt / (tau + dt);
  for (int n = 1; n <= 30; ++n) {
    const T v = vel.update(T(1) + w * dt * T(n), dt);
    EXPECT_NEAR(v, w * (T(1) - std::pow(T(1) - a, T(n))), diff_tol<T>() * w);
  }
  EXPECT_NEAR(vel.velocity(), w, T(1e-4) * w);  // 15 time constants later
  ASSERT_EQ(vel.set_time_constant(T(0)), Status::kOk);  // unfiltered: the raw difference
  EXPECT_NEAR(vel.update(T(1) + w * dt * T(30) - T(0.002), dt), T(-2), diff_tol<T>() * T(2));
}

TYPED_TEST(EncoderTest, VelocityRejectsBadTimeConstantAndRestartsOnBadDt) {
  using T = TypeParam;
  VelocityEstimator<T> vel;
  EXPECT_EQ(vel.set_time_constant(T(-1)), Status::kNegative);
  EXPECT_EQ(vel.set_time_constant(std::numeric_limits<T>::quiet_NaN()), Status::kNotFinite);
  ASSERT_EQ(vel.set_time_constant(T(0)), Status::kOk);
  EXPECT_EQ(vel.update(T(1), T(1e-3)), T(0));  // first sample: at rest
  EXPECT_NEAR(vel.update(T(1.001), T(1e-3)), T(1), diff_tol<T>());
  EXPECT_EQ(vel.update(T(5), T(0)), T(0));  // no elapsed time: restart, never a division by 0
}

}  // namespace
}  // namespace qdd
