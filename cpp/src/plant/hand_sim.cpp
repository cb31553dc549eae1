#include "plant/hand_sim.hpp"

namespace qdd::sim {

const char* signal_name(Signal s) {
  switch (s) {
    case Signal::kXDesired: return "x_desired";
    case Signal::kThetaDesired: return "theta_desired";
    case Signal::kForce: return "force";
    case Signal::kTauJointDesired: return "tau_joint_desired";
    case Signal::kTauJoint: return "tau_joint";
    case Signal::kTauMotor: return "tau_motor";
    case Signal::kIqRef: return "iq_ref";
    case Signal::kUq: return "u_q";
    case Signal::kUd: return "u_d";
    case Signal::kTheta: return "theta";
    case Signal::kThetaDot: return "theta_dot";
    case Signal::kX: return "x";
    case Signal::kXDot: return "x_dot";
    case Signal::kQ: return "q";
    case Signal::kQDot: return "q_dot";
    case Signal::kIq: return "i_q";
    case Signal::kId: return "i_d";
    case Signal::kTemperature: return "temperature";
    case Signal::kThetaTrue: return "theta_true";
    case Signal::kThetaDotTrue: return "theta_dot_true";
    case Signal::kXTrue: return "x_true";
    case Signal::kContactForce: return "contact_force";
    case Signal::kIqTrue: return "i_q_true";
    case Signal::kIdTrue: return "i_d_true";
    case Signal::kShaftTorque: return "shaft_torque";
    case Signal::kTemperatureTrue: return "temperature_true";
    case Signal::kCount: break;
  }
  return "?";
}

const char* flag_name(Flag f) {
  switch (f) {
    case Flag::kMode: return "mode";
    case Flag::kSpecialCase: return "special_case_active";
    case Flag::kForceLimited: return "force_limited";
    case Flag::kCurrentLimited: return "current_limited";
    case Flag::kTriggerFired: return "trigger_fired";
    case Flag::kFaults: return "faults";
    case Flag::kCount: break;
  }
  return "?";
}

HandSim::HandSim(const HandConfig<double>& config, std::uint64_t seed, const PlantOptions& options)
    : config_(config),
      plant_{FingerPlant(config, Side::kLeft, 2 * seed, options),
             FingerPlant(config, Side::kRight, 2 * seed + 1, options)} {
  for (int s = 0; s < 2; ++s) {
    ctrl_[s].configure(config, nullptr);  // precondition: config passed validate()
    set_joint_angles(s, plant_[s].theta());
  }
}

void HandSim::set_joint_angles(int side, const Vec2<double>& theta) {
  plant_[side].set_joint_angles(theta);
  std::uint32_t raw[2];
  plant_[side].encoder_raw(raw);  // homing reads the encoders only: no noise drawn
  ctrl_[side].set_encoder_reference(raw, plant_[side].q());
}

void HandSim::set_trajectory(int side, const double* rows, std::size_t n) {
  traj_[side].assign(rows, rows + 2 * n);
  traj_pos_[side] = 0;
}

void HandSim::start_recording(std::size_t capacity) {
  capacity_ = capacity;
  rows_ = 0;
  t_.assign(capacity, 0.0);
  for (int s = 0; s < 2; ++s) {
    for (auto& v : sig_[s]) v.assign(2 * capacity, 0.0);
    for (auto& v : flags_[s]) v.assign(capacity, 0.0);
  }
  recording_ = true;
}

PlantFault HandSim::run(long periods, int* side) {
  const std::uint32_t ratio = ctrl_[0].foc_ratio();
  const double foc_dt = ctrl_[0].foc_period();
  FingerDuties<double> duties;
  for (long p = 0; p < periods; ++p) {
    for (int s = 0; s < 2; ++s) {
      if (traj_pos_[s] < traj_[s].size() / 2 && ctrl_[s].state().mode == ControlMode::kCartesian) {
        CartesianImpedanceCommand<double> cmd = ctrl_[s].cartesian_command();
        cmd.x_d = Vec2<double>(traj_[s][2 * traj_pos_[s]], traj_[s][2 * traj_pos_[s] + 1]);
        ++traj_pos_[s];
        ctrl_[s].set_cartesian_impedance(cmd);
      }
    }
    for (std::uint32_t k = 0; k < ratio; ++k) {
      for (int s = 0; s < 2; ++s) {
        FingerPlant& plant = plant_[s];
        ctrl_[s].tick(plant.sense(), &duties);
        plant.apply(duties);
        plant.advance(foc_dt);
        if (plant.fault() != PlantFault::kNone) {
          if (side) *side = s;
          return plant.fault();
        }
      }
    }
    if (recording_ && rows_ < capacity_) record_row();
  }
  return PlantFault::kNone;
}

Vec2<double> HandSim::value(int side, Signal sig) const {
  const FingerControlState<double>& st = ctrl_[side].state();
  const FingerPlant& pl = plant_[side];
  switch (sig) {
    case Signal::kXDesired: return ctrl_[side].cartesian_command().x_d;
    case Signal::kThetaDesired: return ctrl_[side].joint_command().theta_d;
    case Signal::kForce: return st.force;
    case Signal::kTauJointDesired: return st.tau_joint_desired;
    case Signal::kTauJoint: return st.tau_joint;
    case Signal::kTauMotor: return st.tau_motor;
    case Signal::kIqRef: return st.iq_ref;
    case Signal::kUq: return st.u_q;
    case Signal::kUd: return st.u_d;
    case Signal::kTheta: return st.theta;
    case Signal::kThetaDot: return st.theta_dot;
    case Signal::kX: return st.x;
    case Signal::kXDot: return st.x_dot;
    case Signal::kQ: return st.q;
    case Signal::kQDot: return st.q_dot;
    case Signal::kIq: return st.i_q;
    case Signal::kId: return st.i_d;
    case Signal::kTemperature: return st.temperature;
    case Signal::kThetaTrue: return pl.theta();
    case Signal::kThetaDotTrue: return pl.theta_dot();
    case Signal::kXTrue: return pl.x();
    case Signal::kContactForce: return pl.contact_force();
    case Signal::kIqTrue: return Vec2<double>(pl.i_q(0), pl.i_q(1));
    case Signal::kIdTrue: return Vec2<double>(pl.i_d(0), pl.i_d(1));
    case Signal::kShaftTorque: return pl.shaft_torque();
    case Signal::kTemperatureTrue: return pl.winding_temperature();
    case Signal::kCount: break;
  }
  return Vec2<double>::Zero();
}

double HandSim::flag_value(int side, Flag f) const {
  const FingerControlState<double>& st = ctrl_[side].state();
  switch (f) {
    case Flag::kMode: return static_cast<double>(st.mode);
    case Flag::kSpecialCase: return st.special_case_active ? 1.0 : 0.0;
    case Flag::kForceLimited: return st.force_limited ? 1.0 : 0.0;
    case Flag::kCurrentLimited: return st.current_limited ? 1.0 : 0.0;
    case Flag::kTriggerFired: return st.trigger_fired ? 1.0 : 0.0;
    case Flag::kFaults: return static_cast<double>(st.faults);
    case Flag::kCount: break;
  }
  return 0.0;
}

void HandSim::record_row() {
  t_[rows_] = time();
  for (int s = 0; s < 2; ++s) {
    for (int k = 0; k < static_cast<int>(Signal::kCount); ++k) {
      const Vec2<double> v = value(s, static_cast<Signal>(k));
      sig_[s][k][2 * rows_] = v[0];
      sig_[s][k][2 * rows_ + 1] = v[1];
    }
    for (int k = 0; k < static_cast<int>(Flag::kCount); ++k)
      flags_[s][k][rows_] = flag_value(s, static_cast<Flag>(k));
  }
  ++rows_;
}

}  // namespace qdd::sim
