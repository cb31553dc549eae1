#pragma once
// Pin map and board constants of one finger board (ESP32-DevKitC + two DRV8302 boards + two
// AS5048A on one SPI bus). Change here, nowhere else. The DRV8302 strap settings these numbers
// assume are in README.md ("DRV8302 board settings").

#include <cstddef>
#include <cstdint>

namespace board {

// SPI bus shared by both encoders (VSPI).
constexpr int kSpiSck = 18, kSpiMiso = 19, kSpiMosi = 23;

struct MotorPins {
  int pwm_a, pwm_b, pwm_c;  // DRV8302 INH_A/B/C (3-PWM mode: M_PWM tied high)
  int enable;               // DRV8302 EN_GATE (10 kOhm pull-down: gates off through a reset)
  int sense_a, sense_b;     // DRV8302 SO1/SO2 (ADC1 pins only: ADC2 is unusable with Wi-Fi)
  int encoder_cs;           // AS5048A chip select
};

// Motor 0 and motor 1 of this finger (docs/hand.md sections 1 and 3: q1, q2 drive the
// differential). Each motor sits on its own MCPWM unit, which SimpleFOC needs for low-side
// sensing; the ESP32 has two, hence two motors per ESP32. EN_GATE avoids GPIO 14, which
// outputs a PWM burst during the ESP32's boot.
constexpr MotorPins kMotor[2] = {
    {25, 26, 27, 21, 36, 39, 5},
    {32, 33, 13, 4, 34, 35, 17},
};

// The DRV8302's nFAULT and nOCTW outputs are open drain: both drivers' nFAULT share one pin and
// both nOCTW another (wired-OR, 10 kOhm pull-ups to 3.3 V). One finger's motors act through one
// differential, so either driver's fault stops both.
constexpr int kFaultPin = 16;    // nFAULT (low: gate-driver fault, bridge shut down)
constexpr int kWarningPin = 22;  // nOCTW (low: over-temperature or over-current warning)

// Current sense: shunt (ohm) and the DRV8302's amplifier gain, set by its GAIN pin: 10 V/V
// (GAIN low) or 40 V/V (GAIN high), nothing else. 2 mOhm x 40 V/V = 0.08 V/A: +-20 A across the
// ADC's +-1.65 V about mid-rail, 2.5 motor.max_current. Measure it on the bench (README.md).
constexpr float kShuntOhm = 0.002f;
constexpr float kAmpGainMagnitude = 40.0f;
// The DRV8302's SOx output falls as current flows into the phase (SO = Vref/2 - G (SN - SP)),
// so the gain is negative in SimpleFOC's sign convention; the HIL torque-sign test catches a
// wrong sign at bring-up.
constexpr float kAmpGain = -kAmpGainMagnitude;

// Boot checks of the sense amplifiers (EN_GATE also powers them, so only after enable+settle).
constexpr std::uint32_t kGateSettleMs = 50;  // EN_GATE to amplifiers and charge pump ready
constexpr float kOffsetMidVolts = 1.65f;     // SO at zero current: Vref/2 (3.3 V reference)
constexpr float kOffsetToleranceVolts = 0.2f;  // outside 1.45..1.85 V: refuse to run

// Low-side sampling needs the low FETs on: with centre-aligned PWM a phase's low-side window is
// (1 - duty) / f_pwm. The ADC needs the window below, so duties are capped at 1 - window f_pwm
// (0.84 at 20 kHz), by scaling the vector about 0.5 so that its direction is kept.
constexpr float kLowSideWindowS = 8e-6f;

// A phase current beyond this (A) is not a motor current: a sensing fault or a short.
constexpr float kImplausibleCurrentA = 18.0f;

// AS5048A read in the loop: one pipelined 16-bit frame per encoder at this clock (max 10 MHz).
constexpr std::uint32_t kEncoderSpiHz = 8000000;
constexpr int kEncoderMaxBadFrames = 3;  // consecutive parity/error-flag frames -> fault

// Scheduling and watchdogs.
constexpr std::uint32_t kStallTicks = 10;          // FOC ticks the loop may miss before the timer
                                                   // interrupt itself drops the gates
constexpr std::uint32_t kTaskWatchdogMs = 300;     // ESP32 task watchdog: panic and reset
constexpr float kMaxMissedTickShare = 0.01f;       // of the ticks of one second: overrun fault

// The calibration record in NVS (Preferences): namespace and key (at most 15 characters), and
// the largest record read back (firmware/app/calibration.hpp: kCalibrationRecordBytes).
constexpr const char* kNvsNamespace = "qddhand";
constexpr const char* kNvsKey = "calibration";
constexpr std::size_t kNvsRecordMax = 128;

// Before a stored record is trusted at power-up, each motor's field is put where the record
// says the rotor's d axis is (kVerifyVolts, ramped over kVerifyRampMs, held kVerifyHoldMs): a
// right record pulls the rotor nowhere; one off by more than a few electrical degrees (an
// encoder or motor remounted) turns it toward the field by its error over the pole pairs.
// Moved more than kVerifyCounts (3 electrical degrees at 7 pole pairs: 20 counts): the record
// is not used and the boot aligns. An error near 180 degrees puts the field where it has no
// torque on the rotor, so the field then steps kVerifyStepRad forward: a right record's rotor
// follows by that over the pole pairs (within kVerifyFollowShare); a reversed field's does not.
constexpr float kVerifyVolts = 0.5f;
constexpr std::uint32_t kVerifyRampMs = 50;
constexpr std::uint32_t kVerifyHoldMs = 150;
constexpr long kVerifyCounts = 20;
constexpr float kVerifyStepRad = 0.785398f;  // 45 electrical degrees
constexpr float kVerifyFollowShare = 0.3f;

constexpr unsigned long kBaud = 921600;  // USB-UART bridge (CP2102) to the PC

}  // namespace board
