#pragma once
//! Fixed-size vector types and small numeric helpers shared by the whole core.
//! Every size is known at compile time, so nothing here touches the heap.

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "qdd/status.hpp"

namespace qdd {

template <class T>
using Vec2 = Eigen::Matrix<T, 2, 1>;  //!< a 2-vector: (joint1, joint2), (motor1, motor2) or (x, y)
template <class T>
using Mat2 = Eigen::Matrix<T, 2, 2>;  //!< a 2x2 matrix: Jacobian, gear matrix, gain matrix

template <class T>
constexpr T kPi = T(3.14159265358979323846);  //!< pi in the scalar type

//! True when x is neither NaN nor infinite.
template <class T>
inline bool is_finite(T x) {
  return std::isfinite(x);
}

//! True when every entry of v is finite.
template <class T>
inline bool is_finite(const Vec2<T>& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]);
}

//! Checks a value that must be finite and >= 0 (gains, limits).
template <class T>
inline Status check_non_negative(T x) {
  if (!std::isfinite(x)) return Status::kNotFinite;
  if (x < T(0)) return Status::kNegative;
  return Status::kOk;
}

//! Checks both entries of a vector that must be finite and >= 0.
template <class T>
inline Status check_non_negative(const Vec2<T>& v) {
  const Status s = check_non_negative(v[0]);
  return s != Status::kOk ? s : check_non_negative(v[1]);
}

//! Checks a value that must be finite and > 0 (lengths, ratios, rates).
template <class T>
inline Status check_positive(T x) {
  if (!std::isfinite(x)) return Status::kNotFinite;
  if (x <= T(0)) return Status::kNotPositive;
  return Status::kOk;
}

//! Clamps x to [-limit, limit]; limit must be >= 0 (an infinite limit means none).
template <class T>
inline T clamp_symmetric(T x, T limit) {
  return x > limit ? limit : (x < -limit ? -limit : x);
}

//! Wraps an angle to [0, 2*pi).
template <class T>
inline T wrap_two_pi(T a) {
  const T two_pi = T(2) * kPi<T>;
  a = std::fmod(a, two_pi);
  return a < T(0) ? a + two_pi : a;
}

}  // namespace qdd
