#pragma once
//! Multi-turn tracking of a single-turn absolute encoder and a velocity estimate from it.
//! The motors turn several times across the joint range (q = G^-1 theta reaches ~2 n1 theta),
//! while an AS5048-class encoder reports one turn in 14 bits.

#include <cstdint>

#include "qdd/types.hpp"

namespace qdd {

template <class T>
class EncoderTracker {
 public:
  //! counts_per_rev: encoder resolution (16384 for the AS5048A), >= 4; offset_rad: the
  //! mechanical angle subtracted from every reading (calibration zero).
  static Status create(std::uint32_t counts_per_rev, T offset_rad, EncoderTracker* out) {
    if (counts_per_rev < 4) return Status::kOutOfRange;
    if (!is_finite(offset_rad)) return Status::kNotFinite;
    *out = EncoderTracker();
    out->cpr_ = counts_per_rev;
    out->offset_ = offset_rad;
    return Status::kOk;
  }

  //! Starts tracking so that `raw` reads as the multi-turn angle nearest `angle_hint` (rad).
  void reset(std::uint32_t raw, T angle_hint) {
    last_ = raw % cpr_;
    const T per_turn = T(2) * kPi<T>;
    const T single = T(last_) * per_turn / T(cpr_) - offset_;
    turns_ = static_cast<std::int32_t>(std::lround((angle_hint - single) / per_turn));
    started_ = true;
  }

  //! Feeds one raw reading in [0, cpr); returns the unwrapped motor angle (rad). Assumes less
  //! than half a turn between readings (at 5 kHz that is 150 rev/s, far above any finger speed).
  T update(std::uint32_t raw) {
    raw %= cpr_;
    if (!started_) {
      reset(raw, T(0));
    } else {
      const std::int32_t diff = static_cast<std::int32_t>(raw) - static_cast<std::int32_t>(last_);
      const std::int32_t half = static_cast<std::int32_t>(cpr_ / 2);
      if (diff > half) --turns_;
      if (diff < -half) ++turns_;
      last_ = raw;
    }
    return angle();
  }

  //! The last unwrapped angle (rad).
  T angle() const {
    const T per_turn = T(2) * kPi<T>;
    return (T(turns_) + T(last_) / T(cpr_)) * per_turn - offset_;
  }
  std::uint32_t counts_per_rev() const { return cpr_; }  //!< resolution (counts/rev)

 private:
  std::uint32_t cpr_ = 16384;
  std::uint32_t last_ = 0;
  std::int32_t turns_ = 0;
  T offset_ = T(0);
  bool started_ = false;
};

//! Velocity from successive angles: a backward difference through a first-order low-pass with
//! time constant tau. Quantised 14-bit angles at 1 kHz differ by 0.38 mrad steps, i.e. 0.38 rad/s
//! velocity noise unfiltered, which the damping term would turn into torque noise.
template <class T>
class VelocityEstimator {
 public:
  //! tau (s) >= 0; zero disables filtering.
  Status set_time_constant(T tau) {
    const Status s = check_non_negative(tau);
    if (s == Status::kOk) tau_ = tau;
    return s;
  }
  //! Restarts from angle (rad) at rest.
  void reset(T angle) {
    last_ = angle;
    velocity_ = T(0);
    started_ = true;
  }
  //! Feeds an angle (rad) dt (s, > 0) after the previous one; returns the velocity (rad/s).
  T update(T angle, T dt) {
    if (!started_ || !(dt > T(0))) {
      reset(angle);
      return velocity_;
    }
    const T raw = (angle - last_) / dt;
    last_ = angle;
    const T alpha = dt / (tau_ + dt);
    velocity_ += alpha * (raw - velocity_);
    return velocity_;
  }
  T velocity() const { return velocity_; }  //!< last estimate (rad/s)

 private:
  T tau_ = T(0.002);
  T last_ = T(0);
  T velocity_ = T(0);
  bool started_ = false;
};

}  // namespace qdd
