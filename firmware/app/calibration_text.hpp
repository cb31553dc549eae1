#pragma once
//! Words for a calibration error (the host and the ESP32 layer; not the MCU check, whose build
//! links no double routine, which printf's %f needs): one sentence naming the motor and what
//! was seen against what was expected (docs/calibration.md lists them).

#include <cstddef>
#include <cstdio>

#include "motor_alignment.hpp"

namespace qdd::firmware {

//! Writes the sentence for error e of motor (0, 1; -1 the finger) into out; returns out.
inline const char* calibration_text(CalibrationError e, int motor, float value, float reference,
                                    char* out, std::size_t cap) {
  const double v = static_cast<double>(value), r = static_cast<double>(reference);
  switch (e) {
    case CalibrationError::kNone: std::snprintf(out, cap, "calibrated"); break;
    case CalibrationError::kBadSettings:
      std::snprintf(out, cap, "motor %d alignment: too few samples or bad settings", motor);
      break;
    case CalibrationError::kDidNotMove:
      std::snprintf(out, cap,
                    "motor %d did not move: the encoder turned %.3f rad where the field should "
                    "have turned the rotor %.3f rad (a stuck rotor or encoder, or an open phase)",
                    motor, v, r);
      break;
    case CalibrationError::kPolePairs:
      std::snprintf(out, cap, "motor %d moved as if it had %.2f pole pairs; motor.pole_pairs is %d",
                    motor, v, static_cast<int>(reference));
      break;
    case CalibrationError::kDidNotReturn:
      std::snprintf(out, cap, "motor %d did not come back: %.3f rad forward, %.3f rad back",
                    motor, v, r);
      break;
    case CalibrationError::kNotSmooth:
      std::snprintf(out, cap,
                    "motor %d did not follow the field smoothly (%.2f rad electrical off, at "
                    "most %.2f allowed): an open phase or a slipping rotor",
                    motor, v, r);
      break;
    case CalibrationError::kNoCurrent:
      std::snprintf(out, cap,
                    "motor %d carried %.2f A where the sweep's voltage drives %.2f A: a "
                    "disconnected phase or motor lead",
                    motor, v, r);
      break;
    case CalibrationError::kSenseOffset:
      std::snprintf(out, cap,
                    "motor %d current sense reads %.3f A with no current flowing (at most %.3f A "
                    "expected): a broken shunt amplifier",
                    motor, v, r);
      break;
    case CalibrationError::kHomingTimeout:
      std::snprintf(out, cap,
                    "homing: the joints did not come to rest against their lower stops in time "
                    "(%.3f rad/s, below %.3f rad/s expected)",
                    v, r);
      break;
    case CalibrationError::kFault:
      std::snprintf(out, cap, "a fault latched during calibration (bits 0x%x)",
                    static_cast<unsigned>(value));
      break;
    case CalibrationError::kAborted: std::snprintf(out, cap, "calibration aborted"); break;
    case CalibrationError::kNotAligned:
      std::snprintf(out, cap, "homing needs an electrical alignment first");
      break;
    default: std::snprintf(out, cap, "calibration error %d", static_cast<int>(e)); break;
  }
  return out;
}

}  // namespace qdd::firmware
