// The hand description: thesis defaults, the field table, per-field rules with the offending
// field named, relations between fields, and float/double conversion.
#include <cstring>
#include <set>
#include <string>

#include "core_testing.hpp"

namespace qdd {
namespace {

template <class T>
class HandConfigTest : public ::testing::Test {};
TYPED_TEST_SUITE(HandConfigTest, testing::Scalars);

TYPED_TEST(HandConfigTest, DefaultsAreTheThesisValuesAndValidate) {
  using T = TypeParam;
  const HandConfig<T> c;
  const char* bad = nullptr;
  EXPECT_EQ(validate(c, &bad), Status::kOk);
  EXPECT_EQ(c.transmission.n1, T(2.57));
  EXPECT_EQ(c.transmission.n2, T(1));
  EXPECT_EQ(c.motor.kv, T(360));
  EXPECT_EQ(c.motor.pole_pairs, T(7));
  EXPECT_EQ(c.encoder.counts_per_rev, T(16384));
  EXPECT_EQ(c.driver.bus_voltage, T(12));
  EXPECT_EQ(c.finger.l1, T(0.055));
  EXPECT_EQ(c.finger.l2, T(0.045));
  EXPECT_EQ(c.finger.theta1_min, T(0));
  EXPECT_EQ(c.finger.theta1_max, T(3));
  EXPECT_EQ(c.finger.theta2_min, -kPi<T> / T(2));
  EXPECT_EQ(c.finger.theta2_max, T(3) * kPi<T> / T(4));
  EXPECT_EQ(c.control.impedance_rate * c.control.foc_ratio, T(5000));  // 1 kHz / 5 kHz
  // kt = 60 / (2 pi KV) = 0.0265 N m/A for the 360 KV motor (docs/hand.md section 5).
  EXPECT_NEAR(torque_constant(c), T(0.0265258), T(1e-6));
}

TYPED_TEST(HandConfigTest, FieldTableIsCompleteAndUnique) {
  using T = TypeParam;
  std::size_t n = 0;
  const ConfigField<T>* fields = config_fields<T>(&n);
  ASSERT_GT(n, 40u);
  std::set<std::string> names;
  HandConfig<T> c;
  std::set<const T*> targets;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string name = fields[i].name;
    EXPECT_NE(name.find('.'), std::string::npos) << name;
    EXPECT_TRUE(names.insert(name).second) << "duplicate " << name;
    ASSERT_NE(fields[i].unit, nullptr);
    EXPECT_EQ(find_config_field<T>(fields[i].name), &fields[i]);
    EXPECT_TRUE(targets.insert(&fields[i].ref(c)).second) << name << " aliases another field";
  }
  // Every scalar of the struct is reachable through the table (the struct holds nothing else).
  EXPECT_EQ(n * sizeof(T), sizeof(HandConfig<T>));
  EXPECT_EQ(find_config_field<T>("motor.kvv"), nullptr);
  EXPECT_EQ(find_config_field<T>("kv"), nullptr);
}

// Each rule rejects what it should, and validate() names exactly the field that broke it.
TYPED_TEST(HandConfigTest, EveryFieldIsValidatedAndNamed) {
  using T = TypeParam;
  std::size_t n = 0;
  const ConfigField<T>* fields = config_fields<T>(&n);
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    struct Case {
      T value;
      Status want;
    };
    Case cases[4] = {{nan, Status::kNotFinite}, {inf, Status::kNotFinite},
                     {-inf, Status::kNotFinite}, {T(0), Status::kOk}};
    int count = 3;
    switch (fields[i].rule) {
      case FieldRule::kFinite: break;
      case FieldRule::kNonNegative: cases[count++] = {T(-1e-3), Status::kNegative}; break;
      case FieldRule::kPositive: cases[count++] = {T(0), Status::kNotPositive}; break;
      case FieldRule::kCount: cases[count++] = {T(2.5), Status::kOutOfRange}; break;
      case FieldRule::kSwitch: cases[count++] = {T(0.5), Status::kOutOfRange}; break;
    }
    for (int k = 0; k < count; ++k) {
      HandConfig<T> c;
      fields[i].ref(c) = cases[k].value;
      const char* bad = nullptr;
      EXPECT_EQ(validate(c, &bad), cases[k].want) << fields[i].name << " = " << cases[k].value;
      ASSERT_NE(bad, nullptr) << fields[i].name;
      EXPECT_STREQ(bad, fields[i].name);
      EXPECT_EQ(check_field_value(fields[i].rule, cases[k].value), cases[k].want);
    }
  }
  EXPECT_EQ(check_field_value(FieldRule::kCount, T(0)), Status::kOutOfRange);
  EXPECT_EQ(check_field_value(FieldRule::kSwitch, T(1)), Status::kOk);
  EXPECT_EQ(check_field_value(FieldRule::kFinite, T(-5)), Status::kOk);
}

