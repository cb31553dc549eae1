#pragma once
//! The simulated finger (host only): two BLDC motors with their drivers and sensors, the belt
//! and bevel differential, and the 2R finger's rigid-body dynamics with joint-limit stops, an
//! external fingertip force and a fixed compliant surface (a scale or a table).
//!
//! FingerPlant is the hardware: sense() gives what the MCU reads (raw encoder counts, noisy
//! quantised phase currents), apply() takes the PWM duties it writes, advance() moves time on.
//! Whoever drives it runs qdd::FingerController<double> -- the firmware's own control stack --
//! in between (see HandSim, cpp/src/drive). FingerDrive (cpp/src/drive/finger_drive.hpp) is the
//! motors, sensors and controller without the mechanism, for a world simulator (MuJoCo) that
//! owns the finger's dynamics. The plant is physics alone: it includes nothing of the firmware
//! application (tests/cpp/check_layers.cmake checks it).
//!
//! Mechanics, in joint coordinates theta (the transmission is rigid, q = G^-1 theta):
//!   (M(theta) + G^-T J_r G^-1) theta_dd + C(theta, theta_dot) theta_dot + g(theta)
//!       = G^-T (kt i_q - cogging - friction) + J^T (F_ext + F_contact) + tau_limits - b_j theta_dot
//! integrated with a fixed step by semi-implicit Euler whose velocity-dependent forces
//! (damping, contact damping, stop damping) and stiff stick springs are linearised implicitly.
//!
//! Friction at the rotors and at the surface is stick-slip (a reset-integrator, or
//! elasto-plastic, model): while a contact sticks, friction is a stiff spring from an anchor
//! plus a damper, and holds any load up to its breakaway (motor.static_friction; contact.
//! static_friction x the normal force), so a load below breakaway moves nothing but the spring's
//! deflection (a fraction of an encoder count; contact.tangential_stiffness at the tip). Beyond
//! breakaway it slips: friction is the kinetic value (motor.coulomb_friction; contact.friction x
//! the normal force) against the motion, and the anchor is dragged along; when the motion stops
//! or turns back, the anchor stays and it sticks again. The joints have viscous friction only
//! (finger.joint_friction): their Coulomb share is the motors' (bearings and belt). The currents use the exact
//! exponential integrator of motor_model.hpp, by default one step per FOC period (200 us): it
//! is exact for the period's held PWM voltage and the speed the mechanics holds over its step,
//! so finer sub-steps (PlantOptions::substeps) give the same currents to rounding (a test
//! compares 1 and 4). The mechanics steps every PlantOptions::mechanical_ratio sub-steps
//! (default one FOC period) with the mean motor torque of those sub-steps, the motor angle
//! extrapolated in between.
//!
//! Where the numbers come from (all from the hand description, HandConfig, unless noted):
//!   motor.kv -> kt = 60/(2 pi KV) and flux lambda = kt/(3/2 p) (thesis KV, docs/hand.md section 5);
//!   motor.pole_pairs, phase_resistance, phase_inductance, rotor_inertia, viscous/coulomb
//!   friction, cogging_amplitude/periods, thermal_* -- documented assumptions there; copper's
//!   tempco 0.00393/K (physics); driver.* (12 V bus from the thesis, DRV8302 sense gain, ESP32
//!   12-bit ADC, offset/noise assumptions); encoder.counts_per_rev (AS5048A, thesis);
//!   finger.l1/l2/link masses/joint_friction and joint limits (thesis limits, chosen lengths);
//!   contact.* for the surface. Plant-only choices (stop stiffness, the rotors' stick springs, the
//!   share of friction in the belt/differential, runaway thresholds) are PlantOptions below,
//!   each marked as an assumption. The encoder is mounted with its zero at electrical zero.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "plant/hand_truth.hpp"
#include "plant/motor_model.hpp"
#include "qdd/core.hpp"

