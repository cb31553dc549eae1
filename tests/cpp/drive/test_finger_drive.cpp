// The plant under the firmware app (cpp/src/drive): a static stiffness test under HandSim whose
// tolerance is the friction and cogging the model contains (tests/cpp/drive/test_hand_sim.cpp
// covers the rest of HandSim), and FingerDrive: the impedance torque it delivers, the motors
// it builds, the fields a world cannot honour, a reboot loading the stored record.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "drive/finger_drive.hpp"
#include "drive/hand_sim.hpp"
#include "plant/finger_plant.hpp"

namespace qdd::sim {
namespace {

HandConfig<double> thesis() { return HandConfig<double>{}; }

TEST(HandSim, StaticStiffnessUnderTheFirmwareApp) {
  // The app's Cartesian spring against an external tip force: displacement F/k, to within
  // what friction and cogging can hold (their torques seen at the tip).
  HandConfig<double> c = thesis();
  PlantOptions o;
  o.gravity = false;
  HandSim h(c, 0, o);
  CartesianImpedanceCommand<float> cmd;
  cmd.x_d = Vec2<float>(0.0f, 0.07f);
  cmd.stiffness = Vec2<float>(300, 300);
  cmd.damping = Vec2<float>(3, 3);
  const Vec2<double> x_d = cmd.x_d.cast<double>();
  Vec2<double> theta;
  ASSERT_EQ(h.plant(0).kinematics().inverse(x_d, &theta), Status::kOk);
  h.place(0, theta);
  ASSERT_EQ(h.app(0).set_cartesian_impedance(cmd), Status::kOk);
  const Vec2<double> f(1.5, -0.9);
  h.plant(0).set_external_force(f);
  ASSERT_EQ(h.run(1500), PlantFault::kNone);
  const Vec2<double> disp = h.plant(0).x() - x_d;
  // Loss torques per motor (stiction's breakaway + cogging: the most they hold) through G^-T,
  // seen at the tip through J^-T.
  const double loss = c.motor.static_friction + c.motor.cogging_amplitude;
  const Vec2<double> tau_j = h.plant(0).transmission().joint_torques(Vec2<double>(loss, loss)).cwiseAbs() +
                             h.plant(0).transmission().joint_torques(Vec2<double>(loss, -loss)).cwiseAbs();
  const Mat2<double> jac = h.plant(0).kinematics().jacobian(h.plant(0).theta());
  const Vec2<double> f_loss = (jac.transpose().inverse() * tau_j).cwiseAbs();
  for (int i = 0; i < 2; ++i)
    EXPECT_NEAR(disp[i], f[i] / cmd.stiffness[i], f_loss.norm() / cmd.stiffness[i] + 1e-4);
}

TEST(FingerDrive, DeliversTheImpedanceTorqueWithinTheMotorLosses) {
  const HandConfig<double> c = thesis();
  FingerDrive d(c, Side::kLeft, 0);
  JointImpedanceCommand<float> cmd;
  cmd.theta_d = Vec2<float>(1.5f, 0.9f);
  cmd.stiffness = Vec2<float>(0.4f, 0.4f);
  ASSERT_EQ(d.app().set_joint_impedance(cmd), Status::kOk);
  const Vec2<double> theta(1.4, 1.0), zero(0, 0);
  Vec2<double> tau;
  for (int k = 0; k < 50; ++k) tau = d.advance(theta, zero, 1e-3);
  const Vec2<double> want =
      cmd.stiffness.cast<double>().cwiseProduct(cmd.theta_d.cast<double>() - theta);
  const double loss = c.motor.cogging_amplitude;  // at rest: cogging only (Coulomb is 0 at w=0)
  const Vec2<double> bound = d.transmission().joint_torques(Vec2<double>(loss, loss)).cwiseAbs() +
                             d.transmission().joint_torques(Vec2<double>(loss, -loss)).cwiseAbs();
  // Plus the current-sense offset's torque (kt * offset through the same map).
  const double off = torque_constant(c) * 2 * c.driver.current_offset;
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(tau[i], want[i], bound[i] + 2 * c.transmission.n1 * off);
  EXPECT_NEAR(d.time(), 50e-3, 1e-6);  // float FOC period: 0.2 ms to float precision
  EXPECT_EQ(d.report().tick, 50u);         // one impedance tick per 1 ms world step
}

TEST(FingerDrive, BuildsItsMotorsFromItsSidesTruthAndThePlantsMotorSection) {
  const HandConfig<double> c = thesis();
  HandTruth truth = HandTruth::nominal(c);
  truth.plant.motor.phase_resistance = 0.25;       // the plant's motor section: the drive's
  truth.motor[0][0].kt_scale = 1.2;                // left motor 0
  truth.motor[0][1].inertia_scale = 1.5;           // left motor 1
  truth.motor[1][0].kt_scale = 2.0;                // the right finger's: not the left drive's
  FingerDrive d(c, Side::kLeft, 0, false, &truth);
  EXPECT_TRUE(d.has_truth());
  const double kt = torque_constant(c);
  EXPECT_DOUBLE_EQ(d.motor(0).params().kt, 1.2 * kt);
  EXPECT_DOUBLE_EQ(d.motor(1).params().kt, kt);
  EXPECT_DOUBLE_EQ(d.motor(1).params().rotor_inertia, 1.5 * c.motor.rotor_inertia);
  EXPECT_DOUBLE_EQ(d.motor(0).params().resistance, 0.25);
  // A nominal truth is the description: the same torques, bit for bit.
  const HandTruth nominal = HandTruth::nominal(c);
  FingerDrive a(c, Side::kLeft, 3), b(c, Side::kLeft, 3, false, &nominal);
  EXPECT_FALSE(b.has_truth());
  JointImpedanceCommand<float> cmd;
  cmd.theta_d = Vec2<float>(1.5f, 0.9f);
  cmd.stiffness = Vec2<float>(0.4f, 0.4f);
  ASSERT_EQ(a.app().set_joint_impedance(cmd), Status::kOk);
  ASSERT_EQ(b.app().set_joint_impedance(cmd), Status::kOk);
  for (int k = 0; k < 20; ++k) {
    const Vec2<double> th(1.4 + 1e-3 * k, 1.0), thd(1.0, 0.0);
    const Vec2<double> ta = a.advance(th, thd, 1e-3), tb = b.advance(th, thd, 1e-3);
    EXPECT_EQ(ta[0], tb[0]);
    EXPECT_EQ(ta[1], tb[1]);
  }
}

TEST(FingerDrive, NamesThePlantFieldsAWorldBuiltFromTheDescriptionCannotHonour) {
  const HandConfig<double> c = thesis();
  HandConfig<double> plant = c;
  plant.motor.kv = 330;
  plant.driver.current_noise = 0.1;
  plant.encoder.counts_per_rev = 4096;
  EXPECT_EQ(FingerDrive::unhonoured_plant_field(c, plant), nullptr);  // the drive's hardware
  plant.transmission.n1 = 3.0;
  EXPECT_STREQ(FingerDrive::unhonoured_plant_field(c, plant), "transmission.n1");
  plant = c;
  plant.control.impedance_rate = 500;
  EXPECT_STREQ(FingerDrive::unhonoured_plant_field(c, plant), "control.impedance_rate");
}

TEST(FingerDrive, ARebootLoadsTheRecordItsStoreHolds) {
  const HandConfig<double> c = thesis();
  FingerDrive d(c, Side::kLeft, 0);
  firmware::CalibrationRecord r;
  r.steps = firmware::kCalAlign;
  r.counts_per_rev = static_cast<std::uint32_t>(c.encoder.counts_per_rev);
  r.pole_pairs = static_cast<std::uint8_t>(c.motor.pole_pairs);
  r.motor[0].direction = -1.0f;
  r.motor[0].electrical_offset = 1.25f;
  std::uint8_t buf[firmware::kCalibrationRecordBytes];
  ASSERT_EQ(firmware::serialise_calibration(r, buf, sizeof(buf)), sizeof(buf));
  d.store().assign(buf, buf + sizeof(buf));
  EXPECT_EQ(d.app().calibration().state, firmware::CalibrationState::kNone);  // until a boot
  d.reboot(Vec2<double>(1.0, 0.5));
  EXPECT_EQ(d.app().calibration().state, firmware::CalibrationState::kLoaded);
  EXPECT_EQ(d.app().calibration_record().motor[0].direction, -1.0f);
  EXPECT_EQ(d.app().calibration_record().motor[0].electrical_offset, 1.25f);
  d.store().clear();  // an empty store: the next boot has the description's nominal mounting
  d.reboot(Vec2<double>(1.0, 0.5));
  EXPECT_EQ(d.app().calibration().state, firmware::CalibrationState::kNone);
  EXPECT_EQ(d.app().calibration_record().steps, 0);
}

}  // namespace
}  // namespace qdd::sim
