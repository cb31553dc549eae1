// The state and recording schema: qddhand's FingerState, the column table, fault names.
#include <pybind11/stl.h>

#include <algorithm>
#include <cstdio>
#include <deque>
#include <string>

#include "common.hpp"
#include "port/refusals.hpp"

namespace qdd::py_bind {

namespace {

using record::Backend;
using record::Column;
using record::ColumnInfo;

const char* backend_name(std::uint8_t b) {
  switch (b) {
    case record::kInternal: return "internal";
    case record::kMujoco: return "mujoco";
    case record::kSerial: return "serial";
    default: return "?";
  }
}

py::list backend_names(std::uint8_t mask) {
  py::list out;
  for (std::uint8_t b : {record::kInternal, record::kMujoco, record::kSerial})
    if (mask & b) out.append(backend_name(b));
  return out;
}

py::object column_object(const ColumnInfo& c, const double v[2]) {
  if (c.width == 1) return py::float_(v[0]);
  Array a(2);
  a.mutable_data()[0] = v[0];
  a.mutable_data()[1] = v[1];
  return std::move(a);
}

py::object state_column(const StateView& s, const ColumnInfo& c) {
  if ((s.columns & record::column_bit(c.id)) == 0)
    throw py::attribute_error(
        std::string(c.name) + ": the " + backend_name(s.backend) + " backend " +
        ((c.backends & s.backend) == 0
             ? "does not produce this column (docs/state.md)"
             : "does not carry this column in the telemetry it subscribed to: ask for it with "
               "Hand.connect(..., telemetry=[...]) (docs/protocol.md, telemetry columns)"));
  double v[2];
  record::column_values(c.id, s.report, &s.truth, v);
  return column_object(c, v);
}

py::list fault_name_list(std::uint8_t faults) {
  py::list out;
  for (const FaultName& f : kFaultNames)
    if (faults & f.bit) out.append(f.name);
  return out;
}

Array column_array(const std::vector<double>& v, std::size_t rows, int width) {
  Array a = width == 1 ? Array(static_cast<py::ssize_t>(rows))
                       : Array({static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(2)});
  std::copy(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(rows * width), a.mutable_data());
  return a;
}

PyObject* g_refused = nullptr;

// A float32 constant as its 6 significant digits (0.15f reads "0.15", not its double expansion).
std::string float_text(float v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", static_cast<double>(v));
  return buf;
}

}  // namespace

PyObject* command_refused_error() { return g_refused; }

std::string refusal_message(const std::string& command, Status s, std::uint8_t faults) {
  const port::Refusal* r = port::find_refusal(command.c_str(), s);
  std::string why = r ? r->before : "an argument " + status_reason(s);
  if (r != nullptr) {
    switch (r->detail) {
      case port::RefusalDetail::kNone: break;
      case port::RefusalDetail::kFaultNames: {
        char names[96];
        record::fault_names(faults, names, sizeof(names));
        why += names[0] ? names : "?";
        break;
      }
      case port::RefusalDetail::kJointLimitMargin: why += float_text(kJointLimitMargin); break;
      case port::RefusalDetail::kTrajectoryCapacity:
        why += std::to_string(firmware::kTrajectoryCapacity);
        break;
    }
    why += r->after;
  }
  return command + ": refused: " + status_name(s) + " (" + why + ")";
}

void check_command(const std::string& command, Status s, std::uint8_t faults) {
  if (s == Status::kOk) return;
  PyErr_SetString(g_refused, refusal_message(command, s, faults).c_str());
  throw py::error_already_set();
}

py::dict recording_dict(const record::FingerRecorder& left, const record::FingerRecorder& right) {
  const std::size_t rows = std::min(left.rows(), right.rows());
  py::dict d;
  d["t"] = column_array(left.time(), rows, 1);
  const record::FingerRecorder* recs[2] = {&left, &right};
  const char* sides[2] = {"left", "right"};
  const bool own_time = left.backend() == record::kSerial;
  for (int s = 0; s < 2; ++s) {
    if (own_time) d[(std::string(sides[s]) + ".t").c_str()] = column_array(recs[s]->time(), rows, 1);
    for (std::size_t k = 0; k < record::kColumnCount; ++k) {
      const ColumnInfo& c = record::columns()[k];
      if (!recs[s]->has(c.id)) continue;
      d[(std::string(sides[s]) + "." + c.name).c_str()] = column_array(recs[s]->values(c.id), rows, c.width);
    }
  }
  return d;
}

// long: one pybind11 registration, a .def (with its docstring) per bound function or class
void bind_record(py::module_& m) {
  g_refused = PyErr_NewException("qddhand._core.CommandRefusedError", PyExc_ValueError, nullptr);
  m.attr("CommandRefusedError") = py::handle(g_refused);
  py::list schema;
  for (std::size_t k = 0; k < record::kColumnCount; ++k) {
    const ColumnInfo& c = record::columns()[k];
    py::dict d;
    d["name"] = c.name;
    d["width"] = static_cast<int>(c.width);
    d["unit"] = c.unit;
    d["frame"] = c.frame;
    d["source"] = c.source == record::Source::kReport ? "report" : "truth";
    d["backends"] = backend_names(c.backends);
    // Over serial: the telemetry columns it travels in or is rebuilt from.
    d["telemetry"] = (c.backends & record::kSerial) ? telemetry_names(c.telemetry) : py::list();
    d["meaning"] = c.meaning;
    schema.append(d);
  }
  m.attr("SCHEMA") = py::tuple(schema);
  m.def("serial_columns", [](const py::object& telemetry) {
    py::list out;
    const record::ColumnSet set = record::serial_columns(telemetry_mask(telemetry, "telemetry"));
    for (std::size_t k = 0; k < record::kColumnCount; ++k)
      if (set & record::column_bit(record::columns()[k].id)) out.append(record::columns()[k].name);
    return out;
  }, py::arg("telemetry") = py::none(),
     "The state and recording columns a serial link produces with these telemetry columns "
     "(None: the default set): those whose telemetry columns are all carried.");

  py::dict faults;
  for (const FaultName& f : kFaultNames) {
    py::dict d;
    d["bit"] = static_cast<int>(f.bit);
    d["what"] = f.what;
    faults[f.name] = d;
  }
  m.attr("FAULTS") = faults;
  py::dict flags;  // telemetry's flag bits (qdd/report.hpp), named as the schema's columns
  for (const FlagName& f : kReportFlagNames) {
    py::dict d;
    d["bit"] = static_cast<int>(f.bit);
    d["what"] = f.what;
    flags[f.name] = d;
  }
  m.attr("REPORT_FLAGS") = flags;
  m.attr("JOINT_LIMIT_MARGIN") = static_cast<double>(kJointLimitMargin);
  m.def("fault_names", [](int bits) {
    if (bits < 0 || bits > 255) throw py::value_error("faults: expected a fault byte 0-255, got " + std::to_string(bits));
    return fault_name_list(static_cast<std::uint8_t>(bits));
  }, py::arg("faults"), "Names of the fault bits set in a faults value, e.g. ['watchdog'].");

  auto cls = py::class_<StateView>(m, "FingerState",
      "One finger's state after the latest impedance tick, the same on every backend: SI units, "
      "finger frame (docs/state.md lists every attribute, its unit and which backends produce "
      "it). Vectors are (2,) numpy arrays, flags floats 0/1.");
  cls.def_property_readonly("t", [](const StateView& s) { return s.t; }, "hand time (s)");
  cls.def_property_readonly("backend", [](const StateView& s) { return backend_name(s.backend); },
                            "which backend produced it: 'internal', 'mujoco' or 'serial'");
  cls.def_property_readonly("age", [](const StateView& s) { return s.age; },
                            "seconds since this report arrived (serial: the telemetry frame's "
                            "age when the state was read; 0 on simulators, whose report is "
                            "the current tick's)");
  cls.def_property_readonly("fault_names", [](const StateView& s) { return fault_name_list(s.report.faults); },
                            "names of the latched faults, e.g. ['watchdog']; [] when none");
  for (std::size_t k = 0; k < record::kColumnCount; ++k) {
    const ColumnInfo* c = &record::columns()[k];
    static std::deque<std::string> docs;  // pybind11 keeps the pointer
    docs.push_back(std::string(c->meaning) + (c->unit[0] ? std::string(" (") + c->unit + ")" : ""));
    cls.def_property_readonly(c->name, [c](const StateView& s) { return state_column(s, *c); },
                              docs.back().c_str());
  }
  cls.def("to_dict", [](const StateView& s) {
    py::dict d;
    d["t"] = s.t;
    for (std::size_t k = 0; k < record::kColumnCount; ++k) {
      const ColumnInfo& c = record::columns()[k];
      if (s.columns & record::column_bit(c.id)) d[c.name] = state_column(s, c);
    }
    return d;
  }, "Every column this state holds, as a dict (and 't').");
  cls.def("__repr__", [](const StateView& s) {
    return "<FingerState " + std::string(backend_name(s.backend)) + " t=" + std::to_string(s.t) +
           " mode=" + std::to_string(static_cast<int>(s.report.mode)) + ">";
  });
}

}  // namespace qdd::py_bind
