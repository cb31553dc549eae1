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
