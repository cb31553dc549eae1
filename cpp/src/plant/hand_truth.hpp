#pragma once
//! The hidden truth of a simulated hand (host only): how the plant differs from the hand
//! description the firmware and the host are told (docs/calibration.md). A plant built from
//! HandTruth::nominal(config) is the plant the description describes, bit for bit: the encoders
//! mounted at electrical zero and turning with the rotor, both motors identical.
//!
//! Per motor, the deviations are factors on the plant description's value (1 = as described)
//! or offsets (0 = none); one field table serves validation, TOML (python/qddhand/backends/truth.py) and
//! the docs, as HandConfig's does.

#include <cstddef>
#include <cstring>

#include "qdd/hand_config.hpp"

namespace qdd::sim {

//! How one motor, its encoder and its current sensing really are.
struct MotorTruth {
  //! Electrical angle offset (rad): the rotor's electrical angle is pole_pairs x (directed
  //! encoder angle) - electrical_offset, the convention of FocConfig::electrical_offset with
  //! the encoder referenced at count 0. 0: encoder zero at electrical zero.
  double electrical_offset = 0.0;
  //! +1: encoder counts rise as the rotor turns forward (the phase order); -1: mounted reversed.
  double encoder_direction = 1.0;
  double kt_scale = 1.0;           //!< torque constant (and flux) over the description's
  double resistance_scale = 1.0;   //!< phase resistance over the description's
  double inductance_scale = 1.0;   //!< phase inductance over the description's
  double coulomb_scale = 1.0;      //!< Coulomb and static friction over the description's
  double viscous_scale = 1.0;      //!< viscous friction over the description's
  double cogging_scale = 1.0;      //!< cogging amplitude over the description's
  double cogging_phase = 0.0;      //!< cogging ripple phase (rad of the ripple)
  double inertia_scale = 1.0;      //!< rotor inertia over the description's
  double sense_gain_scale = 1.0;   //!< measured / true current (shunt and amplifier gain error)
  //! Raw current-sense offsets of phases a and b (A) before any calibration, added to the
  //! description's residual driver.current_offset (+ on a, - on b).
  double sense_offset_a = 0.0;
  double sense_offset_b = 0.0;  //!< see sense_offset_a
  //! 0: all three phases connected; 1, 2, 3: phase a, b or c open (no current flows in it).
  double open_phase = 0.0;
  //! 1: the encoder reads one constant count whatever the rotor does (a stuck sensor).
  double encoder_stuck = 0.0;

  //! True when the motor is exactly as the description says.
  bool nominal() const {
    return electrical_offset == 0.0 && encoder_direction == 1.0 && kt_scale == 1.0 &&
           resistance_scale == 1.0 && inductance_scale == 1.0 && coulomb_scale == 1.0 &&
           viscous_scale == 1.0 && cogging_scale == 1.0 && cogging_phase == 0.0 &&
           inertia_scale == 1.0 && sense_gain_scale == 1.0 && sense_offset_a == 0.0 &&
           sense_offset_b == 0.0 && open_phase == 0.0 && encoder_stuck == 0.0;
  }
};

//! One entry of the motor truth's field table.
struct TruthField {
  const char* name;   //!< key, e.g. "kt_scale"
  const char* unit;   //!< SI unit, "" for ratios
  const char* rule;   //!< "finite", "positive", "direction" (+-1), "phase" (0-3), "switch" (0/1)
  double MotorTruth::*member;  //!< where it lives
};

//! The field table (documentation order).
inline const TruthField* truth_fields(std::size_t* count) {
  static const TruthField kFields[] = {
      {"electrical_offset", "rad", "finite", &MotorTruth::electrical_offset},
      {"encoder_direction", "", "direction", &MotorTruth::encoder_direction},
      {"kt_scale", "", "positive", &MotorTruth::kt_scale},
      {"resistance_scale", "", "positive", &MotorTruth::resistance_scale},
      {"inductance_scale", "", "positive", &MotorTruth::inductance_scale},
      {"coulomb_scale", "", "nonnegative", &MotorTruth::coulomb_scale},
      {"viscous_scale", "", "nonnegative", &MotorTruth::viscous_scale},
      {"cogging_scale", "", "nonnegative", &MotorTruth::cogging_scale},
      {"cogging_phase", "rad", "finite", &MotorTruth::cogging_phase},
      {"inertia_scale", "", "positive", &MotorTruth::inertia_scale},
      {"sense_gain_scale", "", "positive", &MotorTruth::sense_gain_scale},
      {"sense_offset_a", "A", "finite", &MotorTruth::sense_offset_a},
      {"sense_offset_b", "A", "finite", &MotorTruth::sense_offset_b},
      {"open_phase", "", "phase", &MotorTruth::open_phase},
      {"encoder_stuck", "", "switch", &MotorTruth::encoder_stuck},
  };
  *count = sizeof(kFields) / sizeof(kFields[0]);
  return kFields;
}

//! The field of that name, or nullptr.
inline const TruthField* find_truth_field(const char* name) {
  std::size_t n = 0;
  const TruthField* f = truth_fields(&n);
  for (std::size_t i = 0; i < n; ++i)
    if (std::strcmp(f[i].name, name) == 0) return &f[i];
  return nullptr;
}

//! Checks one value against its field's rule.
inline bool truth_value_ok(const TruthField& f, double v) {
  if (!is_finite(v)) return false;
  if (std::strcmp(f.rule, "positive") == 0) return v > 0.0;
  if (std::strcmp(f.rule, "nonnegative") == 0) return v >= 0.0;
  if (std::strcmp(f.rule, "direction") == 0) return v == 1.0 || v == -1.0;
  if (std::strcmp(f.rule, "phase") == 0) return v == 0.0 || v == 1.0 || v == 2.0 || v == 3.0;
  if (std::strcmp(f.rule, "switch") == 0) return v == 0.0 || v == 1.0;
  return true;
}

//! The whole hidden truth: the plant's own description and each motor's deviations.
struct HandTruth {
  HandConfig<double> plant{};  //!< the description the plant is built from
  MotorTruth motor[2][2]{};    //!< [side][motor]: left motor 0, left motor 1, right ...
  //! The plant the description describes.
  static HandTruth nominal(const HandConfig<double>& config) {
    HandTruth t;
    t.plant = config;
    return t;
  }
};

//! Validates every motor's fields (and the plant description); on error *bad names the field
//! ("left.motor1.kt_scale" style names are the caller's: this gives the key).
inline Status validate_truth(const HandTruth& t, const char** bad) {
  const Status s = validate(t.plant, bad);
  if (s != Status::kOk) return s;
  std::size_t n = 0;
  const TruthField* f = truth_fields(&n);
  for (const auto& side : t.motor)
    for (const MotorTruth& m : side)
      for (std::size_t i = 0; i < n; ++i)
        if (!truth_value_ok(f[i], m.*(f[i].member))) {
          if (bad) *bad = f[i].name;
          return Status::kOutOfRange;
        }
  return Status::kOk;
}

}  // namespace qdd::sim
