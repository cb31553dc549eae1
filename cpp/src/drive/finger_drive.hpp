#pragma once
//! The finger firmware application driven from a world simulator (MuJoCo) that owns the
//! finger's mechanism: qdd::firmware::FingerApp (float, the code the ESP32 runs) over a "world
//! HAL" -- micros() from drive time, read_sensors from the motors at the motor angles of the
//! world's joint state (q = G^-1 theta, advanced by q_dot within a step), write_duties to the
//! motors, no serial port. Commands go to app() directly. Around the app the drive keeps what a
//! host keeps: a trajectory feeder (segments beyond the ring's eight topped up each impedance
//! period), the heartbeat that feeds the app's watchdog, and a FingerRecorder of the MuJoCo
//! columns (record/schema.hpp) with the world's truth; the calibration store is its memory
//! (reboot() loads it, as the simulated hand's). Rotor inertia is not included: the world adds
//! the true rotors' (motor(m).params(), a hidden truth included) as armature, reflected onto
//! the joints, or on the motor tendons where a finger's two differ. The rotors' Coulomb friction is the
//! world's when it models it (world_friction true: the MuJoCo world puts it on one fixed tendon
//! per motor, q_m = (G^-1 theta)_m, as MuJoCo's dry-friction constraint, which sticks: an
//! explicitly coupled 1 ms world step cannot hold FingerPlant's stiff stick spring). Otherwise
//! the drive applies it as regularised Coulomb, so a load below motor.coulomb_friction creeps
//! (0.02 rad/s at 90 % of it). The viscous part is always the drive's.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "drive/direct_host.hpp"
#include "finger_app.hpp"
#include "plant/finger_plant.hpp"
#include "plant/hand_truth.hpp"
#include "record/recorder.hpp"

namespace qdd::sim {

class FingerDrive {
 public:
  //! A drive for a validated description; the motors' sensor noise is seeded with seed.
  //! world_friction: the world applies the motors' Coulomb friction (see above).
  //! truth (optional, validated): the hidden truth (docs/calibration.md). The drive's motors,
  //! driver and encoders are built from truth->plant's motor, driver and encoder sections and
  //! this side's truth->motor[side]; the app is told config. The mechanism is the world's,
  //! built from config: a plant differing from it elsewhere is refused first
  //! (unhonoured_plant_field).
  FingerDrive(const HandConfig<double>& config, Side side, std::uint64_t seed,
              bool world_friction = false, const HandTruth* truth = nullptr);
  bool world_friction() const { return world_friction_; }  //!< see the constructor
  //! The first field of plant (a dotted name) that a world built from config cannot honour:
  //! one outside the motor, driver and encoder sections that differs from config's (the
  //! mechanism, geometry and contacts are the world's, from config; control is the firmware's,
  //! told config). nullptr when the drive and the world together are the plant.
  static const char* unhonoured_plant_field(const HandConfig<double>& config,
                                            const HandConfig<double>& plant);
  //! True when the drive's motors deviate from config (a non-nominal truth).
  bool has_truth() const { return has_truth_; }

  //! Power-cycles the app as the hardware's reset does: it starts again from the description
  //! it was told and loads the record its store holds (FingerApp::init), the finger at rest at
  //! joint angles theta (rad, the world's) and referenced from the homing pose as
  //! HandSim::reboot is. Paths and the feeder are dropped.
  void reboot(const Vec2<double>& theta);
  //! The calibration store (memory: it outlives reboot(), not the drive); empty when none.
  std::vector<std::uint8_t>& store() { return store_; }

  //! The firmware application (its command API; re-read foc_period() as it changes).
  firmware::FingerApp& app() { return app_; }
  const firmware::FingerApp& app() const { return app_; }  //!< read only

  //! Runs the FOC ticks that fall within the next dt of world time (drive time follows world
  //! time, so a changed control.impedance_rate re-times the ticks from the next one on) at the
  //! world's joint state theta, theta_dot (the angle advanced by theta_dot within dt for the
  //! encoder readings). Returns the mean joint torque (N m) the motors delivered over those
  //! ticks, G^-T (kt i_q - cogging - friction), with each rotor's friction capped at
  //! J_r |q_dot| / dt (it may stop a rotor within the world's step, never reverse it: explicit
  //! coupling stays chatter-free); the previous torque when no tick fell within dt.
  //! Each impedance tick first tops up the ring from the feeder and feeds the watchdog (when
  //! the heartbeat is on), and after it records one row.
  Vec2<double> advance(const Vec2<double>& theta, const Vec2<double>& theta_dot, double dt);
  //! Impedance ticks the latest advance() ran (0 or 1 when dt is at most one period).
  int impedance_ticks_run() const { return impedance_ticks_run_; }
  //! Re-homes the encoders at joint angles theta (rad) and zeroes the currents: for a world
  //! that teleports the finger (the encoder tracker assumes < half a turn between readings).
  //! The app reports the homed pose at once (at rest).
  void set_joint_angles(const Vec2<double>& theta);
  //! The app's report after its latest impedance tick (after a set_joint_angles: the homed
  //! pose, at rest).
  const FingerReport& report() const { return app_.report(); }

