// The serial client of one finger (qdd::serial::FingerLink) as _core.SerialFinger, with the
// protocol's sizes and the link exceptions. Link statuses become exceptions here, nowhere else.
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>

#include "common.hpp"
#include "qdd/protocol.hpp"
#include "serial/finger_link.hpp"

namespace qdd::py_bind {

namespace {

namespace p = qdd::protocol;
using serial::FingerLink;
using serial::LinkStatus;

PyObject* g_link_error = nullptr;
PyObject* g_disconnected = nullptr;
PyObject* g_timeout = nullptr;
PyObject* g_version = nullptr;
PyObject* g_refused = nullptr;

[[noreturn]] void raise_link(LinkStatus s, const std::string& what) {
  PyObject* type = g_link_error;
  switch (s) {
    case LinkStatus::kDisconnected: type = g_disconnected; break;
    case LinkStatus::kTimeout: type = g_timeout; break;
    case LinkStatus::kVersionMismatch: type = g_version; break;
    case LinkStatus::kRefused: type = g_refused; break;
    default: break;
  }
  PyErr_SetString(type, what.c_str());
  throw py::error_already_set();
}

void check(LinkStatus s, const std::string& what, const std::string& error) {
  if (s != LinkStatus::kOk) raise_link(s, what + ": " + error);
}

void put2(const Vec2d& v, float* out) {
  out[0] = static_cast<float>(v[0]);
  out[1] = static_cast<float>(v[1]);
}

p::CartesianImpedanceMsg cartesian_msg(const py::object& x_d, const py::object& k,
                                       const py::object& b, const py::object& f) {
  p::CartesianImpedanceMsg m;
  put2(to_vec2(x_d, "x_d"), m.x_d);
  put2(to_vec2(k, "stiffness"), m.stiffness);
  put2(to_vec2(b, "damping"), m.damping);
  put2(to_vec2(f, "force_limit"), m.force_limit);
  return m;
}

Array pair(const float* v) { return from_vec2(Vec2d(v[0], v[1])); }

py::dict sample_dict(const serial::TelemetrySample& s) {
  py::dict d;
  const p::Telemetry& t = s.t;
  d["t"] = s.device_time;
  d["host_time"] = s.host_time;
  d["q"] = pair(t.q);
  d["q_dot"] = pair(t.q_dot);
  d["theta"] = from_vec2(s.theta);
  d["theta_dot"] = from_vec2(s.theta_dot);
  d["x"] = from_vec2(s.x);
  d["x_dot"] = from_vec2(s.x_dot);
  d["i_q"] = pair(t.i_q);
  d["i_d"] = pair(t.i_d);
  d["tau_joint"] = pair(t.tau_joint);
  d["tau_motor"] = pair(t.tau_motor);
  d["temperature"] = pair(t.temperature);
  d["faults"] = static_cast<int>(t.faults);
  d["flags"] = static_cast<int>(t.flags);
  d["mode"] = static_cast<int>(t.mode);
  d["special_case_active"] = (t.flags & qdd::kReportSpecialCase) != 0;
  d["force_limited"] = (t.flags & qdd::kReportForceLimited) != 0;
  d["current_limited"] = (t.flags & qdd::kReportCurrentLimited) != 0;
  d["trigger_armed"] = (t.flags & qdd::kReportTriggerArmed) != 0;
  d["trigger_fired"] = (t.flags & qdd::kReportTriggerFired) != 0;
  d["trajectory_running"] = (t.flags & qdd::kReportTrajectory) != 0;
  d["ack_seq"] = static_cast<int>(t.ack_seq);
  d["rx_ok"] = static_cast<int>(t.rx_ok);
  d["rx_bad"] = static_cast<int>(t.rx_bad);
  d["seq"] = static_cast<int>(s.seq);
  return d;
}

py::dict record_dict(const std::vector<serial::TelemetrySample>& rows) {
  const py::ssize_t n = static_cast<py::ssize_t>(rows.size());
  auto vec = [&](auto get) {
    Array a({n, py::ssize_t(2)});
    double* o = a.mutable_data();
    for (py::ssize_t i = 0; i < n; ++i) {
      const Vec2d v = get(rows[static_cast<std::size_t>(i)]);
      o[2 * i] = v[0];
      o[2 * i + 1] = v[1];
    }
    return a;
  };
  auto f2 = [](const float* v) { return Vec2d(v[0], v[1]); };
  auto scalar = [&](auto get) {
    Array a({n});
    double* o = a.mutable_data();
    for (py::ssize_t i = 0; i < n; ++i) o[i] = get(rows[static_cast<std::size_t>(i)]);
    return a;
  };
  using S = serial::TelemetrySample;
  py::dict d;
  d["t"] = scalar([](const S& s) { return s.device_time; });
  d["host_time"] = scalar([](const S& s) { return s.host_time; });
  d["seq"] = scalar([](const S& s) { return double(s.seq); });
  d["q"] = vec([&](const S& s) { return f2(s.t.q); });
  d["q_dot"] = vec([&](const S& s) { return f2(s.t.q_dot); });
  d["theta"] = vec([](const S& s) { return s.theta; });
  d["theta_dot"] = vec([](const S& s) { return s.theta_dot; });
  d["x"] = vec([](const S& s) { return s.x; });
  d["x_dot"] = vec([](const S& s) { return s.x_dot; });
  d["i_q"] = vec([&](const S& s) { return f2(s.t.i_q); });
  d["i_d"] = vec([&](const S& s) { return f2(s.t.i_d); });
  d["tau_joint"] = vec([&](const S& s) { return f2(s.t.tau_joint); });
  d["tau_motor"] = vec([&](const S& s) { return f2(s.t.tau_motor); });
  d["temperature"] = vec([&](const S& s) { return f2(s.t.temperature); });
  d["desired"] = vec([](const S& s) { return s.desired; });
  d["desired_kind"] = scalar([](const S& s) { return double(s.desired_kind); });
  d["faults"] = scalar([](const S& s) { return double(s.t.faults); });
  d["flags"] = scalar([](const S& s) { return double(s.t.flags); });
  return d;
}

class SerialFinger {
 public:
  SerialFinger(const std::string& port, double baud, double timeout, double heartbeat,
               double telemetry_rate, std::uint32_t session_id, int retries) {
    if (retries < 0 || retries > 10) throw py::value_error("retries: expected 0..10");
    retries_ = retries;
    if (!(timeout > 0) || !std::isfinite(timeout))
      throw py::value_error("timeout: must be finite and > 0 (s)");
    if (!(telemetry_rate >= 0) || !std::isfinite(telemetry_rate))
      throw py::value_error("telemetry_rate: must be finite and >= 0 (Hz)");
    serial::LinkOptions o;
    o.baud = baud;
    o.timeout = timeout;
    o.heartbeat = heartbeat;
    o.telemetry_rate = telemetry_rate;
    o.session_id = session_id;
    std::string error;
    LinkStatus s;
    {
      py::gil_scoped_release release;
      s = link_.open(port, o, &error);
    }
    if (s != LinkStatus::kOk) raise_link(s, error);
    port_ = port;
  }

