// HandConfig: the hand description. Fields are reached through the core's field table, so the
// Python names, units and rules are the C++ ones (cfg.motor.kv, cfg.get("motor.kv")).
#include <pybind11/stl.h>

#include <algorithm>
#include <vector>

#include "common.hpp"

namespace qdd::py_bind {

namespace {

using Config = HandConfig<double>;

const char* rule_name(FieldRule r) {
  switch (r) {
    case FieldRule::kFinite: return "finite";
    case FieldRule::kNonNegative: return "non_negative";
    case FieldRule::kPositive: return "positive";
    case FieldRule::kCount: return "count";
    case FieldRule::kSwitch: return "switch";
  }
  return "?";
}

std::string rule_text(FieldRule r) {
  switch (r) {
    case FieldRule::kFinite: return "must be finite";
    case FieldRule::kNonNegative: return "must be finite and >= 0";
    case FieldRule::kPositive: return "must be finite and > 0";
    case FieldRule::kCount: return "must be a whole number >= 1";
    case FieldRule::kSwitch: return "must be 0 or 1";
  }
  return "?";
}

// A value as Python prints it (1e-09, nan, 0.055), not std::to_string's fixed six decimals.

const ConfigField<double>& field_or_throw(const std::string& name) {
  const ConfigField<double>* f = find_config_field<double>(name.c_str());
  if (!f) throw py::key_error("unknown hand-config field '" + name + "' (see HandConfig.fields())");
  return *f;
}

// "must be within [lo, hi] unit (reason)" when v breaks the field's plausibility bound, else "".
std::string bound_violation(const ConfigField<double>& f, double v) {
  const FieldBound<double>* b = find_config_bound<double>(f.name);
  if (b == nullptr || (v >= b->lo && v <= b->hi)) return std::string();
  std::size_t n = 0;
  const char* why = config_bound_text(static_cast<std::size_t>(b - config_bounds<double>(&n)));
  const std::string unit = f.unit[0] ? std::string(" ") + f.unit : std::string();
  return "must be within [" + number_text(b->lo) + ", " + number_text(b->hi) + "]" + unit +
         " (" + why + ")";
}

void set_field(Config& c, const std::string& name, const py::object& value) {
  const ConfigField<double>& f = field_or_throw(name);
  double v = 0;
  if (py::isinstance<py::bool_>(value)) {
    // true/false only mean 1/0 for switches; a bool for a physical value is a typo.
    if (f.rule != FieldRule::kSwitch)
      throw py::type_error(name + ": expected a number, got bool");
    v = value.cast<bool>() ? 1.0 : 0.0;
  } else {
    try {
      v = value.cast<double>();
    } catch (const py::cast_error&) {
      throw py::type_error(name + ": expected a number, got " +
                           std::string(py::str(py::type::of(value).attr("__name__"))));
    }
  }
  if (check_field_value(f.rule, v) != Status::kOk)
    throw py::value_error(name + " " + rule_text(f.rule) + " (got " + number_text(v) + ")");
  if (const std::string why = bound_violation(f, v); !why.empty())
    throw py::value_error(name + " " + why + " (got " + number_text(v) + ")");
  f.ref(c) = v;
}

// " (finger.theta1_min = 3)": the values of the other fields a relation names.
std::string relation_values(const ConfigRelation<double>& r, const Config& c) {
  std::string out;
  for (const char* name : {r.times, r.than}) {
    if (name == nullptr) continue;
    out += std::string(out.empty() ? "" : ", ") + name + " = " +
           number_text(field_or_throw(name).ref(const_cast<Config&>(c)));
  }
  return out.empty() ? out : "; " + out;
}

}  // namespace

// The core's validate, its failure mapped to a ValueError: the field, what it broke (its rule,
// its bound or the relation's row), the value, and a relation's other fields.
void check_config(const Config& c, const std::string& prefix) {
  const char* bad = nullptr;
  const ConfigRelation<double>* rel = nullptr;
  const Status s = validate(c, &bad, &rel);
  if (s == Status::kOk) return;
  const ConfigField<double>& f = field_or_throw(bad);
  const double v = f.ref(const_cast<Config&>(c));
  std::string why = rule_text(f.rule), tail;
  if (rel != nullptr) {
    std::size_t n = 0;
    why = config_relation_text(static_cast<std::size_t>(rel - config_relations<double>(&n)));
    tail = relation_values(*rel, c);
  } else if (check_field_value(f.rule, v) == Status::kOk) {
    why = bound_violation(f, v);  // the rule holds: the bound broke
  }
  throw py::value_error(prefix + bad + " " + why + " (got " + number_text(v) + tail + ")");
}

namespace {

std::vector<std::string> section_fields(const std::string& section) {
  std::size_t n = 0;
  const ConfigField<double>* fields = config_fields<double>(&n);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string full = fields[i].name;
    if (full.compare(0, section.size() + 1, section + ".") == 0)
      out.push_back(full.substr(section.size() + 1));
  }
  return out;
}

std::vector<std::string> sections() {
  std::size_t n = 0;
  const ConfigField<double>* fields = config_fields<double>(&n);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string full = fields[i].name;
    const std::string sec = full.substr(0, full.find('.'));
    // The table is not grouped by section (rows added later sit at its end): each once.
    if (std::find(out.begin(), out.end(), sec) == out.end()) out.push_back(sec);
  }
  return out;
}

