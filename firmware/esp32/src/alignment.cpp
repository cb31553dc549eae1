// Alignment sweep and its analysis (see alignment.hpp).
#include "alignment.hpp"

#include <Arduino.h>

#include <cmath>
#include <cstdio>

#include "calibration_text.hpp"
#include "esp32_hal.hpp"

namespace {
constexpr float kTwoPi = 6.28318530718f;
constexpr float kCpr = 16384.0f;
constexpr int kMaxSamples = qdd::firmware::kMaxAlignmentSamples;
}  // namespace

AlignmentResult analyse_alignment(int motor, const float* theta_e, const std::uint32_t* counts,
                                  int n, int n_forward, int pole_pairs_register,
                                  const AlignmentSettings& st) {
  AlignmentResult r;
  static_cast<qdd::firmware::AlignmentResult&>(r) = qdd::firmware::analyse_alignment(
      theta_e, counts, n, n_forward, pole_pairs_register, static_cast<std::uint32_t>(kCpr), st);
  if (r.ok) return r;
  using qdd::firmware::CalibrationError;
  float v = r.moved_rad, ref = r.expected_rad;
  if (r.error == CalibrationError::kPolePairs) {
    v = r.pole_pairs;
    ref = static_cast<float>(pole_pairs_register);
  } else if (r.error == CalibrationError::kDidNotReturn) {
    ref = r.back_rad;
  } else if (r.error == CalibrationError::kNotSmooth) {
    v = r.spread_rad;
    ref = st.max_spread_rad;
  }
  qdd::firmware::calibration_text(r.error, motor, v, ref, r.reason, sizeof(r.reason));
  return r;
}

AlignmentResult align_motor(Esp32Hal& hal, int m, int pole_pairs_register,
                            const AlignmentSettings& st) {
  static float theta[kMaxSamples];
  static std::uint32_t counts[kMaxSamples];
  const int per_turn = st.samples_per_turn;
  const int n_way = static_cast<int>(st.turns * static_cast<float>(per_turn) + 0.5f);
  AlignmentResult bad;
  if (2 * (n_way + 1) > kMaxSamples || per_turn < 8) {
    std::snprintf(bad.reason, sizeof(bad.reason), "motor %d alignment: bad settings", m);
    return bad;
  }
  const float step = kTwoPi / static_cast<float>(per_turn);
  const auto step_ms = static_cast<unsigned long>(1000.0f / (st.turns_per_s * per_turn) + 0.5f);
  // Ramp up at angle 0, then one unsampled turn: wherever the rotor started (even 180 degrees
  // away, where the first field has no torque) it is locked to the field afterwards.
  const int ramp_steps = 20;
  for (int k = 1; k <= ramp_steps; ++k) {
    hal.apply_voltage(m, st.voltage * static_cast<float>(k) / ramp_steps, 0.0f);
    delay(static_cast<unsigned long>(1000.0f * st.ramp_s / ramp_steps));
  }
  float angle = 0.0f;
  for (int k = 0; k < per_turn; ++k) {
    angle += step;
    hal.apply_voltage(m, st.voltage, angle);
    delay(step_ms);
  }
  int n = 0;
  bool read_ok = true;
  for (int dir = 1; dir >= -1; dir -= 2) {
    for (int k = 0; k <= n_way; ++k) {
      if (k > 0) angle += static_cast<float>(dir) * step;
      hal.apply_voltage(m, st.voltage, angle);
      delay(step_ms);
      theta[n] = angle;
      read_ok = read_ok && hal.sensor_counts(m, &counts[n]);
      ++n;
    }
  }
  // Zero voltage, then wait: the winding current (L/R = 0.4 ms) and the rotor settle before
  // the encoders are referenced and the current loops take over.
  hal.apply_voltage(m, 0.0f, 0.0f);
  delay(static_cast<unsigned long>(st.settle_s * 1000.0f + 0.5f));
  if (!read_ok) {
    std::snprintf(bad.reason, sizeof(bad.reason), "motor %d encoder: no good frame", m);
    return bad;
  }
  return analyse_alignment(m, theta, counts, n, n_way + 1, pole_pairs_register, st);
}