namespace qdd::sim {

//! A fixed half-plane the fingertip can press: free side where (x - point) . normal > 0.
//! Stiffness, damping and friction come from the hand description (contact.*).
struct Surface {
  bool enabled = false;              //!< false: no surface
  Vec2<double> point{0.0, 0.0};      //!< a point on the surface, finger frame (m)
  Vec2<double> normal{0.0, 1.0};     //!< unit outward normal (toward the free side)
};

//! What the motor rotors are doing, for motor-bench experiments with the finger detached.
enum class MotorHold : std::uint8_t {
  kFree = 0,    //!< the rotors move under their torques (normal operation)
  kLocked = 1,  //!< a dynamometer holds both rotors still (torque-vs-current test, R1)
};

//! Simulation options that are not hand parameters.
struct PlantOptions {
  //! Electrical sub-steps per FOC period. 1 (200 us at 5 kHz) is exact: the integrator is the
  //! closed form for the period's held voltage at the mechanical step's constant speed, so more
  //! sub-steps at the same speed only split it (they change results by rounding, about 1e-15).
  int substeps = 1;
  //! Electrical sub-steps per mechanical step, at most `substeps` (the mechanism's time
  //! constants are milliseconds; its step uses the mean motor torque of those sub-steps).
  //! With substeps = 1: the finger moves once per FOC period (200 us).
  int mechanical_ratio = 1;
  bool finger_attached = true;   //!< false: motors run free (thesis's "finger not attached")
  bool gravity = true;           //!< gravity on the links
  Vec2<double> gravity_vector{0.0, -9.81};  //!< finger frame (m/s^2): hand upright, fingers up
  Surface surface{};             //!< a fixed surface (scale, table), off by default
  MotorHold hold = MotorHold::kFree;  //!< motor-bench mode
  bool sensor_noise = true;      //!< false: ideal current sensing (no noise/offset/quantisation)
  //! Stick-slip friction's pre-sliding stiffness at each rotor while it sticks (N m/rad): a
  //! numerical stand-in for a rigid stick, chosen so that the deflection at breakaway
  //! (motor.static_friction / 50 = 4.8e-5 rad) is an eighth of one encoder count
  //! (2 pi / 16384 = 3.8e-4 rad); its mode (205 Hz on the rotor inertia alone) is integrated
  //! implicitly, so it is stable at any step.
  double presliding_stiffness = 50.0;
  //! Damping of that stick (N m s/rad): critical on the rotor inertia, 2 sqrt(50 x 3e-5).
  double presliding_damping = 0.08;
  double limit_stiffness = 50.0;   //!< joint-stop stiffness (N m/rad); assumption
  double limit_damping = 0.05;     //!< joint-stop damping (N m s/rad); assumption
  //! Share of motor.coulomb_friction ("bearing + belt") that belongs to the belt and the
  //! differential, and so disappears with the finger detached; assumption (half).
  double mechanism_friction_share = 0.5;
  double max_speed = 2000.0;       //!< |q_dot| beyond this (rad/s) is called a runaway
  double max_current = 200.0;      //!< |i| beyond this (A) is called a runaway
};

//! Why a plant stopped (divergence detection).
enum class PlantFault : std::uint8_t {
  kNone = 0,
  kNotFinite = 1,       //!< NaN/inf in the state
  kRunawaySpeed = 2,    //!< a motor spun beyond PlantOptions::max_speed
  kRunawayCurrent = 3,  //!< a winding current beyond PlantOptions::max_current
};

//! A human sentence naming the likely cause of a plant fault; never null.
const char* plant_fault_text(PlantFault f);

//! One link's mass properties as the plant models it (and the MuJoCo world copies): a uniform
//! rod of the link's length with the fingertip lumped into link 2's finger.link2_mass.
struct LinkInertial {
  double mass = 0.0;     //!< kg (finger.link1_mass / link2_mass)
  double com = 0.0;      //!< centre of mass from the link's own joint, along the link (m)
  double inertia = 0.0;  //!< about the centre of mass, normal to the finger plane (kg m^2)
};

//! The 2R finger's link dynamics: M(theta), C(theta, theta_dot) theta_dot, g(theta).
//! Uniform links with the centre of mass at mid-length, tip mass lumped into link 2.
struct LinkDynamics {
  double l1 = 0.055, l2 = 0.045;  //!< link lengths (m)
  double m1 = 0.02, m2 = 0.012;   //!< link masses (kg)
  //! The links of a hand description (finger.l1, l2, link1_mass, link2_mass).
  static LinkDynamics from_config(const HandConfig<double>& config);
  //! Link i's (0 or 1) mass, centre of mass and inertia: the one computation the plant and
  //! the world's MJCF share.
  LinkInertial link(int i) const {
    const double l = i == 0 ? l1 : l2, m = i == 0 ? m1 : m2;
    return LinkInertial{m, 0.5 * l, m * l * l / 12.0};
  }
  //! Inertia matrix (kg m^2).
  Mat2<double> mass_matrix(const Vec2<double>& theta) const;
  //! Coriolis and centrifugal torques C theta_dot (N m).
  Vec2<double> coriolis(const Vec2<double>& theta, const Vec2<double>& theta_dot) const;
  //! Gravity torques g(theta) (N m) for gravity g_vec (m/s^2) in the finger frame.
  Vec2<double> gravity(const Vec2<double>& theta, const Vec2<double>& g_vec) const;
};

//! Two motors with drivers and sensors (shared by FingerPlant and drive/finger_drive.hpp's
//! FingerDrive).
class MotorPair {
 public:
  //! Reads the description; h is the electrical sub-step (s).
  //! coulomb_scale multiplies motor.coulomb_friction (1 with the mechanism attached).
  //! truth (optional, two entries): how each motor deviates from the description.
  void configure(const HandConfig<double>& config, std::uint64_t seed, double h,
                 bool sensor_noise, double coulomb_scale = 1.0,
                 const MotorTruth* truth = nullptr);
  //! Raw counts and measured currents at motor angles q.
  FingerSensors<double> sense(const Vec2<double>& q);
  //! Raw counts alone at motor angles q.
  void encoder_raw(const Vec2<double>& q, std::uint32_t raw[2]) const;
  //! Holds duties until the next apply.
  void apply(const FingerDuties<double>& duties);
  //! One electrical sub-step at motor angles q and speeds q_dot.
  void step(const Vec2<double>& q, const Vec2<double>& q_dot);
  //! A new electrical sub-step h (s); currents, temperatures and noise state carry on.
  void set_substep(double h) {
    for (auto& m : motor_) m.set_substep(h);
  }
  //! Motor m's model.
  const MotorModel& motor(int m) const { return motor_[m]; }
  MotorModel& motor(int m) { return motor_[m]; }  //!< mutable (tests)

