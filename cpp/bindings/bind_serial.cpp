// The serial client of one finger (qdd::serial::FingerLink) as _core.SerialFinger, with the
// protocol's sizes and the link exceptions. Link statuses become exceptions here, nowhere else:
// a refusal by the device is a DeviceRefusedError (a CommandRefusedError) whose message names
// the command (and the register) and the remedy; everything else is a LinkError subtype.
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "common.hpp"
#include "qdd/protocol.hpp"
#include "port/link_port.hpp"
#include "serial/finger_link.hpp"

namespace qdd::py_bind {

namespace {

namespace p = qdd::protocol;
using serial::FingerLink;
using serial::LinkStatus;

PyObject* g_link_error = nullptr;
PyObject* g_lost = nullptr;
PyObject* g_disconnected = nullptr;
PyObject* g_timeout = nullptr;
PyObject* g_version = nullptr;
PyObject* g_refused = nullptr;

StateView view_of(const serial::FingerSample& s) {
  StateView v;
  v.t = s.device_time;
  v.report = s.report;
  v.backend = record::kSerial;
  v.columns = record::serial_columns(s.columns);
  v.age = serial::now_seconds() - s.host_time;
  return v;
}

// A limit as the messages quote it: 60, 0.001 (not number_text's 60.0).
std::string short_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

py::dict recorder_dict(const record::FingerRecorder& r) {
  py::dict d;
  const auto rows = static_cast<py::ssize_t>(r.rows());
  Array t(rows);
  std::copy(r.time().begin(), r.time().end(), t.mutable_data());
  d["t"] = t;
  for (std::size_t k = 0; k < record::kColumnCount; ++k) {
    const record::ColumnInfo& c = record::columns()[k];
    if (!r.has(c.id)) continue;
    Array a = c.width == 1 ? Array(rows) : Array({rows, static_cast<py::ssize_t>(2)});
    const std::vector<double>& v = r.values(c.id);
    std::copy(v.begin(), v.end(), a.mutable_data());
    d[c.name] = a;
  }
  return d;
}

class SerialFinger {
 public:
  SerialFinger(const std::string& port, double baud, double timeout, double heartbeat,
               const py::object& telemetry_rate, std::uint32_t session_id, int retries,
               const py::object& config, const py::object& telemetry) {
    if (retries < 0 || retries > serial::kMaxRetries)
      throw py::value_error("retries: expected 0.." + std::to_string(serial::kMaxRetries) +
                            ", got " + std::to_string(retries));
    if (!(timeout > 0) || !(timeout <= serial::kMaxTimeout))
      throw py::value_error("timeout: expected more than 0 and at most " +
                            short_text(serial::kMaxTimeout) + " s (a bound on one answer), got " +
                            number_text(timeout));
    if (!serial::baud_supported(baud))
      throw py::value_error("baud: " + number_text(baud) + " is not a rate the port can be set "
                            "to; use " + serial::supported_bauds());
    serial::LinkOptions o;
    if (!telemetry_rate.is_none()) {
      const double r = telemetry_rate.cast<double>();
      if (!(r >= 0) || !std::isfinite(r))
        throw py::value_error("telemetry_rate: must be None (every impedance tick) or finite "
                              "and >= 0 (Hz)");
      o.telemetry_rate = r;
    }
    o.telemetry_columns = telemetry_mask(telemetry, "telemetry");
    o.baud = baud;
    o.timeout = timeout;
    o.heartbeat = heartbeat;
    o.retries = retries;
    o.session_id = session_id;
    HandConfig<double> cfg{};
    if (!config.is_none()) cfg = config.cast<HandConfig<double>>();
    check_config(cfg);
    const double watchdog = cfg.control.watchdog_timeout;
    static_assert(serial::kHeartbeatsPerWatchdog == 2.0, "the message below says half");
    if (!serial::heartbeat_fits(heartbeat, watchdog))  // one lost ping never trips the watchdog
      throw py::value_error("heartbeat: expected 0 (off) or " + short_text(serial::kMinHeartbeat) +
                            " s to half the watchdog period (control.watchdog_timeout / 2 = " +
                            number_text(watchdog / serial::kHeartbeatsPerWatchdog) + " s), got " +
                            number_text(heartbeat));
    std::string error;
    LinkStatus s;
    {
      py::gil_scoped_release release;
      s = link_.open(port, o, convert_config<float>(cfg), &error);
    }
    port_ = port;
    if (s == LinkStatus::kRefused) fail_telemetry(s, Status::kOk, "connect", error);
    if (s != LinkStatus::kOk) fail(s, Status::kOk, "connect", error);
    handshaken_ = true;
  }

