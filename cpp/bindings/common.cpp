#include "common.hpp"

#include <cmath>
#include <limits>

namespace qdd::py_bind {

std::string status_reason(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNotFinite: return "must be finite (got NaN or inf)";
    case Status::kNegative: return "must be >= 0";
    case Status::kNotPositive: return "must be > 0";
    case Status::kOutOfRange: return "is out of its allowed range";
    case Status::kUnreachable: return "is outside the finger's reach";
    case Status::kJointLimit: return "is reachable only outside the joint limits";
    case Status::kBufferTooSmall: return "buffer too small";
    case Status::kUnknownField: return "is not a known field";
    default: return status_name(s);
  }
}

void throw_if_error(Status s, const std::string& what) {
  if (s != Status::kOk) throw py::value_error(what + " " + status_reason(s));
}

Vec2d to_vec2(const py::object& obj, const char* name) {
  Array a = Array::ensure(obj);
  if (!a) throw py::type_error(std::string(name) + ": expected 2 floats");
  if (a.size() != 2 || a.ndim() > 1)
    throw py::value_error(std::string(name) + ": expected shape (2,), got " +
                          std::to_string(a.size()) + " values in " + std::to_string(a.ndim()) +
                          " dimension(s)");
  return Vec2d(a.data()[0], a.data()[1]);
}

std::string number_text(double v) { return py::repr(py::float_(v)).cast<std::string>(); }

float to_float32(double v, const char* name) {
  // A finite double beyond float32's range would reach the firmware as inf and be refused as
  // not_finite without a name; say which argument it was.
  if (std::isfinite(v) && std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max()))
    throw py::value_error(std::string(name) + ": " + number_text(v) +
                          " is outside the float32 range the firmware computes in "
                          "(|value| <= 3.4e38)");
  return static_cast<float>(v);
}

Vec2<float> vec2f(const py::handle& h, const char* name, bool pair) {
  if (Array::check_(h)) {
    const auto a = py::reinterpret_borrow<Array>(h);
    if (a.ndim() == 1 && a.shape(0) == 2)
      return Vec2<float>(to_float32(a.data()[0], name), to_float32(a.data()[1], name));
  }
  const py::object o = py::reinterpret_borrow<py::object>(h);
  const Vec2d v = pair ? pair_from(o, name) : to_vec2(o, name);
  return Vec2<float>(to_float32(v[0], name), to_float32(v[1], name));
}

namespace {
Vec2<float> limit_f(const py::handle& h) {
  const float inf = std::numeric_limits<float>::infinity();
  return h.is_none() ? Vec2<float>(inf, inf) : vec2f(h, "force_limit", true);
}
}  // namespace

JointImpedanceCommand<float> joint_command_f(const py::handle& theta_d, const py::handle& k,
                                             const py::handle& b) {
  JointImpedanceCommand<float> c;
  c.theta_d = vec2f(theta_d, "theta_d");
  c.stiffness = vec2f(k, "stiffness", true);
  c.damping = vec2f(b, "damping", true);
  return c;
}

CartesianImpedanceCommand<float> cartesian_command_f(const py::handle& x_d, const py::handle& k,
                                                     const py::handle& b, const py::handle& fl) {
  CartesianImpedanceCommand<float> c;
  c.x_d = vec2f(x_d, "x_d");
  c.stiffness = vec2f(k, "stiffness", true);
  c.damping = vec2f(b, "damping", true);
  c.force_limit = limit_f(fl);
  return c;
}

firmware::TrajectoryGains trajectory_gains_f(const py::handle& k, const py::handle& b,
                                             const py::handle& fl) {
  firmware::TrajectoryGains g;
  g.stiffness = vec2f(k, "stiffness", true);
  g.damping = vec2f(b, "damping", true);
  g.force_limit = limit_f(fl);
  return g;
}

std::vector<TrajectorySegment<float>> path_segments(const py::object& path) {
  Array a = Array::ensure(path);
  if (!a || a.ndim() != 2 || a.shape(1) != 7 || a.shape(0) == 0)
    throw py::value_error("path: expected an (N, 7) segment array (qddhand.paths), N >= 1");
  std::vector<TrajectorySegment<float>> out(static_cast<std::size_t>(a.shape(0)));
  const double* r = a.data();
  for (std::size_t i = 0; i < out.size(); ++i, r += 7) {
    const double kind = r[0];
    if (kind != 0.0 && kind != 1.0 && kind != 2.0)
      throw py::value_error("path: row " + std::to_string(i) + " has kind " + std::to_string(kind) +
                            "; expected 0 hold, 1 line, 2 circle");
    TrajectorySegment<float>& s = out[i];
    s.kind = static_cast<TrajectorySegmentKind>(static_cast<int>(kind));
    s.duration = static_cast<float>(r[1]);
    s.point = Vec2<float>(static_cast<float>(r[2]), static_cast<float>(r[3]));
    s.radius = static_cast<float>(r[4]);
    s.angle0 = static_cast<float>(r[5]);
    s.angle1 = static_cast<float>(r[6]);
    const Status st = s.check();
    if (st != Status::kOk)
      throw py::value_error("path: row " + std::to_string(i) + " " + status_reason(st));
  }
  return out;
}

std::uint16_t register_id(int reg) {
  std::size_t count = 0;
  config_fields<float>(&count);
  if (reg < 0 || static_cast<std::size_t>(reg) >= count)
    throw py::value_error("reg: expected a register id 0.." + std::to_string(count - 1) +
                          " (an index into HandConfig.field_names()), got " + std::to_string(reg));
  return static_cast<std::uint16_t>(reg);
}

Array from_vec2(const Vec2d& v) {
  Array out(2);
  out.mutable_data()[0] = v[0];
  out.mutable_data()[1] = v[1];
  return out;
}

Array from_mat2(const Mat2d& m) {
  Array out({2, 2});
  double* o = out.mutable_data();
  o[0] = m(0, 0);
  o[1] = m(0, 1);
  o[2] = m(1, 0);
  o[3] = m(1, 1);
  return out;
}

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

}  // namespace qdd::py_bind