  //! Plays segments from the fingertip's position: the first ones into the app's ring, the
  //! rest queued and topped up as the ring frees slots. A looping path must fit the ring
  //! (kBufferTooSmall otherwise). Nothing changes on refusal (the ring was cleared first).
  Status follow(const TrajectorySegment<float>* segments, std::size_t n,
                const firmware::TrajectoryGains& gains, bool loop);
  //! Stops and empties the ring and the feeder (the last setpoint stays).
  Status stop_trajectory();
  std::size_t feeder_pending() const { return host_.pending(); }  //!< queued segments
  //! On (the default): every impedance tick feeds the app's watchdog, as a connected host
  //! does; off: it trips after control.watchdog_timeout while the finger is active.
  void set_heartbeat(bool on) { host_.set_heartbeat(on); }
  bool heartbeat() const { return host_.heartbeat(); }  //!< see set_heartbeat

  //! Net contact force (N, finger frame) on the finger's links, from the world after its step;
  //! held until changed and recorded as the truth's contact_force.
  void set_contact_force(const Vec2<double>& f) { truth_.contact_force = f; }
  //! The truth as of the latest impedance tick: the world's joint state and fingertip, the
  //! contact force it set, the motors' currents and temperatures.
  const record::PlantTruth& truth() const { return truth_; }
  record::FingerRecorder& recorder() { return recorder_; }  //!< rows per impedance tick
  const record::FingerRecorder& recorder() const { return recorder_; }  //!< read only

  double time() const { return time_; }   //!< drive time (s)
  Side side() const { return side_; }     //!< which finger
  double foc_period() const { return static_cast<double>(app_.foc_period()); }  //!< now (s)
  double impedance_period() const { return static_cast<double>(app_.impedance_period()); }  //!< (s)
  const Transmission<double>& transmission() const { return transmission_; }  //!< G
  const MotorModel& motor(int m) const { return motors_.motor(m); }  //!< true motor state

 private:
  //! The only door the app has: the drive's clock, motors and sensors.
  class WorldHal final : public firmware::Hal {
   public:
    explicit WorldHal(FingerDrive* d) : d_(d) {}
    std::uint32_t micros() override;
    void read_sensors(FingerSensors<float>* sensors) override;
    void write_duties(const FingerDuties<float>& duties) override;
    std::size_t serial_read(std::uint8_t*, std::size_t) override { return 0; }
    std::size_t serial_write(const std::uint8_t*, std::size_t n) override { return n; }
    //! The store is the drive's memory (FingerDrive::store), as the simulated hand's PlantHal.
    bool store_calibration(const std::uint8_t* data, std::size_t n) override;
    std::size_t load_calibration(std::uint8_t* buf, std::size_t cap) override;  //!< see above

   private:
    FingerDrive* d_;
  };

  void retime();  // motors' sub-step after a change of the FOC period
  // After an impedance tick that started at tick_start, the world's joint state then: the
  // truth updated and, when recording, one row.
  void record_tick(const Vec2<double>& theta, const Vec2<double>& theta_dot, double tick_start);

  HandConfig<double> config_;  // told to the app
  HandConfig<double> plant_;   // the motors', driver's and encoders' description (the truth's)
  MotorTruth motor_truth_[2]{};
  bool has_truth_ = false;
  std::vector<std::uint8_t> store_;  // the calibration record (WorldHal)
  Side side_;
  std::uint64_t seed_;
  Transmission<double> transmission_{};
  Finger2R<double> finger_{};
  WorldHal hal_{this};
  firmware::FingerApp app_{};
  MotorPair motors_{};
  DirectHost host_{};  // path feeder and heartbeat (what a connected host does)
  record::FingerRecorder recorder_{record::kMujoco};
  record::PlantTruth truth_{};
  Vec2<double> q_now_{0.0, 0.0};  // motor angles the sensors read now
  Vec2<double> tau_last_{0.0, 0.0};
  int substeps_ = 2;
  bool world_friction_ = false;  // the world applies the rotors' Coulomb friction
  double h_ = 1e-4;
  double foc_dt_ = 2e-4;  // the FOC period the motors are prepared for
  double coulomb_speed_ = 0.01;
  double time_ = 0.0;    // drive time: FOC ticks run (s)
  double target_ = 0.0;  // world time reached (s)
  int impedance_ticks_run_ = 0;
  bool referenced_ = false;
};

}  // namespace qdd::sim
