// The simulated plant: FingerDrive (motors + sensors + controller for a world simulator),
// FingerPlant (the whole simulated finger) and HandSim (two fingers under their controllers).
#include <pybind11/stl.h>

#include <string>

#include "common.hpp"
#include "plant/finger_plant.hpp"

namespace qdd::py_bind {

namespace {

using sim::FingerDrive;
using sim::FingerPlant;

Vec2d pair_from(const py::object& obj, const char* name) {
  if (py::isinstance<py::float_>(obj) || py::isinstance<py::int_>(obj)) {
    const double v = obj.cast<double>();
    return Vec2d(v, v);
  }
  return to_vec2(obj, name);
}

Side side_from(const std::string& side) {
  if (side == "left") return Side::kLeft;
  if (side == "right") return Side::kRight;
  throw py::value_error("side: expected 'left' or 'right', got '" + side + "'");
}

void check_config(const HandConfig<double>& cfg) {
  const char* bad = nullptr;
  const Status s = validate(cfg, &bad);
  if (s != Status::kOk) throw_if_error(s, std::string("config.") + (bad ? bad : "?"));
}

JointImpedanceCommand<double> joint_command(const py::object& theta_d, const py::object& k,
                                            const py::object& b) {
  JointImpedanceCommand<double> cmd{to_vec2(theta_d, "theta_d"), pair_from(k, "stiffness"),
                                    pair_from(b, "damping")};
  if (!is_finite(cmd.theta_d)) throw_if_error(Status::kNotFinite, "theta_d");
  throw_if_error(check_non_negative(cmd.stiffness), "stiffness");
  throw_if_error(check_non_negative(cmd.damping), "damping");
  return cmd;
}

CartesianImpedanceCommand<double> cartesian_command(const py::object& x_d, const py::object& k,
                                                    const py::object& b,
                                                    const py::object& force_limit) {
  CartesianImpedanceCommand<double> cmd;
  cmd.x_d = to_vec2(x_d, "x_d");
  cmd.stiffness = pair_from(k, "stiffness");
  cmd.damping = pair_from(b, "damping");
  if (!force_limit.is_none()) cmd.force_limit = pair_from(force_limit, "force_limit");
  if (!is_finite(cmd.x_d)) throw_if_error(Status::kNotFinite, "x_d");
  throw_if_error(check_non_negative(cmd.stiffness), "stiffness");
  throw_if_error(check_non_negative(cmd.damping), "damping");
  throw_if_error(cmd.check(), "force_limit");
  return cmd;
}

}  // namespace

void bind_plant(py::module_& m) {
  py::class_<FingerDrive>(m, "FingerDrive",
      "Motors, drivers, sensors and the finger's controller (the firmware's FingerController) "
      "with the mechanism supplied from outside: advance(theta, theta_dot, dt) runs the FOC "
      "ticks covering dt and returns the mean joint torques (N m) the motors deliver. Rotor "
      "inertia is not included: add Transmission.reflected_inertia as joint armature.")
      .def(py::init([](const HandConfig<double>& cfg, const std::string& side, std::uint64_t seed) {
             check_config(cfg);
             return new FingerDrive(cfg, side_from(side), seed);
           }), py::arg("config"), py::arg("side") = "left", py::arg("seed") = 0)
      .def("joint_impedance", [](FingerDrive& d, const py::object& theta_d, const py::object& k,
                                 const py::object& b) {
             throw_if_error(d.controller().set_joint_impedance(joint_command(theta_d, k, b)),
                            "joint impedance command");
           }, py::arg("theta_d"), py::arg("stiffness"), py::arg("damping"),
           "Joint impedance: theta_d (rad), stiffness (N m/rad), damping (N m s/rad).")
      .def("cartesian_impedance", [](FingerDrive& d, const py::object& x_d, const py::object& k,
                                     const py::object& b, const py::object& fl) {
             throw_if_error(d.controller().set_cartesian_impedance(cartesian_command(x_d, k, b, fl)),
                            "cartesian impedance command");
           }, py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
           py::arg("force_limit") = py::none(),
           "Cartesian impedance in the finger frame: x_d (m), stiffness (N/m), damping (N s/m), "
           "force_limit (N, None for none).")
      .def("idle", [](FingerDrive& d) { d.controller().set_idle(); }, "Zero current (limp).")
      .def("arm_trigger", [](FingerDrive& d, double displacement, const py::object& x_d,
                             const py::object& k, const py::object& b, const py::object& fl) {
             StiffnessTrigger<double> trig;
             trig.displacement = displacement;
             throw_if_error(check_positive(displacement), "displacement");
             trig.then = cartesian_command(x_d, k, b, fl);
             throw_if_error(d.controller().arm_trigger(trig), "trigger");
           }, py::arg("displacement"), py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
           py::arg("force_limit") = py::none(),
           "Smack-and-snatch: once the tip moved more than displacement (m), switch to this "
           "Cartesian command.")
      .def("clear_faults", [](FingerDrive& d) { d.controller().clear_faults(); })
      .def("advance", [](FingerDrive& d, const py::object& theta, const py::object& theta_dot,
                         double dt) {
             const Vec2d th = to_vec2(theta, "theta"), thd = to_vec2(theta_dot, "theta_dot");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             if (!is_finite(thd)) throw_if_error(Status::kNotFinite, "theta_dot");
             if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt: must be finite and > 0 (s)");
             return from_vec2(d.advance(th, thd, dt));
           }, py::arg("theta"), py::arg("theta_dot"), py::arg("dt"),
           "Runs round(dt / foc_period) FOC ticks (at least one) at this joint state; returns "
           "the mean joint torques (2,) in N m.")
      .def_property_readonly("state", [](const FingerDrive& d) {
             py::dict s = controller_state_dict(d.controller().state());
             s["t"] = d.time();
             s["i_q_true"] = from_vec2(Vec2d(d.i_q(0), d.i_q(1)));
             s["i_d_true"] = from_vec2(Vec2d(d.i_d(0), d.i_d(1)));
             return s;
           }, "The controller's state (dict of numpy arrays, SI units) plus true currents.")
      .def_property_readonly("foc_period", &FingerDrive::foc_period, "FOC period (s).")
      .def_property_readonly("impedance_period", &FingerDrive::impedance_period,
                             "Impedance period (s).")
      .def_property_readonly("time", &FingerDrive::time, "Drive time (s).");
}

}  // namespace qdd::py_bind