  // "left finger (/dev/ttyUSB0)" once the device said who it is, else the port.
  std::string who() const {
    if (!handshaken_) return port_;
    const int id = link_.device().finger_id;
    return std::string(id == 0 ? "left" : id == 1 ? "right" : "finger " + std::to_string(id)) +
           " finger (" + port_ + ")";
  }

  [[noreturn]] void fail(LinkStatus s, Status st, const std::string& command,
                         const std::string& error) const {
    if (s == LinkStatus::kRefused) {
      serial::FingerSample last;
      const std::uint8_t faults = link_.latest(&last) ? last.report.faults : 0;
      const std::string msg = refusal_message(command, st, faults) + " [" + who() + "]";
      PyErr_SetString(g_refused, msg.c_str());
      throw py::error_already_set();
    }
    PyObject* type = g_link_error;
    switch (s) {
      case LinkStatus::kDisconnected: type = g_disconnected; break;
      case LinkStatus::kSilent: type = g_lost; break;
      case LinkStatus::kTimeout: type = g_timeout; break;
      case LinkStatus::kVersionMismatch: type = g_version; break;
      default: break;
    }
    const std::string msg = who() + ": " + command + ": " + error;
    PyErr_SetString(type, msg.c_str());
    throw py::error_already_set();
  }

  // A telemetry request refused: the link's sentence says why (a rate the line cannot carry
  // names the largest it carries), not only the status.
  [[noreturn]] void fail_telemetry(LinkStatus s, Status st, const std::string& command,
                                   const std::string& error) const {
    if (s != LinkStatus::kRefused) fail(s, st, command, error);
    // (at connect the link's sentence starts with the port already)
    const bool named = !port_.empty() && error.rfind(port_, 0) == 0;
    const std::string msg = command + ": refused: " + error + (named ? "" : " [" + who() + "]");
    PyErr_SetString(g_refused, msg.c_str());
    throw py::error_already_set();
  }

  // Raises FingerLostError / DisconnectedError when the finger is gone (see FingerLink::alive).
  void check_alive(const std::string& what) const {
    std::string why;
    const LinkStatus s = link_.alive(&why);
    if (s != LinkStatus::kOk) fail(s, Status::kOk, what, why);
  }

  // A wait on the link failed: the finger's loss is the cause when there is one.
  [[noreturn]] void fail_wait(LinkStatus s, const std::string& what) const {
    std::string why = serial::link_status_name(s);
    if (s == LinkStatus::kSilent || s == LinkStatus::kDisconnected) (void)link_.alive(&why);
    fail(s, Status::kOk, what, why);
  }

  // One command: waits for its answer (GIL released), raises on anything but kOk.
  int send(p::MsgType type, const std::uint8_t* payload, std::size_t n, const char* what) {
    Status st = Status::kOk;
    std::string error;
    std::uint16_t seq = 0;
    LinkStatus s;
    {
      py::gil_scoped_release release;
      s = link_.request(type, payload, n, nullptr, &st, &error, &seq);
    }
    if (s != LinkStatus::kOk) fail(s, st, what, error);
    return seq;
  }

