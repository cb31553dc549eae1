// The portable calibration pieces (firmware/app): the alignment analysis on synthetic sweeps and
// the record's serialisation (a whole run on the plant: drive/test_calibration_run.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "calibration.hpp"
#include "motor_alignment.hpp"

namespace {

using qdd::firmware::AlignmentResult;
using qdd::firmware::AlignmentSettings;
using qdd::firmware::CalibrationError;

constexpr double kTwoPi = 6.283185307179586;
constexpr std::uint32_t kCpr = 16384;

// A rotor that follows the field with a lag (friction: behind the field on both ways), read by
// an encoder mounted with direction d and offset phi: theta_e = p angle(directed) - phi.
struct Sweep {
  std::vector<float> theta;
  std::vector<std::uint32_t> counts;
  int n_forward = 0;
};

Sweep sweep(int pp, double phi, int d, double lag, double moved_share = 1.0) {
  Sweep s;
  const int per_turn = 32, n_way = 64;
  const double step = kTwoPi / per_turn;
  for (int dir = 1; dir >= -1; dir -= 2)
    for (int k = 0; k <= n_way; ++k) {
      const double field = dir > 0 ? kTwoPi + k * step : kTwoPi + (n_way - k) * step;
      const double rotor_e = field - dir * lag;  // the rotor's electrical angle
      const double directed = moved_share * (rotor_e + phi) / pp;  // mechanical, directed
      const double sensor = d > 0 ? directed : -directed;
      const double turns = sensor / kTwoPi - std::floor(sensor / kTwoPi);
      s.theta.push_back(static_cast<float>(field));
      s.counts.push_back(static_cast<std::uint32_t>(turns * kCpr) % kCpr);
      if (dir > 0) ++s.n_forward;
    }
  return s;
}

AlignmentResult analyse(const Sweep& s, int pp) {
  return qdd::firmware::analyse_alignment(s.theta.data(), s.counts.data(),
                                          static_cast<int>(s.theta.size()), s.n_forward, pp,
                                          kCpr, AlignmentSettings{});
}

TEST(Alignment, RecoversOffsetAndDirectionAndCancelsTheLag) {
  for (int d : {1, -1})
    for (double phi : {-2.9, -1.0, 0.0, 0.7, 3.0}) {
      const AlignmentResult r = analyse(sweep(7, phi, d, 0.05), 7);
      ASSERT_TRUE(r.ok) << static_cast<int>(r.error);
      EXPECT_EQ(r.direction, d);
      // Quantisation: one count is p 2 pi / 16384 = 2.7 mrad electrical; the lag cancels.
      EXPECT_NEAR(qdd::firmware::wrap_pi(r.offset_rad - static_cast<float>(phi)), 0.0f, 3e-3f);
      EXPECT_NEAR(r.pole_pairs, 7.0f, 0.05f);
    }
}

TEST(Alignment, RefusesARotorThatDidNotMoveOrMovedAsAnotherMotor) {
  const AlignmentResult still = analyse(sweep(7, 0.3, 1, 0.0, 0.0), 7);
  EXPECT_FALSE(still.ok);
  EXPECT_EQ(still.error, CalibrationError::kDidNotMove);
  const AlignmentResult six = analyse(sweep(6, 0.3, 1, 0.0), 7);  // a 6-pole-pair motor
  EXPECT_FALSE(six.ok);
  EXPECT_EQ(six.error, CalibrationError::kPolePairs);
  EXPECT_NEAR(six.pole_pairs, 6.0f, 0.05f);
}

TEST(CalibrationRecord, RoundTripsAndRefusesADamagedCopy) {
  qdd::firmware::CalibrationRecord r;
  r.steps = qdd::firmware::kCalAll;
  r.counts_per_rev = kCpr;
  r.pole_pairs = 7;
  r.motor[1].direction = -1.0f;
  r.motor[1].electrical_offset = 1.25f;
  r.motor[0].zero_count = 1234;
  std::uint8_t buf[qdd::firmware::kCalibrationRecordBytes];
  ASSERT_EQ(qdd::firmware::serialise_calibration(r, buf, sizeof(buf)), sizeof(buf));
  qdd::firmware::CalibrationRecord back;
  ASSERT_TRUE(qdd::firmware::deserialise_calibration(buf, sizeof(buf), &back));
  EXPECT_EQ(back.motor[1].electrical_offset, 1.25f);
  EXPECT_EQ(back.motor[0].zero_count, 1234u);
  buf[20] ^= 0x10;
  EXPECT_FALSE(qdd::firmware::deserialise_calibration(buf, sizeof(buf), &back));
  EXPECT_FALSE(qdd::firmware::deserialise_calibration(buf, sizeof(buf) - 1, &back));
}

}  // namespace
