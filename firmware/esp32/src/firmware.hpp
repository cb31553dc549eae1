#pragma once
// The ESP32 finger firmware around the portable FingerApp: boot (enable, settle, calibrate the
// current offsets; then the calibration record stored in NVS, or an alignment sweep; reference
// at the homing pose), the timer-paced loop, and the board's fault handling (any fault disables
// the gates). main.cpp owns one Firmware and calls setup()/loop().
//
// Timing: a hardware timer interrupt marks FOC ticks every FingerApp::foc_period(); the loop
// runs one foc_tick() per mark and serves the serial link in between. The controller integrates
// with the fixed period, which is then the time that really passed -- unless the loop misses
// marks: those are counted, and more than board::kMaxMissedTickShare of a second's ticks trips
// the overrun fault. If the loop stops altogether, the interrupt drops EN_GATE itself after
// board::kStallTicks marks; the task watchdog resets the chip after board::kTaskWatchdogMs.

#include <cstdint>

#include "alignment.hpp"
#include "esp32_hal.hpp"
#include "finger_app.hpp"

//! Achieved loop rates over the last whole second (what telemetry would report).
struct LoopRates {
  float foc_hz = 0.0f;           //!< FOC ticks run per second
  float impedance_hz = 0.0f;     //!< impedance ticks run per second
  std::uint32_t missed = 0;      //!< timer marks not served in that second
  std::uint32_t missed_total = 0;  //!< since boot
};

class Firmware {
 public:
  //! Boots; false when the board refused to run: the gates stay off, why() says why, and the
  //! loop still serves the link (telemetry shows the fault). timer_isr must call on_timer_tick().
  bool setup(std::uint8_t finger_id, void (*timer_isr)());
  //! One pass: at most one FOC tick (when the timer marked one), then the serial link.
  void loop();
  //! The timer interrupt's body.
  void on_timer_tick();

  Esp32Hal& hal() { return hal_; }                    //!< the board
  const Esp32Hal& hal() const { return hal_; }        //!< the board
  qdd::firmware::FingerApp& app() { return app_; }    //!< the portable application
  //! The boot sweep's result (ok false when the stored calibration was used instead).
  const AlignmentResult& alignment(int m) const { return alignment_[m & 1]; }
  //! The boot trusted the calibration record stored in NVS: no alignment sweep ran.
  bool from_store() const { return from_store_; }
  //! Counts each rotor turned when the stored record's field was placed on it at boot
  //! (board::kVerifyVolts; 0 when no record was checked).
  long verify_moved(int m) const { return moved_[m & 1]; }
  //! Counts (directed) each rotor followed the check's field step (board::kVerifyStepRad).
  long verify_followed(int m) const { return followed_[m & 1]; }
  //! Electrical offset (rad) the controller uses for motor m (its zeroed, directed angle).
  float electrical_offset(int m) const { return app_.controller().electrical_offset(m); }
  const LoopRates& rates() const { return rates_; }   //!< achieved rates
  bool running() const { return running_; }           //!< setup() succeeded
  const char* why() const { return hal_.why(); }      //!< reason of a refusal or trip

 private:
  bool refuse(const char* reason);
  //! The check of a stored record before it is trusted (board::kVerifyVolts); false, with
  //! stale_why_ set, when a rotor turned toward the field it placed.
  bool stored_record_holds(const qdd::firmware::CalibrationRecord& rec);
  void measure_rates(std::uint32_t now_us, bool impedance_tick);

  Esp32Hal hal_;
  qdd::firmware::FingerApp app_;
  AlignmentResult alignment_[2];
  bool from_store_ = false;
  long moved_[2] = {0, 0};
  long followed_[2] = {0, 0};
  char stale_why_[160] = "";
  float pole_pairs_ = 7.0f;      // the register the motors were aligned with at boot
  float pwm_frequency_ = 20000.0f;  // what SimpleFOC configured at boot
  std::uint32_t period_us_ = 200;
  // One writer each, so no lock: the interrupt counts marks issued, the loop marks served.
  volatile std::uint32_t issued_ = 0;
  volatile std::uint32_t served_ = 0;
  volatile bool stalled_ = false;
  LoopRates rates_{};
  std::uint32_t window_start_us_ = 0;
  std::uint32_t window_foc_ = 0, window_imp_ = 0, window_missed_ = 0;
  bool running_ = false;
};