  FingerLink link_;
  std::string port_;
  bool handshaken_ = false;
  port::LinkPort port{&link_, [this] { return who(); }};  //!< the finger's command port
  record::FingerRecorder last_recording_{record::kSerial};
};

}  // namespace

PyObject* device_refused_error() { return g_refused; }

PyObject* link_error_type(int failure) {
  switch (static_cast<port::Failure>(failure)) {
    case port::Failure::kLost: return g_lost;
    case port::Failure::kDisconnected: return g_disconnected;
    case port::Failure::kTimeout: return g_timeout;
    case port::Failure::kVersion: return g_version;
    case port::Failure::kRefused: return g_refused;
    default: return g_link_error;
  }
}

// long: one pybind11 registration, a .def (with its docstring) per bound method
void bind_serial(py::module_& m) {
  static py::exception<std::runtime_error> link_error(m, "LinkError", PyExc_ConnectionError);
  link_error.attr("__doc__") = "A serial-link failure.";
  g_link_error = link_error.ptr();
  // A finger that vanished (hang-up) or went silent (no telemetry for a watchdog period).
  static py::exception<std::runtime_error> lost(m, "FingerLostError", g_link_error);
  lost.attr("__doc__") = "A finger vanished (hang-up) or went silent: no telemetry for its "
                         "watchdog period.";
  g_lost = lost.ptr();
  static py::exception<std::runtime_error> disconnected(m, "DisconnectedError", g_lost);
  disconnected.attr("__doc__") = "The device went away (port closed or vanished).";
  g_disconnected = disconnected.ptr();
  {
    // A timeout is both a LinkError and a builtin TimeoutError.
    py::tuple bases = py::make_tuple(py::handle(g_link_error), py::handle(PyExc_TimeoutError));
    g_timeout = PyErr_NewExceptionWithDoc("qddhand._core.LinkTimeoutError",
                                          "No answer within the allowed time.", bases.ptr(),
                                          nullptr);
    m.attr("LinkTimeoutError") = py::handle(g_timeout);
  }
  static py::exception<std::runtime_error> version(m, "VersionMismatchError", g_link_error);
  version.attr("__doc__") = "The device speaks another protocol version.";
  g_version = version.ptr();
  {
    py::tuple bases = py::make_tuple(py::handle(g_link_error), py::handle(command_refused_error()));
    g_refused = PyErr_NewExceptionWithDoc(
        "qddhand._core.DeviceRefusedError",
        "The device refused a command (validation, mode or latched fault); the message names "
        "the command, the register for parameters, and the remedy.", bases.ptr(), nullptr);
    m.attr("DeviceRefusedError") = py::handle(g_refused);
  }

  m.attr("PROTOCOL_VERSION") = p::kProtocolVersion;
  m.def("config_hash", [](const HandConfig<double>& c) {
    return p::config_hash(convert_config<float>(c));
  }, py::arg("config"), "The protocol's fingerprint of a hand description (HelloReply's "
     "config_hash; docs/protocol.md).");
  m.def("telemetry_rate_for", [](double impedance_rate, double baud, const py::object& columns) {
    return serial::telemetry_rate_for(impedance_rate, baud, telemetry_mask(columns, "columns"));
  }, py::arg("impedance_rate"), py::arg("baud") = 921600.0, py::arg("columns") = py::none(),
        "The telemetry rate (Hz) 'every tick' asks for with these columns (None: the default "
        "set): every impedance tick when the line carries it, else every n-th tick for the "
        "smallest n that fits in 80 % of it.");
  m.def("telemetry_capacity", [](double baud, const py::object& columns) {
    return serial::telemetry_capacity(baud, telemetry_mask(columns, "columns"));
  }, py::arg("baud") = 921600.0, py::arg("columns") = py::none(),
        "Telemetry frames per second (Hz) 80 % of a line of this baud carries with these "
        "columns (None: the default set).");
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
     "One frame on the wire (0x00, COBS + CRC-16, 0x00), for tests and tools.");
  m.def("protocol_decode", [](const py::bytes& wire) {
    const std::string s = wire;
    std::size_t n = s.size(), at = 0;
    if (n > 0 && s[n - 1] == 0) --n;  // the delimiters are optional here
    if (n > 0 && s[0] == 0) at = 1;
    p::Frame f;
    throw_if_error(p::decode_frame(reinterpret_cast<const std::uint8_t*>(s.data()) + at, n - at,
                                   &f),
                   "wire");
    return py::make_tuple(static_cast<int>(f.type), static_cast<int>(f.seq),
                          py::bytes(reinterpret_cast<const char*>(f.payload), f.length));
  }, py::arg("wire"), "(type, seq, payload) of one frame; ValueError on a bad frame or CRC.");
  py::dict sizes;
  auto wire = [](std::size_t payload) { return p::wire_bytes(payload); };
  sizes["telemetry"] = wire(p::kDefaultTelemetrySize);
  sizes["telemetry_full"] = wire(p::kFullTelemetrySize);
  sizes["hello"] = wire(p::kHelloSize);
  sizes["set_param"] = wire(p::kParamSize);
  sizes["joint_impedance"] = wire(p::kJointSize);
  sizes["cartesian_impedance"] = wire(p::kCartesianSize);
  sizes["motor_currents"] = wire(p::kMotorCurrentsSize);
  sizes["ack"] = wire(p::kAckSize);
  sizes["ping"] = wire(0);
  sizes["trajectory_segment"] = wire(p::kSegmentSize);
  m.attr("PROTOCOL_WIRE_SIZES") = sizes;

