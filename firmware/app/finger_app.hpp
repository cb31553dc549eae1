#pragma once
//! The finger firmware application: one FingerApp per ESP32 (one finger, two motors). It is the
//! unit every backend drives -- the ESP32 over its HAL and the serial protocol, the virtual hand
//! over the simulated plant behind a pseudo-terminal, the simulated hand and the MuJoCo world
//! over a plant/world HAL with commands passed in directly (no bytes). Mode, commands, the
//! trajectory ring, the trigger, limits, faults, the watchdog and the tick periods live here
//! and only here; after each impedance tick it publishes one FingerReport (qdd/report.hpp).
//!
//! Scheduling: the caller runs foc_tick() every foc_period() (a timer interrupt on the ESP32,
//! the plant's clock on the host) and poll() as often as it can; both periods follow the
//! configuration, so a SetParam of control.impedance_rate changes them at once (the caller
//! reads foc_period() before each tick).
//!
//! Safety (safe state = joint impedance with zero stiffness and damping control.safe_damping,
//! trajectory stopped, trigger disarmed):
//!  - watchdog: no command or heartbeat() for control.watchdog_timeout while not idle -> safe
//!    state and kFwFaultWatchdog latched;
//!  - joint limits: a joint beyond its limit by more than kJointLimitMargin while not idle ->
//!    safe state and kFwFaultJointLimit latched;
//!  - current limit (motor.max_current) and thermal protection (motor.max_temperature) run in the
//!    FingerController; its faults zero the currents;
//!  - latched faults refuse every motion command (kFault) until clear_faults().

#include <cstddef>
#include <cstdint>
#include <limits>

#include "calibration.hpp"
#include "hal.hpp"
#include "qdd/controller.hpp"
#include "qdd/protocol.hpp"
#include "qdd/report.hpp"
#include "qdd/trajectory.hpp"

namespace qdd::firmware {

constexpr std::uint32_t kFirmwareVersion = (0u << 16) | (2u << 8) | 0u;  //!< 0.2.0
constexpr std::size_t kTxBufferSize = 1024;  //!< bytes queued for the link (about 11 ms)
constexpr std::size_t kTrajectoryCapacity = 8;  //!< segments in the ring

//! Link and safety counters (also reported, wrapped to 16 bits, in telemetry).
struct AppCounters {
  std::uint32_t rx_ok = 0;             //!< frames with good framing and CRC
  std::uint32_t rx_bad_crc = 0;        //!< frames failing the CRC
  std::uint32_t rx_bad_frame = 0;      //!< COBS errors, overlong or short frames
  std::uint32_t rx_bad_payload = 0;    //!< good CRC but unknown type or wrong payload length
  std::uint32_t rx_rejected = 0;       //!< well-formed commands refused (validation, mode, fault)
  std::uint32_t commands_applied = 0;  //!< commands that changed the application's state
  std::uint32_t tx_dropped = 0;        //!< outgoing frames dropped because the link was full
  std::uint32_t telemetry_sent = 0;    //!< telemetry frames queued
  std::uint32_t watchdog_trips = 0;    //!< times the watchdog fired
  std::uint32_t rx_duplicate = 0;      //!< repeats of an applied command, answered, not applied
};

//! How many of the newest applied seqs the app remembers, to answer a host's re-send of a
//! command whose answer was lost without applying it twice (docs/protocol.md, re-sends).
constexpr int kSeqWindow = 32;

//! Gains a trajectory runs with (the setpoint comes from the ring).
struct TrajectoryGains {
  Vec2<float> stiffness{0.0f, 0.0f};    //!< N/m
  Vec2<float> damping{0.0f, 0.0f};      //!< N s/m
  Vec2<float> force_limit{std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::infinity()};  //!< N (inf = none)
};

class FingerApp {
 public:
  //! Configures the controller (float) and resets everything. kOk or the config's error.
  //! hal may have no serial port (serial_read returns 0) for a direct backend.
  Status init(Hal* hal, const HandConfig<float>& config, std::uint8_t finger_id);
  //! Encoder calibration (homing pose on the hand, the truth in simulation); the report shows
  //! the homed pose at once.
  void set_encoder_reference(const std::uint32_t raw[2], const Vec2<float>& q);
  //! Motor m's electrical angle at q = 0 (rad) and encoder direction (+1/-1), from alignment.
  Status set_electrical_offset(int m, float offset_rad, float direction) {
    return controller_.set_electrical_offset(m, offset_rad, direction);
  }