  // One request; an idempotent one (setpoints, gains, idle, parameters, clear) is re-sent
  // with a fresh seq when its answer times out (a frame lost on a noisy line), up to retries_.
  LinkStatus send(p::MsgType type, const std::uint8_t* payload, std::size_t n, p::Frame* reply,
                  Status* st, std::string* error, std::uint16_t* seq) {
    const bool idempotent = type != p::MsgType::kTrajAppend && type != p::MsgType::kArmTrigger &&
                            type != p::MsgType::kTrajStart;
    LinkStatus s = LinkStatus::kTimeout;
    py::gil_scoped_release release;
    for (int attempt = 0; attempt <= (idempotent ? retries_ : 0); ++attempt) {
      *seq = link_.next_seq();
      s = link_.request(type, payload, n, reply, st, error);
      if (s != LinkStatus::kTimeout) break;
    }
    return s;
  }

  template <class Msg>
  int command(p::MsgType type, const Msg& msg, const char* what, std::uint8_t kind = 0,
              const Vec2d* desired = nullptr) {
    std::uint8_t payload[p::kMaxPayload];
    p::Writer w(payload, sizeof(payload));
    msg.encode(w);
    p::Frame reply;
    Status st = Status::kOk;
    std::string error;
    std::uint16_t seq = 0;
    const LinkStatus s = send(type, payload, w.size(), &reply, &st, &error, &seq);
    check(s, port_ + ": " + what, error);
    if (desired) link_.note_desired(kind, *desired);
    return seq;
  }

