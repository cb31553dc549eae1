// The simulated plant: FingerDrive (motors + sensors + controller for a world simulator),
// FingerPlant (the whole simulated finger) and HandSim (the firmware app on two plants).
#include <pybind11/stl.h>

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "plant/finger_plant.hpp"
#include "drive/hand_sim.hpp"
#include "port/finger_port.hpp"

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

void raise_fault(sim::PlantFault f, int side) {
  if (f == sim::PlantFault::kNone) return;
  throw std::runtime_error(std::string("simulation diverged (") + (side == 0 ? "left" : "right") +
                           " finger): " + sim::plant_fault_text(f));
}



// ---- HandSim: the firmware application on the internal plant ------------------------------
// Kept cheap per call (state and commands are the hot path of a Python control loop): sides
// are ints, a float64 (2,) array is read in place, anything else goes through to_vec2.

int finger_index(int side) {
  if (side != 0 && side != 1)
    throw py::value_error("side: expected 0 (left) or 1 (right), got " + std::to_string(side));
  return side;
}

// long: one pybind11 registration, a .def (with its docstring) per bound method
void bind_hand_sim(py::module_& m) {
  py::class_<HandSim>(m, "HandSim",
      "The simulated two-finger hand: the finger firmware application (FingerApp, float, the "
      "ESP32's code) of each finger on its plant (motors, driver, sensors, finger dynamics, "
      "double), run and recorded in C++. Commands go to the app's command API and raise "
      "CommandRefusedError when it refuses; sides are 0 (left) and 1 (right); SI units.")
      .def(py::init([](const HandConfig<double>& cfg, std::uint64_t seed, int substeps,
                       bool finger_attached, bool gravity, const py::object& gravity_vector,
                       const std::string& hold, bool sensor_noise, int mechanical_ratio,
                       const py::object& truth) {
             check_config(cfg);
             const PlantOptions o = plant_options(substeps, finger_attached, gravity,
                                                  gravity_vector, hold, sensor_noise,
                                                  mechanical_ratio);
             if (truth.is_none()) return new HandSim(cfg, seed, o);
             const sim::HandTruth& t = truth.cast<const sim::HandTruth&>();
             const char* bad = nullptr;
             const Status s = sim::validate_truth(t, &bad);
             if (s != Status::kOk)
               throw py::value_error(std::string("truth: ") + (bad ? bad : "?") + ": " +
                                     status_reason(s));
             return new HandSim(cfg, t, seed, o);
           }), py::arg("config"), py::arg("seed") = 0, py::arg("substeps") = 1,
           py::arg("finger_attached") = true, py::arg("gravity") = true,
           py::arg("gravity_vector") = py::make_tuple(0.0, -9.81), py::arg("hold") = "free",
           py::arg("sensor_noise") = true, py::arg("mechanical_ratio") = 1,
           py::arg("truth") = py::none())
      // -- calibration (docs/calibration.md) --
      .def("calibration", [](const HandSim& h, int side) {
             return app_calibration_dict(h.app(finger_index(side)));
           }, py::arg("side"),
           "The finger's last calibration report (a dict; applied_steps: the record in use).")
      .def("reboot", [](HandSim& h, int side) { h.reboot(finger_index(side)); }, py::arg("side"),
           "Power-cycles a finger's app: the stored calibration is loaded, the pose taken for "
           "the homing pose (refined by a stored joint zero).")
      .def("calibration_store", [](HandSim& h, int side) {
             const std::vector<std::uint8_t>& b = h.hal(finger_index(side)).store();
             return py::bytes(reinterpret_cast<const char*>(b.data()), b.size());
           }, py::arg("side"), "The bytes the finger's store holds (empty: none).")
      .def("set_calibration_store", [](HandSim& h, int side, const py::bytes& data) {
             const std::string b = data;
             h.hal(finger_index(side)).store().assign(b.begin(), b.end());
           }, py::arg("side"), py::arg("data"), "Replaces the store's bytes (read at reboot).")
      .def("true_motor_angles", [](const HandSim& h, int side) {
             return from_vec2(h.plant(finger_index(side)).q()); }, py::arg("side"),
           "True motor angles (rad) of a finger's plant.")
      // -- commands: the app's command API through the finger's port --
      .def("finger_port", [](HandSim& h, int side) {
             const int s = finger_index(side);
             return std::unique_ptr<port::FingerPort>(new port::AppPort(
                 &h.app(s),
                 [&h, s](const TrajectorySegment<float>* seg, std::size_t n,
                         const firmware::TrajectoryGains& g, bool loop) {
                   return h.follow(s, seg, n, g, loop);
                 },
                 [&h, s] { return h.stop_trajectory(s); }));
           }, py::arg("side"), py::keep_alive<0, 1>(),
           "The finger's command port (_core.FingerPort): the app's command API, paths fed "
           "from C++ each impedance period.")
      .def("path_pending", [](const HandSim& h, int side) { return h.path_pending(finger_index(side)); },
           py::arg("side"), "Segments of the path not yet handed to the ring.")
      .def("set_heartbeat", &HandSim::set_heartbeat, py::arg("on"),
           "Feeds (True, default) or starves both watchdogs each impedance period.")
      .def_property_readonly("heartbeat", &HandSim::heartbeat, "Heartbeat on.")
      .def("place", [](HandSim& h, int side, const py::object& theta) {
             const int s = finger_index(side);
             const Vec2d th = to_vec2(theta, "theta");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             h.place(s, th);
           }, py::arg("side"), py::arg("theta"),
           "Puts a finger at rest at theta (rad) and re-homes its encoders there.")
      // -- running, state, recording --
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
      .def("state", [](const HandSim& h, int side) {
             const int s = finger_index(side);
             return StateView{h.time(), h.app(s).report(), h.truth(s), record::kInternal};
           }, py::arg("side"), "The finger's FingerState: the app's report and the plant's truth.")
      .def("start_recording", [](HandSim& h, std::size_t capacity) {
             if (capacity > (std::size_t(1) << 26)) throw py::value_error("capacity: too large");
             h.start_recording(capacity);
           }, py::arg("capacity"), "Reserves `capacity` rows and starts recording.")
      .def("stop_recording", [](HandSim& h) {
             h.stop_recording();
             return recording_dict(h.recorder(0), h.recorder(1));
           }, "Stops recording; {'t', '<side>.<column>'}, one row per impedance period.")
      .def("take_recording", [](HandSim& h) {
             // The rows so far, and recording goes on from an empty table (no tick runs in
             // between: the hand only advances inside run()). Restarting keeps each
             // recorder's capacity, so memory stays at one chunk's rows.
             py::dict d = recording_dict(h.recorder(0), h.recorder(1));
             h.start_recording(0);
             return d;
           }, "The rows since the last take (or start); recording goes on (streaming).")
      .def_property_readonly("recording", &HandSim::recording, "True while recording.")
      .def_property_readonly("rows", [](const HandSim& h) { return h.recorder(0).rows(); },
                             "Rows recorded so far.")
      .def_property_readonly("time", &HandSim::time, "Hand time (s).")
      .def_property_readonly("period", &HandSim::period,
                             "Impedance period now (s), from the left app (follows impedance_rate).")
      .def_property_readonly("foc_period", [](const HandSim& h) {
             const HandConfig<float>& c = h.app(0).config();
             return 1.0 / (static_cast<double>(c.control.impedance_rate) *
                           static_cast<double>(c.control.foc_ratio));
           }, "FOC period now (s), from the left app's description.")
      .def("faults", [](const HandSim& h, int side) {
             return static_cast<int>(h.app(finger_index(side)).faults()); }, py::arg("side"),
           "Latched fault bits (FaultBits | FirmwareFaultBits).")
      .def_property_readonly("torque_constant", [](const HandSim& h) {
             return static_cast<double>(h.app(0).controller().torque_constant()); }, "kt (N m/A).")
      .def_property_readonly("substep", [](const HandSim& h) { return h.plant(0).substep(); },
                             "Plant integration sub-step (s).")
      // -- the plant (simulation only) --
      .def("set_external_force", [](HandSim& h, int side, const py::object& f) {
             const Vec2d v = to_vec2(f, "force");
             if (!is_finite(v)) throw_if_error(Status::kNotFinite, "force");
             h.plant(finger_index(side)).set_external_force(v);
           }, py::arg("side"), py::arg("force"), "Fingertip force (N, finger frame), held.")
      .def("set_external_motor_torque", [](HandSim& h, int side, const py::object& t) {
             const Vec2d v = to_vec2(t, "torque");
             if (!is_finite(v)) throw_if_error(Status::kNotFinite, "torque");
             h.plant(finger_index(side)).set_external_motor_torque(v);
           }, py::arg("side"), py::arg("torque"), "Torques on the rotors (N m), held.")
      .def("set_surface", [](HandSim& h, int side, const py::object& point,
                             const py::object& normal) {
             h.plant(finger_index(side)).set_surface(surface_from(point, normal));
           }, py::arg("side"), py::arg("point"), py::arg("normal"),
           "A fixed surface through point (m) with outward normal, finger frame.")
      .def("clear_surface", [](HandSim& h, int side) {
             h.plant(finger_index(side)).set_surface(sim::Surface{}); }, py::arg("side"),
           "Removes the surface.");
}

}  // namespace

// long: one pybind11 registration, a .def (with its docstring) per bound method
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
           py::arg("substeps") = 1, py::arg("finger_attached") = true, py::arg("gravity") = true,
           py::arg("gravity_vector") = py::make_tuple(0.0, -9.81), py::arg("hold") = "free",
           py::arg("sensor_noise") = true, py::arg("mechanical_ratio") = 1)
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
      .def("clear_surface", [](FingerPlant& p) { p.set_surface(sim::Surface{}); },
           "Removes the surface.")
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

  bind_hand_sim(m);
}

}  // namespace qdd::py_bind
