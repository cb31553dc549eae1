// Alignment analysis (see motor_alignment.hpp): float only, no arrays beyond the caller's samples.
#include "motor_alignment.hpp"

#include <cmath>

namespace qdd::firmware {

namespace {
constexpr float kTwoPi = 6.28318530718f;
constexpr float kPiF = 3.14159265359f;

// Count difference b - a wrapped to half a turn either way.
float count_delta(std::uint32_t a, std::uint32_t b, float cpr) {
  float d = static_cast<float>(b) - static_cast<float>(a);
  if (d >= cpr / 2) d -= cpr;
  if (d < -cpr / 2) d += cpr;
  return d;
}

// Sample k's offset: theta_e = pp * angle(directed count) - offset, so
// offset = pp * angle - theta_e (the rotor's d axis sits on the field).
float sample_offset(const float* theta_e, const std::uint32_t* counts, int k, int direction,
                    float pp, float cpr) {
  const float c = static_cast<float>(counts[k]);
  const float directed = direction > 0 ? c : std::fmod(cpr - c, cpr);
  return wrap_pi(pp * directed * (kTwoPi / cpr) - theta_e[k]);
}

// Circular mean of samples [from, to): atan2 of the summed unit vectors.
float mean_offset(const float* theta_e, const std::uint32_t* counts, int from, int to,
                  int direction, float pp, float cpr) {
  float s = 0.0f, c = 0.0f;
  for (int k = from; k < to; ++k) {
    const float o = sample_offset(theta_e, counts, k, direction, pp, cpr);
    s += std::sin(o);
    c += std::cos(o);
  }
  return std::atan2(s, c);
}
}  // namespace

float wrap_pi(float a) {
  a = std::fmod(a + kPiF, kTwoPi);
  if (a < 0.0f) a += kTwoPi;
  return a - kPiF;
}

AlignmentResult analyse_alignment(const float* theta_e, const std::uint32_t* counts, int n,
                                  int n_forward, int pole_pairs_register, std::uint32_t cpr_u,
                                  const AlignmentSettings& st) {
  AlignmentResult r;
  if (n_forward < 4 || n - n_forward < 4 || n > kMaxAlignmentSamples || cpr_u < 4 ||
      pole_pairs_register < 1)
    return r;  // kBadSettings
  const float cpr = static_cast<float>(cpr_u);
  // Unwrapped mechanical motion (rad) over the forward sweep and back.
  float moved_fwd = 0.0f, moved_back = 0.0f;
  for (int k = 1; k < n; ++k) {
    const float d = count_delta(counts[k - 1], counts[k], cpr) * (kTwoPi / cpr);
    if (k < n_forward) moved_fwd += d;
    else moved_back += d;
  }
  const float swept_fwd = theta_e[n_forward - 1] - theta_e[0];
  const float expected = swept_fwd / static_cast<float>(pole_pairs_register);
  r.moved_rad = moved_fwd;
  r.back_rad = moved_back;
  r.expected_rad = expected;
  r.swept_rad = swept_fwd;
  if (std::fabs(moved_fwd) < 0.5f * expected) {
    r.error = CalibrationError::kDidNotMove;
    return r;
  }
  r.direction = moved_fwd > 0.0f ? 1 : -1;
  r.pole_pairs = swept_fwd / std::fabs(moved_fwd);
  const float pp = static_cast<float>(pole_pairs_register);
  if (std::fabs(r.pole_pairs - pp) > st.pole_pair_tolerance * pp) {
    r.error = CalibrationError::kPolePairs;
    return r;
  }
  if (std::fabs(moved_back + moved_fwd) > 0.2f * std::fabs(moved_fwd)) {
    r.error = CalibrationError::kDidNotReturn;
    return r;
  }
  const float fwd = mean_offset(theta_e, counts, 0, n_forward, r.direction, pp, cpr);
  const float back = mean_offset(theta_e, counts, n_forward, n, r.direction, pp, cpr);
  float spread = 0.0f;
  for (int k = 0; k < n; ++k) {
    const float o = sample_offset(theta_e, counts, k, r.direction, pp, cpr);
    const float d = std::fabs(wrap_pi(o - (k < n_forward ? fwd : back)));
    spread = d > spread ? d : spread;
  }
  r.spread_rad = spread;
  if (spread > st.max_spread_rad) {
    r.error = CalibrationError::kNotSmooth;
    return r;
  }
  // Forward lags the field by friction, back leads it: their mean is the offset.
  r.offset_rad = wrap_pi(fwd + 0.5f * wrap_pi(back - fwd));
  r.error = CalibrationError::kNone;
  r.ok = true;
  return r;
}

}  // namespace qdd::firmware
