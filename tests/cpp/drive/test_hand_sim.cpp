// HandSim runs the firmware application: its periods follow a SetParam of the impedance rate,
// its watchdog trips on a silent host (and not on a heartbeat), its joint-limit trip and
// clear_faults work, and a path longer than the trajectory ring plays through the host-side
// feeder with the tracking error the stiffness allows.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstring>

#include "drive/hand_sim.hpp"

namespace qdd::sim {
namespace {

using record::Column;

std::uint16_t reg(const char* name) {
  std::size_t n = 0;
  const ConfigField<float>* f = config_fields<float>(&n);
  for (std::size_t i = 0; i < n; ++i)
    if (std::strcmp(f[i].name, name) == 0) return static_cast<std::uint16_t>(i);
  ADD_FAILURE() << "no register " << name;
  return 0;
}

JointImpedanceCommand<float> hold_at(const Vec2<double>& theta, float k) {
  JointImpedanceCommand<float> c;
  c.theta_d = theta.cast<float>();
  c.stiffness = Vec2<float>(k, k);
  c.damping = Vec2<float>(0.01f, 0.01f);
  return c;
}

// Loss torques (stiction's breakaway + cogging of both motors: the most they hold, through
// G^-T) seen at the tip (N).
double loss_force(const HandSim& h, const HandConfig<double>& c) {
  const double loss = c.motor.static_friction + c.motor.cogging_amplitude;
  const Transmission<double>& tr = h.plant(0).transmission();
  const Vec2<double> tau = tr.joint_torques(Vec2<double>(loss, loss)).cwiseAbs() +
                           tr.joint_torques(Vec2<double>(loss, -loss)).cwiseAbs();
  const Mat2<double> jac = h.plant(0).kinematics().jacobian(h.plant(0).theta());
  return (jac.transpose().inverse() * tau).cwiseAbs().norm();
}

TEST(HandSim, IsTheFirmwareAppOverThePlantAndNothingElse) {
  // The loop by hand -- the firmware app ticking over a PlantHal, the plant advancing by the
  // app's FOC period, a heartbeat per impedance period -- reproduces HandSim bit for bit.
  const HandConfig<double> c;
  const std::uint64_t seed = 4;
  const Vec2<double> theta0(1.3, 0.9);
  CartesianImpedanceCommand<float> cmd;
  cmd.x_d = Vec2<float>(0.01f, 0.075f);
  cmd.stiffness = Vec2<float>(300, 300);
  cmd.damping = Vec2<float>(2, 2);
  HandSim h(c, seed);
  h.place(0, theta0);
  ASSERT_EQ(h.app(0).set_cartesian_impedance(cmd), Status::kOk);
  ASSERT_EQ(h.run(200), PlantFault::kNone);

  FingerPlant plant(c, Side::kLeft, 2 * seed);  // HandSim seeds the left plant 2 * seed
  PlantHal hal(&plant);
  firmware::FingerApp app;
  ASSERT_EQ(app.init(&hal, convert_config<float>(c), 0), Status::kOk);
  plant.set_joint_angles(theta0);
  std::uint32_t raw[2];
  plant.encoder_raw(raw);
  app.set_encoder_reference(raw, plant.q().cast<float>());
  ASSERT_EQ(app.set_cartesian_impedance(cmd), Status::kOk);
  for (int p = 0; p < 200; ++p) {
    app.heartbeat();
    for (std::uint32_t k = 0; k < app.foc_ratio(); ++k) {
      app.foc_tick();
      plant.advance(static_cast<double>(app.foc_period()));
    }
  }
  EXPECT_EQ(plant.theta(), h.plant(0).theta());
  EXPECT_EQ(app.report().i_q, h.app(0).report().i_q);
  EXPECT_EQ(app.report().x, h.app(0).report().x);
}

TEST(HandSim, ImpedanceRateParamChangesThePeriodTheVelocityAndTheRows) {
  const HandConfig<double> c;
  HandSim h(c, 1);
  float rate = 500.0f;
  ASSERT_EQ(h.app(0).set_param(reg("control.impedance_rate"), &rate), Status::kOk);
  EXPECT_FLOAT_EQ(h.app(0).impedance_period(), 2e-3f);
  EXPECT_DOUBLE_EQ(h.period(), 2e-3);
  // A slow joint-1 swing: the reported velocity must integrate to the true motion, which it
  // does only if the estimate divides by the new 2 ms period (the old 1 ms would double it).
  JointImpedanceCommand<float> cmd = hold_at(h.plant(0).theta() + Vec2<double>(0.4, 0.0), 0.3f);
  cmd.damping = Vec2<float>(0.02f, 0.02f);
  ASSERT_EQ(h.app(0).set_joint_impedance(cmd), Status::kOk);
  h.start_recording(400);
  const double t0 = h.time();
  const Vec2<double> q0 = h.plant(0).q();
  ASSERT_EQ(h.run(300), PlantFault::kNone);  // 0.6 s at 500 Hz
  EXPECT_NEAR(h.time() - t0, 0.6, 1e-9);
  const record::FingerRecorder& r = h.recorder(0);
  ASSERT_EQ(r.rows(), 300u);
  for (std::size_t i = 1; i < r.rows(); ++i) EXPECT_NEAR(r.time()[i] - r.time()[i - 1], 2e-3, 1e-9);
  const std::vector<double>& qd = r.values(Column::kQDot);
  Vec2<double> integral(0, 0);
  for (std::size_t i = 0; i < r.rows(); ++i) integral += Vec2<double>(qd[2 * i], qd[2 * i + 1]) * 2e-3;
  const Vec2<double> moved = h.plant(0).q() - q0;
  ASSERT_GT(moved.cwiseAbs().maxCoeff(), 0.5);  // rad of motor: a real motion (target 1.03)
  // The estimate's low-pass (control.velocity_filter) lags by its time constant: the last
  // tau of motion is missing from the integral, bounded by tau times the peak speed.
  double peak = 0;
  for (double v : qd) peak = std::fmax(peak, std::fabs(v));
  for (int m = 0; m < 2; ++m)
    EXPECT_NEAR(integral[m], moved[m], c.control.velocity_filter * peak + 2e-3 * peak + 0.01);
}

TEST(HandSim, WatchdogTripsOnASilentHostAndNotOnAHeartbeat) {
  const HandConfig<double> c;
  for (bool heartbeat : {true, false}) {
    HandSim h(c, 2);
    h.set_heartbeat(heartbeat);
    ASSERT_EQ(h.app(0).set_joint_impedance(hold_at(h.plant(0).theta(), 0.5f)), Status::kOk);
    const double t_cmd = h.time();
    h.start_recording(500);
    ASSERT_EQ(h.run(static_cast<long>(2 * c.control.watchdog_timeout / h.period())), PlantFault::kNone);
    const record::FingerRecorder& r = h.recorder(0);
    const std::vector<double>& faults = r.values(Column::kFaults);
    std::size_t trip = r.rows();
    for (std::size_t i = 0; i < r.rows() && trip == r.rows(); ++i)
      if (static_cast<int>(faults[i]) & kFwFaultWatchdog) trip = i;
    if (heartbeat) {
      EXPECT_EQ(trip, r.rows()) << "tripped at t = " << r.time()[trip];
      EXPECT_EQ(h.app(0).faults(), 0);
      continue;
    }
    ASSERT_LT(trip, r.rows());
    const double silent = r.time()[trip] - t_cmd;
    EXPECT_GE(silent, c.control.watchdog_timeout - 1e-6);
    EXPECT_LE(silent, c.control.watchdog_timeout + h.period() + 1e-6);
    EXPECT_TRUE(h.app(0).in_safe_state());
    // Latched: motion refused until cleared; then accepted again.
    EXPECT_EQ(h.app(0).set_joint_impedance(hold_at(h.plant(0).theta(), 0.5f)), Status::kFault);
    EXPECT_EQ(h.app(0).clear_faults(), Status::kOk);
    EXPECT_EQ(h.app(0).set_joint_impedance(hold_at(h.plant(0).theta(), 0.5f)), Status::kOk);
    ASSERT_EQ(h.run(1), PlantFault::kNone);
    EXPECT_EQ(h.app(0).report().faults, 0);
  }
}

TEST(HandSim, JointBeyondItsLimitTripsWhileActiveOnly) {
  HandConfig<double> c;
  PlantOptions o;
  o.finger_attached = false;  // no stops: the motors can sit where a joint would be past one
  HandSim h(c, 3, o);
  const Vec2<double> beyond(c.finger.theta1_max + kJointLimitMargin + 0.05, 0.5);
  h.place(0, beyond);
  ASSERT_EQ(h.run(2), PlantFault::kNone);  // idle: no trip
  EXPECT_EQ(h.app(0).faults(), 0);
  // A target there is refused (it lies past the trip margin); one inside the limits is
  // accepted, and the finger, still beyond, trips.
  EXPECT_EQ(h.app(0).set_joint_impedance(hold_at(beyond, 0.2f)), Status::kJointLimit);
  const Vec2<double> inside(c.finger.theta1_max - 0.1, 0.5);
  ASSERT_EQ(h.app(0).set_joint_impedance(hold_at(inside, 0.2f)), Status::kOk);
  ASSERT_EQ(h.run(1), PlantFault::kNone);
  EXPECT_EQ(h.app(0).report().faults, kFwFaultJointLimit);
  EXPECT_NE(h.app(0).report().flags & kReportSafeState, 0);
  EXPECT_EQ(h.app(1).faults(), 0);  // the other finger is untouched
}

TEST(HandSim, APathLongerThanTheRingPlaysThroughTheFeeder) {
  HandConfig<double> c;
  PlantOptions o;
  o.gravity = false;
  HandSim h(c, 4, o);
  const Vec2<double> start(-0.01, 0.07), end(0.01, 0.07);
  Vec2<double> theta;
  ASSERT_EQ(h.plant(0).kinematics().inverse(start, &theta), Status::kOk);
  h.place(0, theta);
  firmware::TrajectoryGains g;
  g.stiffness = Vec2<float>(500, 500);
  g.damping = Vec2<float>(3, 3);
  CartesianImpedanceCommand<float> hold;
  hold.x_d = start.cast<float>();
  hold.stiffness = g.stiffness;
  hold.damping = g.damping;
  ASSERT_EQ(h.app(0).set_cartesian_impedance(hold), Status::kOk);
  ASSERT_EQ(h.run(1), PlantFault::kNone);  // the ring starts from a measured fingertip
  constexpr int kSegments = 50;  // > kTrajectoryCapacity
  const double seg_time = 0.04;  // s: 0.4 mm per segment, 10 mm/s
  std::vector<TrajectorySegment<float>> path(kSegments);
  for (int i = 0; i < kSegments; ++i) {
    path[i].kind = TrajectorySegmentKind::kLine;
    path[i].duration = static_cast<float>(seg_time);
    path[i].point = (start + (end - start) * (i + 1.0) / kSegments).cast<float>();
  }
  ASSERT_EQ(h.follow(0, path.data(), path.size(), g, false), Status::kOk);
  EXPECT_EQ(h.path_pending(0), kSegments - firmware::kTrajectoryCapacity);
  const long periods = static_cast<long>(kSegments * seg_time / h.period()) + 50;
  h.start_recording(static_cast<std::size_t>(periods));
  ASSERT_EQ(h.run(periods), PlantFault::kNone);
  EXPECT_EQ(h.path_pending(0), 0u);
  const record::FingerRecorder& r = h.recorder(0);
  const std::vector<double>& xd = r.values(Column::kXDesired);
  const std::vector<double>& x = r.values(Column::kX);
  // Every segment's end point is the target at its end time: all 50 played, in order.
  const int per_segment = static_cast<int>(std::lround(seg_time / h.period()));
  for (int i = 0; i < kSegments; ++i) {
    const std::size_t row = static_cast<std::size_t>((i + 1) * per_segment - 1);
    EXPECT_NEAR(xd[2 * row], path[i].point[0], 2e-6) << "segment " << i;
    EXPECT_NEAR(xd[2 * row + 1], path[i].point[1], 2e-6) << "segment " << i;
  }
  EXPECT_EQ(r.values(Column::kTrajectoryRunning).back(), 0.0);  // ran dry at its end point
  // Tracking: the spring must hold the motor losses (f_loss / k) and drag the damper along at
  // the path's speed (b v / k); 0.1 mm for the start transient and the encoders.
  const double v = (end - start).norm() / (kSegments * seg_time);
  const double bound = loss_force(h, c) / g.stiffness[0] + g.damping[0] * v / g.stiffness[0] + 1e-4;
  for (std::size_t i = 0; i < r.rows(); ++i) {
    const double e = std::hypot(x[2 * i] - xd[2 * i], x[2 * i + 1] - xd[2 * i + 1]);
    ASSERT_LT(e, bound) << "row " << i;
  }
}

TEST(HandSim, ARefusedPathChangesNothing) {
  HandSim h(HandConfig<double>{}, 5);
  TrajectorySegment<float> bad;
  bad.kind = TrajectorySegmentKind::kLine;
  bad.duration = 0.0f;
  firmware::TrajectoryGains g;
  g.stiffness = Vec2<float>(100, 100);
  EXPECT_EQ(h.follow(0, &bad, 1, g, false), Status::kNotPositive);
  std::vector<TrajectorySegment<float>> nine(9);
  for (auto& s : nine) s.duration = 0.1f;
  EXPECT_EQ(h.follow(0, nine.data(), nine.size(), g, true), Status::kBufferTooSmall);
  EXPECT_EQ(h.app(0).trajectory().size(), 0u);
  EXPECT_EQ(h.app(0).controller().state().mode, ControlMode::kIdle);
}

}  // namespace
}  // namespace qdd::sim
