// Finger firmware entry point on the ESP32: boots the HAL, aligns the motors, references the
// encoders at the homing pose, then runs the portable FingerApp: foc_tick() at the FOC rate
// (5 kHz default) paced by the microsecond clock, poll() (serial) in between. Both run in the
// one Arduino loop task, so the app's buffers are never shared with an interrupt.
#include <Arduino.h>

#include <cmath>

#include "board.hpp"
#include "esp32_hal.hpp"
#include "finger_app.hpp"

#ifndef QDD_FINGER_ID
#define QDD_FINGER_ID 0
#endif

namespace {

Esp32Hal hal;
qdd::firmware::FingerApp app;
qdd::HandConfig<float> config;  // the documented defaults; the PC overwrites registers
std::uint32_t next_tick_us = 0;

// Raw-count difference b - a wrapped to half a turn either way (encoder.counts_per_rev).
long count_delta(std::uint32_t a, std::uint32_t b, long cpr) {
  long d = static_cast<long>(b) - static_cast<long>(a);
  if (d >= cpr / 2) d -= cpr;
  if (d < -cpr / 2) d += cpr;
  return d;
}

// The FOC period now (us): it follows control.impedance_rate, which the PC may change.
std::uint32_t foc_period_us() { return static_cast<std::uint32_t>(app.foc_period() * 1e6f + 0.5f); }

}  // namespace

void setup() {
  Serial.setRxBufferSize(1024);
  Serial.setTxBufferSize(1024);
  Serial.begin(board::kBaud);
  if (!hal.begin(config.driver.bus_voltage, config.driver.pwm_frequency)) {
    while (true) delay(1000);  // no driver: never enable the gates
  }
  if (app.init(&hal, config, QDD_FINGER_ID) != qdd::Status::kOk) {
    hal.disable();
    while (true) delay(1000);
  }
  // Reference the encoders at the homing pose of the hand description (hand.home_theta1/2):
  // q = G^-1 theta (transmission.hpp). The core's trackers take counts whose zero is q = 0, so
  // first zero the HAL's counts: at home the reading must equal q0 mod 2 pi.
  const qdd::Transmission<float>& tr = app.controller().transmission();
  const qdd::Vec2<float> q0 =
      tr.motor_angles(qdd::Vec2<float>(config.hand.home_theta1, config.hand.home_theta2));
  const auto cpr = static_cast<std::uint32_t>(config.encoder.counts_per_rev);
  for (int m = 0; m < 2; ++m) {
    const float turn = 6.28318530718f;
    const float single = q0[m] - turn * std::floor(q0[m] / turn);
    const std::uint32_t want =
        static_cast<std::uint32_t>(single * (static_cast<float>(cpr) / turn) + 0.5f) % cpr;
    hal.set_count_offset(m, (hal.sensor_counts(m) + cpr - want) % cpr);
  }
  qdd::FingerSensors<float> s0;
  hal.read_sensors(&s0);
  app.set_encoder_reference(s0.encoder_raw, q0);
  // Electrical zero of each motor: hold a d-axis voltage at electrical angle 0 and read where
  // the rotor settles; FocConfig computes theta_e = pp q - offset, so offset = pp q_there.
  for (int m = 0; m < 2; ++m) {
    hal.apply_voltage(m, 1.0f, 0.0f);
    delay(500);
    qdd::FingerSensors<float> s;
    hal.read_sensors(&s);
    hal.apply_voltage(m, 0.0f, 0.0f);
    const float q_there =
        q0[m] + static_cast<float>(count_delta(s0.encoder_raw[m], s.encoder_raw[m],
                                               static_cast<long>(cpr))) *
                    (6.28318530718f / static_cast<float>(cpr));
    app.set_electrical_offset(m, std::fmod(config.motor.pole_pairs * q_there, 6.28318530718f),
                              1.0f);
  }
  next_tick_us = micros();
}

void loop() {
  const std::uint32_t now = micros();
  if (static_cast<std::int32_t>(now - next_tick_us) >= 0) {
    const std::uint32_t period = foc_period_us();  // re-read: a SetParam may change it
    next_tick_us += period;
    // A long stall (flash write, debugger) must not trigger a burst of catch-up ticks.
    if (static_cast<std::int32_t>(now - next_tick_us) > static_cast<std::int32_t>(10 * period))
      next_tick_us = now + period;
    app.foc_tick();
  }
  app.poll();
}
