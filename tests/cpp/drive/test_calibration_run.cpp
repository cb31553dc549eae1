// The calibration run of the firmware app on the simulated plant (HandSim): a hidden truth found,
// a record used as given or refused, a loaded record dropped (the alignment analysis and the
// record's serialisation alone: firmware/test_calibration.cpp).
#include <gtest/gtest.h>

#include <cmath>

#include "calibration.hpp"
#include "drive/hand_sim.hpp"
#include "motor_alignment.hpp"

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr std::uint32_t kCpr = 16384;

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
