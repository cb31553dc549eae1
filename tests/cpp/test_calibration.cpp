// The portable calibration pieces (firmware/app): the alignment analysis on synthetic sweeps,
// the record's serialisation, and a whole run of the app on a plant with a hidden truth.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "calibration.hpp"
#include "motor_alignment.hpp"
#include "drive/hand_sim.hpp"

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

TEST(CalibrationRun, FindsAHiddenTruthOnThePlant) {
  const qdd::HandConfig<double> cfg;
  qdd::sim::HandTruth truth = qdd::sim::HandTruth::nominal(cfg);
  truth.motor[0][0].electrical_offset = 2.2;
  truth.motor[0][0].encoder_direction = -1;
  truth.motor[0][1].kt_scale = 0.85;
  qdd::sim::HandSim h(cfg, truth, 4);
  ASSERT_EQ(h.app(0).start_calibration(qdd::firmware::CalibrationSettings{}), qdd::Status::kOk);
  for (int k = 0; k < 200 && h.app(0).calibrating(); ++k) h.run(100);
  const qdd::firmware::CalibrationReport& rep = h.app(0).calibration();
  ASSERT_EQ(rep.state, qdd::firmware::CalibrationState::kDone) << static_cast<int>(rep.error);
  EXPECT_EQ(rep.record.motor[0].direction, -1.0f);
  // The bound: 2 electrical degrees.
  EXPECT_NEAR(qdd::firmware::wrap_pi(rep.record.motor[0].electrical_offset - 2.2f), 0.0f, 0.035f);
  EXPECT_TRUE(rep.stored);
  EXPECT_EQ(h.hal(0).store().size(), qdd::firmware::kCalibrationRecordBytes);
}

// A record found outside a run (the ESP32's boot sweep, or its NVS): FingerApp::use_calibration.
TEST(CalibrationRecord, UsedAsGivenOrRefusedWithTheOldOneKept) {
  const qdd::HandConfig<double> cfg;
  qdd::sim::HandSim h(cfg, 3);
  qdd::firmware::FingerApp& app = h.app(0);
  // The nominal mounting as a record: direction +1, offset 0, joint zero at count 0 (homed).
  qdd::firmware::CalibrationRecord r;
  r.steps = qdd::firmware::kCalAlign | qdd::firmware::kCalHome;
  r.counts_per_rev = kCpr;
  r.pole_pairs = 7;
  std::uint32_t raw[2];
  h.plant(0).encoder_raw(raw);
  const qdd::Vec2<double> q_true = h.plant(0).q();
  const qdd::Vec2<float> q(static_cast<float>(q_true[0]), static_cast<float>(q_true[1]));
  // Refused, naming nothing applied: another motor, a direction not +-1, a pose not finite.
  qdd::firmware::CalibrationRecord other = r;
  other.pole_pairs = 6;
  EXPECT_EQ(app.use_calibration(other, raw, q), qdd::Status::kOutOfRange);
  other = r;
  other.motor[1].direction = 0.5f;
  EXPECT_EQ(app.use_calibration(other, raw, q), qdd::Status::kOutOfRange);
  EXPECT_EQ(app.use_calibration(r, raw, qdd::Vec2<float>(NAN, 0.0f)), qdd::Status::kOutOfRange);
  EXPECT_EQ(app.calibration_record().steps, 0u);
  qdd::JointImpedanceCommand<float> hold;
  hold.theta_d = app.controller().state().theta;
  ASSERT_EQ(app.set_joint_impedance(hold), qdd::Status::kOk);
  EXPECT_EQ(app.use_calibration(r, raw, q), qdd::Status::kWrongMode);  // not while it drives
  ASSERT_EQ(app.set_idle(), qdd::Status::kOk);
  // With a joint zero the pose given only picks the motor turn: 0.05 rad off, the encoders
  // still give the true pose (to one count, 0.4 mrad) after the first tick.
  const qdd::Vec2<float> off(0.05f, -0.05f);
  ASSERT_EQ(app.use_calibration(r, raw, q + off), qdd::Status::kOk);
  EXPECT_EQ(app.calibration_record().steps, r.steps);
  EXPECT_EQ(app.calibration().state, qdd::firmware::CalibrationState::kNone);  // report kept
  h.run(1);
  for (int m = 0; m < 2; ++m)
    EXPECT_NEAR(app.controller().state().q[m], h.plant(0).q()[m], kTwoPi / kCpr);
}

// The ESP32's boot check found a loaded record wrong for the hardware: the app drops it.
TEST(CalibrationRecord, ALoadedRecordDroppedIsNeitherUsedNorReported) {
  const qdd::HandConfig<double> cfg;
  qdd::sim::HandSim h(cfg, 5);
  qdd::firmware::CalibrationSettings st;
  st.steps = qdd::firmware::kCalSenseOffset | qdd::firmware::kCalAlign;
  ASSERT_EQ(h.app(0).start_calibration(st), qdd::Status::kOk);
  for (int k = 0; k < 200 && h.app(0).calibrating(); ++k) h.run(100);
  ASSERT_EQ(h.app(0).calibration().state, qdd::firmware::CalibrationState::kDone);
  h.reboot(0);
  ASSERT_EQ(h.app(0).calibration().state, qdd::firmware::CalibrationState::kLoaded);
  h.app(0).drop_loaded_calibration();
  EXPECT_EQ(h.app(0).calibration().state, qdd::firmware::CalibrationState::kNone);
  EXPECT_EQ(h.app(0).calibration_record().steps, 0u);
  EXPECT_EQ(h.hal(0).store().size(), qdd::firmware::kCalibrationRecordBytes);  // still stored
  // Dropping twice, or with nothing loaded, changes nothing.
  h.app(0).drop_loaded_calibration();
  EXPECT_EQ(h.app(0).calibration().state, qdd::firmware::CalibrationState::kNone);
}

}  // namespace