TYPED_TEST(HandConfigTest, RelationsBetweenFieldsAreChecked) {
  using T = TypeParam;
  auto bad_field = [](const HandConfig<T>& c) {
    const char* bad = nullptr;
    return validate(c, &bad) == Status::kOk ? std::string("ok") : std::string(bad);
  };
  HandConfig<T> c;
  c.finger.theta1_min = T(3);
  EXPECT_EQ(bad_field(c), "finger.theta1_max");
  c = HandConfig<T>{};
  c.finger.theta2_max = T(-2);
  EXPECT_EQ(bad_field(c), "finger.theta2_max");
  c = HandConfig<T>{};
  c.motor.max_temperature = T(20);
  EXPECT_EQ(bad_field(c), "motor.max_temperature");
  // Stiction holds at least what slipping drags (breakaway >= kinetic), or nothing sticks.
  c = HandConfig<T>{};
  c.motor.static_friction = c.motor.coulomb_friction * T(0.5);
  EXPECT_EQ(bad_field(c), "motor.static_friction");
  c = HandConfig<T>{};
  c.contact.static_friction = c.contact.friction * T(0.5);
  EXPECT_EQ(bad_field(c), "contact.static_friction");
  c = HandConfig<T>{};
  c.contact.tangential_stiffness = T(0);
  EXPECT_EQ(bad_field(c), "contact.tangential_stiffness");
  c = HandConfig<T>{};
  c.motor.static_friction = c.motor.coulomb_friction;  // equal: allowed (no breakaway peak)
  EXPECT_EQ(validate(c, static_cast<const char**>(nullptr)), Status::kOk);
  c = HandConfig<T>{};
  c.control.foc_ratio = T(25);  // 1 kHz x 25 = 25 kHz > 20 kHz PWM
  EXPECT_EQ(bad_field(c), "control.impedance_rate");
  c = HandConfig<T>{};
  c.encoder.counts_per_rev = T(2);
  EXPECT_EQ(bad_field(c), "encoder.counts_per_rev");
  c = HandConfig<T>{};
  c.motor.pole_pairs = T(100);
  EXPECT_EQ(bad_field(c), "motor.pole_pairs");
  const char* unused = nullptr;
  EXPECT_EQ(validate(HandConfig<T>{}, &unused), Status::kOk);
  EXPECT_EQ(validate(c, nullptr), Status::kOutOfRange);  // bad_field is optional
}

// Breaks relation r in c through its blamed field; where that field's own bound forbids the
// breaking value, the field sits at that bound's edge and the relation's factor breaks it.
template <class T>
void break_relation(const ConfigRelation<T>& r, HandConfig<T>* c) {
  T& x = find_config_field<T>(r.field)->ref(*c);
  T* factor = r.times ? &find_config_field<T>(r.times)->ref(*c) : nullptr;
  const T right = r.than ? find_config_field<T>(r.than)->ref(*c) : r.bound;
  T want = right / (factor ? *factor : T(1));  // equal: breaks "greater than"
  if (r.op == RelationOp::kAtLeast) want = right > T(0) ? want / T(2) : want - T(1);
  if (r.op == RelationOp::kAtMost) want = right > T(0) ? want * T(2) : want + T(1);
  const FieldBound<T>* b = find_config_bound<T>(r.field);
  if (b == nullptr || (want >= b->lo && want <= b->hi) || factor == nullptr) {
    x = want;
    return;
  }
  x = want < b->lo ? b->lo : b->hi;
  *factor = r.op == RelationOp::kAtMost ? right / x * T(2) : right / x / T(2);
}

