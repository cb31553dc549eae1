// FOC maths: Clarke/Park and inverses, space-vector modulation, the PI current controller.
#include "common.hpp"

namespace qdd::py_bind {

namespace {

// Applies f to every row of an (..., n_in) array, producing (..., n_out).
template <int NIn, int NOut, class F>
Array map_rows(const py::object& obj, const char* name, F&& f) {
  Array a = Array::ensure(obj);
  if (!a) throw py::type_error(std::string(name) + ": expected an array of floats");
  if (a.ndim() < 1 || a.shape(a.ndim() - 1) != NIn)
    throw py::value_error(std::string(name) + ": expected a last axis of length " +
                          std::to_string(NIn));
  std::vector<py::ssize_t> shape(a.shape(), a.shape() + a.ndim());
  shape.back() = NOut;
  Array out(shape);
  const py::ssize_t rows = a.size() / NIn;
  for (py::ssize_t r = 0; r < rows; ++r) f(a.data() + NIn * r, out.mutable_data() + NOut * r, r);
  return out;
}

// theta_e broadcast: a scalar or one angle per row.
struct Angles {
  Array a;
  double at(py::ssize_t r) const { return a.size() == 1 ? a.data()[0] : a.data()[r]; }
};

Angles angles_for(const py::object& theta, py::ssize_t rows, const char* name) {
  Angles an{Array::ensure(theta)};
  if (!an.a) throw py::type_error(std::string(name) + ": expected float(s)");
  if (an.a.size() != 1 && an.a.size() != rows)
    throw py::value_error(std::string(name) + ": expected one angle or one per row (" +
                          std::to_string(rows) + ")");
  return an;
}

}  // namespace

// long: one pybind11 registration, a .def (with its docstring) per bound function or class
void bind_foc(py::module_& m) {
  m.def("clarke", [](const py::object& abc) {
        return map_rows<3, 2>(abc, "abc", [](const double* i, double* o, py::ssize_t) {
          const AlphaBeta<double> r = clarke(PhaseValues<double>{i[0], i[1], i[2]});
          o[0] = r.alpha; o[1] = r.beta; }); },
        py::arg("abc"),
        "Amplitude-invariant Clarke: (..., 3) phase values (a, b, c) -> (..., 2) (alpha, beta).");
  m.def("inverse_clarke", [](const py::object& ab) {
        return map_rows<2, 3>(ab, "alpha_beta", [](const double* i, double* o, py::ssize_t) {
          const PhaseValues<double> r = inverse_clarke(AlphaBeta<double>{i[0], i[1]});
          o[0] = r.a; o[1] = r.b; o[2] = r.c; }); },
        py::arg("alpha_beta"), "Inverse Clarke: (..., 2) -> (..., 3).");
  m.def("park", [](const py::object& ab, const py::object& theta_e) {
        Array a = Array::ensure(ab);
        if (!a) throw py::type_error("alpha_beta: expected an array of floats");
        const Angles an = angles_for(theta_e, a.size() / 2, "theta_e");
        return map_rows<2, 2>(a, "alpha_beta", [&](const double* i, double* o, py::ssize_t r) {
          const DirectQuadrature<double> v = park(AlphaBeta<double>{i[0], i[1]}, an.at(r));
          o[0] = v.d; o[1] = v.q; }); },
        py::arg("alpha_beta"), py::arg("theta_e"),
        "Park: (..., 2) (alpha, beta) and electrical angle(s) (rad) -> (..., 2) (d, q).");
  m.def("inverse_park", [](const py::object& dq, const py::object& theta_e) {
        Array a = Array::ensure(dq);
        if (!a) throw py::type_error("dq: expected an array of floats");
        const Angles an = angles_for(theta_e, a.size() / 2, "theta_e");
        return map_rows<2, 2>(a, "dq", [&](const double* i, double* o, py::ssize_t r) {
          const AlphaBeta<double> v = inverse_park(DirectQuadrature<double>{i[0], i[1]}, an.at(r));
          o[0] = v.alpha; o[1] = v.beta; }); },
        py::arg("dq"), py::arg("theta_e"), "Inverse Park: (..., 2) (d, q) -> (..., 2) (alpha, beta).");
  m.def("svpwm", [](const py::object& v_ab, double v_bus) {
        throw_if_error(check_positive(v_bus), "v_bus");
        return map_rows<2, 3>(v_ab, "v_alpha_beta", [&](const double* i, double* o, py::ssize_t) {
          PhaseValues<double> d;
          throw_if_error(svpwm(AlphaBeta<double>{i[0], i[1]}, v_bus, &d), "v_alpha_beta");
          o[0] = d.a; o[1] = d.b; o[2] = d.c; }); },
        py::arg("v_alpha_beta"), py::arg("v_bus"),
        "Space-vector modulation: (..., 2) voltage vectors (V) on a v_bus (V) bus -> (..., 3) "
        "duties in [0, 1]. Vectors beyond v_bus/sqrt(3) are scaled onto that circle.");
  m.def("phase_voltages", [](const py::object& duties, double v_bus) {
        throw_if_error(check_positive(v_bus), "v_bus");
        return map_rows<3, 3>(duties, "duties", [&](const double* i, double* o, py::ssize_t) {
          const PhaseValues<double> p = phase_voltages(PhaseValues<double>{i[0], i[1], i[2]}, v_bus);
          o[0] = p.a; o[1] = p.b; o[2] = p.c; }); },
        py::arg("duties"), py::arg("v_bus"), "Zero-sequence-free phase voltages (V) of duties.");
  m.def("svpwm_linear_limit", &svpwm_linear_limit<double>, py::arg("v_bus"),
        "Largest voltage vector (V) SVPWM makes without clipping: v_bus / sqrt(3).");

  struct PiController {
    PiConfig<double> config;
    PiState<double> state;
  };
  py::class_<PiController>(m, "PiController",
      "PI controller with output limit and conditional-integration anti-windup.")
      .def(py::init([](double kp, double ki, double limit) {
             PiController c;
             c.config = {kp, ki, limit};
             throw_if_error(check_non_negative(kp), "kp");
             throw_if_error(check_non_negative(ki), "ki");
             throw_if_error(check_positive(limit), "limit");
             return c;
           }), py::arg("kp"), py::arg("ki"), py::arg("limit"),
           "kp (>= 0), ki (>= 0, per second), limit (> 0): |output| <= limit.")
      .def("step", [](PiController& c, double error, double dt) {
        if (!is_finite(error)) throw_if_error(Status::kNotFinite, "error");
        throw_if_error(check_positive(dt), "dt");
        return pi_step(c.config, c.state, error, dt, c.config.limit); },
        py::arg("error"), py::arg("dt"), "One step; returns the limited output.")
      .def("reset", [](PiController& c) { c.state = {}; }, "Zeroes the integrator.")
      .def_property_readonly("integral", [](const PiController& c) { return c.state.integral; },
                             "The integral term (output units).")
      .def_property_readonly("kp", [](const PiController& c) { return c.config.kp; },
                             "Proportional gain (output per unit error).")
      .def_property_readonly("ki", [](const PiController& c) { return c.config.ki; },
                             "Integral gain (output per unit error per s).")
      .def_property_readonly("limit", [](const PiController& c) { return c.config.limit; },
                             "Output limit: |output| <= limit.")
      .def(py::pickle(  // gains, limit and the integrator: a pickled loop resumes where it was
          [](const PiController& c) {
            return py::make_tuple(c.config.kp, c.config.ki, c.config.limit, c.state.integral);
          },
          [](const py::tuple& st) {
            PiController c;
            c.config = {st[0].cast<double>(), st[1].cast<double>(), st[2].cast<double>()};
            throw_if_error(c.config.check(), "pickled PiController");
            c.state.integral = clamp_symmetric(st[3].cast<double>(), c.config.limit);
            return c;
          }));
}

}  // namespace qdd::py_bind