  py::class_<SerialFinger>(m, "SerialFinger",
      "One finger over its serial port (real or virtual): handshake, commands acknowledged by "
      "the MCU, telemetry decoded into the finger's report in a reader thread, heartbeat for "
      "the MCU watchdog, the trajectory feeder (docs/protocol.md).")
      .def(py::init<const std::string&, double, double, double, const py::object&, std::uint32_t,
                    int, const py::object&, const py::object&>(),
           py::arg("port"), py::arg("baud") = 921600.0, py::arg("timeout") = 0.5,
           py::arg("heartbeat") = 0.02, py::arg("telemetry_rate") = py::none(),
           py::arg("session_id") = 0, py::arg("retries") = 10, py::arg("config") = py::none(),
           py::arg("telemetry") = py::none(),
           "telemetry_rate None: every impedance tick when the line carries the columns (follows "
           "control.impedance_rate), else every n-th tick; a rate the line cannot carry is "
           "refused. telemetry: column names (qddhand.core.TELEMETRY_COLUMNS; None: the default "
           "set). config: the hand description telemetry is rebuilt with (default: the thesis "
           "hand).")
      .def_property_readonly("port", [](const SerialFinger& f) { return f.port_; }, "The port path.")
      .def_property_readonly("finger_port", [](SerialFinger& f) -> port::FingerPort& {
             return f.port; }, py::return_value_policy::reference_internal,
           "The finger's command port (_core.FingerPort): every command goes through it.")
      .def_property_readonly("last_seq", [](const SerialFinger& f) { return f.port.last_seq(); },
                             "The seq of the last command sent through finger_port (wait_ack).")
      .def_property_readonly("connected", [](const SerialFinger& f) { return f.link_.connected(); },
                             "True while the link is up.")
      .def_property_readonly("device", [](const SerialFinger& f) {
        const p::HelloReply& r = f.link_.device();
        py::dict d;
        d["protocol_version"] = r.protocol_version;
        d["firmware_version"] = r.firmware_version;
        d["finger_id"] = r.finger_id;
        d["session_id"] = r.session_id;
        d["register_count"] = r.register_count;
        d["impedance_rate"] = r.impedance_rate;
        d["config_hash"] = r.config_hash;
        return d;
      }, "What the device reported in the handshake (versions, finger_id, session_id, "
         "register_count, impedance_rate, config_hash).")
      .def("set_config", [](SerialFinger& f, const HandConfig<double>& cfg) {
        check_config(cfg);
        throw_if_error(f.link_.set_config(convert_config<float>(cfg)), "config");
      }, py::arg("config"), "The hand description telemetry is rebuilt with.")
      .def_property_readonly("config", [](const SerialFinger& f) {
        return convert_config<double>(f.link_.config());
      }, "The description in use here (follows every applied set_param).")
      .def("calibration", [](SerialFinger& f) {
        Status st = Status::kOk;
        std::string error;
        p::Frame reply;
        LinkStatus s;
        {
          py::gil_scoped_release release;
          s = f.link_.request(p::MsgType::kGetCalibration, nullptr, 0, &reply, &st, &error);
        }
        if (s != LinkStatus::kOk) f.fail(s, st, "calibration", error);
        p::CalibrationResultMsg m;
        if (reply.type != p::MsgType::kCalibrationResult || !p::unpack(reply, &m))
          f.fail(LinkStatus::kBadReply, Status::kOk, "calibration", "malformed CalibrationResult");
        firmware::CalibrationReport r;
        r.state = static_cast<firmware::CalibrationState>(m.state);
        r.phase = static_cast<firmware::CalibrationPhase>(m.phase);
        r.error = static_cast<firmware::CalibrationError>(m.error);
        r.motor = m.motor;
        r.value = m.value;
        r.reference = m.reference;
        r.stored = m.stored != 0;
        r.record.steps = m.steps;
        r.record.motor[0] = m.motors[0];
        r.record.motor[1] = m.motors[1];
        py::dict d = calibration_dict(r);
        d["applied_steps"] = static_cast<int>(m.applied_steps);  // as app_calibration_dict
        return d;
      }, "The finger's calibration report (GetCalibration, docs/protocol.md; applied_steps: the "
         "record in use).")
      .def("set_telemetry", [](SerialFinger& f, const py::object& rate, const py::object& columns) {
        double r = serial::kTelemetryEveryTick;
        if (!rate.is_none()) {
          r = rate.cast<double>();
          if (!(r >= 0) || !std::isfinite(r))
            throw py::value_error("rate_hz: must be None (every impedance tick) or finite and "
                                  ">= 0 (Hz), got " + number_text(r));
        }
        const std::uint32_t mask =
            columns.is_none() ? f.link_.telemetry_columns() : telemetry_mask(columns, "columns");
        Status st = Status::kOk;
        std::string error;
        LinkStatus s;
        {
          py::gil_scoped_release release;
          s = f.link_.set_telemetry(r, mask, &st, &error);
        }
        if (s != LinkStatus::kOk) f.fail_telemetry(s, st, "set_telemetry", error);
      }, py::arg("rate_hz") = py::none(), py::arg("columns") = py::none(),
         "Asks for telemetry at rate_hz (None: every tick the line carries) with these columns "
         "(None: the ones in use). A rate the line cannot carry is refused (DeviceRefusedError "
         "naming the largest rate it carries).")
      .def_property_readonly("telemetry_rate", [](const SerialFinger& f) {
        return f.link_.telemetry_rate();
      }, "The telemetry rate the device was asked for (Hz; 0: off)")
      .def_property_readonly("telemetry_columns", [](const SerialFinger& f) {
        return telemetry_names(f.link_.telemetry_columns());
      }, "The telemetry columns this link carries (docs/protocol.md)")

