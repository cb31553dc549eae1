#pragma once
// Helpers shared by the core's GoogleTest files: the scalar types every core test runs in, and
// tolerances derived from each type's machine epsilon (not from observed outputs).

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include "qdd/core.hpp"

namespace qdd::testing {

//! The core runs in float on the MCU and in double on the host: every maths test runs in both.
using Scalars = ::testing::Types<float, double>;

//! Relative tolerance for a short chain of well-conditioned operations (a few hundred ulp).
template <class T>
constexpr T rel_tol() {
  return T(512) * std::numeric_limits<T>::epsilon();
}

//! A fixed-seed generator so that a failure reproduces.
inline std::mt19937& rng() {
  static std::mt19937 gen(20240601u);
  return gen;
}

//! A uniform draw in [lo, hi).
template <class T>
T uniform(T lo, T hi) {
  std::uniform_real_distribution<double> d(static_cast<double>(lo), static_cast<double>(hi));
  return static_cast<T>(d(rng()));
}

//! A uniform 2-vector with both entries in [lo, hi).
template <class T>
Vec2<T> uniform2(T lo, T hi) {
  return Vec2<T>(uniform(lo, hi), uniform(lo, hi));
}

//! "(a, b)" for failure messages (the core is built with EIGEN_NO_IO, so Eigen cannot print).
template <class T>
std::string str(const Vec2<T>& v) {
  return "(" + std::to_string(static_cast<double>(v[0])) + ", " +
         std::to_string(static_cast<double>(v[1])) + ")";
}

}  // namespace qdd::testing
