// FingerDrive: the firmware application on the world's mechanism (see finger_drive.hpp).
#include "drive/finger_drive.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace qdd::sim {

std::uint32_t FingerDrive::WorldHal::micros() {
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(d_->time_ * 1e6 + 0.5));
}

void FingerDrive::WorldHal::read_sensors(FingerSensors<float>* s) {
  const FingerSensors<double> m = d_->motors_.sense(d_->q_now_);
  for (int k = 0; k < 2; ++k) {
    s->encoder_raw[k] = m.encoder_raw[k];
    s->currents[k].a = static_cast<float>(m.currents[k].a);
    s->currents[k].b = static_cast<float>(m.currents[k].b);
    s->currents[k].c = static_cast<float>(m.currents[k].c);
  }
}

void FingerDrive::WorldHal::write_duties(const FingerDuties<float>& f) {
  FingerDuties<double> d;
  for (int k = 0; k < 2; ++k)
    d.motor[k] = {static_cast<double>(f.motor[k].a), static_cast<double>(f.motor[k].b),
                  static_cast<double>(f.motor[k].c)};
  d_->motors_.apply(d);
}

bool FingerDrive::WorldHal::store_calibration(const std::uint8_t* data, std::size_t n) {
  d_->store_.assign(data, data + n);
  return true;
}

std::size_t FingerDrive::WorldHal::load_calibration(std::uint8_t* buf, std::size_t cap) {
  const std::vector<std::uint8_t>& s = d_->store_;
  if (s.empty() || s.size() > cap) return 0;
  std::copy(s.begin(), s.end(), buf);
  return s.size();
}

const char* FingerDrive::unhonoured_plant_field(const HandConfig<double>& config,
                                                const HandConfig<double>& plant) {
  std::size_t n = 0;
  const ConfigField<double>* f = config_fields<double>(&n);
  HandConfig<double> told = config, real = plant;
  for (std::size_t i = 0; i < n; ++i) {
    const char* name = f[i].name;
    if (std::strncmp(name, "motor.", 6) == 0 || std::strncmp(name, "driver.", 7) == 0 ||
        std::strncmp(name, "encoder.", 8) == 0)
      continue;  // the drive's own hardware: built from the plant
    if (f[i].ref(told) != f[i].ref(real)) return name;
  }
  return nullptr;
}

FingerDrive::FingerDrive(const HandConfig<double>& config, Side side, std::uint64_t seed,
                         bool world_friction, const HandTruth* truth)
    : config_(config),
      plant_(truth != nullptr ? truth->plant : config),
      side_(side),
      seed_(seed),
      world_friction_(world_friction) {
  // Precondition: config (and truth) passed validation and unhonoured_plant_field (the
  // bindings check them), so init cannot fail.
  if (truth != nullptr) {
    const int s = side == Side::kLeft ? 0 : 1;
    for (int m = 0; m < 2; ++m) motor_truth_[m] = truth->motor[s][m];
    has_truth_ = !motor_truth_[0].nominal() || !motor_truth_[1].nominal();
    std::size_t n = 0;
    const ConfigField<double>* f = config_fields<double>(&n);
    HandConfig<double> a = config, b = plant_;
    for (std::size_t i = 0; i < n; ++i) has_truth_ = has_truth_ || f[i].ref(a) != f[i].ref(b);
  }
  Transmission<double>::create(config.transmission.n1, config.transmission.n2, &transmission_);
  make_finger(config, &finger_);
  app_.init(&hal_, convert_config<float>(config), static_cast<std::uint8_t>(side));
  retime();
}

void FingerDrive::retime() {
  foc_dt_ = static_cast<double>(app_.foc_period());
  h_ = foc_dt_ / substeps_;
  // Nominal motor truths keep MotorPair's nominal fast paths: bit for bit the description.
  motors_.configure(plant_, seed_, h_, true, 1.0, motor_truth_);
}

void FingerDrive::reboot(const Vec2<double>& theta) {
  app_.init(&hal_, convert_config<float>(config_), static_cast<std::uint8_t>(side_));
  host_.stop(app_);
  if (static_cast<double>(app_.foc_period()) != foc_dt_) retime();  // the told rate again
  // At power-up the firmware takes the pose for the homing pose (the ESP32's boot); a stored
  // joint zero refines it to the pose itself (within half a motor turn of home).
  const Vec2<double> q = transmission_.motor_angles(theta);
  std::uint32_t raw[2];
  motors_.encoder_raw(q, raw);
  const Vec2<double> home(config_.hand.home_theta1, config_.hand.home_theta2);
  const Vec2<double> q_home = transmission_.motor_angles(home);
  app_.set_encoder_reference(raw, Vec2<float>(static_cast<float>(q_home[0]),
                                              static_cast<float>(q_home[1])));
  q_now_ = q;
  referenced_ = true;
}

