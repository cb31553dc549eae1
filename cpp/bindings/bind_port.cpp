// _core.FingerPort: one finger's command API, bound once for every backend (the internal
// plant's and the MuJoCo world's FingerApp in process, the serial link's FingerLink). The
// methods only map Python arguments to commands and outcomes to exceptions: the reasons come
// from the status table (refusal_message), the bounds from the app's rules. A refusal raises
// CommandRefusedError (over serial its DeviceRefusedError, naming the finger); a link failure
// the serial link's LinkError subtype.
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "common.hpp"
#include "port/finger_port.hpp"

namespace qdd::py_bind {

namespace {

using port::Failure;
using port::FingerPort;
using port::Outcome;

std::string register_label(int reg) {
  std::size_t count = 0;
  const ConfigField<float>* fields = config_fields<float>(&count);
  if (reg >= 0 && static_cast<std::size_t>(reg) < count) return fields[reg].name;
  return "register " + std::to_string(reg);
}

// A register by dotted name or id (index into HandConfig.field_names()).
std::uint16_t register_from(const py::object& name) {
  if (py::isinstance<py::int_>(name) && !py::isinstance<py::bool_>(name))
    return register_id(name.cast<int>());
  if (!py::isinstance<py::str>(name))
    throw py::type_error("name: expected a dotted parameter name or a register id");
  const std::string n = name.cast<std::string>();
  std::size_t count = 0;
  const ConfigField<float>* fields = config_fields<float>(&count);
  for (std::size_t i = 0; i < count; ++i)
    if (n == fields[i].name) return static_cast<std::uint16_t>(i);
  throw py::value_error("name: unknown parameter '" + n + "'; see HandConfig.field_names()");
}

[[noreturn]] void raise_outcome(const FingerPort& p, const std::string& command,
                                const Outcome& o) {
  if (o.failure == Failure::kRefused) {
    std::string msg = refusal_message(command, o.status, p.faults());
    if (p.remote()) msg += " [" + p.who() + "]";
    PyErr_SetString(p.remote() ? device_refused_error() : command_refused_error(), msg.c_str());
    throw py::error_already_set();
  }
  const std::string msg = p.who() + ": " + command + ": " + o.error;
  PyErr_SetString(link_error_type(static_cast<int>(o.failure)), msg.c_str());
  throw py::error_already_set();
}

// Runs one command (the GIL released over a link, where it waits for the answer).
template <class F>
void run(FingerPort& p, const char* command, F&& f) {
  Outcome o;
  if (p.remote()) {
    py::gil_scoped_release release;
    o = f();
  } else {
    o = f();
  }
  if (!o.ok()) raise_outcome(p, command, o);
}

}  // namespace

void bind_port(py::module_& m) {
  py::class_<FingerPort>(m, "FingerPort",
      "One finger's command port, the same on every backend (HandSim.finger_port(side), "
      "FingerDrive.finger_port, SerialFinger.finger_port): each command goes to the finger firmware "
      "application (in process, or over the serial link) and raises CommandRefusedError when "
      "it refuses (over serial DeviceRefusedError naming the finger, and the LinkError "
      "subtypes when the link fails). SI units.")
      .def("set_idle", [](FingerPort& p) { run(p, "set_idle", [&] { return p.set_idle(); }); },
           "Zero current (also ends the safe state).")
      .def("set_joint_impedance", [](FingerPort& p, const py::handle& theta_d,
                                     const py::handle& k, const py::handle& b) {
             const JointImpedanceCommand<float> c = joint_command_f(theta_d, k, b);
             run(p, "joint_impedance", [&] { return p.set_joint_impedance(c); });
           }, py::arg("theta_d"), py::arg("stiffness"), py::arg("damping"),
           "Joint impedance: theta_d (rad), stiffness (N m/rad), damping (N m s/rad).")
      .def("set_cartesian_impedance", [](FingerPort& p, const py::handle& x_d,
                                         const py::handle& k, const py::handle& b,
                                         const py::handle& fl) {
             const CartesianImpedanceCommand<float> c = cartesian_command_f(x_d, k, b, fl);
             run(p, "cartesian_impedance", [&] { return p.set_cartesian_impedance(c); });
           }, py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
           py::arg("force_limit") = py::none(),
           "Cartesian impedance: x_d (m, finger frame), stiffness (N/m), damping (N s/m), "
           "force_limit (N, None or inf for none).")
      .def("set_motor_currents", [](FingerPort& p, const py::handle& iq) {
             const Vec2<float> v = vec2f(iq, "i_q");
             run(p, "motor_currents", [&] { return p.set_motor_currents(v); });
           }, py::arg("i_q"),
           "Motor current mode: i_q references (A) of both motors, each within motor.max_current.")
      .def("arm_trigger", [](FingerPort& p, double displacement, const py::handle& x_d,
                             const py::handle& k, const py::handle& b, const py::handle& fl) {
             StiffnessTrigger<float> t;
             t.displacement = to_float32(displacement, "displacement");
             t.then = cartesian_command_f(x_d, k, b, fl);
             run(p, "arm_trigger", [&] { return p.arm_trigger(t); });
           }, py::arg("displacement"), py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
           py::arg("force_limit") = py::none(),
           "Smack-and-snatch: once the tip moved more than displacement (m), switch to this "
           "Cartesian command.")
      .def("disarm_trigger", [](FingerPort& p) {
             run(p, "disarm_trigger", [&] { return p.disarm_trigger(); }); },
           "Disarms a waiting trigger.")
      .def("clear_faults", [](FingerPort& p) {
             run(p, "clear_faults", [&] { return p.clear_faults(); }); },
           "Clears latched controller and firmware faults (mode stays).")
      .def("follow", [](FingerPort& p, const py::object& path, const py::handle& k,
                        const py::handle& b, const py::handle& fl, bool loop) {
             const std::vector<TrajectorySegment<float>> seg = path_segments(path);
             const firmware::TrajectoryGains g = trajectory_gains_f(k, b, fl);
             Outcome o;
             if (p.remote()) {
               py::gil_scoped_release release;
               o = p.follow(seg.data(), seg.size(), g, loop);
             } else {
               o = p.follow(seg.data(), seg.size(), g, loop);
             }
             if (o.ok()) return;
             std::string what = "follow";
             if (o.segment >= 0) what += " (segment " + std::to_string(o.segment) + ")";
             if (o.failure == Failure::kRefused && o.status == Status::kBufferTooSmall && loop &&
                 !o.error.empty())
               what += ": " + o.error;
             raise_outcome(p, what, o);
           }, py::arg("path"), py::arg("stiffness"), py::arg("damping"),
           py::arg("force_limit") = py::none(), py::arg("loop") = false,
           "Plays an (N, 7) path (qddhand.paths) on the app's ring from the fingertip, the host "
           "topping the ring up as it plays; a looping path must fit the ring.")
      .def("stop_trajectory", [](FingerPort& p) {
             run(p, "stop_trajectory", [&] { return p.stop_trajectory(); }); },
           "Stops and empties the ring (the finger holds its last target).")
      .def("get_param", [](FingerPort& p, const py::object& name) {
             const std::uint16_t reg = register_from(name);
             float v = 0.0f;
             const std::string what = p.remote() ? "get_param " + register_label(reg) : "get_param";
             run(p, what.c_str(), [&] { return p.get_param(reg, &v); });
             return static_cast<double>(v);
           }, py::arg("name"),
           "Reads a register by dotted name or id (index into HandConfig.field_names()).")
      .def("set_param", [](FingerPort& p, const py::object& name, double value) {
             const std::uint16_t reg = register_from(name);
             float v = to_float32(value, "value");
             const std::string what = p.remote() ? "set_param " + register_label(reg) : "set_param";
             run(p, what.c_str(), [&] { return p.set_param(reg, &v); });
             return static_cast<double>(v);
           }, py::arg("name"), py::arg("value"),
           "Writes a register (idle only); returns the value the finger holds.")
      .def("start_calibration", [](FingerPort& p, int steps) {
             const firmware::CalibrationSettings s = calibration_settings(steps);
             run(p, "calibrate", [&] { return p.start_calibration(s); });
           }, py::arg("steps") = 15, "Starts a calibration run (bits of STEPS; docs/calibration.md).")
      .def_property_readonly("faults", [](const FingerPort& p) { return static_cast<int>(p.faults()); },
                             "Latched fault bits as last known (FaultBits | FirmwareFaultBits).")
      .def_property_readonly("remote", &FingerPort::remote, "True over a serial link.")
      .def_property_readonly("who", &FingerPort::who,
                             "'left finger (port)' over a link; '' in process.");
}

}  // namespace qdd::py_bind