// A view of one section of a config, e.g. cfg.motor; reads and writes go to the config.
struct SectionView {
  py::object owner;  // keeps the HandConfig alive
  Config* config;
  std::string section;
};

}  // namespace

// long: one pybind11 registration, a .def (with its docstring) per bound function or class
void bind_config(py::module_& m) {
  py::class_<SectionView>(m, "HandConfigSection", "One section of a HandConfig (e.g. cfg.motor).")
      .def("__getattr__", [](const SectionView& s, const std::string& name) {
        const std::string full = s.section + "." + name;
        const ConfigField<double>* f = find_config_field<double>(full.c_str());
        if (!f) throw py::attribute_error("HandConfig has no field '" + full + "'");
        return f->ref(*s.config); })
      .def("__setattr__", [](SectionView& s, const std::string& name, const py::object& v) {
        set_field(*s.config, s.section + "." + name, v); })
      .def("__dir__", [](const SectionView& s) { return section_fields(s.section); })
      .def("__repr__", [](const SectionView& s) {
        std::string r = s.section + "(";
        bool first = true;
        for (const auto& f : section_fields(s.section)) {
          r += (first ? "" : ", ") + f + "=" +
               std::string(py::repr(py::float_(field_or_throw(s.section + "." + f).ref(*s.config))));
          first = false;
        }
        return r + ")"; });

  auto cls = py::class_<Config>(m, "HandConfigBase",
      "The hand description (SI units). Sections: finger, hand, transmission, motor, driver, "
      "encoder, control, contact; e.g. cfg.motor.kv. Defaults are the thesis values and the "
      "documented assumptions of docs/hand.md section 5.");
  cls.def(py::init<>())
      .def("get", [](Config& c, const std::string& name) { return field_or_throw(name).ref(c); },
           py::arg("name"), "Value of a dotted field, e.g. get('motor.kv').")
      .def("set", &set_field, py::arg("name"), py::arg("value"),
           "Sets a dotted field after checking its rule; ValueError naming the field otherwise.")
      .def("validate", [](const Config& c) { check_config(c, "HandConfig."); },
           "Checks every field and the relations between them; ValueError naming the field.")
      .def("copy", [](const Config& c) { return Config(c); })
      .def_property_readonly("torque_constant", [](const Config& c) { return torque_constant(c); },
                             "kt = 60 / (2 pi KV) (N m/A).")
      .def_static("fields", []() {
        std::size_t n = 0;
        const ConfigField<double>* fields = config_fields<double>(&n);
        py::list out;
        for (std::size_t i = 0; i < n; ++i)
          out.append(py::make_tuple(fields[i].name, fields[i].unit, rule_name(fields[i].rule)));
        return out; }, "List of (dotted name, unit, rule) for every field, in register order.")
      .def_static("sections", &sections, "Section names in order.")
      .def("__eq__", [](Config& a, Config& b) {
        std::size_t n = 0;
        const ConfigField<double>* fields = config_fields<double>(&n);
        for (std::size_t i = 0; i < n; ++i)
          if (fields[i].ref(a) != fields[i].ref(b)) return false;
        return true; })
      .def(py::pickle(
          [](Config& c) {
            std::size_t n = 0;
            const ConfigField<double>* fields = config_fields<double>(&n);
            py::dict d;
            for (std::size_t i = 0; i < n; ++i) d[fields[i].name] = fields[i].ref(c);
            return d; },
          [](const py::dict& d) {
            Config c;
            for (auto item : d) set_field(c, item.first.cast<std::string>(), py::reinterpret_borrow<py::object>(item.second));
            return c; }));
  for (const std::string& sec : sections()) {
    cls.def_property_readonly(sec.c_str(), [sec](py::object self) {
      return SectionView{self, self.cast<Config*>(), sec}; });
  }
}

}  // namespace qdd::py_bind
