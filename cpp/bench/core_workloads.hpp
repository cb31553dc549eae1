#pragma once
// The core's per-step workloads, shared by the Google Benchmark program (bench_core.cpp) and the
// std::chrono timer bound as _core.bench_core_steps (cpp/bindings/bind_bench.cpp), so both time
// exactly the same work. Inputs are precomputed into small fixed tables, so a step costs only
// the core call, and every step's result feeds a checksum the compiler cannot drop.

#include <array>
#include <cstdint>

#include "qdd/core.hpp"

namespace qdd::bench {

constexpr std::uint32_t kTableSize = 64;  //!< input sets cycled through (a power of two)

//! One foc_step: Clarke, Park, two PIs, inverse Park, SVPWM.
template <class T>
class FocWorkload {
 public:
  FocWorkload() {
    for (std::uint32_t k = 0; k < kTableSize; ++k) {
      const T a = T(2) * kPi<T> * T(k) / T(kTableSize);
      const T i = T(3);
      currents_[k] = {i * std::cos(a), i * std::cos(a - T(2) * kPi<T> / T(3)), i * std::cos(a + T(2) * kPi<T> / T(3))};
      angle_[k] = a / T(7);
    }
  }
  //! Runs step i; returns a value depending on the result.
  T step(std::uint32_t i) {
    const std::uint32_t k = i & (kTableSize - 1);
    foc_step(config_, state_, currents_[k], angle_[k], T(2), T(2e-4), &duties_);
    return duties_.a;
  }

 private:
  FocConfig<T> config_{};
  FocState<T> state_{};
  PhaseValues<T> duties_{};
  std::array<PhaseValues<T>, kTableSize> currents_{};
  std::array<T, kTableSize> angle_{};
};

//! One joint-space or Cartesian impedance evaluation over varying joint states.
template <class T>
class ImpedanceWorkload {
 public:
  ImpedanceWorkload() {
    joint_.theta_d = Vec2<T>(T(1), T(0.5));
    joint_.stiffness = Vec2<T>(T(0.5), T(0.3));
    joint_.damping = Vec2<T>(T(0.01), T(0.01));
    cart_.x_d = Vec2<T>(T(0.02), T(0.07));
    cart_.stiffness = Vec2<T>(T(100), T(100));
    cart_.damping = Vec2<T>(T(1), T(1));
    cart_.force_limit = Vec2<T>(T(3), T(3));
    for (std::uint32_t k = 0; k < kTableSize; ++k) {
      const T s = T(k) / T(kTableSize);
      theta_[k] = Vec2<T>(T(0.5) + s, T(0.2) + T(1.2) * s);
      theta_dot_[k] = Vec2<T>(T(0.3) - s, s - T(0.2));
    }
  }
  //! tau = K (theta_d - theta) - B theta_dot.
  T joint_step(std::uint32_t i) {
    const std::uint32_t k = i & (kTableSize - 1);
    const Vec2<T> tau = joint_impedance_torque(joint_, theta_[k], theta_dot_[k]);
    return tau[0] + tau[1];
  }
  //! tau = J^T clamp(Kx (x_d - x) - Bx x_dot), with the tau* special case.
  T cartesian_step(std::uint32_t i) {
    const std::uint32_t k = i & (kTableSize - 1);
    const CartesianOutput<T> out =
        cartesian_impedance_torque(finger_, cart_, special_, theta_[k], theta_dot_[k]);
    return out.tau_joint[0] + out.tau_joint[1];
  }

 private:
  Finger2R<T> finger_{};
  SpecialCase<T> special_{};
  JointImpedanceCommand<T> joint_{};
  CartesianImpedanceCommand<T> cart_{};
  std::array<Vec2<T>, kTableSize> theta_{};
  std::array<Vec2<T>, kTableSize> theta_dot_{};
};

//! One FingerController::tick (encoders, two FOC loops; every 5th also the impedance loop).
template <class T>
class ControllerWorkload {
 public:
  //! cogging: with a calibrated cogging feedforward on both motors (0.15 A, the default
  //! ripple over kt), to time what compensation adds.
  explicit ControllerWorkload(bool cogging = false) {
    controller_.configure(HandConfig<T>{}, nullptr);
    if (cogging)
      for (int m = 0; m < 2; ++m) controller_.set_cogging_compensation(m, T(0.1), T(-0.11), T(0.3));
    const std::uint32_t home[2] = {1000u, 3000u};
    controller_.set_encoder_reference(home, Vec2<T>(T(5), T(-2)));
    CartesianImpedanceCommand<T> cmd;
    cmd.x_d = Vec2<T>(T(0.02), T(0.07));
    cmd.stiffness = Vec2<T>(T(100), T(100));
    cmd.damping = Vec2<T>(T(1), T(1));
    controller_.set_cartesian_impedance(cmd);
    for (std::uint32_t k = 0; k < kTableSize; ++k) {
      for (int m = 0; m < 2; ++m) {
        sensors_[k].encoder_raw[m] = home[m] + 3u * k;
        const T i = T(0.05) * T(k % 8);
        sensors_[k].currents[m] = {i, T(-0.5) * i, T(-0.5) * i};
      }
    }
  }
  //! Runs tick i; returns a duty.
  T step(std::uint32_t i) {
    controller_.tick(sensors_[i & (kTableSize - 1)], &duties_);
    return duties_.motor[0].a;
  }

 private:
  FingerController<T> controller_{};
  FingerDuties<T> duties_{};
  std::array<FingerSensors<T>, kTableSize> sensors_{};
};

}  // namespace qdd::bench
