#pragma once
//! The belt + bevel differential of one finger (docs/hand.md section 3).
//!
//! Motor angles q = (q1, q2) map to joint angles theta = G q with
//!   G = [[1/(2 n1), -1/(2 n1)], [1/(2 n1 n2), 1/(2 n1 n2)]].
//! Torques map by virtual work, tau_q = G^T tau_theta, so that tau_q^T dq = tau_theta^T dtheta.
//! (The thesis prints 2 G^T, which breaks that power balance; see README, departures.)

#include "qdd/types.hpp"

namespace qdd {

template <class T>
class Transmission {
 public:
  //! The thesis transmission: n1 = 2.57 (belt), n2 = 1 (bevel pair).
  Transmission() : Transmission(T(2.57), T(1)) {}

  //! Validates the ratios (finite, > 0) and fills *out; *out is untouched on error.
  static Status create(T n1, T n2, Transmission* out) {
    Status s = check_positive(n1);
    if (s != Status::kOk) return s;
    s = check_positive(n2);
    if (s != Status::kOk) return s;
    *out = Transmission(n1, n2);
    return Status::kOk;
  }

  T n1() const { return n1_; }  //!< belt reduction motor -> differential input
  T n2() const { return n2_; }  //!< bevel-pair ratio into joint 2

  //! G: joint angles (rad) from motor angles (rad).
  const Mat2<T>& joint_from_motor() const { return g_; }
  //! G^-1: motor angles (rad) from joint angles (rad).
  const Mat2<T>& motor_from_joint() const { return g_inv_; }

  //! Joint angles (rad) from motor angles (rad).
  Vec2<T> joint_angles(const Vec2<T>& q) const { return g_ * q; }
  //! Motor angles (rad) from joint angles (rad).
  Vec2<T> motor_angles(const Vec2<T>& theta) const { return g_inv_ * theta; }
  //! Joint velocities (rad/s) from motor velocities (rad/s).
  Vec2<T> joint_velocities(const Vec2<T>& q_dot) const { return g_ * q_dot; }
  //! Motor velocities (rad/s) from joint velocities (rad/s).
  Vec2<T> motor_velocities(const Vec2<T>& theta_dot) const { return g_inv_ * theta_dot; }
  //! Motor torques (N m) that produce the joint torques tau_joint (N m): G^T tau_joint.
  Vec2<T> motor_torques(const Vec2<T>& tau_joint) const { return g_.transpose() * tau_joint; }
  //! Joint torques (N m) produced by the motor torques tau_motor (N m): G^-T tau_motor.
  Vec2<T> joint_torques(const Vec2<T>& tau_motor) const {
    return g_inv_.transpose() * tau_motor;
  }
  //! Inertia (kg m^2) at the joints of two equal rotors of inertia j_rotor: G^-T J G^-1.
  //! It is diagonal, diag(2 n1^2, 2 n1^2 n2^2) j_rotor, so it also fits a simulator's armature.
  Mat2<T> reflected_inertia(T j_rotor) const { return g_inv_.transpose() * g_inv_ * j_rotor; }

 private:
  Transmission(T n1, T n2) : n1_(n1), n2_(n2) {
    const T a = T(1) / (T(2) * n1);
    const T b = T(1) / (T(2) * n1 * n2);
    g_ << a, -a, b, b;
    g_inv_ << n1, n1 * n2, -n1, n1 * n2;
  }

  T n1_;
  T n2_;
  Mat2<T> g_;
  Mat2<T> g_inv_;
};

}  // namespace qdd