 private:
  //! Raw counts of motor m's encoder at motor angle q (the truth's mounting).
  std::uint32_t counts(int m, double q) const;

  MotorModel motor_[2]{};
  CurrentSensor sensor_[2]{};
  MotorTruth truth_[2]{};
  bool nominal_ = true;  // both motors exactly as described: the original fast paths
  Rng rng_{};
  std::uint32_t cpr_ = 16384;
  bool noise_ = true;
};

class FingerPlant {
 public:
  //! A finger at rest at theta = (pi/2, pi/4), zero currents, duties 0.5 (no voltage).
  FingerPlant(const HandConfig<double>& config, Side side, std::uint64_t seed,
              const PlantOptions& options = {});
  //! The same with a hidden truth of its two motors (truth[0], truth[1]; docs/calibration.md).
  FingerPlant(const HandConfig<double>& config, Side side, std::uint64_t seed,
              const PlantOptions& options, const MotorTruth truth[2]);

  //! Puts the finger at rest at joint angles theta (rad); currents to zero.
  void set_joint_angles(const Vec2<double>& theta);
  //! Puts the rotors at rest at motor angles q (rad) (same as set_joint_angles(G q)).
  void set_motor_angles(const Vec2<double>& q);
  //! What the MCU reads now: raw encoder counts and measured phase currents.
  FingerSensors<double> sense();
  //! The raw encoder counts alone (no current reading, so no noise drawn): for homing.
  void encoder_raw(std::uint32_t raw[2]) const;
  //! PWM duties, held (zero-order) until the next apply.
  void apply(const FingerDuties<double>& duties);
  //! Integrates dt seconds with fixed sub-steps of foc_period / substeps (dt is rounded to
  //! whole sub-steps, at least one). Does nothing once faulted.
  void advance(double dt);
  //! The FOC period the firmware now runs (s, > 0): the sub-step becomes dt / substeps, so each
  //! FOC tick is whole sub-steps at any control.impedance_rate (a driver calls it when the
  //! app's period changes; the state carries on).
  void set_foc_period(double dt);