  int empty(p::MsgType type, const char* what) {
    p::Frame reply;
    Status st = Status::kOk;
    std::string error;
    std::uint16_t seq = 0;
    const LinkStatus s = send(type, nullptr, 0, &reply, &st, &error, &seq);
    check(s, port_ + ": " + what, error);
    return seq;
  }

  float param(bool set, int reg, float value) {
    if (reg < 0 || reg > 0xFFFF) throw py::value_error("reg: out of range");
    std::uint8_t payload[p::kParamSize];
    p::Writer w(payload, sizeof(payload));
    p::ParamMsg m;
    m.reg = static_cast<std::uint16_t>(reg);
    m.value = value;
    m.encode(w, set);
    p::Frame reply;
    Status st = Status::kOk;
    std::string error;
    std::uint16_t seq = 0;
    const LinkStatus s = send(set ? p::MsgType::kSetParam : p::MsgType::kGetParam, payload,
                              w.size(), &reply, &st, &error, &seq);
    check(s, port_ + (set ? ": set_param " : ": get_param ") + std::to_string(reg), error);
    p::ParamMsg back;
    p::Reader r(reply.payload, reply.length);
    if (reply.type != p::MsgType::kParamValue || !back.decode(r, true) || !r.done())
      raise_link(LinkStatus::kBadReply, port_ + ": malformed parameter reply");
    return back.value;
  }

