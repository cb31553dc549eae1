#pragma once
// Pin map and board constants of one finger board (ESP32-DevKitC + two DRV8302 boards + two
// AS5048A on one SPI bus). Change here, nowhere else.

namespace board {

// SPI bus shared by both encoders (VSPI).
constexpr int kSpiSck = 18, kSpiMiso = 19, kSpiMosi = 23;

struct MotorPins {
  int pwm_a, pwm_b, pwm_c;  // DRV8302 INH_A/B/C (3-PWM mode: M_PWM tied high)
  int enable;               // DRV8302 EN_GATE
  int sense_a, sense_b;     // DRV8302 SO1/SO2 (ADC1 pins only: ADC2 is unusable with Wi-Fi)
  int encoder_cs;           // AS5048A chip select
};

// Motor 0 and motor 1 of this finger (see docs/hand.md sections 1 and 3: q1, q2 drive the differential).
// Each motor sits on its own MCPWM unit, which SimpleFOC needs for low-side sensing; the
// ESP32 has two, hence two motors per ESP32.
constexpr MotorPins kMotor[2] = {
    {25, 26, 27, 14, 36, 39, 5},
    {32, 33, 13, 4, 34, 35, 17},
};

// DRV8302 current sense: the board's shunt (ohm) and amplifier gain (V/V). The product must
// match the hand description's driver.current_sense_gain (V/A); checked at boot.
constexpr float kShuntOhm = 0.002f;
// The DRV8302's SOx output falls as current flows into the phase, so the gain is negative for
// SimpleFOC's sign convention; the HIL torque-sign test catches a wrong sign at bring-up.
constexpr float kAmpGain = -20.0f;

constexpr unsigned long kBaud = 921600;  // USB-UART bridge (CP2102) to the PC

}  // namespace board
