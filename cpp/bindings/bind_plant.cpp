// The simulated plant: FingerDrive (motors + sensors + controller for a world simulator),
// FingerPlant (the whole simulated finger) and HandSim (two fingers under their controllers).
#include <pybind11/stl.h>

#include <string>

#include "common.hpp"
#include "plant/finger_plant.hpp"
#include "plant/hand_sim.hpp"

namespace qdd::py_bind {

namespace {

using sim::FingerPlant;
using sim::HandSim;
using sim::PlantOptions;

PlantOptions plant_options(int substeps, bool finger_attached, bool gravity,
                           const py::object& gravity_vector, const std::string& hold,
                           bool sensor_noise, int mechanical_ratio) {
  PlantOptions o;
  if (substeps < 1 || substeps > 1000) throw py::value_error("substeps: expected 1..1000");
  if (mechanical_ratio < 1) throw py::value_error("mechanical_ratio: expected >= 1");
  if (mechanical_ratio > substeps) mechanical_ratio = substeps;  // at most once per FOC period
  o.substeps = substeps;
  o.mechanical_ratio = mechanical_ratio;
  o.finger_attached = finger_attached;
  o.gravity = gravity;
  o.gravity_vector = to_vec2(gravity_vector, "gravity_vector");
  if (!is_finite(o.gravity_vector)) throw_if_error(Status::kNotFinite, "gravity_vector");
  if (hold == "free") o.hold = sim::MotorHold::kFree;
  else if (hold == "locked") o.hold = sim::MotorHold::kLocked;
  else throw py::value_error("hold: expected 'free' or 'locked', got '" + hold + "'");
  o.sensor_noise = sensor_noise;
  return o;
}

sim::Surface surface_from(const py::object& point, const py::object& normal) {
  sim::Surface s;
  s.enabled = true;
  s.point = to_vec2(point, "point");
  s.normal = to_vec2(normal, "normal");
  if (!is_finite(s.point)) throw_if_error(Status::kNotFinite, "point");
  if (!is_finite(s.normal) || s.normal.norm() < 1e-9)
    throw py::value_error("normal: must be a finite non-zero (2,) vector");
  s.normal /= s.normal.norm();
  return s;
}

Array rows2(const double* data, std::size_t rows) {
  Array out({static_cast<py::ssize_t>(rows), py::ssize_t(2)});
  std::copy(data, data + 2 * rows, out.mutable_data());
  return out;
}
Array rows1(const double* data, std::size_t rows) {
  Array out(static_cast<py::ssize_t>(rows));
  std::copy(data, data + rows, out.mutable_data());
  return out;
}

void raise_fault(sim::PlantFault f, int side) {
  if (f == sim::PlantFault::kNone) return;
  throw std::runtime_error(std::string("simulation diverged (") + (side == 0 ? "left" : "right") +
                           " finger): " + sim::plant_fault_text(f));
}

int side_index(const py::object& side) {
  if (py::isinstance<py::str>(side)) return static_cast<int>(side_from(side.cast<std::string>()));
  if (py::isinstance<py::int_>(side)) {
    const int s = side.cast<int>();
    if (s == 0 || s == 1) return s;
  }
  throw py::value_error("side: expected 'left', 'right', 0 or 1");
}


}  // namespace

void bind_plant(py::module_& m) {
  bind_finger_drive(m);  // FingerDrive, the MuJoCo world's finger: bind_drive.cpp

  py::class_<FingerPlant>(m, "FingerPlant",
      "One simulated finger as hardware: sense() gives what the MCU reads (raw encoder counts, "
      "measured phase currents), apply() takes PWM duties, advance(dt) moves time on. Drive it "
      "with a FingerController tick by tick (HandSim does the same loop in C++).")
      .def(py::init([](const HandConfig<double>& cfg, const std::string& side, std::uint64_t seed,
                       int substeps, bool finger_attached, bool gravity,
                       const py::object& gravity_vector, const std::string& hold,
                       bool sensor_noise, int mechanical_ratio) {
             check_config(cfg);
             return new FingerPlant(cfg, side_from(side), seed,
                                    plant_options(substeps, finger_attached, gravity,
                                                  gravity_vector, hold, sensor_noise,
                                                  mechanical_ratio));
           }), py::arg("config"), py::arg("side") = "left", py::arg("seed") = 0,
           py::arg("substeps") = 2, py::arg("finger_attached") = true, py::arg("gravity") = true,
           py::arg("gravity_vector") = py::make_tuple(0.0, -9.81), py::arg("hold") = "free",
           py::arg("sensor_noise") = true, py::arg("mechanical_ratio") = 2)
      .def("set_joint_angles", [](FingerPlant& p, const py::object& theta) {
             const Vec2d th = to_vec2(theta, "theta");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             p.set_joint_angles(th);
           }, py::arg("theta"), "Puts the finger at rest at theta (rad).")
      .def("sense", [](FingerPlant& p) {
             const FingerSensors<double> s = p.sense();
             Array cur({2, 3});
             for (int k = 0; k < 2; ++k) {
               cur.mutable_data()[3 * k] = s.currents[k].a;
               cur.mutable_data()[3 * k + 1] = s.currents[k].b;
               cur.mutable_data()[3 * k + 2] = s.currents[k].c;
             }
             return py::make_tuple(std::array<std::uint32_t, 2>{s.encoder_raw[0], s.encoder_raw[1]}, cur);
           }, "(raw encoder counts (2,), measured phase currents (2, 3) in A).")
      .def_property_readonly("encoder_raw", [](const FingerPlant& p) {
             std::array<std::uint32_t, 2> raw{};
             p.encoder_raw(raw.data());
             return raw;
           }, "Raw encoder counts (2,) alone (no current reading, no noise drawn): for homing.")
      .def("apply", [](FingerPlant& p, const py::object& duties) {
             Array a = Array::ensure(duties);
             if (!a || a.size() != 6) throw py::value_error("duties: expected shape (2, 3) in [0, 1]");
             FingerDuties<double> d;
             for (int k = 0; k < 2; ++k) {
               d.motor[k] = {a.data()[3 * k], a.data()[3 * k + 1], a.data()[3 * k + 2]};
               for (double v : {d.motor[k].a, d.motor[k].b, d.motor[k].c})
                 if (!(v >= 0.0 && v <= 1.0)) throw py::value_error("duties: must lie in [0, 1]");
             }
             p.apply(d);
           }, py::arg("duties"), "PWM duties (2, 3), held until the next apply.")
      .def("advance", [](FingerPlant& p, double dt) {
             if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt: must be finite and > 0 (s)");
             p.advance(dt);
             raise_fault(p.fault(), p.side() == Side::kLeft ? 0 : 1);
           }, py::arg("dt"), "Integrates dt (s) in fixed sub-steps; RuntimeError on divergence.")
      .def("set_external_force", [](FingerPlant& p, const py::object& f) {
             const Vec2d v = to_vec2(f, "force");
             if (!is_finite(v)) throw_if_error(Status::kNotFinite, "force");
             p.set_external_force(v);
           }, py::arg("force"), "Fingertip force (N, finger frame), held.")
      .def("set_surface", [](FingerPlant& p, const py::object& point, const py::object& normal) {
             p.set_surface(surface_from(point, normal)); }, py::arg("point"), py::arg("normal"),
           "A fixed surface through point (m) with outward normal, finger frame.")
      .def("clear_surface", [](FingerPlant& p) { p.set_surface(sim::Surface{}); })
      .def_property_readonly("theta", [](const FingerPlant& p) { return from_vec2(p.theta()); },
                             "True joint angles (rad).")
      .def_property_readonly("theta_dot", [](const FingerPlant& p) { return from_vec2(p.theta_dot()); },
                             "True joint velocities (rad/s).")
      .def_property_readonly("q", [](const FingerPlant& p) { return from_vec2(p.q()); },
                             "True motor angles (rad).")
      .def_property_readonly("x", [](const FingerPlant& p) { return from_vec2(p.x()); },
                             "True fingertip position (m).")
      .def_property_readonly("contact_force", [](const FingerPlant& p) { return from_vec2(p.contact_force()); },
                             "Surface force on the tip (N).")
      .def_property_readonly("shaft_torque", [](const FingerPlant& p) { return from_vec2(p.shaft_torque()); },
                             "Torques the rotors deliver (N m).")
      .def_property_readonly("winding_temperature", [](const FingerPlant& p) {
             return from_vec2(p.winding_temperature()); }, "True winding temperatures (deg C).")
      .def_property_readonly("time", &FingerPlant::time, "Plant time (s).")
      .def_property_readonly("foc_period", &FingerPlant::foc_period, "FOC period (s).");

  py::class_<HandSim>(m, "HandSim",
      "The simulated two-finger hand: two plants (motors, driver, sensors, finger dynamics), "
      "each under its own FingerController (the firmware's control stack), run and recorded in "
      "C++. Sides are 'left'/'right' or 0/1; SI units.")
      .def(py::init([](const HandConfig<double>& cfg, std::uint64_t seed, int substeps,
                       bool finger_attached, bool gravity, const py::object& gravity_vector,
                       const std::string& hold, bool sensor_noise, int mechanical_ratio) {
             check_config(cfg);
             return new HandSim(cfg, seed, plant_options(substeps, finger_attached, gravity,
                                                         gravity_vector, hold, sensor_noise,
                                                         mechanical_ratio));
           }), py::arg("config"), py::arg("seed") = 0, py::arg("substeps") = 2,
           py::arg("finger_attached") = true, py::arg("gravity") = true,
           py::arg("gravity_vector") = py::make_tuple(0.0, -9.81), py::arg("hold") = "free",
           py::arg("sensor_noise") = true, py::arg("mechanical_ratio") = 2)
      .def("set_joint_angles", [](HandSim& h, const py::object& side, const py::object& theta) {
             const Vec2d th = to_vec2(theta, "theta");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             h.set_joint_angles(side_index(side), th);
           }, py::arg("side"), py::arg("theta"), "Puts a finger at rest at theta (rad), re-homed.")
      .def("joint_impedance", [](HandSim& h, const py::object& side, const py::object& theta_d,
                                 const py::object& k, const py::object& b) {
             throw_if_error(h.controller(side_index(side)).set_joint_impedance(joint_command(theta_d, k, b)),
                            "joint impedance command");
           }, py::arg("side"), py::arg("theta_d"), py::arg("stiffness"), py::arg("damping"))
      .def("cartesian_impedance", [](HandSim& h, const py::object& side, const py::object& x_d,
                                     const py::object& k, const py::object& b, const py::object& fl) {
             throw_if_error(h.controller(side_index(side)).set_cartesian_impedance(cartesian_command(x_d, k, b, fl)),
                            "cartesian impedance command");
           }, py::arg("side"), py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
           py::arg("force_limit") = py::none())
      .def("idle", [](HandSim& h, const py::object& side) { h.controller(side_index(side)).set_idle(); },
           py::arg("side"))
      .def("arm_trigger", [](HandSim& h, const py::object& side, double displacement,
                             const py::object& x_d, const py::object& k, const py::object& b,
                             const py::object& fl) {
             StiffnessTrigger<double> trig;
             throw_if_error(check_positive(displacement), "displacement");
             trig.displacement = displacement;
             trig.then = cartesian_command(x_d, k, b, fl);
             throw_if_error(h.controller(side_index(side)).arm_trigger(trig), "trigger");
           }, py::arg("side"), py::arg("displacement"), py::arg("x_d"), py::arg("stiffness"),
           py::arg("damping"), py::arg("force_limit") = py::none())
      .def("set_special_case", [](HandSim& h, const py::object& side, bool enabled,
                                  double threshold, double tau_star) {
             SpecialCase<double> sc{enabled, threshold, tau_star};
             throw_if_error(h.controller(side_index(side)).set_special_case(sc), "special case");
           }, py::arg("side"), py::arg("enabled"), py::arg("theta2_threshold") = 0.05,
           py::arg("tau_star") = 0.03, "tau* special case: threshold (rad), tau_star (N m).")
      .def("clear_faults", [](HandSim& h, const py::object& side) {
             h.controller(side_index(side)).clear_faults(); }, py::arg("side"))
      .def("set_trajectory", [](HandSim& h, const py::object& side, const py::object& rows) {
             Array a = Array::ensure(rows);
             if (!a || a.ndim() != 2 || a.shape(1) != 2)
               throw py::value_error("x_d: expected shape (N, 2) (m)");
             for (py::ssize_t i = 0; i < a.size(); ++i)
               if (!std::isfinite(a.data()[i])) throw py::value_error("x_d: must be finite");
             h.set_trajectory(side_index(side), a.data(), static_cast<std::size_t>(a.shape(0)));
           }, py::arg("side"), py::arg("x_d"),
           "One desired fingertip position (m) per impedance period, used from the next run().")
      .def("clear_trajectory", [](HandSim& h, const py::object& side) {
             h.clear_trajectory(side_index(side)); }, py::arg("side"))
      .def("trajectory_remaining", [](const HandSim& h, const py::object& side) {
             return h.trajectory_remaining(side_index(side)); }, py::arg("side"))
      .def("run", [](HandSim& h, long periods) {
             if (periods < 0) throw py::value_error("periods: must be >= 0");
             int side = 0;
             sim::PlantFault f;
             {
               py::gil_scoped_release release;
               f = h.run(periods, &side);
             }
             raise_fault(f, side);
           }, py::arg("periods"),
           "Runs impedance periods in C++; RuntimeError naming the likely cause on divergence.")
      .def("set_external_force", [](HandSim& h, const py::object& side, const py::object& f) {
             const Vec2d v = to_vec2(f, "force");
             if (!is_finite(v)) throw_if_error(Status::kNotFinite, "force");
             h.plant(side_index(side)).set_external_force(v);
           }, py::arg("side"), py::arg("force"), "Fingertip force (N, finger frame), held.")
      .def("set_external_motor_torque", [](HandSim& h, const py::object& side, const py::object& t) {
             const Vec2d v = to_vec2(t, "torque");
             if (!is_finite(v)) throw_if_error(Status::kNotFinite, "torque");
             h.plant(side_index(side)).set_external_motor_torque(v);
           }, py::arg("side"), py::arg("torque"), "Torques on the rotors (N m), held.")
      .def("set_surface", [](HandSim& h, const py::object& side, const py::object& point,
                             const py::object& normal) {
             h.plant(side_index(side)).set_surface(surface_from(point, normal));
           }, py::arg("side"), py::arg("point"), py::arg("normal"),
           "A fixed surface through point (m) with outward normal, finger frame.")
      .def("clear_surface", [](HandSim& h, const py::object& side) {
             h.plant(side_index(side)).set_surface(sim::Surface{}); }, py::arg("side"))
      .def("state", [](const HandSim& h, const py::object& side) {
             const int s = side_index(side);
             const FingerPlant& p = h.plant(s);
             py::dict d = controller_state_dict(h.controller(s).state());
             d["t"] = p.time();
             d["theta_true"] = from_vec2(p.theta());
             d["theta_dot_true"] = from_vec2(p.theta_dot());
             d["x_true"] = from_vec2(p.x());
             d["q_true"] = from_vec2(p.q());
             d["contact_force"] = from_vec2(p.contact_force());
             d["shaft_torque"] = from_vec2(p.shaft_torque());
             d["i_q_true"] = from_vec2(Vec2d(p.i_q(0), p.i_q(1)));
             d["i_d_true"] = from_vec2(Vec2d(p.i_d(0), p.i_d(1)));
             d["temperature_true"] = from_vec2(p.winding_temperature());
             d["x_desired"] = from_vec2(h.controller(s).cartesian_command().x_d);
             d["theta_desired"] = from_vec2(h.controller(s).joint_command().theta_d);
             return d;
           }, py::arg("side"), "Controller state plus plant truth (dict of numpy arrays).")
      .def("start_recording", [](HandSim& h, std::size_t capacity) {
             if (capacity > (std::size_t(1) << 26)) throw py::value_error("capacity: too large");
             h.start_recording(capacity);
           }, py::arg("capacity"), "Preallocates `capacity` rows and starts recording.")
      .def("stop_recording", [](HandSim& h) {
             h.stop_recording();
             py::dict d;
             const std::size_t n = h.rows();
             d["t"] = rows1(h.time_column(), n);
             const char* sides[2] = {"left.", "right."};
             for (int s = 0; s < 2; ++s) {
               for (int k = 0; k < static_cast<int>(sim::Signal::kCount); ++k) {
                 const auto sig = static_cast<sim::Signal>(k);
                 d[py::str(std::string(sides[s]) + sim::signal_name(sig))] = rows2(h.signal(s, sig), n);
               }
               for (int k = 0; k < static_cast<int>(sim::Flag::kCount); ++k) {
                 const auto f = static_cast<sim::Flag>(k);
                 d[py::str(std::string(sides[s]) + sim::flag_name(f))] = rows1(h.flag(s, f), n);
               }
             }
             return d;
           }, "Stops recording; dict of numpy arrays, one row per impedance period.")
      .def_property_readonly("recording", &HandSim::recording)
      .def_property_readonly("rows", &HandSim::rows)
      .def_property_readonly("time", &HandSim::time, "Hand time (s).")
      .def_property_readonly("period", &HandSim::period, "Impedance period (s).")
      .def_property_readonly("foc_period", [](const HandSim& h) { return h.controller(0).foc_period(); })
      .def_property_readonly("substep", [](const HandSim& h) { return h.plant(0).substep(); },
                             "Plant integration sub-step (s).")
      .def_property_readonly("torque_constant", [](const HandSim& h) {
             return h.controller(0).torque_constant(); }, "kt (N m/A).");
}

}  // namespace qdd::py_bind
