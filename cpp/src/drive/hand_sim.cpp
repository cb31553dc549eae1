#include "drive/hand_sim.hpp"

#include <algorithm>

namespace qdd::sim {

// ---- PlantHal ------------------------------------------------------------------------------

std::uint32_t PlantHal::micros() {
  // Wraps at 2^32 us like the MCU's counter; the app only takes differences.
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(plant_->time() * 1e6 + 0.5));
}

void PlantHal::read_sensors(FingerSensors<float>* s) {
  const FingerSensors<double> d = plant_->sense();
  for (int m = 0; m < 2; ++m) {
    s->encoder_raw[m] = d.encoder_raw[m];
    s->currents[m].a = static_cast<float>(d.currents[m].a);
    s->currents[m].b = static_cast<float>(d.currents[m].b);
    s->currents[m].c = static_cast<float>(d.currents[m].c);
  }
}

void PlantHal::write_duties(const FingerDuties<float>& f) {
  FingerDuties<double> d;
  for (int m = 0; m < 2; ++m) d.motor[m] = {f.motor[m].a, f.motor[m].b, f.motor[m].c};
  plant_->apply(d);
}

bool PlantHal::store_calibration(const std::uint8_t* data, std::size_t n) {
  store_.assign(data, data + n);
  return true;
}

std::size_t PlantHal::load_calibration(std::uint8_t* buf, std::size_t cap) {
  if (store_.empty() || store_.size() > cap) return 0;
  std::copy(store_.begin(), store_.end(), buf);
  return store_.size();
}

// ---- HandSim -------------------------------------------------------------------------------

HandSim::HandSim(const HandConfig<double>& config, std::uint64_t seed, const PlantOptions& options)
    : HandSim(config, HandTruth::nominal(config), seed, options) {}

HandSim::HandSim(const HandConfig<double>& config, const HandTruth& truth, std::uint64_t seed,
                 const PlantOptions& options)
    : config_(config),
      truth_(truth),
      plant_{FingerPlant(truth.plant, Side::kLeft, 2 * seed, options, truth.motor[0]),
             FingerPlant(truth.plant, Side::kRight, 2 * seed + 1, options, truth.motor[1])},
      hal_{PlantHal(&plant_[0]), PlantHal(&plant_[1])} {
  const HandConfig<float> cfg = convert_config<float>(config);
  for (int s = 0; s < 2; ++s) {
    app_[s].init(&hal_[s], cfg, static_cast<std::uint8_t>(s));  // precondition: valid config
    place(s, plant_[s].theta());
  }
}

void HandSim::place(int side, const Vec2<double>& theta) {
  plant_[side].set_joint_angles(theta);
  std::uint32_t raw[2];
  plant_[side].encoder_raw(raw);  // homing reads the encoders only: no noise drawn
  const Vec2<double> q = plant_[side].q();
  app_[side].set_encoder_reference(raw, Vec2<float>(static_cast<float>(q[0]),
                                                     static_cast<float>(q[1])));
}

void HandSim::reboot(int side) {
  app_[side].init(&hal_[side], convert_config<float>(config_), static_cast<std::uint8_t>(side));
  host_[side].stop(app_[side]);
  // At power-up the firmware takes the pose for the homing pose (the ESP32's boot); a stored
  // joint zero refines it to the pose itself (within half a motor turn of home).
  std::uint32_t raw[2];
  plant_[side].encoder_raw(raw);
  const Vec2<double> home(config_.hand.home_theta1, config_.hand.home_theta2);
  const Vec2<double> q = plant_[side].transmission().motor_angles(home);
  app_[side].set_encoder_reference(raw, Vec2<float>(static_cast<float>(q[0]),
                                                     static_cast<float>(q[1])));
}

Status HandSim::follow(int side, const TrajectorySegment<float>* segments, std::size_t n,
                       const firmware::TrajectoryGains& gains, bool loop) {
  return host_[side].follow(app_[side], segments, n, gains, loop);
}

Status HandSim::stop_trajectory(int side) { return host_[side].stop(app_[side]); }

PlantFault HandSim::run(long periods, int* side) {
  for (int s = 0; s < 2; ++s) {  // the fingers do not interact: each runs its own loop
    FingerPlant& plant = plant_[s];
    firmware::FingerApp& app = app_[s];
    record::FingerRecorder& rec = rec_[s];
    for (long p = 0; p < periods; ++p) {
      host_[s].period_start(app);
      const std::uint32_t ratio = app.foc_ratio();
      // The FOC period of the app's rate in double (the plant's own clock), re-read each period:
      // a SetParam of control.impedance_rate or foc_ratio re-times the plant's sub-steps too.
      const HandConfig<float>::Control& c = app.config().control;
      plant.set_foc_period(1.0 / (static_cast<double>(c.impedance_rate) *
                                  static_cast<double>(c.foc_ratio)));
      for (std::uint32_t k = 0; k < ratio; ++k) {
        app.foc_tick();  // k == 0 is the impedance tick: it publishes the report
        if (k == 0 && rec.recording()) {
          // The row carries the instant the report was measured, with the truth of that instant.
          const record::PlantTruth t = truth(s);
          rec.add(plant.time(), app.report(), &t);
        }
        plant.advance(plant.foc_period());
        if (plant.fault() != PlantFault::kNone) {
          if (side) *side = s;
          return plant.fault();
        }
      }
    }
  }
  return PlantFault::kNone;
}

void HandSim::start_recording(std::size_t capacity) {
  for (auto& r : rec_) r.start(capacity);
}

void HandSim::stop_recording() {
  for (auto& r : rec_) r.stop();
}

record::PlantTruth HandSim::truth(int side) const {
  const FingerPlant& p = plant_[side];
  record::PlantTruth t;
  t.theta = p.theta();
  t.theta_dot = p.theta_dot();
  t.x = p.x();
  t.contact_force = p.contact_force();
  t.i_q = Vec2<double>(p.i_q(0), p.i_q(1));
  t.i_d = Vec2<double>(p.i_d(0), p.i_d(1));
  t.temperature = p.winding_temperature();
  t.shaft_torque = p.shaft_torque();
  return t;
}

}  // namespace qdd::sim