  FingerLink link_;
  std::string port_;
  int retries_ = 1;
};

}  // namespace

void bind_serial(py::module_& m) {
  static py::exception<std::runtime_error> link_error(m, "LinkError", PyExc_ConnectionError);
  g_link_error = link_error.ptr();
  static py::exception<std::runtime_error> disconnected(m, "DisconnectedError", g_link_error);
  g_disconnected = disconnected.ptr();
  {
    // A timeout is both a LinkError and a builtin TimeoutError.
    py::tuple bases = py::make_tuple(py::handle(g_link_error), py::handle(PyExc_TimeoutError));
    g_timeout = PyErr_NewException("qddhand._core.LinkTimeoutError", bases.ptr(), nullptr);
    m.attr("LinkTimeoutError") = py::handle(g_timeout);
  }
  static py::exception<std::runtime_error> version(m, "VersionMismatchError", g_link_error);
  g_version = version.ptr();
  {
    py::tuple bases = py::make_tuple(py::handle(g_link_error), py::handle(command_refused_error()));
    g_refused = PyErr_NewException("qddhand._core.DeviceRefusedError", bases.ptr(), nullptr);
    m.attr("DeviceRefusedError") = py::handle(g_refused);
  }

  m.attr("PROTOCOL_VERSION") = p::kProtocolVersion;
  m.def("protocol_encode", [](int type, int seq, const py::bytes& payload) {
    const std::string s = payload;
    if (type < 0 || type > 255) throw py::value_error("type: expected 0..255");
    if (seq < 0 || seq > 0xFFFF) throw py::value_error("seq: expected 0..65535");
    if (s.size() > p::kMaxPayload)
      throw py::value_error("payload: at most " + std::to_string(p::kMaxPayload) + " bytes");
    p::Frame f;
    f.type = static_cast<p::MsgType>(type);
    f.seq = static_cast<std::uint16_t>(seq);
    f.length = static_cast<std::uint8_t>(s.size());
    std::memcpy(f.payload, s.data(), s.size());
    std::uint8_t wire[p::kMaxWire];
    std::size_t n = 0;
    throw_if_error(p::encode_frame(f, wire, sizeof(wire), &n), "frame");
    return py::bytes(reinterpret_cast<const char*>(wire), n);
  }, py::arg("type"), py::arg("seq"), py::arg("payload"),
     "One frame on the wire (COBS + CRC-16 + 0x00 delimiter), for tests and tools.");
  m.def("protocol_decode", [](const py::bytes& wire) {
    const std::string s = wire;
    std::size_t n = s.size();
    if (n > 0 && s[n - 1] == 0) --n;  // the delimiter is optional here
    p::Frame f;
    throw_if_error(p::decode_frame(reinterpret_cast<const std::uint8_t*>(s.data()), n, &f),
                   "wire");
    return py::make_tuple(static_cast<int>(f.type), static_cast<int>(f.seq),
                          py::bytes(reinterpret_cast<const char*>(f.payload), f.length));
  }, py::arg("wire"), "(type, seq, payload) of one frame; ValueError on a bad frame or CRC.");
  py::dict sizes;
  auto wire = [](std::size_t payload) {
    // header + payload + CRC, COBS code byte (payloads < 254 B), delimiter
    return p::kHeaderSize + payload + p::kCrcSize + 1 + 1;
  };
  sizes["telemetry"] = wire(p::kTelemetrySize);
  sizes["joint_impedance"] = wire(p::kJointSize);
  sizes["cartesian_impedance"] = wire(p::kCartesianSize);
  sizes["ack"] = wire(p::kAckSize);
  sizes["ping"] = wire(0);
  sizes["trajectory_segment"] = wire(p::kSegmentSize);
  m.attr("PROTOCOL_WIRE_SIZES") = sizes;

  py::class_<SerialFinger>(m, "SerialFinger",
      "One finger over its serial port (real or virtual): handshake, commands acknowledged by "
      "the MCU, telemetry in a reader thread, heartbeat for the MCU watchdog.")
      .def(py::init<const std::string&, double, double, double, double, std::uint32_t, int>(),
           py::arg("port"), py::arg("baud") = 921600.0, py::arg("timeout") = 0.5,
           py::arg("heartbeat") = 0.05, py::arg("telemetry_rate") = 1000.0,
           py::arg("session_id") = 0, py::arg("retries") = 1)
      .def_property_readonly("port", [](const SerialFinger& f) { return f.port_; })
      .def_property_readonly("connected", [](const SerialFinger& f) { return f.link_.connected(); })
      .def_property_readonly("device", [](const SerialFinger& f) {
        const p::HelloReply& r = f.link_.device();
        py::dict d;
        d["protocol_version"] = r.protocol_version;
        d["firmware_version"] = r.firmware_version;
        d["finger_id"] = r.finger_id;
        d["session_id"] = r.session_id;
        d["register_count"] = r.register_count;
        d["impedance_rate"] = r.impedance_rate;
        return d;
      })
      .def("set_kinematics", [](SerialFinger& f, double n1, double n2, double l1, double l2) {
        Transmission<double> tr;
        Finger2R<double> fk;
        throw_if_error(Transmission<double>::create(n1, n2, &tr), "n1/n2");
        throw_if_error(Finger2R<double>::create(l1, l2, JointLimits<double>{}, &fk), "l1/l2");
        f.link_.set_kinematics(tr, fk);
      }, py::arg("n1"), py::arg("n2"), py::arg("l1"), py::arg("l2"))
      .def("joint_impedance", [](SerialFinger& f, const py::object& theta_d, const py::object& k,
                                 const py::object& b) {
        p::JointImpedanceMsg m;
        const Vec2d td = to_vec2(theta_d, "theta_d");
        put2(td, m.theta_d);
        put2(to_vec2(k, "stiffness"), m.stiffness);
        put2(to_vec2(b, "damping"), m.damping);
        return f.command(p::MsgType::kJointImpedance, m, "joint_impedance", 1, &td);
      }, py::arg("theta_d"), py::arg("stiffness"), py::arg("damping"),
         "Joint impedance (rad, N m/rad, N m s/rad); returns the command's seq.")
      .def("cartesian_impedance", [](SerialFinger& f, const py::object& x_d, const py::object& k,
                                     const py::object& b, const py::object& fl) {
        const p::CartesianImpedanceMsg m = cartesian_msg(x_d, k, b, fl);
        const Vec2d xd = to_vec2(x_d, "x_d");
        return f.command(p::MsgType::kCartesianImpedance, m, "cartesian_impedance", 2, &xd);
      }, py::arg("x_d"), py::arg("stiffness"), py::arg("damping"), py::arg("force_limit"),
         "Cartesian impedance (m, N/m, N s/m, N); returns the command's seq.")
      .def("idle", [](SerialFinger& f) {
        const int seq = f.empty(p::MsgType::kSetIdle, "idle");
        f.link_.note_desired(0, Vec2d(0, 0));
        return seq;
      })
      .def("arm_trigger", [](SerialFinger& f, double displacement, const py::object& x_d,
                             const py::object& k, const py::object& b, const py::object& fl) {
        p::ArmTriggerMsg m;
        m.displacement = static_cast<float>(displacement);
        m.then = cartesian_msg(x_d, k, b, fl);
        return f.command(p::MsgType::kArmTrigger, m, "arm_trigger");
      }, py::arg("displacement"), py::arg("x_d"), py::arg("stiffness"), py::arg("damping"),
         py::arg("force_limit"))
      .def("disarm_trigger", [](SerialFinger& f) {
        return f.empty(p::MsgType::kDisarmTrigger, "disarm_trigger");
      })
      .def("clear_faults", [](SerialFinger& f) {
        return f.empty(p::MsgType::kClearFaults, "clear_faults");
      })
      .def("set_telemetry", [](SerialFinger& f, double rate) {
        p::SetTelemetryMsg m;
        m.rate_hz = static_cast<float>(rate);
        return f.command(p::MsgType::kSetTelemetry, m, "set_telemetry");
      }, py::arg("rate_hz"))
      .def("get_param", [](SerialFinger& f, int reg) { return f.param(false, reg, 0.0f); },
           py::arg("reg"), "Reads register reg (index into HandConfig.fields()).")
      .def("set_param", [](SerialFinger& f, int reg, double value) {
        return f.param(true, reg, static_cast<float>(value));
      }, py::arg("reg"), py::arg("value"), "Writes register reg (idle mode only).")
      .def("trajectory_append", [](SerialFinger& f, const std::string& kind, double duration,
                                   const py::object& point, double radius, double angle0,
                                   double angle1) {
        p::TrajSegmentMsg m;
        if (kind == "hold") m.kind = static_cast<std::uint8_t>(p::SegmentKind::kHold);
        else if (kind == "line") m.kind = static_cast<std::uint8_t>(p::SegmentKind::kLine);
        else if (kind == "circle") m.kind = static_cast<std::uint8_t>(p::SegmentKind::kCircle);
        else throw py::value_error("kind: expected 'hold', 'line' or 'circle', got '" + kind + "'");
        m.duration = static_cast<float>(duration);
        put2(to_vec2(point, "point"), m.point);
        m.radius = static_cast<float>(radius);
        m.angle0 = static_cast<float>(angle0);
        m.angle1 = static_cast<float>(angle1);
        return f.command(p::MsgType::kTrajAppend, m, "trajectory_append");
      }, py::arg("kind"), py::arg("duration"), py::arg("point"), py::arg("radius") = 0.0,
         py::arg("angle0") = 0.0, py::arg("angle1") = 0.0)
      .def("trajectory_start", [](SerialFinger& f, const py::object& k, const py::object& b,
                                  const py::object& fl, bool loop) {
        p::TrajStartMsg m;
        put2(to_vec2(k, "stiffness"), m.stiffness);
        put2(to_vec2(b, "damping"), m.damping);
        put2(to_vec2(fl, "force_limit"), m.force_limit);
        m.loop = loop ? 1 : 0;
        return f.command(p::MsgType::kTrajStart, m, "trajectory_start");
      }, py::arg("stiffness"), py::arg("damping"), py::arg("force_limit"), py::arg("loop") = false)
      .def("trajectory_clear", [](SerialFinger& f) {
        return f.empty(p::MsgType::kTrajClear, "trajectory_clear");
      })
      .def("ping", [](SerialFinger& f) {
        const double t0 = serial::now_seconds();
        f.empty(p::MsgType::kPing, "ping");
        return serial::now_seconds() - t0;
      }, "Round trip of a ping (s).")
      .def("send_raw", [](SerialFinger& f, const py::bytes& data) {
        const std::string s = data;
        bool ok;
        {
          py::gil_scoped_release release;
          ok = f.link_.write_raw(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
        }
        if (!ok) raise_link(LinkStatus::kDisconnected, f.port_ + ": write failed");
      }, py::arg("data"), "Writes raw bytes (fault-injection tests).")
      .def("state", [](SerialFinger& f) -> py::object {
        serial::TelemetrySample s;
        if (!f.link_.latest(&s)) return py::none();
        return sample_dict(s);
      }, "Latest telemetry as a dict (None before the first frame).")
      .def("wait_device_time", [](SerialFinger& f, double t, double timeout) {
        LinkStatus s;
        {
          py::gil_scoped_release release;
          s = f.link_.wait_device_time(t, timeout);
        }
        check(s, f.port_ + ": waiting for device time " + std::to_string(t) + " s",
              serial::link_status_name(s));
      }, py::arg("t"), py::arg("timeout"))
      .def("wait_ack", [](SerialFinger& f, int seq, double timeout) {
        LinkStatus s;
        serial::TelemetrySample out;
        {
          py::gil_scoped_release release;
          s = f.link_.wait_ack_seq(static_cast<std::uint16_t>(seq), timeout, &out);
        }
        check(s, f.port_ + ": waiting for telemetry acknowledging seq " + std::to_string(seq),
              serial::link_status_name(s));
        return sample_dict(out);
      }, py::arg("seq"), py::arg("timeout"),
         "Waits for telemetry whose ack_seq reached seq; returns that telemetry.")
      .def("start_recording", [](SerialFinger& f) { f.link_.start_recording(); })
      .def("stop_recording", [](SerialFinger& f) { return record_dict(f.link_.stop_recording()); })
      .def("set_heartbeat", [](SerialFinger& f, bool on) { f.link_.set_heartbeat(on); },
           py::arg("on"))
      .def("stats", [](const SerialFinger& f) {
        const serial::LinkStats s = f.link_.stats();
        py::dict d;
        d["bytes_rx"] = s.bytes_rx;
        d["bytes_tx"] = s.bytes_tx;
        d["frames_rx"] = s.frames_rx;
        d["bad_frames"] = s.bad_frames;
        d["telemetry"] = s.telemetry;
        d["telemetry_lost"] = s.telemetry_lost;
        d["commands"] = s.commands;
        d["unmatched_replies"] = s.unmatched_replies;
        return d;
      })
      .def("close", [](SerialFinger& f) {
        py::gil_scoped_release release;
        f.link_.close();
      });
}

}  // namespace qdd::py_bind