void FingerDrive::set_joint_angles(const Vec2<double>& theta) {
  const Vec2<double> q = transmission_.motor_angles(theta);
  for (int m = 0; m < 2; ++m) motors_.motor(m).reset();
  motors_.step(q, Vec2<double>::Zero());
  std::uint32_t raw[2];
  motors_.encoder_raw(q, raw);
  app_.set_encoder_reference(raw, Vec2<float>(static_cast<float>(q[0]), static_cast<float>(q[1])));
  q_now_ = q;
  tau_last_.setZero();
  referenced_ = true;
  truth_.theta = theta;
  truth_.theta_dot.setZero();
  truth_.x = finger_.forward(theta);
}

Status FingerDrive::follow(const TrajectorySegment<float>* segments, std::size_t n,
                           const firmware::TrajectoryGains& gains, bool loop) {
  return host_.follow(app_, segments, n, gains, loop);
}

Status FingerDrive::stop_trajectory() { return host_.stop(app_); }

void FingerDrive::record_tick(const Vec2<double>& theta, const Vec2<double>& theta_dot,
                              double tick_start) {
  truth_.theta = theta;
  truth_.theta_dot = theta_dot;
  truth_.x = finger_.forward(truth_.theta);
  for (int m = 0; m < 2; ++m) {
    truth_.i_q[m] = motors_.motor(m).i_q();
    truth_.i_d[m] = motors_.motor(m).i_d();
    truth_.temperature[m] = motors_.motor(m).temperature();
  }
  // A row per impedance tick, stamped with the end of its period: with one tick per world
  // step (the default) that is the end of the step, where the world samples its own
  // columns (objects); with several, each gets that step's world sample.
  if (recorder_.recording())
    recorder_.add(tick_start + impedance_period(), app_.report(), &truth_);
}

Vec2<double> FingerDrive::advance(const Vec2<double>& theta, const Vec2<double>& theta_dot,
                                  double dt) {
  const Vec2<double> q0 = transmission_.motor_angles(theta);
  const Vec2<double> q_dot = transmission_.motor_velocities(theta_dot);
  if (!referenced_) set_joint_angles(theta);
  const double t_start = time_;
  target_ += dt;
  impedance_ticks_run_ = 0;
  Vec2<double> sum(0.0, 0.0);
  int n = 0;
  // Ticks whose start lies before the world's new time (half a tick of slack against rounding).
  for (int guard = 0; guard < 100000; ++guard) {
    if (static_cast<double>(app_.foc_period()) != foc_dt_) retime();  // impedance_rate changed
    if (time_ + 0.5 * foc_dt_ > target_) break;
    const double t_local = time_ - t_start;
    q_now_ = q0 + t_local * q_dot;
    const firmware::FingerApp& app = app_;
    const bool impedance = app.controller().state().ticks % app.foc_ratio() == 0;
    const double tick_start = time_;
    if (impedance) host_.period_start(app_);
    app_.foc_tick();
    for (int i = 0; i < substeps_; ++i) {
      const double tl = time_ - t_start;
      const Vec2<double> q = q0 + tl * q_dot;
      motors_.step(q, q_dot);
      for (int m = 0; m < 2; ++m)
        sum[m] += motors_.motor(m).mean_torque() - motors_.motor(m).cogging_torque(q[m]);
      ++n;
      time_ += h_;
    }
    if (impedance) {
      ++impedance_ticks_run_;
      record_tick(theta + t_local * theta_dot, theta_dot, tick_start);
    }
  }
  if (n == 0) return tau_last_;
  const double span = time_ - t_start;
  Vec2<double> mean = sum / static_cast<double>(n);
  // Friction, applied by a world that integrates explicitly over the span: capped at the torque
  // that stops the rotor within it (J_r |w| / span), so that the stiff regularised Coulomb law
  // can slow a rotor to rest but never flip its velocity back and forth (chatter).
  for (int m = 0; m < 2; ++m) {
    const MotorParams& mp = motors_.motor(m).params();  // the true motor (its truth's scales)
    double f = world_friction_ ? mp.viscous * q_dot[m]
                               : motors_.motor(m).friction_torque(q_dot[m], coulomb_speed_);
    const double cap = mp.rotor_inertia * std::fabs(q_dot[m]) / span;
    if (std::fabs(f) > cap) f = f > 0.0 ? cap : -cap;
    mean[m] -= f;
  }
  tau_last_ = transmission_.joint_torques(mean);
  return tau_last_;
}

}  // namespace qdd::sim