  // ---- Calibration (docs/calibration.md; finger_calibration.cpp) -------------------------
  //! Starts a calibration run (idle, no latched fault, nothing else running; kWrongMode or
  //! kFault otherwise, kOutOfRange for bad settings). The run drives the motors from the FOC
  //! ticks with bounded voltages and currents, ends idle, and applies and stores its record
  //! only when every step succeeded. set_idle() aborts it.
  Status start_calibration(const CalibrationSettings& settings);
  //! The last run's report (or kLoaded with the record loaded at boot).
  const CalibrationReport& calibration() const { return cal_report_; }
  //! The record in use (steps == 0: none, the description's nominal mounting).
  const CalibrationRecord& calibration_record() const { return cal_record_; }
  bool calibrating() const { return cal_report_.state == CalibrationState::kRunning; }  //!< running
  //! Uses r, found outside a run (the ESP32's boot alignment), as the record in use and
  //! references the encoders at pose q of the HAL's counts raw; not stored, the report kept.
  //! Idle and not calibrating only (kWrongMode); kOutOfRange for a record this description
  //! cannot use (another encoder or pole-pair count, a direction not +-1, a non-finite value).
  Status use_calibration(const CalibrationRecord& r, const std::uint32_t raw[2],
                         const Vec2<float>& q);
  //! The record loaded at boot does not fit the hardware (the ESP32's check saw a rotor turn):
  //! dropped, the report says none was loaded (the store keeps it until a run replaces it).
  void drop_loaded_calibration();

  // ---- Commands: the one semantics. The protocol server decodes a frame and calls one of
  // these; a direct backend calls them itself. Each validates everything first and changes
  // nothing on error; each accepted command also feeds the watchdog. ----------------------
  Status set_idle();  //!< zero current (also leaves the safe state)
  Status set_joint_impedance(const JointImpedanceCommand<float>& cmd);  //!< joint mode
  //! Cartesian mode; kUnreachable when |x_d| > l1 + l2 (no pose puts the tip there: the
  //! spring would only stretch the finger straight into its singular pose).
  Status set_cartesian_impedance(const CartesianImpedanceCommand<float>& cmd);
  //! Motor current mode: both motors' i_q references (A), each within motor.max_current
  //! (kOutOfRange otherwise, never clamped). For bring-up checks, identification and a
  //! host-side control loop; the watchdog, joint-limit trip and faults act as in every mode.
  Status set_motor_currents(const Vec2<float>& iq);
  Status arm_trigger(const StiffnessTrigger<float>& trigger);  //!< smack-and-snatch trigger
  Status disarm_trigger();  //!< disarms a waiting trigger
  Status clear_faults();    //!< clears controller and firmware faults (mode stays)
  Status trajectory_append(const TrajectorySegment<float>& segment);  //!< ring not running
  //! Starts the ring from the fingertip's position with these gains (Cartesian mode).
  Status trajectory_start(const TrajectoryGains& gains, bool loop);
  Status trajectory_clear();  //!< stops and empties the ring (the last setpoint stays)
  //! Reads register reg (index into config_fields<float>()).
  Status get_param(std::uint16_t reg, float* value) const;
  //! Writes register reg: idle only (kWrongMode otherwise), validated with the whole
  //! description (kUnknownField, or the field's rule). *value is what the device holds.
  Status set_param(std::uint16_t reg, float* value);
  //! Telemetry rate (Hz, 0 = off; at most the impedance rate): the stream runs every
  //! round(impedance_rate / hz) impedance ticks, recomputed when the rate changes.
  Status set_telemetry_rate(float hz);
  //! Telemetry rate and columns (protocol::TelemetryColumn bits; kOutOfRange for bits beyond
  //! the table), under the client's layout tag every frame then carries.
  Status set_telemetry(float hz, std::uint32_t columns, std::uint8_t layout);
  //! The telemetry columns the stream carries.
  std::uint32_t telemetry_columns() const { return telemetry_columns_; }
  //! Feeds the watchdog without a command (the host's heartbeat).
  void heartbeat();

