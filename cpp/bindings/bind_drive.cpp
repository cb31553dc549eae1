// FingerDrive: the finger firmware application on a world simulator's mechanism (the MuJoCo
// backend, python/qddhand/backends/mujoco.py). Commands go to the app's command API and a refusal
// raises CommandRefusedError; state is the schema's FingerState (backend "mujoco", with truth).
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "common.hpp"
#include "drive/finger_drive.hpp"
#include "plant/hand_truth.hpp"
#include "port/finger_port.hpp"

namespace qdd::py_bind {

namespace {

using sim::FingerDrive;

// The world's arrays a drive reads and writes each physics step (MjData views; kept alive).
struct Coupling {
  py::array qpos, qvel, qfrc;
  const double* pos = nullptr;
  const double* vel = nullptr;
  double* frc = nullptr;
};

double* buffer_of(py::array& a, const char* name, py::ssize_t need) {
  if (!py::isinstance<py::array_t<double>>(a) || !(a.flags() & py::array::c_style) || a.ndim() != 1 ||
      a.shape(0) < need)
    throw py::value_error(std::string(name) + ": expected a C-contiguous float64 vector of at least " +
                          std::to_string(need) + " entries (an MjData array)");
  return static_cast<double*>(a.mutable_data());
}

}  // namespace

//! The bound object: the drive and, once coupled, the world arrays it steps against.
struct Bound {
  FingerDrive drive;
  Coupling world;
  int qadr = -1, dadr = -1;
  //! The finger's command port: the app's command API, paths through the drive's feeder.
  port::AppPort port{&drive.app(),
                     [this](const TrajectorySegment<float>* seg, std::size_t n,
                            const firmware::TrajectoryGains& g, bool loop) {
                       return drive.follow(seg, n, g, loop);
                     },
                     [this] { return drive.stop_trajectory(); }};
  Bound(const HandConfig<double>& c, Side s, std::uint64_t seed, bool world_friction,
        const sim::HandTruth* truth)
      : drive(c, s, seed, world_friction, truth) {}
};

// A hidden truth for a drive: validated, and its plant one the world can honour (the mechanism
// is the world's, built from the told description): ValueError naming the field otherwise.
const sim::HandTruth* drive_truth(const HandConfig<double>& cfg, const py::object& truth) {
  if (truth.is_none()) return nullptr;
  if (!py::isinstance<sim::HandTruth>(truth))
    throw py::type_error("truth: expected None or a _core.HandTruth");
  const sim::HandTruth& t = truth.cast<const sim::HandTruth&>();
  const char* bad = nullptr;
  const Status s = sim::validate_truth(t, &bad);
  if (s != Status::kOk)
    throw py::value_error(std::string("truth: ") + (bad ? bad : "?") + ": " + status_reason(s));
  if (const char* f = FingerDrive::unhonoured_plant_field(cfg, t.plant))
    throw py::value_error(std::string("truth: plant ") + f +
                          " differs from the hand description, and the MuJoCo world cannot "
                          "honour that: its mechanism (finger, hand, transmission, contact) is "
                          "built from the description and the control registers are the "
                          "firmware's; only the plant's motor, driver and encoder sections and "
                          "the per-motor truth can differ (world='internal' takes any plant)");
  return &t;
}

int step_drive_pair(Bound& left, Bound& right, double dt) {
  int ticks = 0;
  for (Bound* b : {&left, &right}) {
    const Coupling& c = b->world;
    const Vec2d th(c.pos[b->qadr], c.pos[b->qadr + 1]);
    const Vec2d thd(c.vel[b->dadr], c.vel[b->dadr + 1]);
    const Vec2d tau = b->drive.advance(th, thd, dt);
    c.frc[b->dadr] = tau[0];
    c.frc[b->dadr + 1] = tau[1];
    ticks = b->drive.impedance_ticks_run();
  }
  return ticks;
}

void set_drive_contact_force(Bound& b, double fx, double fy) {
  b.drive.set_contact_force(Vec2d(fx, fy));
}

Bound* bound_from(py::handle drive) {
  if (!py::isinstance<Bound>(drive)) throw py::type_error("left, right: expected _core.FingerDrive");
  Bound* b = drive.cast<Bound*>();
  if (b->world.frc == nullptr) throw py::value_error("left, right: couple() the drives first");
  return b;
}

void bind_world_stepper(py::module_& m);  // bind_world.cpp: the MuJoCo world's step

// long: one pybind11 registration, a .def (with its docstring) per bound method
void bind_finger_drive(py::module_& m) {
  m.def("link_inertials", [](const HandConfig<double>& cfg) {
          check_config(cfg);
          const sim::LinkDynamics links = sim::LinkDynamics::from_config(cfg);
          py::list out;
          for (int i = 0; i < 2; ++i) {
            const sim::LinkInertial l = links.link(i);
            py::dict d;
            d["mass"] = l.mass;
            d["com"] = l.com;
            d["inertia"] = l.inertia;
            out.append(d);
          }
          return py::tuple(out);
        }, py::arg("config"),
        "Both links' mass properties as the internal plant models them, the one source of the "
        "world's MJCF: ({'mass' kg, 'com' m from the link's joint along it, 'inertia' kg m^2 "
        "about the COM normal to the plane}, ...) for link 1 and link 2 (the tip lumped in).");
  m.def("link_mass_matrix", [](const HandConfig<double>& cfg, const py::object& theta) {
          check_config(cfg);
          return from_mat2(sim::LinkDynamics::from_config(cfg).mass_matrix(to_vec2(theta, "theta")));
        }, py::arg("config"), py::arg("theta"),
        "The internal plant's link inertia matrix M(theta) (kg m^2), without the rotors.");
  m.def("link_gravity_torque", [](const HandConfig<double>& cfg, const py::object& theta,
                                  const py::object& gravity) {
          check_config(cfg);
          return from_vec2(sim::LinkDynamics::from_config(cfg).gravity(to_vec2(theta, "theta"),
                                                                       to_vec2(gravity, "gravity")));
        }, py::arg("config"), py::arg("theta"), py::arg("gravity") = py::make_tuple(0.0, -9.81),
        "The internal plant's gravity torques g(theta) (N m; the torque the joints must supply "
        "to hold the links still) for gravity (m/s^2) in the finger frame.");
  py::class_<Bound>(m, "FingerDrive",
      "The finger firmware application (FingerApp, float: the code the ESP32 runs) with its "
      "motors, drivers and sensors, on a mechanism a world simulator integrates: advance(theta, "
      "theta_dot, dt) runs the FOC ticks within dt and returns the mean joint torques (N m) the "
      "motors deliver. Commands go to the app and raise CommandRefusedError when it refuses. "
      "Rotor inertia is not included: add Transmission.reflected_inertia as joint armature.")
      .def(py::init([](const HandConfig<double>& cfg, const std::string& side, std::uint64_t seed,
                       bool world_friction, const py::object& truth) {
             check_config(cfg);
             return new Bound(cfg, side_from(side), seed, world_friction, drive_truth(cfg, truth));
           }), py::arg("config"), py::arg("side") = "left", py::arg("seed") = 0,
           py::arg("world_friction") = false, py::arg("truth") = py::none(),
           "world_friction: the world applies the motors' Coulomb friction (the MuJoCo world: "
           "dry friction on one tendon per motor); else the drive applies it, regularised. "
           "truth: None or a _core.HandTruth (docs/calibration.md): this side's motor truths and "
           "the plant's motor, driver and encoder sections build the motors; a plant that differs "
           "from config elsewhere is refused (ValueError naming the field).")
      .def_property_readonly("world_friction", [](const Bound& b) { return b.drive.world_friction(); },
                             "True when the world applies the motors' Coulomb friction.")
      .def_property_readonly("has_truth", [](const Bound& b) { return b.drive.has_truth(); },
                             "True when the motors deviate from the description (a hidden truth).")
      .def_property_readonly("true_motors", [](const Bound& b) {
             py::list out;
             for (int m = 0; m < 2; ++m) {
               const sim::MotorParams& p = b.drive.motor(m).params();
               py::dict d;
               d["rotor_inertia"] = p.rotor_inertia;
               d["coulomb_friction"] = p.coulomb;
               d["viscous_friction"] = p.viscous;
               out.append(d);
             }
             return py::tuple(out);
           },
           "The true motors' mechanical parameters the world must carry (rotor_inertia kg m^2 "
           "as armature, coulomb_friction N m as dry friction, viscous_friction N m s/rad), "
           "truth included: ({...}, {...}) for motor 0 and 1.")
      // -- calibration (docs/calibration.md) --
      .def("calibration", [](const Bound& b) { return app_calibration_dict(b.drive.app()); },
           "The finger's last calibration report (a dict; applied_steps: the record in use).")
      .def("reboot", [](Bound& b, const py::object& theta) {
             const Vec2d th = to_vec2(theta, "theta");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             b.drive.reboot(th);
           }, py::arg("theta"),
           "Power-cycles the app at the world's joint angles theta (rad): it loads the stored "
           "calibration and takes the pose for the homing pose (refined by a stored joint zero).")
      .def("calibration_store", [](Bound& b) {
             const std::vector<std::uint8_t>& s = b.drive.store();
             return py::bytes(reinterpret_cast<const char*>(s.data()), s.size());
           }, "The bytes the finger's store holds (empty: none).")
      .def("set_calibration_store", [](Bound& b, const py::bytes& data) {
             const std::string s = data;
             b.drive.store().assign(s.begin(), s.end());
           }, py::arg("data"), "Replaces the store's bytes (read at reboot).")
      .def_property_readonly("finger_port", [](Bound& b) -> port::FingerPort& { return b.port; },
                             py::return_value_policy::reference_internal,
                             "The finger's command port (_core.FingerPort): the app's command "
                             "API, paths through a host-side feeder topping the ring up.")
      .def_property_readonly("feeder_pending", [](const Bound& b) { return b.drive.feeder_pending(); },
                             "Segments queued on the host side, not yet in the ring.")
      .def_property("heartbeat", [](const Bound& b) { return b.drive.heartbeat(); },
                    [](Bound& b, bool on) { b.drive.set_heartbeat(on); },
                    "True (default): each impedance tick feeds the app's watchdog, like a host.")
      .def("place", [](Bound& b, const py::object& theta) {
             const Vec2d th = to_vec2(theta, "theta");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             b.drive.set_joint_angles(th);
           }, py::arg("theta"),
           "Re-homes the encoders at theta (rad), currents to zero (after a world teleport).")
      .def("advance", [](Bound& b, const py::object& theta, const py::object& theta_dot, double dt) {
             const Vec2d th = to_vec2(theta, "theta"), thd = to_vec2(theta_dot, "theta_dot");
             if (!is_finite(th)) throw_if_error(Status::kNotFinite, "theta");
             if (!is_finite(thd)) throw_if_error(Status::kNotFinite, "theta_dot");
             if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt: must be finite and > 0 (s)");
             return from_vec2(b.drive.advance(th, thd, dt));
           }, py::arg("theta"), py::arg("theta_dot"), py::arg("dt"),
           "Runs the FOC ticks within the next dt (s) at this joint state; returns the mean "
           "joint torques (2,) in N m.")
      .def("couple", [](Bound& b, py::array qpos, py::array qvel, py::array qfrc, int qadr, int dadr) {
             if (qadr < 0 || dadr < 0) throw py::value_error("qadr, dadr: must be >= 0");
             Coupling& c = b.world;
             c.pos = buffer_of(qpos, "qpos", qadr + 2);
             c.vel = buffer_of(qvel, "qvel", dadr + 2);
             c.frc = buffer_of(qfrc, "qfrc_applied", dadr + 2);
             c.qpos = qpos;
             c.qvel = qvel;
             c.qfrc = qfrc;
             b.qadr = qadr;
             b.dadr = dadr;
           }, py::arg("qpos"), py::arg("qvel"), py::arg("qfrc_applied"), py::arg("qadr"),
           py::arg("dadr"),
           "Binds the world's MjData.qpos/qvel/qfrc_applied (kept alive) and this finger's two "
           "consecutive joint addresses, for step_pair.")
      .def_static("step_pair", [](Bound& left, Bound& right, double dt) {
             if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt: must be finite and > 0 (s)");
             if (left.world.frc == nullptr || right.world.frc == nullptr)
               throw py::value_error("step_pair: couple() both drives first");
             return step_drive_pair(left, right, dt);
           }, py::arg("left"), py::arg("right"), py::arg("dt"),
           "Both coupled drives advance dt (s) at the world's joint state and write their joint "
           "torques into qfrc_applied: the per-physics-step coupling in one call. Returns the "
           "impedance ticks run (0 or 1).")
      .def("set_contact_force", [](Bound& b, double fx, double fy) {
             b.drive.set_contact_force(Vec2d(fx, fy)); }, py::arg("fx"), py::arg("fy"),
           "Net contact force (N, finger frame) on the finger's links, recorded as truth.")
      .def("state", [](const Bound& b, double t) {
             StateView v;
             v.t = t;
             v.report = b.drive.report();
             v.truth = b.drive.truth();
             v.backend = record::kMujoco;
             v.columns = record::backend_columns(record::kMujoco);
             return v;
           }, py::arg("t"), "The FingerState after the latest impedance tick (hand time t, s).")
      .def("start_recording", [](Bound& b, std::size_t capacity) {
             if (capacity > (std::size_t(1) << 26)) throw py::value_error("capacity: too large");
             b.drive.recorder().start(capacity);
           }, py::arg("capacity") = 4096, "Starts recording (one row per impedance tick).")
      .def("stop_recording", [](Bound& b) { b.drive.recorder().stop(); },
           "Stops recording (the rows stay for recording()).")
      .def_property_readonly("rows", [](const Bound& b) { return b.drive.recorder().rows(); },
                             "Rows recorded.")
      .def_static("recording", [](const Bound& left, const Bound& right) {
             return recording_dict(left.drive.recorder(), right.drive.recorder());
           }, py::arg("left"), py::arg("right"),
           "The two recorders' rows as {'t', '<side>.<column>'} (the schema's mujoco columns).")
      .def_static("take_recording", [](Bound& left, Bound& right) {
             record::FingerRecorder rows[2];
             left.drive.recorder().take(&rows[0]);
             right.drive.recorder().take(&rows[1]);
             return recording_dict(rows[0], rows[1]);
           }, py::arg("left"), py::arg("right"),
           "The rows since the last take (or start) as recording() does; recording goes on.")
      .def_property_readonly("faults", [](const Bound& b) { return static_cast<int>(b.drive.app().faults()); },
                             "Latched fault bits.")
      .def_property_readonly("period", [](const Bound& b) { return b.drive.impedance_period(); },
                             "Impedance period now (s): follows control.impedance_rate.")
      .def_property_readonly("foc_period", [](const Bound& b) { return b.drive.foc_period(); },
                             "FOC period now (s).")
      .def_property_readonly("impedance_period", [](const Bound& b) { return b.drive.impedance_period(); },
                             "Impedance period now (s).")
      .def_property_readonly("time", [](const Bound& b) { return b.drive.time(); }, "Drive time (s).");
  bind_world_stepper(m);
}

}  // namespace qdd::py_bind
