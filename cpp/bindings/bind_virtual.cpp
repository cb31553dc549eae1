// The virtual hand (firmware app over the simulated plant behind two ptys) as _core.VirtualHand.
#include <pybind11/stl.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "common.hpp"
#include "virtual_hand.hpp"

namespace qdd::py_bind {

namespace {

using virtual_hand::VirtualHand;
using virtual_hand::VirtualOptions;
using virtual_hand::VirtualOptionRange;
using virtual_hand::find_virtual_option_range;

// v when it lies within option `name`'s range (kVirtualOptionRanges), else ValueError.
double checked(double v, const char* name) {
  const VirtualOptionRange* r = find_virtual_option_range(name);
  if (r == nullptr) throw std::logic_error(std::string("no range for option ") + name);
  if (!std::isfinite(v) || v < r->lo || v > r->hi)
    throw py::value_error(std::string(name) + ": must be within [" + number_text(r->lo) + ", " +
                          number_text(r->hi) + "], got " + number_text(v));
  return v;
}

int side_index(const py::object& side) {
  if (py::isinstance<py::str>(side)) {
    const std::string s = side.cast<std::string>();
    if (s == "left") return 0;
    if (s == "right") return 1;
  } else if (py::isinstance<py::int_>(side)) {
    const int i = side.cast<int>();
    if (i == 0 || i == 1) return i;
  }
  throw py::value_error("side: expected 'left', 'right', 0 or 1");
}

}  // namespace

// long: one pybind11 registration, a .def (with its docstring) per bound function or class
void bind_virtual(py::module_& m) {
  py::class_<VirtualHand>(m, "VirtualHand",
      "Both fingers' firmware running here on the simulated plant, one pseudo-terminal per "
      "finger, bytes paced to the baud rate; start() then connect to ports().")
      .def(py::init([](const HandConfig<double>& config, double baud, double latency,
                       double drop_rate, double corrupt_rate, double realtime_factor,
                       std::uint64_t seed, bool gravity, const py::object& truth,
                       const std::string& calibration_file) {
        check_config(config);
        const char* bad = nullptr;
        VirtualOptions o;
        o.baud = checked(baud, "baud");
        o.latency = checked(latency, "latency");
        o.drop_rate = checked(drop_rate, "drop_rate");
        o.corrupt_rate = checked(corrupt_rate, "corrupt_rate");
        o.realtime_factor = checked(realtime_factor, "realtime_factor");
        o.seed = seed;
        o.plant.gravity = gravity;
        if (!truth.is_none()) {
          o.truth = truth.cast<const sim::HandTruth&>();
          const Status ts = sim::validate_truth(o.truth, &bad);
          if (ts != Status::kOk)
            throw py::value_error(std::string("truth: ") + (bad ? bad : "?") + ": " +
                                  status_reason(ts));
          o.has_truth = true;
        }
        o.calibration_file = calibration_file;
        return std::make_unique<VirtualHand>(config, o);
      }), py::arg("config"), py::arg("baud") = 921600.0, py::arg("latency") = 0.0,
          py::arg("drop_rate") = 0.0, py::arg("corrupt_rate") = 0.0,
          py::arg("realtime_factor") = 1.0, py::arg("seed") = 1, py::arg("gravity") = true,
          py::arg("truth") = py::none(), py::arg("calibration_file") = std::string())
      .def("start", [](VirtualHand& h) {
        std::string error;
        if (!h.start(&error)) throw py::value_error("virtual hand: " + error);
      }, "Starts both fingers.")
      .def("stop", [](VirtualHand& h) {
        py::gil_scoped_release release;
        h.stop();
      }, "Stops both fingers and closes the ptys (a client sees the device vanish).")
      .def("ports", [](const VirtualHand& h) { return py::make_tuple(h.port(0), h.port(1)); },
           "(left, right) pseudo-terminal paths.")
      .def_property_readonly("running", &VirtualHand::running, "True between start() and stop().")
      .def("set_external_force", [](VirtualHand& h, const py::object& side, const py::object& f) {
        h.set_external_force(side_index(side), to_vec2(f, "force"));
      }, py::arg("side"), py::arg("force"), "External fingertip force (N, finger frame).")
      .def("stats", [](const VirtualHand& h, const py::object& side) {
        const virtual_hand::VirtualStats s = h.stats(side_index(side));
        py::dict d;
        d["rx_ok"] = s.app.rx_ok;
        d["rx_bad_crc"] = s.app.rx_bad_crc;
        d["rx_bad_frame"] = s.app.rx_bad_frame;
        d["rx_bad_payload"] = s.app.rx_bad_payload;
        d["rx_rejected"] = s.app.rx_rejected;
        d["commands_applied"] = s.app.commands_applied;
        d["tx_dropped"] = s.app.tx_dropped;
        d["telemetry_sent"] = s.app.telemetry_sent;
        d["watchdog_trips"] = s.app.watchdog_trips;
        d["rx_duplicate"] = s.app.rx_duplicate;
        d["bytes_to_host"] = s.bytes_to_host;
        d["bytes_from_host"] = s.bytes_from_host;
        d["bytes_dropped"] = s.bytes_dropped;
        d["bytes_corrupted"] = s.bytes_corrupted;
        d["late_periods"] = s.late_periods;
        d["time"] = s.time;
        d["firmware_faults"] = s.firmware_faults;
        d["controller_faults"] = s.controller_faults;
        d["mode"] = s.mode;
        d["theta"] = from_vec2(Vec2d(s.theta[0], s.theta[1]));
        d["calibration"] = calibration_dict(s.calibration);
        return d;
      }, py::arg("side"), "Firmware and link counters of one finger, and its true joint angles.");
}

}  // namespace qdd::py_bind