  // ---- Ticks ----------------------------------------------------------------------------
  //! One FOC period: sensors -> controller -> duties; every foc_ratio-th tick also samples the
  //! trajectory, runs the watchdog and limit checks, publishes the report, and snapshots
  //! telemetry when due (queued by the next poll(), after that period's replies).
  void foc_tick();
  //! Reads whatever the HAL has received and serves complete frames; flushes queued output.
  void poll();
  //! Serves raw received bytes directly (tests and the fuzzer).
  void receive(const std::uint8_t* data, std::size_t n);

  // ---- What it shows ----------------------------------------------------------------------
  const FingerReport& report() const { return report_; }  //!< after the latest impedance tick
  float foc_period() const { return controller_.foc_period(); }  //!< s, from the config
  float impedance_period() const { return controller_.impedance_period(); }  //!< s
  std::uint32_t foc_ratio() const { return controller_.foc_ratio(); }  //!< FOC ticks per tick
  const FingerController<float>& controller() const { return controller_; }  //!< control stack
  const HandConfig<float>& config() const { return controller_.config(); }  //!< in use
  const AppCounters& counters() const { return counters_; }                   //!< link counters
  //! FOC ticks per second achieved, measured on the HAL clock over the last second or more
  //! (0 before the first second): what a slow board really runs, not what was asked for.
  float achieved_foc_rate() const { return achieved_foc_rate_; }
  //! Impedance ticks per second achieved (the FOC rate over control.foc_ratio).
  float achieved_impedance_rate() const {
    return achieved_foc_rate_ / static_cast<float>(controller_.foc_ratio());
  }
  std::uint8_t firmware_faults() const { return fw_faults_; }   //!< FirmwareFaultBits latched
  //! Every latched fault: controller FaultBits | FirmwareFaultBits.
  std::uint8_t faults() const;
  bool in_safe_state() const { return safe_state_; }            //!< damping-only after a trip
  bool handshaken() const { return handshaken_; }               //!< a valid Hello was served
  std::uint32_t session_id() const { return session_id_; }      //!< from the last Hello
  std::uint32_t telemetry_divider() const { return telemetry_divider_; }  //!< 0 = off
  const TrajectoryPlayer<float, kTrajectoryCapacity>& trajectory() const { return trajectory_; }
  std::uint16_t ack_seq() const { return ack_seq_; }  //!< seq of the last command applied
  //! Bytes queued for sending but not yet accepted by the HAL.
  std::size_t tx_pending() const { return tx_used_; }
  //! Fills a telemetry message from the latest report (what the next frame would carry).
  void fill_telemetry(protocol::Telemetry* t) const;

  //! One protocol message handler (the server's dispatch table, finger_app.cpp).
  struct Handler;

 private:
  void handle_frame(const protocol::Frame& frame);
  void reply(protocol::MsgType type, std::uint16_t seq, const std::uint8_t* payload,
             std::size_t n);
  template <class Msg>
  void reply_msg(protocol::MsgType type, std::uint16_t seq, const Msg& msg);
  void ack(const protocol::Frame& frame, Status s);
  void mark_applied(std::uint16_t seq);
  bool applied_before(std::uint16_t seq) const;
  void error(const protocol::Frame& frame, Status s, std::uint8_t detail = 0);
  bool motion_blocked() const { return faults() != 0; }
  Status accepted();  // bookkeeping of an applied command
  void enter_safe_state(std::uint8_t fault);
  void impedance_tick_checks();
  void publish_report();
  void send_telemetry();
  void flush();
  Status reconfigure(const HandConfig<float>& config);
  void update_telemetry_divider();
  // Calibration (finger_calibration.cpp).
  void correct_sensors(FingerSensors<float>* s) const;  // the record's direction and offsets
  std::uint32_t directed(int m, std::uint32_t raw) const;
  void reference_counts(const std::uint32_t hal_raw[2], const Vec2<float>& q, std::uint32_t out[2]);
  bool controller_set_nominal_mounting();
  void apply_record(const CalibrationRecord& r, const Vec2<float>* q_now = nullptr);
  void adopt_record(const CalibrationRecord& r, const std::uint32_t hal_raw[2], const Vec2<float>& q);
  void calibration_impedance_tick();
  void calibration_foc_tick(const FingerSensors<float>& raw, FingerDuties<float>* duties);
  void cogging_tick(const FingerSensors<float>& raw, FingerDuties<float>* duties);
  void after_alignment();
  void finish_calibration(CalibrationError e, int motor, float value, float reference);
  void load_stored_calibration();
  bool record_fits(const CalibrationRecord& r) const;  // measured with this encoder and motor