      .def_property_readonly("feed_queued", [](const SerialFinger& f) { return f.link_.feed_queued(); },
                             "Path segments the feeder has not sent yet.")
      .def("device_stats", [](SerialFinger& f) {
        Status st = Status::kOk;
        std::string error;
        p::Frame reply;
        LinkStatus s;
        {
          py::gil_scoped_release release;
          s = f.link_.request(p::MsgType::kGetStats, nullptr, 0, &reply, &st, &error);
        }
        if (s != LinkStatus::kOk) f.fail(s, st, "device_stats", error);
        p::StatsMsg m;
        if (reply.type != p::MsgType::kStats || !p::unpack(reply, &m))
          f.fail(LinkStatus::kBadReply, Status::kOk, "device_stats", "malformed Stats reply");
        py::dict d;
        d["foc_rate"] = m.foc_rate;
        d["impedance_rate"] = m.impedance_rate;
        d["rx_ok"] = m.rx_ok;
        d["rx_bad"] = m.rx_bad;
        d["rx_rejected"] = m.rx_rejected;
        d["rx_duplicate"] = m.rx_duplicate;
        d["commands_applied"] = m.commands_applied;
        d["tx_dropped"] = m.tx_dropped;
        d["telemetry_sent"] = m.telemetry_sent;
        d["watchdog_trips"] = m.watchdog_trips;
        return d;
      }, "The MCU's achieved loop rates (Hz, measured on its clock over the last second) and "
         "its link and safety counters (GetStats, docs/protocol.md).")
      .def("ping", [](SerialFinger& f) {
        const double t0 = serial::now_seconds();
        f.send(p::MsgType::kPing, nullptr, 0, "ping");
        return serial::now_seconds() - t0;
      }, "Round trip of a ping (s).")
      .def("send_raw", [](SerialFinger& f, const py::bytes& data) {
        const std::string s = data;
        bool ok;
        {
          py::gil_scoped_release release;
          ok = f.link_.write_raw(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
        }
        if (!ok) f.fail(LinkStatus::kDisconnected, Status::kOk, "send_raw", "write failed");
      }, py::arg("data"), "Writes raw bytes (fault-injection tests).")
      .def("state", [](SerialFinger& f) -> py::object {
        f.check_alive("state");
        serial::FingerSample s;
        if (!f.link_.latest(&s)) return py::none();
        return py::cast(view_of(s));
      }, "The finger's state from the latest telemetry (FingerState, backend 'serial', t = "
         "device time, age = s since it arrived), None before the first frame. Raises "
         "FingerLostError when telemetry stopped for longer than stale_after (the watchdog "
         "period), DisconnectedError after a hang-up.")
      .def("last_state", [](SerialFinger& f) -> py::object {
        serial::FingerSample s;
        if (!f.link_.latest(&s)) return py::none();
        return py::cast(view_of(s));
      }, "The latest telemetry's state even when the finger is lost (post-mortem); None "
         "before the first frame.")
      .def("check", [](SerialFinger& f) { f.check_alive("check"); },
           "Raises FingerLostError / DisconnectedError when the finger is gone.")
      .def_property_readonly("lost", [](const SerialFinger& f) -> py::object {
        std::string why;
        if (f.link_.alive(&why) == LinkStatus::kOk) return py::none();
        return py::str(why);
      }, "None while the finger is there, else why it is lost (a sentence).")
      .def_property_readonly("stale_after", [](const SerialFinger& f) { return f.link_.stale_after(); },
                             "s without telemetry after which the finger counts as lost")
      .def_property_readonly("who", &SerialFinger::who, "'left finger (port)' or the port")
      .def("telemetry", [](SerialFinger& f) -> py::object {
        serial::FingerSample s;
        if (!f.link_.latest(&s)) return py::none();
        py::dict d;
        d["t"] = s.device_time;
        d["host_time"] = s.host_time;
        d["seq"] = s.seq;
        d["ack_seq"] = s.ack_seq;
        d["rx_ok"] = s.rx_ok;
        d["rx_bad"] = s.rx_bad;
        d["mode"] = static_cast<int>(s.report.mode);
        d["flags"] = static_cast<int>(s.report.flags);
        d["faults"] = static_cast<int>(s.report.faults);
        d["trajectory_free"] = static_cast<int>(s.report.trajectory_free);
        return d;
      }, "Raw fields of the latest telemetry frame: t, host_time, seq, ack_seq, rx_ok, rx_bad, "
         "mode, flags, faults, trajectory_free (bytes as ints; docs/protocol.md).")
      .def("wait_device_time", [](SerialFinger& f, double t, double timeout) {
        LinkStatus s;
        {
          py::gil_scoped_release release;
          s = f.link_.wait_device_time(t, timeout);
        }
        if (s != LinkStatus::kOk)
          f.fail_wait(s, "waiting for device time " + number_text(t) + " s");
      }, py::arg("t"), py::arg("timeout"), "Waits (timeout s) until the device clock passes t (s).")
      .def("wait_ack", [](SerialFinger& f, int seq, double timeout) {
        LinkStatus s;
        serial::FingerSample out;
        {
          py::gil_scoped_release release;
          s = f.link_.wait_ack_seq(static_cast<std::uint16_t>(seq), timeout, &out);
        }
        if (s != LinkStatus::kOk)
          f.fail_wait(s, "waiting for telemetry acknowledging seq " + std::to_string(seq));
        return view_of(out);
      }, py::arg("seq"), py::arg("timeout"),
         "Waits for telemetry whose ack_seq reached seq; returns that state.")
      .def("wait_applied", [](SerialFinger& f, double timeout) {
        LinkStatus s;
        {
          py::gil_scoped_release release;
          s = f.link_.wait_applied(timeout, nullptr);
        }
        if (s != LinkStatus::kOk) f.fail_wait(s, "waiting for telemetry showing the last command");
      }, py::arg("timeout"),
         "Waits until telemetry reflects every command this client had applied (causality for "
         "step()).")
      .def("start_recording", [](SerialFinger& f) { f.link_.start_recording(); },
           "Starts recording telemetry (the serial backend's columns).")
      .def("stop_recording", [](SerialFinger& f) {
        f.last_recording_ = f.link_.stop_recording();
        return recorder_dict(f.last_recording_);
      }, "Stops recording; {'t': device time, column: values} for the serial columns.")
      .def("set_heartbeat", [](SerialFinger& f, bool on) { f.link_.set_heartbeat(on); },
           py::arg("on"), "Turns the watchdog heartbeat on or off (off: fault-injection tests).")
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
        d["resends"] = s.resends;
        d["unmatched_replies"] = s.unmatched_replies;
        d["feed_sent"] = s.feed_sent;
        d["feed_refused"] = s.feed_refused;
        d["feed_underruns"] = s.feed_underruns;
        return d;
      }, "Link counters (bytes, frames, lost telemetry, re-sends, feeder).")
      .def("close", [](SerialFinger& f) {
        py::gil_scoped_release release;
        f.link_.close();
      }, "Sends idle (best effort) and closes the port.");

  m.def("serial_recording", [](SerialFinger& left, SerialFinger& right) {
    record::FingerRecorder rows[2];
    {
      py::gil_scoped_release nogil;  // the links' reader threads deliver the last frames
      serial::stop_recordings(left.link_, right.link_, rows);
    }
    left.last_recording_ = std::move(rows[0]);
    right.last_recording_ = std::move(rows[1]);
    return recording_dict(left.last_recording_, right.last_recording_);
  }, py::arg("left"), py::arg("right"),
     "Stops both fingers' recordings; the hand recording {'t', '<side>.t', '<side>.<column>'}.");
  m.def("serial_take_recording", [](SerialFinger& left, SerialFinger& right) {
    // As many rows from each as both hold: the rows are paired by arrival order, and a
    // finger's extra rows wait for the next take instead of being dropped.
    const std::size_t n = std::min(left.link_.recorded_rows(), right.link_.recorded_rows());
    record::FingerRecorder rows[2] = {left.link_.take_recording(n), right.link_.take_recording(n)};
    return recording_dict(rows[0], rows[1]);
  }, py::arg("left"), py::arg("right"),
     "Both fingers' rows since the last take (or start), as serial_recording gives them; "
     "recording goes on.");
}

}  // namespace qdd::py_bind
