#pragma once
//! Planar 2R finger kinematics and the two-finger hand frame (docs/hand.md section 3).
//!
//! Finger frame: origin at joint 1, X toward the other finger (the grip direction), Y away from
//! the palm. theta1 is measured from X, theta2 from link 1. Forward kinematics (thesis eq. 2.8):
//!   x = l1 cos(theta1) + l2 cos(theta1 + theta2),  y = l1 sin(theta1) + l2 sin(theta1 + theta2).

#include <cstddef>

#include "qdd/types.hpp"

namespace qdd {

//! Closed joint-angle box [lower, upper] (rad).
template <class T>
struct JointLimits {
  Vec2<T> lower{T(0), -kPi<T> / T(2)};        //!< thesis: theta1 > 0, theta2 > -pi/2
  Vec2<T> upper{T(3), T(3) * kPi<T> / T(4)};  //!< thesis: theta1 < 3, theta2 < 3 pi/4

  //! True when theta lies inside the box (bounds included).
  bool contains(const Vec2<T>& theta) const {
    return theta[0] >= lower[0] && theta[0] <= upper[0] && theta[1] >= lower[1] &&
           theta[1] <= upper[1];
  }
  //! kOk, kNotFinite, or kOutOfRange when a lower bound is not below its upper bound.
  Status check() const {
    if (!is_finite(lower) || !is_finite(upper)) return Status::kNotFinite;
    if (!(lower[0] < upper[0]) || !(lower[1] < upper[1])) return Status::kOutOfRange;
    return Status::kOk;
  }
};

template <class T>
class Finger2R {
 public:
  //! The documented defaults of docs/hand.md section 5: l1 = 55 mm, l2 = 45 mm, thesis joint limits.
  Finger2R() : l1_(T(0.055)), l2_(T(0.045)) {}

  //! Validates lengths (finite, > 0) and limits; fills *out, untouched on error.
  static Status create(T l1, T l2, const JointLimits<T>& limits, Finger2R* out) {
    Status s = check_positive(l1);
    if (s != Status::kOk) return s;
    s = check_positive(l2);
    if (s != Status::kOk) return s;
    s = limits.check();
    if (s != Status::kOk) return s;
    out->l1_ = l1;
    out->l2_ = l2;
    out->limits_ = limits;
    return Status::kOk;
  }

  T l1() const { return l1_; }                            //!< proximal link length (m)
  T l2() const { return l2_; }                            //!< distal link length (m)
  const JointLimits<T>& limits() const { return limits_; }  //!< joint limits (rad)

  //! Fingertip position (m) in the finger frame.
  Vec2<T> forward(const Vec2<T>& theta) const {
    const T c1 = std::cos(theta[0]), s1 = std::sin(theta[0]);
    const T c12 = std::cos(theta[0] + theta[1]), s12 = std::sin(theta[0] + theta[1]);
    return Vec2<T>(l1_ * c1 + l2_ * c12, l1_ * s1 + l2_ * s12);
  }

  //! Position of joint 2 (the elbow, m) in the finger frame.
  Vec2<T> elbow(const Vec2<T>& theta) const {
    return Vec2<T>(l1_ * std::cos(theta[0]), l1_ * std::sin(theta[0]));
  }

  //! J(theta) with x_dot = J theta_dot (m/rad).
  Mat2<T> jacobian(const Vec2<T>& theta) const {
    const T s1 = std::sin(theta[0]), c1 = std::cos(theta[0]);
    const T s12 = std::sin(theta[0] + theta[1]), c12 = std::cos(theta[0] + theta[1]);
    Mat2<T> j;
    j << -l1_ * s1 - l2_ * s12, -l2_ * s12, l1_ * c1 + l2_ * c12, l2_ * c12;
    return j;
  }