  Vec2<double> theta() const { return theta_; }          //!< true joint angles (rad)
  Vec2<double> theta_dot() const { return theta_dot_; }  //!< true joint velocities (rad/s)
  Vec2<double> q() const;                                //!< true motor angles (rad)
  Vec2<double> q_dot() const;                            //!< true motor velocities (rad/s)
  Vec2<double> x() const;                                //!< true fingertip position (m)
  Vec2<double> x_dot() const;                            //!< true fingertip velocity (m/s)
  //! External fingertip force (N, finger frame), held until changed.
  void set_external_force(const Vec2<double>& f_tip_finger_frame);
  //! External torques on the rotors (N m), held until changed (motor-bench disturbances).
  void set_external_motor_torque(const Vec2<double>& tau);
  //! True while rotor m sticks (stick-slip friction at rest), false while it slips.
  bool rotor_sticks(int m) const { return rotor_[m].sticks; }
  //! True while the fingertip touches the surface and sticks to it.
  bool tip_sticks() const { return tip_in_contact_ && tip_.sticks; }
  //! Force the surface exerts on the fingertip (N, finger frame); zero off contact.
  Vec2<double> contact_force() const { return contact_force_; }
  //! Replaces the surface.
  void set_surface(const Surface& surface);
  double time() const { return time_; }  //!< simulated time (s)

  //! True electromagnetic motor torques kt i_q (N m).
  Vec2<double> motor_torque() const;
  //! Torques the rotors deliver to the transmission (N m): kt i_q minus cogging and friction;
  //! with MotorHold::kLocked this is what the dynamometer reads.
  Vec2<double> shaft_torque() const { return shaft_torque_; }
  //! True i_q and i_d (A) of motor m.
  double i_q(int m) const { return motors_.motor(m).i_q(); }
  double i_d(int m) const { return motors_.motor(m).i_d(); }  //!< true i_d (A)
  //! True winding temperatures (deg C) of both motors.
  Vec2<double> winding_temperature() const {
    return Vec2<double>(motors_.motor(0).temperature(), motors_.motor(1).temperature());
  }
  //! Latest fault (kNone while healthy).
  PlantFault fault() const { return fault_; }
  const PlantOptions& options() const { return options_; }     //!< options in use
  const HandConfig<double>& config() const { return config_; }  //!< description in use
  Side side() const { return side_; }                           //!< which finger
  double foc_period() const { return foc_dt_; }                 //!< FOC period (s)
  double substep() const { return h_; }                         //!< integration sub-step (s)
  const Transmission<double>& transmission() const { return transmission_; }  //!< G
  const Finger2R<double>& kinematics() const { return finger_; }              //!< l1, l2
  MotorPair& motors() { return motors_; }  //!< the motors (tests)

 private:
  void substep_once();
  void mechanical_step();
  //! One stick-slip contact in one coordinate: its anchor, mode and slip direction.
  struct StickSlip {
    double anchor = 0.0;  // where the stick spring is relaxed
    bool sticks = true;
    //! Friction opposing +coordinate at s, speed v: k (s - anchor) + b v while it sticks
    //! (stick spring k, damper b), the kinetic force against the slip while it slips.
    double force(double s, double v, double k, double b, double kinetic) const;
    //! After a step to s: breakaway (|k (s - anchor)| > stick_limit) or the anchor dragged
    //! to slip_limit / k behind s, and back to sticking once it needs no dragging.
    void update(double s, double k, double stick_limit, double slip_limit);
  };
  Vec2<double> contact(const Vec2<double>& x, const Vec2<double>& x_dot, Mat2<double>* d,
                       Mat2<double>* k, double* f_normal);

  HandConfig<double> config_;
  PlantOptions options_;
  Side side_;
  Transmission<double> transmission_{};
  Finger2R<double> finger_{};
  LinkDynamics links_{};
  MotorPair motors_{};
  Mat2<double> armature_ = Mat2<double>::Zero();  // G^-T J_r G^-1
  Vec2<double> theta_{0.0, 0.0};
  Vec2<double> theta_dot_{0.0, 0.0};
  Vec2<double> f_ext_{0.0, 0.0};
  Vec2<double> tau_motor_ext_{0.0, 0.0};
  Vec2<double> contact_force_{0.0, 0.0};
  Vec2<double> shaft_torque_{0.0, 0.0};
  double time_ = 0.0;
  double foc_dt_ = 2e-4;
  double h_ = 1e-4;
  int mech_ratio_ = 1;
  int em_count_ = 0;                        // electrical sub-steps since the mechanical step
  double mech_elapsed_ = 0.0;               // their duration (s)
  Vec2<double> em_sum_{0.0, 0.0};           // their summed electromagnetic torques (N m)
  PlantFault fault_ = PlantFault::kNone;
  StickSlip rotor_[2]{};     // each rotor's stick-slip friction, in motor angle (rad)
  StickSlip tip_{};          // the tip's along the surface, in tangential position (m)
  bool tip_in_contact_ = false;
};

}  // namespace qdd::sim