// Every relation row blames a field of the field table and names only fields it has; the
// defaults keep it, and breaking it makes validate() name that row and its blamed field.
TYPED_TEST(HandConfigTest, EveryRelationRowIsCheckedAndNamed) {
  using T = TypeParam;
  std::size_t n = 0;
  const ConfigRelation<T>* rows = config_relations<T>(&n);
  ASSERT_GE(n, 11u);
  for (std::size_t i = 0; i < n; ++i) {
    const ConfigRelation<T>& r = rows[i];
    ASSERT_NE(find_config_field<T>(r.field), nullptr) << r.field;
    ASSERT_TRUE(r.times == nullptr || find_config_field<T>(r.times) != nullptr) << r.times;
    ASSERT_TRUE(r.than == nullptr || find_config_field<T>(r.than) != nullptr) << r.than;
    EXPECT_GT(std::strlen(config_relation_text(i)), 10u) << r.field;
    HandConfig<T> c;
    EXPECT_TRUE(relation_holds(r, c)) << r.field << ": the defaults keep it";
    break_relation(r, &c);
    EXPECT_FALSE(relation_holds(r, c)) << r.field << " " << config_relation_text(i);
    const char* bad = nullptr;
    const ConfigRelation<T>* broken = nullptr;
    EXPECT_EQ(validate(c, &bad, &broken), Status::kOutOfRange) << r.field;
    EXPECT_EQ(broken, &r) << "row " << i << " (" << r.field << "): "
                          << (broken ? broken->field : "no relation") << " named instead";
    EXPECT_STREQ(bad, r.field);
  }
  EXPECT_STREQ(config_relation_text(n), "");
  // A field's own rule or bound names no relation.
  HandConfig<T> c;
  c.motor.kv = T(1);
  const ConfigRelation<T>* broken = &rows[0];
  EXPECT_EQ(validate(c, nullptr, &broken), Status::kOutOfRange);
  EXPECT_EQ(broken, nullptr);
}

// Every bound row names a field of the field table, holds its default and has its reason.
TYPED_TEST(HandConfigTest, EveryBoundRowIsAFieldWithItsReason) {
  using T = TypeParam;
  std::size_t n = 0;
  const FieldBound<T>* rows = config_bounds<T>(&n);
  HandConfig<T> c;
  for (std::size_t i = 0; i < n; ++i) {
    const ConfigField<T>* f = find_config_field<T>(rows[i].name);
    ASSERT_NE(f, nullptr) << rows[i].name;
    EXPECT_LT(rows[i].lo, rows[i].hi) << rows[i].name;
    EXPECT_TRUE(f->ref(c) >= rows[i].lo && f->ref(c) <= rows[i].hi) << rows[i].name;
    EXPECT_EQ(find_config_bound<T>(rows[i].name), &rows[i]) << "one bound per field";
    EXPECT_GT(std::strlen(config_bound_text(i)), 5u) << rows[i].name;
  }
  EXPECT_STREQ(config_bound_text(n), "");
}

TEST(HandConfigConvert, DoubleToFloatAndBack) {
  HandConfig<double> d;
  d.motor.kv = 420.5;
  d.finger.l1 = 0.061;
  const HandConfig<float> f = convert_config<float>(d);
  EXPECT_EQ(f.motor.kv, 420.5f);
  EXPECT_EQ(f.finger.l1, 0.061f);
  const HandConfig<double> back = convert_config<double>(f);
  std::size_t n = 0;
  const ConfigField<double>* fields = config_fields<double>(&n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = fields[i].ref(d), b = fields[i].ref(const_cast<HandConfig<double>&>(back));
    EXPECT_NEAR(a, b, 1e-7 * std::abs(a)) << fields[i].name;  // float keeps 7 digits
  }
}

}  // namespace
}  // namespace qdd