  //! The fingertip force (N, finger frame) that joint torques tau (N m) stand for, F = J^-T tau
  //! (proprioception: what the motors push with, statics of J^T F = tau). Returns kOutOfRange
  //! and NaN near a singular pose, where |det J| = l1 l2 |sin theta2| < 1e-3 l1 l2 (theta2
  //! within 1 mrad of 0 or pi): no finite force stands for a torque there.
  Status tip_force(const Vec2<T>& theta, const Vec2<T>& tau, Vec2<T>* force) const {
    const Mat2<T> j = jacobian(theta);
    const T det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
    if (!(std::abs(det) > T(1e-3) * l1_ * l2_)) {
      *force = Vec2<T>(std::numeric_limits<T>::quiet_NaN(), std::numeric_limits<T>::quiet_NaN());
      return Status::kOutOfRange;
    }
    // J^T F = tau, solved by Cramer's rule on J^T = [[j00, j10], [j01, j11]].
    *force = Vec2<T>((j(1, 1) * tau[0] - j(1, 0) * tau[1]) / det,
                     (-j(0, 1) * tau[0] + j(0, 0) * tau[1]) / det);
    return Status::kOk;
  }

  //! Analytic inverse kinematics. Tries the theta2 > 0 branch first, then theta2 < 0.
  //! Returns kUnreachable when |x| lies outside [|l1 - l2|, l1 + l2], kJointLimit when both
  //! branches violate the joint limits by more than limit_slack() (then *theta holds the
  //! preferred branch, for display), kNotFinite for a NaN/inf target. On kOk, *theta lies
  //! inside the limits.
  Status inverse(const Vec2<T>& x, Vec2<T>* theta) const {
    if (!is_finite(x)) return Status::kNotFinite;
    const T r2 = x.squaredNorm();
    T c2 = (r2 - l1_ * l1_ - l2_ * l2_) / (T(2) * l1_ * l2_);
    // A target exactly on the boundary can land a rounding step past +-1.
    const T eps = T(16) * std::numeric_limits<T>::epsilon();
    if (c2 > T(1) + eps || c2 < T(-1) - eps) return Status::kUnreachable;
    c2 = c2 > T(1) ? T(1) : (c2 < T(-1) ? T(-1) : c2);
    const T t2 = std::acos(c2);
    Vec2<T> preferred = solve_branch(x, t2);
    if (fit_to_limits(&preferred)) {
      *theta = preferred;
      return Status::kOk;
    }
    Vec2<T> other = solve_branch(x, -t2);
    if (fit_to_limits(&other)) {
      *theta = other;
      return Status::kOk;
    }
    *theta = preferred;
    return Status::kJointLimit;
  }

  //! How far (rad) an inverse() solution may fall outside a limit and still count as on it:
  //! a pose on a limit comes back a rounding step off, and acos near +-1 keeps only half the
  //! digits, hence sqrt(eps) (3.5e-4 rad in float, 1.5e-8 rad in double).
  static T limit_slack() { return std::sqrt(std::numeric_limits<T>::epsilon()); }

  //! Fills out[0 .. n1*n2) with fingertip positions on an n1 x n2 grid over the joint limits
  //! (row-major in theta1). Returns kBufferTooSmall when capacity < n1*n2, kOutOfRange when
  //! n1 or n2 < 2.
  Status sample_workspace(std::size_t n1, std::size_t n2, Vec2<T>* out,
                          std::size_t capacity) const {
    if (n1 < 2 || n2 < 2) return Status::kOutOfRange;
    if (capacity < n1 * n2) return Status::kBufferTooSmall;
    for (std::size_t i = 0; i < n1; ++i) {
      const T t1 = limits_.lower[0] + (limits_.upper[0] - limits_.lower[0]) * T(i) / T(n1 - 1);
      for (std::size_t k = 0; k < n2; ++k) {
        const T t2 = limits_.lower[1] + (limits_.upper[1] - limits_.lower[1]) * T(k) / T(n2 - 1);
        out[i * n2 + k] = forward(Vec2<T>(t1, t2));
      }
    }
    return Status::kOk;
  }

 private:
  // True when theta is inside the limits or within limit_slack() of them; then clamps it onto
  // the limit it grazed. A pose farther out is left as it is (reported, never moved).
  bool fit_to_limits(Vec2<T>* theta) const {
    const T slack = limit_slack();
    for (int i = 0; i < 2; ++i) {
      if (!((*theta)[i] >= limits_.lower[i] - slack && (*theta)[i] <= limits_.upper[i] + slack))
        return false;
    }
    for (int i = 0; i < 2; ++i) {
      if ((*theta)[i] < limits_.lower[i]) (*theta)[i] = limits_.lower[i];
      if ((*theta)[i] > limits_.upper[i]) (*theta)[i] = limits_.upper[i];
    }
    return true;
  }

