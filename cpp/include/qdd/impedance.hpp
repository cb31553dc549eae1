#pragma once
//! Joint-space and Cartesian impedance laws (docs/hand.md section 4; thesis eqs. 2.12-2.17).
//! Pure functions of caller-owned commands and the measured state: no state, no heap.

#include "qdd/kinematics.hpp"

namespace qdd {

//! tau = K (theta_d - theta) - B theta_dot, K and B diagonal (thesis eq. 2.17).
template <class T>
struct JointImpedanceCommand {
  Vec2<T> theta_d{T(0), T(0)};    //!< desired joint angles (rad)
  Vec2<T> stiffness{T(0), T(0)};  //!< diagonal of K_theta (N m/rad), >= 0
  Vec2<T> damping{T(0), T(0)};    //!< diagonal of B_theta (N m s/rad), >= 0

  //! kOk, or the first problem: kNotFinite / kNegative.
  Status check() const {
    if (!is_finite(theta_d)) return Status::kNotFinite;
    const Status s = check_non_negative(stiffness);
    return s != Status::kOk ? s : check_non_negative(damping);
  }
};

//! F = Kx (x_d - x) - Bx x_dot, tau = J^T F (thesis eq. 2.13), with a per-axis force limit.
template <class T>
struct CartesianImpedanceCommand {
  Vec2<T> x_d{T(0), T(0.06)};     //!< desired fingertip position in the finger frame (m)
  Vec2<T> stiffness{T(0), T(0)};  //!< (kx, ky) (N/m), >= 0
  Vec2<T> damping{T(0), T(0)};    //!< (bx, by) (N s/m), >= 0
  //! |F_x| <= force_limit[0], |F_y| <= force_limit[1] (N), >= 0; +inf means no limit. The
  //! spring force is clamped to this box first and the spring-damper sum again: damping still
  //! acts while the spring saturates (clamping only the sum would cancel it, and a finger
  //! closing on a fragile object under its limit would hit it at full speed), and |F| never
  //! exceeds the limit.
  Vec2<T> force_limit{std::numeric_limits<T>::infinity(), std::numeric_limits<T>::infinity()};

  //! kOk, or the first problem: kNotFinite / kNegative.
  Status check() const {
    if (!is_finite(x_d)) return Status::kNotFinite;
    Status s = check_non_negative(stiffness);
    if (s != Status::kOk) return s;
    s = check_non_negative(damping);
    if (s != Status::kOk) return s;
    if (std::isnan(force_limit[0]) || std::isnan(force_limit[1])) return Status::kNotFinite;
    if (force_limit[0] < T(0) || force_limit[1] < T(0)) return Status::kNegative;
    return Status::kOk;
  }
};

//! The tau* special case (thesis eq. 2.16): when theta2 drops below the threshold (toward the
//! undesired elbow branch) the joint-2 torque is replaced by the constant tau_star > 0, so the
//! finger cannot get stuck in the wrong configuration.
template <class T>
struct SpecialCase {
  bool enabled = true;       //!< false reproduces the thesis's stuck finger
  T theta2_threshold = T(0.05);  //!< engage when theta2 < this (rad)
  T tau_star = T(0.03);          //!< joint-2 torque while engaged (N m), >= 0

  Status check() const {
    if (!is_finite(theta2_threshold)) return Status::kNotFinite;
    return check_non_negative(tau_star);
  }
};

//! What the Cartesian law produced, for telemetry and tests.
template <class T>
struct CartesianOutput {
  Vec2<T> force{T(0), T(0)};       //!< commanded fingertip force after the limit (N)
  Vec2<T> tau_joint{T(0), T(0)};   //!< joint torques (N m)
  bool special_case_active = false;  //!< tau* replaced the joint-2 torque
  bool force_limited = false;        //!< the force limit clamped at least one axis
};

//! Joint impedance torque (N m). The command must have passed check().
template <class T>
Vec2<T> joint_impedance_torque(const JointImpedanceCommand<T>& cmd, const Vec2<T>& theta,
                               const Vec2<T>& theta_dot) {
  return cmd.stiffness.cwiseProduct(cmd.theta_d - theta) - cmd.damping.cwiseProduct(theta_dot);
}

//! Cartesian impedance torque with force limit and special case. The command and special
//! case must have passed check().
template <class T>
CartesianOutput<T> cartesian_impedance_torque(const Finger2R<T>& finger,
                                              const CartesianImpedanceCommand<T>& cmd,
                                              const SpecialCase<T>& special,
                                              const Vec2<T>& theta, const Vec2<T>& theta_dot) {
  CartesianOutput<T> out;
  const Mat2<T> j = finger.jacobian(theta);
  const Vec2<T> x = finger.forward(theta);
  const Vec2<T> x_dot = j * theta_dot;
  const Vec2<T> spring = cmd.stiffness.cwiseProduct(cmd.x_d - x);
  const Vec2<T> damper = cmd.damping.cwiseProduct(x_dot);
  for (int i = 0; i < 2; ++i) {
    const T capped = clamp_symmetric(spring[i], cmd.force_limit[i]);
    out.force[i] = clamp_symmetric(capped - damper[i], cmd.force_limit[i]);
    if (out.force[i] != spring[i] - damper[i]) out.force_limited = true;
  }
  out.tau_joint = j.transpose() * out.force;
  if (special.enabled && theta[1] < special.theta2_threshold) {
    out.tau_joint[1] = special.tau_star;
    out.special_case_active = true;
  }
  return out;
}

}  // namespace qdd