  // Protocol handlers (one per message type; see the table in finger_app.cpp).
  void on_hello(const protocol::Frame& f);
  void on_ping(const protocol::Frame& f);
  void on_set_idle(const protocol::Frame& f);
  void on_joint(const protocol::Frame& f);
  void on_motor_currents(const protocol::Frame& f);
  void on_cartesian(const protocol::Frame& f);
  void on_arm_trigger(const protocol::Frame& f);
  void on_disarm_trigger(const protocol::Frame& f);
  void on_clear_faults(const protocol::Frame& f);
  void on_set_telemetry(const protocol::Frame& f);
  void on_param(const protocol::Frame& f);
  void on_traj_append(const protocol::Frame& f);
  void on_traj_start(const protocol::Frame& f);
  void on_traj_clear(const protocol::Frame& f);
  void on_get_stats(const protocol::Frame& f);
  void on_calibrate(const protocol::Frame& f);
  void on_get_calibration(const protocol::Frame& f);

  Hal* hal_ = nullptr;
  FingerController<float> controller_{};
  TrajectoryPlayer<float, kTrajectoryCapacity> trajectory_{};
  TrajectoryGains trajectory_gains_{};
  FingerReport report_{};
  protocol::FrameReader reader_{};
  AppCounters counters_{};
  std::uint8_t tx_[kTxBufferSize]{};
  std::size_t tx_used_ = 0;
  std::uint32_t last_raw_[2] = {0, 0};      // the counts the controller saw last
  std::uint32_t last_hal_raw_[2] = {0, 0};  // the HAL's own counts last read
  std::uint32_t zero_[2] = {0, 0};          // directed count at motor angle 0 (with a record)
  std::uint32_t last_rx_us_ = 0;
  std::uint32_t session_id_ = 0;
  float telemetry_rate_ = 0.0f;  // requested (Hz)
  std::uint32_t telemetry_columns_ = protocol::kDefaultTelemetryColumns;
  std::uint8_t telemetry_layout_ = 0;
  std::uint32_t telemetry_divider_ = 0;
  std::uint32_t telemetry_count_ = 0;
  protocol::Telemetry pending_telemetry_{};  // snapshot taken at the impedance tick
  bool telemetry_due_ = false;               // queued by the next poll()
  std::uint16_t tx_seq_ = 0;
  std::uint16_t ack_seq_ = 0;
  // Applied seqs of this session: newest_seq_ and a bitmap of it and the kSeqWindow - 1 below
  // (bit i: newest_seq_ - i was applied).
  std::uint32_t rate_window_start_us_ = 0;  // the achieved-rate window: start and FOC ticks
  std::uint32_t rate_window_ticks_ = 0;
  float achieved_foc_rate_ = 0.0f;
  std::uint16_t newest_seq_ = 0;
  std::uint32_t applied_window_ = 0;
  std::uint8_t finger_id_ = 0;
  std::uint8_t fw_faults_ = 0;
  bool handshaken_ = false;
  bool safe_state_ = false;
  // Calibration: the record in use, the last report, and the run's working state.
  CalibrationRecord cal_record_{};
  CalibrationRecord cal_backup_{};  // the record before the run (restored on failure)
  CalibrationReport cal_report_{};
  CalibrationSettings cal_settings_{};
  struct CalibrationRun {
    std::uint32_t tick = 0;       // FOC ticks in the current phase
    float sum_a[2] = {0, 0}, sum_b[2] = {0, 0};
    std::uint32_t samples = 0;    // current readings summed
    float current_sum = 0.0f;     // |i| summed over the sampled sweep
    std::uint32_t current_n = 0;
    float angle = 0.0f;           // field angle (electrical rad)
    int n = 0;                    // alignment samples taken
    std::uint32_t rest_ticks = 0; // impedance ticks at rest while homing
    std::uint32_t homing_ticks = 0;
    float cog_s = 0.0f, cog_c = 0.0f, cog_mean = 0.0f;  // sums of i_q sin, cos, i_q
    std::uint32_t cog_n = 0;
    bool at_stops = false;        // homing ended against the stops, at q_stop
    Vec2<float> q_stop{0.0f, 0.0f};
    float theta_e[kMaxAlignmentSamples];
    std::uint32_t counts[kMaxAlignmentSamples];
  } run_{};
};

}  // namespace qdd::firmware
