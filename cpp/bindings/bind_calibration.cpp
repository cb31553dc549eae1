// The hidden truth of a simulated hand (HandTruth) and calibration results as dicts
// (docs/calibration.md): shared by the simulated hand, the virtual hand and the serial client.
#include <pybind11/stl.h>

#include <string>

#include "calibration_text.hpp"
#include "common.hpp"
#include "plant/hand_truth.hpp"

namespace qdd::py_bind {

namespace {

using sim::HandTruth;
using sim::MotorTruth;

sim::MotorTruth& motor_of(HandTruth& t, int side, int motor) {
  if (side != 0 && side != 1) throw py::value_error("side: expected 0 (left) or 1 (right)");
  if (motor != 0 && motor != 1) throw py::value_error("motor: expected 0 or 1");
  return t.motor[side][motor];
}

const sim::TruthField& field_of(const std::string& name) {
  const sim::TruthField* f = sim::find_truth_field(name.c_str());
  if (f == nullptr) {
    std::string known;
    std::size_t n = 0;
    const sim::TruthField* all = sim::truth_fields(&n);
    for (std::size_t i = 0; i < n; ++i) known += (i ? ", " : "") + std::string(all[i].name);
    throw py::key_error("unknown motor truth field '" + name + "' (known: " + known + ")");
  }
  return *f;
}

}  // namespace

py::dict calibration_dict(const firmware::CalibrationReport& r) {
  static const char* kStates[] = {"none", "running", "done", "failed", "loaded"};
  static const char* kPhases[] = {"idle", "sense_offset", "align_motor0", "align_motor1",
                                  "homing", "cogging_motor0", "cogging_motor1"};
  py::dict d;
  const auto state = static_cast<unsigned>(r.state), phase = static_cast<unsigned>(r.phase);
  d["state"] = state < 5 ? kStates[state] : "unknown";
  d["phase"] = phase < 7 ? kPhases[phase] : "unknown";
  d["error"] = static_cast<int>(r.error);
  d["motor"] = static_cast<int>(r.motor);
  d["value"] = static_cast<double>(r.value);
  d["reference"] = static_cast<double>(r.reference);
  char text[240];
  d["message"] = r.state == firmware::CalibrationState::kFailed
                     ? std::string(firmware::calibration_text(r.error, r.motor, r.value,
                                                              r.reference, text, sizeof(text)))
                     : std::string();
  d["stored"] = r.stored;
  d["steps"] = static_cast<int>(r.record.steps);
  py::list motors;
  for (const firmware::MotorCalibration& m : r.record.motor) {
    py::dict md;
    md["direction"] = static_cast<int>(m.direction);
    md["electrical_offset"] = static_cast<double>(m.electrical_offset);
    md["pole_pairs"] = static_cast<double>(m.pole_pairs);
    md["spread"] = static_cast<double>(m.spread);
    md["current_offset"] = py::make_tuple(static_cast<double>(m.current_offset_a),
                                          static_cast<double>(m.current_offset_b));
    md["current"] = static_cast<double>(m.current);
    md["zero_count"] = m.zero_count;
    md["cogging"] = py::make_tuple(static_cast<double>(m.cog_sin), static_cast<double>(m.cog_cos));
    motors.append(md);
  }
  d["motors"] = motors;
  return d;
}

firmware::CalibrationSettings calibration_settings(int steps) {
  if (steps < 1 || steps > 15)
    throw py::value_error("steps: expected 1..15 (1 sense offsets, 2 alignment, 4 homing, 8 cogging), got " +
                          std::to_string(steps));
  firmware::CalibrationSettings st;
  st.steps = static_cast<std::uint8_t>(steps);
  return st;
}

py::dict app_calibration_dict(const firmware::FingerApp& app) {
  py::dict d = calibration_dict(app.calibration());
  d["applied_steps"] = static_cast<int>(app.calibration_record().steps);
  return d;
}

void bind_calibration(py::module_& m) {
  py::class_<HandTruth>(m, "HandTruth",
      "The hidden truth of a simulated hand: the plant's own hand description and, per motor, "
      "how it deviates (electrical offset, encoder direction, kt, R, L, friction, cogging, "
      "inertia, current sensing, faults). The default is the plant the description describes "
      "(docs/calibration.md).")
      .def(py::init([](const HandConfig<double>& plant) { return HandTruth::nominal(plant); }),
           py::arg("plant"))
      .def_static("fields", [] {
             std::size_t n = 0;
             const sim::TruthField* f = sim::truth_fields(&n);
             py::list out;
             for (std::size_t i = 0; i < n; ++i)
               out.append(py::make_tuple(f[i].name, f[i].unit, f[i].rule));
             return out;
           }, "[(name, unit, rule)] of every per-motor field.")
      .def_property("plant", [](const HandTruth& t) { return t.plant; },
                    [](HandTruth& t, const HandConfig<double>& c) { check_config(c); t.plant = c; },
                    "The plant's hand description (a copy).")
      .def("get", [](HandTruth& t, int side, int motor, const std::string& name) {
             return motor_of(t, side, motor).*(field_of(name).member);
           }, py::arg("side"), py::arg("motor"), py::arg("name"),
           "One motor's field (its unit: fields()).")
      .def("set", [](HandTruth& t, int side, int motor, const std::string& name, double v) {
             const sim::TruthField& f = field_of(name);
             if (!sim::truth_value_ok(f, v))
               throw py::value_error(name + ": expected a " + f.rule + " value, got " +
                                     std::to_string(v));
             motor_of(t, side, motor).*(f.member) = v;
           }, py::arg("side"), py::arg("motor"), py::arg("name"), py::arg("value"),
           "Sets one motor's field; ValueError when its rule is broken.")
      .def("nominal", [](const HandTruth& t, int side, int motor) {
             return const_cast<HandTruth&>(t).motor[side & 1][motor & 1].nominal();
           }, py::arg("side"), py::arg("motor"), "True when that motor is as described.");
  m.def("calibration_text", [](int error, int motor, double value, double reference) {
          char text[240];
          return std::string(firmware::calibration_text(
              static_cast<firmware::CalibrationError>(error), motor, static_cast<float>(value),
              static_cast<float>(reference), text, sizeof(text)));
        }, py::arg("error"), py::arg("motor"), py::arg("value"), py::arg("reference"),
        "The sentence for a calibration error code (docs/calibration.md).");
}

}  // namespace qdd::py_bind