  // theta1 from a difference of two atan2 values lies in (-2 pi, 2 pi), but the thesis range
  // (0, 3) rad reaches past pi (targets behind the base and below its axis). When the raw angle
  // misses the limits, its 2 pi-equivalent (the same physical pose) is taken if that one fits;
  // a pose outside the limits is never moved into them.
  Vec2<T> solve_branch(const Vec2<T>& x, T t2) const {
    const T two_pi = T(2) * kPi<T>;
    T t1 = std::atan2(x[1], x[0]) - std::atan2(l2_ * std::sin(t2), l1_ + l2_ * std::cos(t2));
    const T slack = limit_slack();
    if (t1 < limits_.lower[0] - slack && t1 + two_pi <= limits_.upper[0] + slack) t1 += two_pi;
    if (t1 > limits_.upper[0] + slack && t1 - two_pi >= limits_.lower[0] - slack) t1 -= two_pi;
    return Vec2<T>(t1, t2);
  }

  T l1_;
  T l2_;
  JointLimits<T> limits_{};
};

//! Which finger. Each finger frame has Y away from the palm; its X is mirrored between the two.
enum class Side : std::uint8_t { kLeft = 0, kRight = 1 };

//! The hand frame: origin at the palm centre, X from the left finger's base to the right's,
//! Y away from the palm. Each finger's base sits at (-+spacing/2, base_height). The two finger
//! frames are mirror images in the hand's Y axis. With elbows_out (the default) each finger's X
//! points away from the other finger, so the preferred theta2 > 0 branch bends the elbows
//! outward and the fingertips curl toward each other, as a pinching hand does; without it both
//! X axes point inward (toward the other finger) and theta2 > 0 bends the elbows toward each
//! other.
template <class T>
class HandFrame {
 public:
  HandFrame() = default;
  //! spacing: distance between the two joint-1 axes (m, > 0); base_height: their height above
  //! the palm (m, finite); elbows_out: the finger X direction described above.
  static Status create(T spacing, T base_height, bool elbows_out, HandFrame* out) {
    Status s = check_positive(spacing);
    if (s != Status::kOk) return s;
    if (!is_finite(base_height)) return Status::kNotFinite;
    out->spacing_ = spacing;
    out->base_height_ = base_height;
    out->elbows_out_ = elbows_out;
    return Status::kOk;
  }

  T spacing() const { return spacing_; }          //!< base spacing (m)
  T base_height() const { return base_height_; }  //!< joint-1 height above the palm (m)
  bool elbows_out() const { return elbows_out_; }  //!< finger X away from the other finger

  //! The sign of finger X in hand X: -1 for the left finger and +1 for the right with
  //! elbows_out, the opposite without.
  T mirror(Side side) const {
    const bool left = side == Side::kLeft;
    return left == elbows_out_ ? T(-1) : T(1);
  }
  //! Joint-1 axis position in the hand frame (m).
  Vec2<T> base(Side side) const {
    const T s = side == Side::kLeft ? T(-1) : T(1);
    return Vec2<T>(s * spacing_ / T(2), base_height_);
  }
  //! A point from a finger frame to the hand frame.
  Vec2<T> to_hand(Side side, const Vec2<T>& p_finger) const {
    return base(side) + vector_to_hand(side, p_finger);
  }
  //! A point from the hand frame to a finger frame.
  Vec2<T> to_finger(Side side, const Vec2<T>& p_hand) const {
    return vector_to_hand(side, p_hand - base(side));
  }
  //! A direction (velocity, force) from a finger frame to the hand frame (and back: it is its
  //! own inverse).
  Vec2<T> vector_to_hand(Side side, const Vec2<T>& v) const {
    return Vec2<T>(mirror(side) * v[0], v[1]);
  }

 private:
  T spacing_ = T(0.08);       // the HandConfig defaults hand.base_spacing,
  T base_height_ = T(0.03);   // hand.base_height and hand.elbows_out, as the Python
  bool elbows_out_ = true;    // HandFrame() has them
};

}  // namespace qdd
