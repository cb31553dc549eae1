#pragma once
//! The hand description: every physical and control parameter in one caller-owned struct, with
//! the documented defaults of docs/hand.md section 5, and one table of its fields (name, unit, rule) that
//! serves validation, TOML loading (Python), and the protocol's parameter registers alike.
//!
//! Every value is stored in the core's scalar type so that the table is uniform; counts and
//! switches are marked in the table and validated as whole numbers / 0-1.

#include <cstddef>
#include <cstring>

#include "qdd/kinematics.hpp"
#include "qdd/types.hpp"

namespace qdd {

template <class T>
struct HandConfig {
  struct Finger {
    T l1 = T(0.055);           //!< proximal link (m); not in the thesis: chosen, docs/hand.md section 5
    T l2 = T(0.045);           //!< distal link (m); chosen likewise
    T theta1_min = T(0);       //!< thesis joint limits (rad)
    T theta1_max = T(3);
    T theta2_min = -kPi<T> / T(2);
    T theta2_max = T(3) * kPi<T> / T(4);
    T link1_mass = T(0.020);   //!< 3D-printed link with shafts (kg); assumption
    T link2_mass = T(0.012);   //!< distal link and tip (kg); assumption
    T joint_friction = T(0.002);  //!< viscous friction at each joint (N m s/rad); assumption
  } finger;
  struct Hand {
    T base_spacing = T(0.08);  //!< distance between the joint-1 axes (m); assumption
    T base_height = T(0.03);   //!< joint-1 axes above the palm surface (m); assumption
    //! 1: each finger's X points away from the other finger, so the preferred theta2 > 0 branch
    //! bends the elbows outward and the fingertips close near the palm (the default; README,
    //! "departures"); 0: X toward the other finger, the thesis's wording, elbows inward.
    T elbows_out = T(1);
    //! Homing pose (rad): where each finger rests against its homing block at power-up, and
    //! where every simulated finger starts; the encoders are referenced there.
    T home_theta1 = T(1.5707963267948966);
    T home_theta2 = T(0.78539816339744831);  //!< see home_theta1
  } hand;
  struct Transmission {
    T n1 = T(2.57);  //!< belt reduction (thesis)
    T n2 = T(1);     //!< bevel pair into joint 2 (thesis)
  } transmission;
  struct Motor {
    T kv = T(360);                   //!< BDUAV 5010 360KV (rpm/V, thesis); kt = 60/(2 pi kv)
    T pole_pairs = T(7);             //!< 12N14P outrunner; docs/hand.md section 5
    T phase_resistance = T(0.20);    //!< per phase (ohm); assumption for a 5010 360KV
    T phase_inductance = T(80e-6);   //!< per phase, d = q (H); assumption
    T rotor_inertia = T(3.0e-5);     //!< outrunner bell (kg m^2); assumption from 92 g, 50 mm
    T viscous_friction = T(1.0e-5);  //!< bearing drag (N m s/rad); assumption
    T coulomb_friction = T(2.0e-3);  //!< bearing + belt, while slipping (N m); assumption
    //! Breakaway torque (N m) a rotor at rest holds before it slips, >= coulomb_friction;
    //! assumption: 1.2x the running friction, typical of greased bearings and a belt.
    T static_friction = T(2.4e-3);
    T cogging_amplitude = T(4.0e-3);  //!< torque ripple amplitude (N m); assumption
    T cogging_periods = T(84);       //!< ripple periods per revolution: lcm(12 slots, 14 poles)
    T max_current = T(8);            //!< i_q limit (A); the thesis's 8.2 N tip force needs ~6 A
    T thermal_resistance = T(6);     //!< winding to ambient (K/W); assumption, no airflow
    T thermal_capacitance = T(40);   //!< winding + stator (J/K); assumption
    T max_temperature = T(80);       //!< winding temperature that latches a fault (deg C)
    T ambient_temperature = T(25);   //!< start and ambient temperature (deg C)
  } motor;
  struct Driver {
    T bus_voltage = T(12);            //!< thesis operating voltage (V)
    T pwm_frequency = T(20000);       //!< DRV8302 PWM (Hz)
    T current_sense_gain = T(0.04);   //!< V/A, simulated plant only (the ESP32 board: 0.08, board.hpp)
    T current_offset = T(0.02);       //!< residual offset after calibration (A); assumption
    T current_noise = T(0.05);        //!< sense noise, standard deviation (A); assumption
    T adc_bits = T(12);               //!< ESP32 ADC resolution
    T adc_range = T(3.3);             //!< ADC full scale (V)
  } driver;
  struct Encoder {
    T counts_per_rev = T(16384);  //!< AS5048A, 14 bit (thesis)
  } encoder;
  struct Control {
    T impedance_rate = T(1000);   //!< outer loop (Hz); chosen, docs/hand.md section 5
    T foc_ratio = T(5);           //!< FOC steps per impedance step (thesis: 5x)
    T current_kp = T(0.15);       //!< i_q/i_d PI proportional gain (V/A): ~L x 300 Hz x 2 pi
    T current_ki = T(400);        //!< integral gain (V/(A s)): ~R x 300 Hz x 2 pi
    T id_control = T(1);          //!< 1: PI on i_d; 0: U_d = 0 (thesis comparison)
    T velocity_filter = T(0.002); //!< joint velocity low-pass time constant (s)
    T special_case = T(1);        //!< 1: tau* special case on
    T theta2_threshold = T(0.05); //!< engage tau* below this theta2 (rad)
    T tau_star = T(0.03);         //!< tau* (N m)
    T watchdog_timeout = T(0.2);  //!< no command for this long -> safe state (s)
    T safe_damping = T(0.02);     //!< joint damping in the safe state (N m s/rad)
  } control;
  struct Contact {
    T stiffness = T(2.0e4);  //!< fixed surface (scale/table) normal stiffness (N/m)
    T damping = T(40);       //!< its normal damping (N s/m)
    T friction = T(0.6);     //!< its Coulomb (kinetic) friction coefficient, while sliding
    //! Static coefficient: a tip at rest holds a tangential load up to static_friction x the
    //! normal force before it slides, >= friction; assumption (fingertip on plastic or wood).
    T static_friction = T(0.7);
    //! Tangential (pre-sliding) stiffness of the contact while it sticks (N/m): the pad's shear
    //! compliance; assumption, equal to the normal stiffness.
    T tangential_stiffness = T(2.0e4);
  } contact;
};

//! How a field is validated.
enum class FieldRule : std::uint8_t {
  kFinite,       //!< any finite value
  kNonNegative,  //!< finite, >= 0
  kPositive,     //!< finite, > 0
  kCount,        //!< a whole number >= 1
  kSwitch,       //!< 0 or 1
};

//! One entry of the field table: "section.name", unit, rule, and where it lives.
template <class T>
struct ConfigField {
  const char* name;            //!< dotted name, e.g. "motor.kv"; also the TOML key path
  const char* unit;            //!< SI unit, "" for pure numbers
  FieldRule rule;              //!< validation rule
  T& (*ref)(HandConfig<T>&);   //!< the field inside a config
};

#define QDD_CONFIG_FIELD(section, field, unit, rule) \
  ConfigField<T> { #section "." #field, unit, FieldRule::rule, \
    [](HandConfig<T>& c) -> T& { return c.section.field; } }

//! The field table (its order is the protocol's register numbering: append, never reorder).
// long: the table itself, one row per register
template <class T>
inline const ConfigField<T>* config_fields(std::size_t* count) {
  static const ConfigField<T> kFields[] = {
      QDD_CONFIG_FIELD(finger, l1, "m", kPositive),
      QDD_CONFIG_FIELD(finger, l2, "m", kPositive),
      QDD_CONFIG_FIELD(finger, theta1_min, "rad", kFinite),
      QDD_CONFIG_FIELD(finger, theta1_max, "rad", kFinite),
      QDD_CONFIG_FIELD(finger, theta2_min, "rad", kFinite),
      QDD_CONFIG_FIELD(finger, theta2_max, "rad", kFinite),
      QDD_CONFIG_FIELD(finger, link1_mass, "kg", kPositive),
      QDD_CONFIG_FIELD(finger, link2_mass, "kg", kPositive),
      QDD_CONFIG_FIELD(finger, joint_friction, "N m s/rad", kNonNegative),
      QDD_CONFIG_FIELD(hand, base_spacing, "m", kPositive),
      QDD_CONFIG_FIELD(hand, base_height, "m", kFinite),
      QDD_CONFIG_FIELD(transmission, n1, "", kPositive),
      QDD_CONFIG_FIELD(transmission, n2, "", kPositive),
      QDD_CONFIG_FIELD(motor, kv, "rpm/V", kPositive),
      QDD_CONFIG_FIELD(motor, pole_pairs, "", kCount),
      QDD_CONFIG_FIELD(motor, phase_resistance, "ohm", kPositive),
      QDD_CONFIG_FIELD(motor, phase_inductance, "H", kPositive),
      QDD_CONFIG_FIELD(motor, rotor_inertia, "kg m^2", kPositive),
      QDD_CONFIG_FIELD(motor, viscous_friction, "N m s/rad", kNonNegative),
      QDD_CONFIG_FIELD(motor, coulomb_friction, "N m", kNonNegative),
      QDD_CONFIG_FIELD(motor, cogging_amplitude, "N m", kNonNegative),
      QDD_CONFIG_FIELD(motor, cogging_periods, "", kCount),
      QDD_CONFIG_FIELD(motor, max_current, "A", kPositive),
      QDD_CONFIG_FIELD(motor, thermal_resistance, "K/W", kPositive),
      QDD_CONFIG_FIELD(motor, thermal_capacitance, "J/K", kPositive),
      QDD_CONFIG_FIELD(motor, max_temperature, "degC", kFinite),
      QDD_CONFIG_FIELD(motor, ambient_temperature, "degC", kFinite),
      QDD_CONFIG_FIELD(driver, bus_voltage, "V", kPositive),
      QDD_CONFIG_FIELD(driver, pwm_frequency, "Hz", kPositive),
      QDD_CONFIG_FIELD(driver, current_sense_gain, "V/A", kPositive),
      QDD_CONFIG_FIELD(driver, current_offset, "A", kFinite),
      QDD_CONFIG_FIELD(driver, current_noise, "A", kNonNegative),
      QDD_CONFIG_FIELD(driver, adc_bits, "", kCount),
      QDD_CONFIG_FIELD(driver, adc_range, "V", kPositive),
      QDD_CONFIG_FIELD(encoder, counts_per_rev, "", kCount),
      QDD_CONFIG_FIELD(control, impedance_rate, "Hz", kPositive),
      QDD_CONFIG_FIELD(control, foc_ratio, "", kCount),
      QDD_CONFIG_FIELD(control, current_kp, "V/A", kNonNegative),
      QDD_CONFIG_FIELD(control, current_ki, "V/(A s)", kNonNegative),
      QDD_CONFIG_FIELD(control, id_control, "", kSwitch),
      QDD_CONFIG_FIELD(control, velocity_filter, "s", kNonNegative),
      QDD_CONFIG_FIELD(control, special_case, "", kSwitch),
      QDD_CONFIG_FIELD(control, theta2_threshold, "rad", kFinite),
      QDD_CONFIG_FIELD(control, tau_star, "N m", kNonNegative),
      QDD_CONFIG_FIELD(control, watchdog_timeout, "s", kPositive),
      QDD_CONFIG_FIELD(control, safe_damping, "N m s/rad", kNonNegative),
      QDD_CONFIG_FIELD(contact, stiffness, "N/m", kPositive),
      QDD_CONFIG_FIELD(contact, damping, "N s/m", kNonNegative),
      QDD_CONFIG_FIELD(contact, friction, "", kNonNegative),
      QDD_CONFIG_FIELD(hand, elbows_out, "", kSwitch),
      QDD_CONFIG_FIELD(hand, home_theta1, "rad", kFinite),
      QDD_CONFIG_FIELD(hand, home_theta2, "rad", kFinite),
      QDD_CONFIG_FIELD(motor, static_friction, "N m", kNonNegative),
      QDD_CONFIG_FIELD(contact, static_friction, "", kNonNegative),
      QDD_CONFIG_FIELD(contact, tangential_stiffness, "N/m", kPositive),
  };
  *count = sizeof(kFields) / sizeof(kFields[0]);
  return kFields;
}

#undef QDD_CONFIG_FIELD

//! Looks a field up by dotted name; nullptr when unknown.
template <class T>
inline const ConfigField<T>* find_config_field(const char* name) {
  std::size_t n = 0;
  const ConfigField<T>* fields = config_fields<T>(&n);
  for (std::size_t i = 0; i < n; ++i)
    if (std::strcmp(fields[i].name, name) == 0) return &fields[i];
  return nullptr;
}

//! A plausibility bound on a field: a value outside [lo, hi] is a unit mistake or beyond what
//! this hardware can be (validate() refuses it with kOutOfRange, naming the field). The row is
//! text-free (the firmware links it); its reason is config_bound_text() of its index.
template <class T>
struct FieldBound {
  const char* name;  //!< dotted field name
  T lo, hi;          //!< inclusive bounds, in the field's unit
};

//! The bounds (a field not listed has only its rule), one X(name, lo, hi, why) row each, in the
//! scalar type of the description (constants: no double arithmetic on a float MCU); `why` is
//! the reason, for the error message.
// long: the table itself, one row per bound
#define QDD_CONFIG_BOUNDS(X)                                                                  \
  X("finger.l1", 0, 0.5, "a link of a hand-sized finger; a value in mm or cm is a unit mistake") \
  X("finger.l2", 0, 0.5, "a link of a hand-sized finger; a value in mm or cm is a unit mistake") \
  X("finger.theta1_min", -6.2832, 6.2832, "a joint limit within one turn")                   \
  X("finger.theta1_max", -6.2832, 6.2832, "a joint limit within one turn")                   \
  X("finger.theta2_min", -6.2832, 6.2832, "a joint limit within one turn")                   \
  X("finger.theta2_max", -6.2832, 6.2832, "a joint limit within one turn")                   \
  X("finger.link1_mass", 0, 5, "a finger link's mass")                                        \
  X("finger.link2_mass", 0, 5, "a finger link's mass")                                        \
  X("hand.base_spacing", 0, 1, "the distance between the finger bases")                       \
  X("hand.base_height", -1, 1, "the finger bases' height above the palm")                     \
  X("motor.kv", 10, 5000, "a BLDC motor's KV rating")                                         \
  X("motor.pole_pairs", 1, 64, "a BLDC motor's pole pairs")                                   \
  X("motor.max_current", 0, 100, "a current a DRV8302 bridge can carry")                      \
  X("motor.max_temperature", -40, 180, "a winding limit (insulation class H is 180 degC)")    \
  X("driver.bus_voltage", 0, 60, "the DRV8302's supply range")                                \
  X("driver.adc_bits", 1, 24, "an ADC's resolution")                                          \
  X("encoder.counts_per_rev", 4, 16777216, "an encoder's resolution (2^24 counts at most)")   \
  X("control.impedance_rate", 50, 20000, "an impedance loop an MCU can run")                  \
  X("control.foc_ratio", 1, 100, "FOC steps per impedance step")                              \
  X("control.watchdog_timeout", 0.005, 2,                                                     \
    "the finger must fall safe within 2 s of losing its host, and under 5 ms ordinary "       \
    "link jitter would trip it")

#define QDD_BOUND_ROW(name, lo, hi, why) FieldBound<T>{name, T(lo), T(hi)},
#define QDD_BOUND_TEXT(name, lo, hi, why) why,

//! The bound rows (constant data: no code runs to build them).
template <class T>
inline constexpr FieldBound<T> kConfigBounds[] = {QDD_CONFIG_BOUNDS(QDD_BOUND_ROW)};

//! Each bound's reason, by the row's index (host only: the firmware does not link it).
inline constexpr const char* kConfigBoundTexts[] = {QDD_CONFIG_BOUNDS(QDD_BOUND_TEXT)};

#undef QDD_BOUND_ROW
#undef QDD_BOUND_TEXT

//! The bound table and its length.
template <class T>
inline const FieldBound<T>* config_bounds(std::size_t* count) {
  *count = sizeof(kConfigBounds<T>) / sizeof(kConfigBounds<T>[0]);
  return kConfigBounds<T>;
}

//! The bound of a field, or nullptr.
template <class T>
inline const FieldBound<T>* find_config_bound(const char* name) {
  std::size_t n = 0;
  const FieldBound<T>* b = config_bounds<T>(&n);
  for (std::size_t i = 0; i < n; ++i)
    if (std::strcmp(b[i].name, name) == 0) return &b[i];
  return nullptr;
}

//! Why bound `index` of config_bounds() holds ("a BLDC motor's KV rating"); "" past the end.
inline const char* config_bound_text(std::size_t index) {
  constexpr std::size_t n = sizeof(kConfigBoundTexts) / sizeof(kConfigBoundTexts[0]);
  return index < n ? kConfigBoundTexts[index] : "";
}

//! Checks one value against a rule.
template <class T>
inline Status check_field_value(FieldRule rule, T v) {
  if (!is_finite(v)) return Status::kNotFinite;
  switch (rule) {
    case FieldRule::kFinite: return Status::kOk;
    case FieldRule::kNonNegative: return v < T(0) ? Status::kNegative : Status::kOk;
    case FieldRule::kPositive: return v <= T(0) ? Status::kNotPositive : Status::kOk;
    case FieldRule::kCount:
      return (v < T(1) || v != std::floor(v)) ? Status::kOutOfRange : Status::kOk;
    case FieldRule::kSwitch: return (v != T(0) && v != T(1)) ? Status::kOutOfRange : Status::kOk;
  }
  return Status::kOutOfRange;
}

//! How a relation compares its two sides (see ConfigRelation).
enum class RelationOp : std::uint8_t {
  kGreater,  //!< left > right
  kAtLeast,  //!< left >= right
  kAtMost,   //!< left <= right
};

//! A relation between fields: `field` (times `times`, when given) `op` `than` (or `bound`,
//! when `than` is null). validate() checks them in table order, after every field's rule and
//! bound, and blames `field`. The row is text-free (the firmware links it); what the relation
//! says, for an error message, is config_relation_text() of its index.
template <class T>
struct ConfigRelation {
  const char* field;  //!< the field it blames (dotted name)
  const char* times;  //!< a field the left side is multiplied by, or nullptr
  RelationOp op;
  const char* than;   //!< the right side's field, or nullptr: then `bound`
  T bound;            //!< the right side when `than` is null, in the left side's unit
};

//! The relations between fields, one X(field, times, op, than, bound, text) row each; `text`
//! says the relation after the blamed field's name.
// long: the table itself, one row per relation
#define QDD_CONFIG_RELATIONS(X)                                                              \
  X("finger.theta1_max", nullptr, kGreater, "finger.theta1_min", 0,                         \
    "must be greater than finger.theta1_min")                                               \
  X("finger.theta2_max", nullptr, kGreater, "finger.theta2_min", 0,                         \
    "must be greater than finger.theta2_min")                                               \
  /* The homing pose lies within the joint limits (the stops hold the finger there). */     \
  X("hand.home_theta1", nullptr, kAtLeast, "finger.theta1_min", 0,                          \
    "must be at least finger.theta1_min (the homing pose lies within the joint limits)")    \
  X("hand.home_theta1", nullptr, kAtMost, "finger.theta1_max", 0,                           \
    "must be at most finger.theta1_max (the homing pose lies within the joint limits)")     \
  X("hand.home_theta2", nullptr, kAtLeast, "finger.theta2_min", 0,                          \
    "must be at least finger.theta2_min (the homing pose lies within the joint limits)")    \
  X("hand.home_theta2", nullptr, kAtMost, "finger.theta2_max", 0,                           \
    "must be at most finger.theta2_max (the homing pose lies within the joint limits)")     \
  X("motor.max_temperature", nullptr, kGreater, "motor.ambient_temperature", 0,             \
    "must be above motor.ambient_temperature")                                              \
  /* Stiction: what holds at rest is at least what drags while slipping. */                 \
  X("motor.static_friction", nullptr, kAtLeast, "motor.coulomb_friction", 0,                \
    "must be at least motor.coulomb_friction (breakaway holds at least what slipping "      \
    "drags)")                                                                               \
  X("contact.static_friction", nullptr, kAtLeast, "contact.friction", 0,                    \
    "must be at least contact.friction (sticking holds at least what sliding drags)")       \
  /* The FOC loop must run at most as fast as the PWM updates duties. */                    \
  X("control.impedance_rate", "control.foc_ratio", kAtMost, "driver.pwm_frequency", 0,      \
    "times control.foc_ratio must not exceed driver.pwm_frequency (the FOC loop runs at "   \
    "most as fast as the PWM updates duties)")                                              \
  /* The watchdog must outlast a few impedance periods (one late tick is no lost host). */  \
  X("control.watchdog_timeout", "control.impedance_rate", kAtLeast, nullptr, 3,             \
    "must last at least 3 impedance periods (3 / control.impedance_rate: one late tick is " \
    "no lost host)")

#define QDD_RELATION_ROW(field, times, op, than, bound, text) \
  ConfigRelation<T>{field, times, RelationOp::op, than, T(bound)},
#define QDD_RELATION_TEXT(field, times, op, than, bound, text) text,

//! The relation rows (constant data: no code runs to build them).
template <class T>
inline constexpr ConfigRelation<T> kConfigRelations[] = {QDD_CONFIG_RELATIONS(QDD_RELATION_ROW)};

//! What each relation says, by the row's index (host only: the firmware does not link it).
inline constexpr const char* kConfigRelationTexts[] = {QDD_CONFIG_RELATIONS(QDD_RELATION_TEXT)};

#undef QDD_RELATION_ROW
#undef QDD_RELATION_TEXT

//! The relation table and its length.
template <class T>
inline const ConfigRelation<T>* config_relations(std::size_t* count) {
  *count = sizeof(kConfigRelations<T>) / sizeof(kConfigRelations<T>[0]);
  return kConfigRelations<T>;
}

//! What relation `index` of config_relations() says ("must be greater than ..."); "" past the
//! end.
inline const char* config_relation_text(std::size_t index) {
  constexpr std::size_t n = sizeof(kConfigRelationTexts) / sizeof(kConfigRelationTexts[0]);
  return index < n ? kConfigRelationTexts[index] : "";
}

//! Whether config keeps relation r; false also when r names a field the table lacks.
template <class T>
inline bool relation_holds(const ConfigRelation<T>& r, const HandConfig<T>& config) {
  HandConfig<T>& c = const_cast<HandConfig<T>&>(config);  // read only: ref() is shared
  const ConfigField<T>* f = find_config_field<T>(r.field);
  const ConfigField<T>* times = r.times ? find_config_field<T>(r.times) : nullptr;
  const ConfigField<T>* than = r.than ? find_config_field<T>(r.than) : nullptr;
  if (f == nullptr || (r.times && times == nullptr) || (r.than && than == nullptr)) return false;
  const T left = times ? f->ref(c) * times->ref(c) : f->ref(c);
  const T right = than ? than->ref(c) : r.bound;
  switch (r.op) {
    case RelationOp::kGreater: return left > right;
    case RelationOp::kAtLeast: return left >= right;
    case RelationOp::kAtMost: return left <= right;
  }
  return false;
}

//! Validates every field (its rule, then its bound) and the relations between fields. On
//! error, *bad_field (if given) names the first offending field ("finger.theta1_max" when
//! min >= max, and so on) and *relation (if given) is the relation it broke (nullptr when the
//! field broke its own rule or bound).
template <class T>
inline Status validate(const HandConfig<T>& config, const char** bad_field,
                       const ConfigRelation<T>** relation = nullptr) {
  if (relation) *relation = nullptr;
  auto fail = [&](const char* name, Status s) {
    if (bad_field) *bad_field = name;
    return s;
  };
  std::size_t n = 0;
  const ConfigField<T>* fields = config_fields<T>(&n);
  HandConfig<T>& c = const_cast<HandConfig<T>&>(config);  // read only: ref() is shared
  for (std::size_t i = 0; i < n; ++i) {
    const Status s = check_field_value(fields[i].rule, fields[i].ref(c));
    if (s != Status::kOk) return fail(fields[i].name, s);
  }
  std::size_t nb = 0;
  const FieldBound<T>* bounds = config_bounds<T>(&nb);
  for (std::size_t i = 0; i < nb; ++i) {
    const ConfigField<T>* f = find_config_field<T>(bounds[i].name);
    if (f == nullptr) continue;
    const T v = f->ref(c);
    if (v < bounds[i].lo || v > bounds[i].hi) return fail(bounds[i].name, Status::kOutOfRange);
  }
  std::size_t nr = 0;
  const ConfigRelation<T>* relations = config_relations<T>(&nr);
  for (std::size_t i = 0; i < nr; ++i) {
    if (relation_holds(relations[i], config)) continue;
    if (relation) *relation = &relations[i];
    return fail(relations[i].field, Status::kOutOfRange);
  }
  return Status::kOk;
}

//! Torque constant (N m/A) from the KV rating: kt = 60 / (2 pi kv) (docs/hand.md section 5).
template <class T>
inline T torque_constant(const HandConfig<T>& config) {
  return T(60) / (T(2) * kPi<T> * config.motor.kv);
}

//! The finger kinematics of a description: link lengths and joint limits (finger.*).
template <class T>
inline Status make_finger(const HandConfig<T>& config, Finger2R<T>* out) {
  JointLimits<T> limits;
  limits.lower = Vec2<T>(config.finger.theta1_min, config.finger.theta2_min);
  limits.upper = Vec2<T>(config.finger.theta1_max, config.finger.theta2_max);
  return Finger2R<T>::create(config.finger.l1, config.finger.l2, limits, out);
}

//! The hand frame of a description (hand.base_spacing, base_height, elbows_out).
template <class T>
inline Status make_hand_frame(const HandConfig<T>& config, HandFrame<T>* out) {
  return HandFrame<T>::create(config.hand.base_spacing, config.hand.base_height,
                              config.hand.elbows_out != T(0), out);
}

//! A config in another scalar type (double on the host, float on the MCU), field by field.
template <class To, class From>
inline HandConfig<To> convert_config(const HandConfig<From>& from) {
  HandConfig<To> to;
  std::size_t n = 0;
  const ConfigField<From>* src = config_fields<From>(&n);
  const ConfigField<To>* dst = config_fields<To>(&n);
  HandConfig<From>& f = const_cast<HandConfig<From>&>(from);  // read only
  for (std::size_t i = 0; i < n; ++i) dst[i].ref(to) = static_cast<To>(src[i].ref(f));
  return to;
}

}  // namespace qdd
