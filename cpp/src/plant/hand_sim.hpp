#pragma once
//! The simulated two-finger hand: two FingerPlants, each driven by its own
//! qdd::FingerController<double> (the firmware's control stack) exactly as the MCU drives the
//! hardware -- sense, tick, apply, advance one FOC period -- plus what makes long runs cheap
//! from Python: per-period desired trajectories held in C++ and a recorder writing one row per
//! impedance period into preallocated buffers.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "plant/finger_plant.hpp"

namespace qdd::sim {

//! The recorded signals, each two columns (one per joint/motor/axis) except the last few.
//! Names are "<side>.<name>" in Python; desired, commanded, measured and true values apart.
enum class Signal : std::uint8_t {
  // desired (what the user asked for)
  kXDesired, kThetaDesired,
  // commanded (what the controller computed)
  kForce, kTauJointDesired, kTauJoint, kTauMotor, kIqRef, kUq, kUd,
  // measured (what the controller sees through its sensors)
  kTheta, kThetaDot, kX, kXDot, kQ, kQDot, kIq, kId, kTemperature,
  // truth (the plant's state, which hardware cannot see)
  kThetaTrue, kThetaDotTrue, kXTrue, kContactForce, kIqTrue, kIdTrue, kShaftTorque,
  kTemperatureTrue,
  kCount
};
//! The Python-side name of a signal, e.g. "x_desired".
const char* signal_name(Signal s);
//! One-column flags recorded per finger.
enum class Flag : std::uint8_t {
  kMode, kSpecialCase, kForceLimited, kCurrentLimited, kTriggerFired, kFaults, kCount
};
//! The Python-side name of a flag, e.g. "special_case_active".
const char* flag_name(Flag f);

class HandSim {
 public:
  //! Both fingers at rest at theta = (pi/2, pi/4), controllers idle and referenced.
  HandSim(const HandConfig<double>& config, std::uint64_t seed, const PlantOptions& options = {});

  FingerPlant& plant(int side) { return plant_[side]; }                //!< side 0 left, 1 right
  const FingerPlant& plant(int side) const { return plant_[side]; }   //!< read only
  FingerController<double>& controller(int side) { return ctrl_[side]; }  //!< its control stack
  const FingerController<double>& controller(int side) const { return ctrl_[side]; }  //!< r/o

  //! Puts a finger at rest at theta (rad) and re-references its encoders there (homing).
  void set_joint_angles(int side, const Vec2<double>& theta);
  //! Per-period desired fingertip positions (m, finger frame, row-major (n, 2)): while rows
  //! remain, each impedance period replaces the Cartesian command's x_d by the next row (the
  //! finger must be in Cartesian mode; its gains stay). Copied.
  void set_trajectory(int side, const double* rows, std::size_t n);
  //! Stops a trajectory (the last x_d stays).
  void clear_trajectory(int side) { traj_[side].clear(); traj_pos_[side] = 0; }
  //! Rows of a trajectory not yet used.
  std::size_t trajectory_remaining(int side) const { return traj_[side].size() / 2 - traj_pos_[side]; }

  //! Runs `periods` impedance periods (foc_ratio FOC ticks each). Stops early when a plant
  //! diverges; returns the fault (kNone when all periods ran) and which side in *side.
  PlantFault run(long periods, int* side = nullptr);

  //! Starts recording with room for `capacity` rows (allocated now, never during run()).
  void start_recording(std::size_t capacity);
  //! Stops recording; the buffers stay readable until the next start.
  void stop_recording() { recording_ = false; }
  bool recording() const { return recording_; }  //!< a recording is running
  std::size_t rows() const { return rows_; }  //!< rows recorded
  std::size_t capacity() const { return capacity_; }  //!< rows reserved
  //! Recorded time column (s), rows() entries.
  const double* time_column() const { return t_.data(); }
  //! A recorded two-column signal, row-major (rows(), 2).
  const double* signal(int side, Signal s) const {
    return sig_[side][static_cast<int>(s)].data();
  }
  //! A recorded one-column flag (rows()).
  const double* flag(int side, Flag f) const { return flags_[side][static_cast<int>(f)].data(); }

  double time() const { return plant_[0].time(); }  //!< hand time (s)
  double period() const { return ctrl_[0].impedance_period(); }  //!< impedance period (s)
  const HandConfig<double>& config() const { return config_; }   //!< description in use

 private:
  void record_row();
  Vec2<double> value(int side, Signal s) const;
  double flag_value(int side, Flag f) const;

  HandConfig<double> config_;
  FingerPlant plant_[2];
  FingerController<double> ctrl_[2];
  std::vector<double> traj_[2];
  std::size_t traj_pos_[2] = {0, 0};
  std::vector<double> t_;
  std::vector<double> sig_[2][static_cast<int>(Signal::kCount)];
  std::vector<double> flags_[2][static_cast<int>(Flag::kCount)];
  std::size_t rows_ = 0, capacity_ = 0;
  bool recording_ = false;
};

}  // namespace qdd::sim
