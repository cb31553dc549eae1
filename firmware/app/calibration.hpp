#pragma once
//! The calibration record and run of one finger (portable; docs/calibration.md): what the
//! calibration found per motor (current-sense offsets, encoder direction, electrical offset,
//! the pole pairs measured) and per finger (the joint zero, as each motor's directed encoder
//! count at motor angle 0), how the run is set up, and what it reports. FingerApp runs it from
//! its FOC ticks, applies a record only when the whole run succeeded, and persists it through
//! the HAL (Hal::store_calibration; the next boot loads it in FingerApp::init).

#include <cstddef>
#include <cstdint>

#include "motor_alignment.hpp"
#include "qdd/protocol.hpp"

namespace qdd::firmware {

//! Which steps a run does and a record holds.
enum CalibrationSteps : std::uint8_t {
  kCalSenseOffset = 1u << 0,  //!< current-sense offsets, zero voltage
  kCalAlign = 1u << 1,        //!< encoder direction, electrical offset, pole-pair check
  kCalHome = 1u << 2,         //!< joint zero: homing against the lower stops
  kCalCogging = 1u << 3,      //!< cogging profile: a slow sweep's torque ripple per motor
  kCalAll = kCalSenseOffset | kCalAlign | kCalHome | kCalCogging,
};

//! One motor's calibration: the protocol's type (qdd/protocol.hpp), so that the record and
//! the CalibrationResult message carry the same fields in the same bytes.
using MotorCalibration = protocol::MotorCalibration;

//! What a finger's calibration holds (valid steps in `steps`).
struct CalibrationRecord {
  std::uint8_t steps = 0;           //!< CalibrationSteps held
  std::uint32_t counts_per_rev = 0; //!< the encoder it was measured with
  std::uint8_t pole_pairs = 0;      //!< motor.pole_pairs it was checked against
  MotorCalibration motor[2]{};
};

//! Bytes of a serialised record: magic, version, fields, CRC-16.
constexpr std::size_t kCalibrationRecordBytes = 4 + 1 + 1 + 4 + 1 + 2 * 40 + 2;
//! Writes a record; returns the bytes written (0 when cap is too small).
std::size_t serialise_calibration(const CalibrationRecord& r, std::uint8_t* out,
                                  std::size_t cap);
//! Reads a record; false (and *r untouched) on a bad magic, version, length or CRC, or a
//! record valid_record refuses.
bool deserialise_calibration(const std::uint8_t* in, std::size_t n, CalibrationRecord* r);
//! Steps known, an encoder given, directions +-1, every value finite, joint zeros within a turn.
bool valid_record(const CalibrationRecord& r);

//! How a run goes; every current and speed bounded.
struct CalibrationSettings {
  std::uint8_t steps = kCalAll;   //!< CalibrationSteps to run
  float sense_settle_s = 0.01f;   //!< zero voltage before the offsets are averaged (s)
  float sense_time_s = 0.1f;      //!< averaging time (s): 500 readings at 5 kHz
  float max_sense_offset = 0.5f;  //!< an offset beyond this (A) is a broken amplifier
  AlignmentSettings align{};      //!< the sweep (1 V: 5 A in the nominal winding)
  float min_current_share = 0.25f;  //!< sweep current below this share of V / R: open winding
  float homing_torque = 0.05f;    //!< joint torque toward the lower stops (N m): ~1 A
  float homing_damping = 0.04f;   //!< joint damping while homing (N m s/rad): <= 1 rad/s
  float homing_timeout_s = 8.0f;  //!< give up when not at rest against the stops by then
  float rest_speed = 0.05f;       //!< |theta_dot| below this (rad/s) is at rest
  float rest_time_s = 0.3f;       //!< at rest this long (after min_homing_s) is at the stops
  float min_homing_s = 0.5f;      //!< homing runs at least this long
  //! Cogging sweep: the field turns this many electrical turns each way this slowly, so the
  //! ripple (12 periods per electrical turn) comes at 6 Hz, well below the rotor's 28 Hz on
  //! the field's stiffness (quasi-static within 5 %).
  float cogging_turns = 1.0f;
  float cogging_turns_per_s = 0.5f;  //!< see cogging_turns
};

//! Where a run is.
enum class CalibrationState : std::uint8_t {
  kNone = 0,     //!< never run, nothing loaded
  kRunning = 1,  //!< a run is under way
  kDone = 2,     //!< the last run succeeded; its record is applied (and stored)
  kFailed = 3,   //!< the last run failed (error, motor, value, reference); nothing applied
  kLoaded = 4,   //!< a stored record was loaded at boot
};

//! The step a run is in.
enum class CalibrationPhase : std::uint8_t {
  kIdle = 0, kSenseOffset = 1, kAlignMotor0 = 2, kAlignMotor1 = 3, kHoming = 4,
  kCoggingMotor0 = 5, kCoggingMotor1 = 6,
};

//! What a run reports (also the protocol's CalibrationResult).
struct CalibrationReport {
  CalibrationState state = CalibrationState::kNone;
  CalibrationPhase phase = CalibrationPhase::kIdle;
  CalibrationError error = CalibrationError::kNone;
  std::int8_t motor = -1;       //!< motor the error concerns (0, 1; -1: the finger)
  float value = 0.0f;           //!< what was seen (unit by error, calibration_text.hpp)
  float reference = 0.0f;       //!< what was expected
  bool stored = false;          //!< the record was persisted through the HAL
  CalibrationRecord record{};   //!< what the run found (applied only when state is kDone)
};

}  // namespace qdd::firmware
