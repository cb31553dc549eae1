// Transmission, finger kinematics, the hand frame and the impedance laws.
#include <pybind11/stl.h>

#include <limits>

#include "common.hpp"

namespace qdd::py_bind {

namespace {

JointLimits<double> limits_from(const py::object& lower, const py::object& upper) {
  JointLimits<double> lim;
  if (!lower.is_none()) lim.lower = to_vec2(lower, "theta_min");
  if (!upper.is_none()) lim.upper = to_vec2(upper, "theta_max");
  return lim;
}

}  // namespace

// long: one pybind11 registration, a .def (with its docstring) per bound function or class
void bind_kinematics(py::module_& m) {
  py::class_<Transmission<double>>(m, "Transmission",
      "Belt + bevel differential of one finger: theta = G q, tau_q = G^T tau_theta (docs/hand.md 3).")
      .def(py::init([](double n1, double n2) {
             Transmission<double> t;
             const Status s = Transmission<double>::create(n1, n2, &t);
             if (s != Status::kOk) {
               const bool first = check_positive(n1) != Status::kOk;
               throw_if_error(s, first ? "n1" : "n2");
             }
             return t;
           }),
           py::arg("n1") = 2.57, py::arg("n2") = 1.0,
           "n1: belt reduction (> 0), n2: bevel ratio into joint 2 (> 0).")
      .def_property_readonly("n1", &Transmission<double>::n1,
                             "Belt reduction motor -> differential input (dimensionless).")
      .def_property_readonly("n2", &Transmission<double>::n2,
                             "Bevel-pair ratio into joint 2 (dimensionless).")
      .def_property_readonly("G", [](const Transmission<double>& t) {
        return from_mat2(t.joint_from_motor()); }, "G (2x2): joint angles from motor angles.")
      .def_property_readonly("G_inv", [](const Transmission<double>& t) {
        return from_mat2(t.motor_from_joint()); }, "G^-1 (2x2): motor angles from joint angles.")
      .def("joint_angles", [](const Transmission<double>& t, const py::object& q) {
        return map_rows2(q, "q", [&](const Vec2d& v) { return t.joint_angles(v); }); },
        py::arg("q"), "Joint angles (rad) from motor angles q (rad), shape (2,) or (N, 2).")
      .def("motor_angles", [](const Transmission<double>& t, const py::object& th) {
        return map_rows2(th, "theta", [&](const Vec2d& v) { return t.motor_angles(v); }); },
        py::arg("theta"), "Motor angles (rad) from joint angles (rad), (2,) or (N, 2).")
      .def("joint_velocities", [](const Transmission<double>& t, const py::object& q_dot) {
        return map_rows2(q_dot, "q_dot", [&](const Vec2d& v) { return t.joint_velocities(v); }); },
        py::arg("q_dot"), "Joint velocities (rad/s) from motor velocities (rad/s), (2,) or (N, 2).")
      .def("motor_velocities", [](const Transmission<double>& t, const py::object& th_dot) {
        return map_rows2(th_dot, "theta_dot",
                         [&](const Vec2d& v) { return t.motor_velocities(v); }); },
        py::arg("theta_dot"),
        "Motor velocities (rad/s) from joint velocities (rad/s), (2,) or (N, 2).")
      .def("motor_torques", [](const Transmission<double>& t, const py::object& tau) {
        return map_rows2(tau, "tau_joint", [&](const Vec2d& v) { return t.motor_torques(v); }); },
        py::arg("tau_joint"),
        "Motor torques (N m) giving joint torques tau_joint (N m): G^T tau, (2,) or "
        "(N, 2).")
      .def("joint_torques", [](const Transmission<double>& t, const py::object& tau) {
        return map_rows2(tau, "tau_motor", [&](const Vec2d& v) { return t.joint_torques(v); }); },
        py::arg("tau_motor"),
        "Joint torques (N m) from motor torques (N m): G^-T tau, (2,) or (N, 2).")
      .def("reflected_inertia", [](const Transmission<double>& t, double j) {
        throw_if_error(check_positive(j), "rotor_inertia");
        return from_mat2(t.reflected_inertia(j)); }, py::arg("rotor_inertia"),
        "Joint-space inertia (kg m^2, 2x2) of two rotors of the given inertia.")
      .def(py::pickle(
          [](const Transmission<double>& t) { return py::make_tuple(t.n1(), t.n2()); },
          [](const py::tuple& st) {
            Transmission<double> t;
            throw_if_error(Transmission<double>::create(st[0].cast<double>(), st[1].cast<double>(), &t),
                           "pickled Transmission");
            return t;
          }))
      .def("__repr__", [](const Transmission<double>& t) {
        return "Transmission(n1=" + std::to_string(t.n1()) + ", n2=" + std::to_string(t.n2()) + ")"; });

  py::class_<Finger2R<double>>(m, "Finger2R",
      "Planar 2R finger: forward kinematics, Jacobian, analytic inverse (theta2 > 0 preferred).")
      .def(py::init([](double l1, double l2, const py::object& lo, const py::object& hi) {
             Finger2R<double> f;
             const JointLimits<double> lim = limits_from(lo, hi);
             const Status s = Finger2R<double>::create(l1, l2, lim, &f);
             if (s != Status::kOk) {
               if (check_positive(l1) != Status::kOk) throw_if_error(s, "l1");
               if (check_positive(l2) != Status::kOk) throw_if_error(s, "l2");
               throw py::value_error("theta_min/theta_max: must be finite with theta_min < theta_max");
             }
             return f;
           }),
           py::arg("l1") = 0.055, py::arg("l2") = 0.045, py::arg("theta_min") = py::none(),
           py::arg("theta_max") = py::none(),
           "l1, l2: link lengths (m, > 0); theta_min/theta_max: joint limits (rad, (2,)), "
           "thesis limits by default.")
      .def_static("from_config", [](const HandConfig<double>& c) {
             Finger2R<double> f;
             throw_if_error(make_finger(c, &f), "config.finger");
             return f;
           }, py::arg("config"), "The finger of a hand description (finger.l1, l2 and the "
           "joint limits).")
      .def_property_readonly("l1", &Finger2R<double>::l1, "Proximal link length (m).")
      .def_property_readonly("l2", &Finger2R<double>::l2, "Distal link length (m).")
      .def_property_readonly("theta_min", [](const Finger2R<double>& f) { return from_vec2(f.limits().lower); },
                             "Lower joint limits (rad, (2,)).")
      .def_property_readonly("theta_max", [](const Finger2R<double>& f) { return from_vec2(f.limits().upper); },
                             "Upper joint limits (rad, (2,)).")
      .def("forward", [](const Finger2R<double>& f, const py::object& th) {
        return map_rows2(th, "theta", [&](const Vec2d& v) { return f.forward(v); }); },
        py::arg("theta"), "Fingertip position (m) from joint angles (rad), (2,) or (N, 2).")
      .def("elbow", [](const Finger2R<double>& f, const py::object& th) {
        return map_rows2(th, "theta", [&](const Vec2d& v) { return f.elbow(v); }); },
        py::arg("theta"), "Joint-2 position (m) from joint angles (rad), (2,) or (N, 2).")
      .def("jacobian", [](const Finger2R<double>& f, const py::object& th) {
        return from_mat2(f.jacobian(to_vec2(th, "theta"))); }, py::arg("theta"),
        "J(theta) (m/rad, 2x2) with x_dot = J theta_dot.")
      .def("inverse", [](const Finger2R<double>& f, const py::object& x) {
        Vec2d th;
        const Status s = f.inverse(to_vec2(x, "x"), &th);
        throw_if_error(s, "x");
        return from_vec2(th); }, py::arg("x"),
        "Joint angles (rad) reaching x (m) inside the limits, theta2 > 0 preferred. "
        "ValueError when x is unreachable or only reachable outside the joint limits.")
      .def("within_limits", [](const Finger2R<double>& f, const py::object& th) {
        return f.limits().contains(to_vec2(th, "theta")); }, py::arg("theta"),
        "True when theta (rad, (2,)) lies inside the joint limits (bounds included).")
      .def("sample_workspace", [](const Finger2R<double>& f, std::size_t n1, std::size_t n2) {
        if (n1 < 2 || n2 < 2) throw py::value_error("n1, n2: need at least 2 samples per joint");
        Array out({static_cast<py::ssize_t>(n1 * n2), py::ssize_t(2)});
        auto* p = reinterpret_cast<Vec2d*>(out.mutable_data());
        throw_if_error(f.sample_workspace(n1, n2, p, n1 * n2), "workspace");
        return out; }, py::arg("n1") = 60, py::arg("n2") = 60,
        "Fingertip positions (m, (n1*n2, 2)) on a grid over the joint limits.")
      .def(py::pickle(
          [](const Finger2R<double>& f) {
            return py::make_tuple(f.l1(), f.l2(), from_vec2(f.limits().lower), from_vec2(f.limits().upper));
          },
          [](const py::tuple& st) {
            Finger2R<double> f;
            throw_if_error(Finger2R<double>::create(st[0].cast<double>(), st[1].cast<double>(),
                                                    limits_from(st[2], st[3]), &f),
                           "pickled Finger2R");
            return f;
          }));

  py::class_<HandFrame<double>>(m, "HandFrame",
      "Hand frame: origin at the palm centre, X from left base to right base, Y away from the "
      "palm. The finger frames are mirror images; with elbows_out (the default) each finger's X "
      "points away from the other finger, so theta2 > 0 bends the elbows outward.")
      .def(py::init([](double spacing, double base_height, bool elbows_out) {
             HandFrame<double> h;
             if (check_positive(spacing) != Status::kOk)
               throw_if_error(check_positive(spacing), "spacing");
             throw_if_error(HandFrame<double>::create(spacing, base_height, elbows_out, &h),
                            "base_height");
             return h;
           }), py::arg("spacing") = 0.08, py::arg("base_height") = 0.03,
           py::arg("elbows_out") = true)
      .def_static("from_config", [](const HandConfig<double>& c) {
             HandFrame<double> h;
             throw_if_error(make_hand_frame(c, &h), "config.hand");
             return h;
           }, py::arg("config"), "The frame of a hand description (hand.base_spacing, "
           "hand.base_height, hand.elbows_out).")
      .def(py::pickle(
          [](const HandFrame<double>& h) {
            return py::make_tuple(h.spacing(), h.base_height(), h.elbows_out()); },
          [](const py::tuple& st) {
            HandFrame<double> h;
            throw_if_error(HandFrame<double>::create(st[0].cast<double>(), st[1].cast<double>(),
                                                     st[2].cast<bool>(), &h),
                           "pickled HandFrame");
            return h;
          }))
      .def_property_readonly("spacing", &HandFrame<double>::spacing, "Base spacing (m).")
      .def_property_readonly("base_height", &HandFrame<double>::base_height,
                             "Joint-1 height above the palm (m).")
      .def_property_readonly("elbows_out", &HandFrame<double>::elbows_out,
                             "True when each finger's X points away from the other finger.")
      .def("mirror", [](const HandFrame<double>& h, const std::string& side) {
        return h.mirror(side_from(side)); }, py::arg("side"),
        "The sign of finger X in hand X (-1 or +1).")
      .def("base", [](const HandFrame<double>& h, const std::string& side) {
        return from_vec2(h.base(side_from(side))); }, py::arg("side"),
        "Joint-1 axis position (m, (2,)) of side \"left\"/\"right\" in the hand frame.")
      .def("to_hand", [](const HandFrame<double>& h, const std::string& side, const py::object& p) {
        const Side s = side_from(side);
        return map_rows2(p, "p_finger", [&](const Vec2d& v) { return h.to_hand(s, v); }); },
        py::arg("side"), py::arg("p_finger"),
        "Points (m) from a finger frame to the hand frame, (2,) or (N, 2).")
      .def("to_finger", [](const HandFrame<double>& h, const std::string& side, const py::object& p) {
        const Side s = side_from(side);
        return map_rows2(p, "p_hand", [&](const Vec2d& v) { return h.to_finger(s, v); }); },
        py::arg("side"), py::arg("p_hand"),
        "Points (m) from the hand frame to a finger frame, (2,) or (N, 2).")
      .def("vector_to_hand", [](const HandFrame<double>& h, const std::string& side, const py::object& v) {
        const Side s = side_from(side);
        return map_rows2(v, "v", [&](const Vec2d& w) { return h.vector_to_hand(s, w); }); },
        py::arg("side"), py::arg("v"),
        "Directions (forces N, velocities m/s) finger -> hand (self-inverse), (2,) or "
        "(N, 2).");

  m.def("joint_impedance_torque",
        [](const py::object& theta_d, const py::object& stiffness, const py::object& damping,
           const py::object& theta, const py::object& theta_dot) {
          JointImpedanceCommand<double> c;
          c.theta_d = to_vec2(theta_d, "theta_d");
          c.stiffness = to_vec2(stiffness, "stiffness");
          c.damping = to_vec2(damping, "damping");
          if (!is_finite(c.theta_d)) throw_if_error(Status::kNotFinite, "theta_d");
          throw_if_error(check_non_negative(c.stiffness), "stiffness");
          throw_if_error(check_non_negative(c.damping), "damping");
          return from_vec2(joint_impedance_torque(c, to_vec2(theta, "theta"), to_vec2(theta_dot, "theta_dot")));
        },
        py::arg("theta_d"), py::arg("stiffness"), py::arg("damping"), py::arg("theta"),
        py::arg("theta_dot"), "tau = K (theta_d - theta) - B theta_dot (N m); K in N m/rad, B in N m s/rad.");

  m.def("cartesian_impedance_torque",
        [](const Finger2R<double>& f, const py::object& x_d, const py::object& stiffness,
           const py::object& damping, const py::object& theta, const py::object& theta_dot,
           const py::object& force_limit, bool special_case, double theta2_threshold,
           double tau_star) {
          CartesianImpedanceCommand<double> c;
          c.x_d = to_vec2(x_d, "x_d");
          c.stiffness = to_vec2(stiffness, "stiffness");
          c.damping = to_vec2(damping, "damping");
          if (!force_limit.is_none()) {
            py::object fl = force_limit;
            if (py::isinstance<py::float_>(fl) || py::isinstance<py::int_>(fl)) {
              const double v = fl.cast<double>();
              c.force_limit = Vec2d(v, v);
            } else {
              c.force_limit = to_vec2(fl, "force_limit");
            }
          }
          if (!is_finite(c.x_d)) throw_if_error(Status::kNotFinite, "x_d");
          throw_if_error(check_non_negative(c.stiffness), "stiffness");
          throw_if_error(check_non_negative(c.damping), "damping");
          throw_if_error(c.check(), "force_limit");
          SpecialCase<double> sc{special_case, theta2_threshold, tau_star};
          if (!is_finite(theta2_threshold)) throw_if_error(Status::kNotFinite, "theta2_threshold");
          throw_if_error(sc.check(), "tau_star");
          const CartesianOutput<double> out = cartesian_impedance_torque(
              f, c, sc, to_vec2(theta, "theta"), to_vec2(theta_dot, "theta_dot"));
          py::dict d;
          d["tau_joint"] = from_vec2(out.tau_joint);
          d["force"] = from_vec2(out.force);
          d["special_case_active"] = out.special_case_active;
          d["force_limited"] = out.force_limited;
          return d;
        },
        py::arg("finger"), py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
        py::arg("theta"), py::arg("theta_dot"), py::arg("force_limit") = py::none(),
        py::arg("special_case") = true, py::arg("theta2_threshold") = 0.05,
        py::arg("tau_star") = 0.03,
        "Cartesian impedance: F = Kx (x_d - x) - Bx x_dot clamped per axis to force_limit (N), "
        "tau = J^T F, and tau_2 = tau_star while theta2 < theta2_threshold. Returns a dict with "
        "tau_joint (N m), force (N), special_case_active, force_limited.");
}

}  // namespace qdd::py_bind
