// FingerController: the per-finger control stack the firmware runs, for tests and notebooks.
#include <pybind11/stl.h>

#include "common.hpp"

namespace qdd::py_bind {

namespace {

using Controller = FingerController<double>;

}  // namespace

py::dict controller_state_dict(const FingerControlState<double>& s) {
  py::dict d;
  d["q"] = from_vec2(s.q);
  d["q_dot"] = from_vec2(s.q_dot);
  d["theta"] = from_vec2(s.theta);
  d["theta_dot"] = from_vec2(s.theta_dot);
  d["x"] = from_vec2(s.x);
  d["x_dot"] = from_vec2(s.x_dot);
  d["force"] = from_vec2(s.force);
  d["force_command"] = from_vec2(s.force_command);
  d["tau_joint_desired"] = from_vec2(s.tau_joint_desired);
  d["tau_joint"] = from_vec2(s.tau_joint);
  d["tau_motor"] = from_vec2(s.tau_motor);
  d["iq_ref"] = from_vec2(s.iq_ref);
  d["i_q"] = from_vec2(s.i_q);
  d["i_d"] = from_vec2(s.i_d);
  d["u_q"] = from_vec2(s.u_q);
  d["u_d"] = from_vec2(s.u_d);
  d["temperature"] = from_vec2(s.temperature);
  d["faults"] = s.faults;
  d["ticks"] = s.ticks;
  d["mode"] = static_cast<int>(s.mode);
  d["special_case_active"] = s.special_case_active;
  d["force_limited"] = s.force_limited;
  d["current_limited"] = s.current_limited;
  d["trigger_armed"] = s.trigger_armed;
  d["trigger_fired"] = s.trigger_fired;
  return d;
}

void bind_controller(py::module_& m) {
  py::enum_<ControlMode>(m, "ControlMode", "What the impedance loop does.")
      .value("IDLE", ControlMode::kIdle)
      .value("JOINT", ControlMode::kJoint)
      .value("CARTESIAN", ControlMode::kCartesian)
      .value("CURRENT", ControlMode::kCurrent);
  m.attr("FAULT_OVER_TEMPERATURE") = static_cast<std::uint32_t>(kFaultOverTemperature);
  m.attr("FAULT_SENSOR") = static_cast<std::uint32_t>(kFaultSensor);

  py::class_<Controller>(m, "FingerController",
      "The control stack of one finger as the firmware runs it: call tick() at the FOC rate "
      "with raw encoder counts and phase currents; apply the duties it returns.")
      .def(py::init([](const HandConfig<double>& cfg) {
             Controller c;
             const char* bad = nullptr;
             const Status s = c.configure(cfg, &bad);
             if (s != Status::kOk) throw_if_error(s, std::string("config.") + (bad ? bad : "?"));
             return c;
           }), py::arg("config"), "ValueError naming the offending config field.")
      .def("set_encoder_reference", [](Controller& c, std::array<std::uint32_t, 2> raw, const py::object& q) {
        c.set_encoder_reference(raw.data(), to_vec2(q, "q")); }, py::arg("raw"), py::arg("q"),
        "Declares that raw encoder counts (2,) correspond to motor angles q (rad).")
      .def("joint_impedance", [](Controller& c, const py::object& theta_d, const py::object& k, const py::object& b) {
        const JointImpedanceCommand<double> cmd = joint_command(theta_d, k, b);
        throw_if_error(c.set_joint_impedance(cmd), "joint impedance command"); },
        py::arg("theta_d"), py::arg("stiffness"), py::arg("damping"),
        "Joint impedance: theta_d (rad), stiffness (N m/rad), damping (N m s/rad).")
      .def("cartesian_impedance", [](Controller& c, const py::object& x_d, const py::object& k,
                                     const py::object& b, const py::object& force_limit) {
        const CartesianImpedanceCommand<double> cmd = cartesian_command(x_d, k, b, force_limit);
        throw_if_error(c.set_cartesian_impedance(cmd), "cartesian impedance command"); },
        py::arg("x_d"), py::arg("stiffness"), py::arg("damping"), py::arg("force_limit") = py::none(),
        "Cartesian impedance: x_d (m, finger frame), stiffness (N/m), damping (N s/m), "
        "force_limit (N per axis, None for none).")
      .def("idle", &Controller::set_idle, "Zero current references (limp).")
      .def("clear_faults", &Controller::clear_faults,
           "Clears latched faults (a persisting cause latches them again).")
      .def("tick", [](Controller& c, std::array<std::uint32_t, 2> raw, const py::object& currents) {
        Array a = Array::ensure(currents);
        if (!a || a.size() != 6) throw py::value_error("currents: expected shape (2, 3) (A)");
        FingerSensors<double> s;
        for (int k = 0; k < 2; ++k) {
          s.encoder_raw[k] = raw[k];
          s.currents[k] = {a.data()[3 * k], a.data()[3 * k + 1], a.data()[3 * k + 2]};
        }
        FingerDuties<double> d;
        c.tick(s, &d);
        Array out({2, 3});
        for (int k = 0; k < 2; ++k) {
          out.mutable_data()[3 * k] = d.motor[k].a;
          out.mutable_data()[3 * k + 1] = d.motor[k].b;
          out.mutable_data()[3 * k + 2] = d.motor[k].c;
        }
        return out; }, py::arg("encoder_raw"), py::arg("currents"),
        "One FOC tick; returns duties (2, 3) in [0, 1].")
      .def_property_readonly("state", [](const Controller& c) { return controller_state_dict(c.state()); },
          "Latest state (SI units): q, q_dot, theta, theta_dot, x, x_dot, force, "
          "tau_joint_desired, tau_joint, tau_motor, iq_ref, i_q, i_d, u_q, u_d, temperature "
          "(degC), faults, ticks, mode, special_case_active, force_limited, current_limited, "
          "trigger_armed, trigger_fired.")
      .def_property_readonly("torque_constant", &Controller::torque_constant, "kt (N m/A).")
      .def_property_readonly("foc_period", &Controller::foc_period, "FOC tick (s).")
      .def_property_readonly("impedance_period", &Controller::impedance_period,
                             "Impedance tick (s).");
}

}  // namespace qdd::py_bind
