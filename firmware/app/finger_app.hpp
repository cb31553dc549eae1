#pragma once
//! The finger firmware: one FingerApp per ESP32 (one finger, two motors).
//!
//! Scheduling: the caller runs foc_tick() at the FOC rate (impedance_rate x foc_ratio, 5 kHz by
//! default: a timer interrupt on the ESP32, the plant's clock on the host) and poll() as often as
//! it can (main loop); every real-time loop closes here, the link carries only commands and
//! telemetry (docs/protocol.md).
//!
//! Safety (documented safe state = joint impedance with zero stiffness and damping
//! control.safe_damping, trajectory stopped, trigger disarmed):
//!  - watchdog: no valid frame for control.watchdog_timeout while not idle -> safe state and
//!    kFwFaultWatchdog latched;
//!  - joint limits: a joint beyond its limit by more than kJointLimitMargin while not idle ->
//!    safe state and kFwFaultJointLimit latched;
//!  - current limit (motor.max_current) and thermal protection (motor.max_temperature) run in the
//!    FingerController; its faults zero the currents;
//!  - latched faults refuse every motion command (Ack status kFault) until kClearFaults.

#include <cstddef>
#include <cstdint>

#include "hal.hpp"
#include "qdd/controller.hpp"
#include "qdd/protocol.hpp"
#include "qdd/trajectory.hpp"

namespace qdd::firmware {

constexpr std::uint32_t kFirmwareVersion = (0u << 16) | (1u << 8) | 0u;  //!< 0.1.0
constexpr float kJointLimitMargin = 0.15f;  //!< rad beyond a joint limit that trips the fault
constexpr std::size_t kTxBufferSize = 1024;  //!< bytes queued for the link (about 11 ms)

//! Link and safety counters (also reported, wrapped to 16 bits, in telemetry).
struct AppCounters {
  std::uint32_t rx_ok = 0;             //!< frames with good framing and CRC
  std::uint32_t rx_bad_crc = 0;        //!< frames failing the CRC
  std::uint32_t rx_bad_frame = 0;      //!< COBS errors, overlong or short frames
  std::uint32_t rx_bad_payload = 0;    //!< good CRC but unknown type or wrong payload length
  std::uint32_t rx_rejected = 0;       //!< well-formed commands refused (validation, mode, fault)
  std::uint32_t commands_applied = 0;  //!< commands that changed the controller
  std::uint32_t tx_dropped = 0;        //!< outgoing frames dropped because the link was full
  std::uint32_t telemetry_sent = 0;    //!< telemetry frames queued
  std::uint32_t watchdog_trips = 0;    //!< times the watchdog fired
};

class FingerApp {
 public:
  //! Configures the controller (float) and resets everything. kOk or the config's error.
  Status init(Hal* hal, const HandConfig<float>& config, std::uint8_t finger_id);
  //! Encoder calibration (homing pose on the hand, the truth in simulation).
  void set_encoder_reference(const std::uint32_t raw[2], const Vec2<float>& q);
  //! Motor m's electrical angle at q = 0 (rad) and encoder direction (+1/-1), from alignment.
  Status set_electrical_offset(int m, float offset_rad, float direction) {
    return controller_.set_electrical_offset(m, offset_rad, direction);
  }

  //! One FOC period: sensors -> controller -> duties; every foc_ratio-th tick also samples the
  //! trajectory, runs the watchdog and limit checks, and snapshots telemetry when due (queued
  //! by the next poll(), after that period's replies).
  void foc_tick();
  //! Reads whatever the HAL has received and serves complete frames; flushes queued output.
  void poll();
  //! Serves raw received bytes directly (tests and the fuzzer).
  void receive(const std::uint8_t* data, std::size_t n);

  const FingerController<float>& controller() const { return controller_; }  //!< control stack
  const AppCounters& counters() const { return counters_; }                   //!< link counters
  std::uint8_t firmware_faults() const { return fw_faults_; }   //!< FirmwareFaultBits latched
  bool in_safe_state() const { return safe_state_; }            //!< damping-only after a trip
  bool handshaken() const { return handshaken_; }               //!< a valid Hello was served
  std::uint32_t session_id() const { return session_id_; }      //!< from the last Hello
  std::uint32_t telemetry_divider() const { return telemetry_divider_; }  //!< 0 = off
  const TrajectoryPlayer<float>& trajectory() const { return trajectory_; }  //!< the ring
  //! Bytes queued for sending but not yet accepted by the HAL.
  std::size_t tx_pending() const { return tx_used_; }
  //! Fills a telemetry message from the current state (what the next frame would carry).
  void fill_telemetry(protocol::Telemetry* t) const;

 private:
  void handle_frame(const protocol::Frame& frame);
  void reply(protocol::MsgType type, std::uint16_t seq, const std::uint8_t* payload,
             std::size_t n);
  template <class Msg>
  void reply_msg(protocol::MsgType type, std::uint16_t seq, const Msg& msg);
  void ack(const protocol::Frame& frame, Status s, std::uint8_t detail = 0);
  void error(const protocol::Frame& frame, Status s, std::uint8_t detail = 0);
  void enter_safe_state(std::uint8_t fault);
  void impedance_tick_checks();
  void send_telemetry();
  void flush();
  Status reconfigure(const HandConfig<float>& config);

  Hal* hal_ = nullptr;
  FingerController<float> controller_{};
  TrajectoryPlayer<float> trajectory_{};
  CartesianImpedanceCommand<float> trajectory_gains_{};
  protocol::FrameReader reader_{};
  AppCounters counters_{};
  std::uint8_t tx_[kTxBufferSize]{};
  std::size_t tx_used_ = 0;
  std::uint32_t last_raw_[2] = {0, 0};
  std::uint32_t last_rx_us_ = 0;
  std::uint32_t session_id_ = 0;
  std::uint32_t telemetry_divider_ = 0;
  std::uint32_t telemetry_count_ = 0;
  protocol::Telemetry pending_telemetry_{};  // snapshot taken at the impedance tick
  bool telemetry_due_ = false;               // queued by the next poll()
  std::uint16_t tx_seq_ = 0;
  std::uint16_t ack_seq_ = 0;
  std::uint8_t finger_id_ = 0;
  std::uint8_t fw_faults_ = 0;
  bool handshaken_ = false;
  bool safe_state_ = false;
};

}  // namespace qdd::firmware
