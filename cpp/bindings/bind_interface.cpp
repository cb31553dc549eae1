// The interface table (qdd/interface.hpp) as Python data: qddhand.core.MESSAGES and
// TELEMETRY_COLUMNS, which docs/protocol.md's generated tables and the client's column names
// come from. Bindings only map: every value here is the table's.
#include <pybind11/stl.h>

#include "common.hpp"
#include "qdd/protocol.hpp"

namespace qdd::py_bind {

namespace p = qdd::protocol;

namespace {

const char* wire_name(p::Wire w) {
  switch (w) {
    case p::Wire::kF32: return "f32";
    case p::Wire::kI16: return "i16";
    case p::Wire::kU16: return "u16";
  }
  return "?";
}


py::list field_list(const p::FieldInfo* fields, std::size_t count) {
  py::list out;
  for (std::size_t f = 0; f < count; ++f) {
    const p::FieldInfo& fi = fields[f];
    py::dict fd;
    fd["name"] = fi.name;
    fd["type"] = fi.type;
    fd["count"] = static_cast<int>(fi.count);
    fd["bytes"] = static_cast<int>(fi.bytes);
    fd["unit"] = fi.unit;
    fd["bound"] = p::bound_name(fi.bound);
    fd["meaning"] = fi.meaning;
    fd["fields"] = field_list(fi.nested, fi.nested_count);
    out.append(fd);
  }
  return out;
}

py::list rule_names(std::uint8_t rules) {
  py::list out;
  if (rules & p::kNeedsSession) out.append("needs_session");
  if (rules & p::kReadOnly) out.append("read_only");
  if (rules & p::kEndsTrajectory) out.append("ends_trajectory");
  if (rules & p::kVariable) out.append("variable_length");
  if (rules & p::kFromDevice) out.append("from_device");
  return out;
}

}  // namespace

std::uint32_t telemetry_mask(const py::object& columns, const char* name) {
  if (columns.is_none()) return p::kDefaultTelemetryColumns;
  if (py::isinstance<py::str>(columns))
    throw py::type_error(std::string(name) + ": expected a list of telemetry column names, got "
                         "one string");
  std::uint32_t mask = 0;
  for (const py::handle& h : columns) {
    if (!py::isinstance<py::str>(h))
      throw py::type_error(std::string(name) + ": expected column names (str), got " +
                           std::string(py::str(py::type::of(h).attr("__name__"))));
    const std::string n = h.cast<std::string>();
    std::size_t i = 0;
    while (i < p::kTelemetryColumnCount && n != p::kTelemetryColumns[i].name) ++i;
    if (i == p::kTelemetryColumnCount) {
      std::string known;
      for (const p::TelemetryColumnInfo& c : p::kTelemetryColumns)
        known += (known.empty() ? "" : ", ") + std::string(c.name);
      throw py::value_error(std::string(name) + ": unknown telemetry column '" + n +
                            "'; the columns are " + known + " (docs/protocol.md)");
    }
    mask |= 1u << i;
  }
  return mask;
}

py::list telemetry_names(std::uint32_t mask) {
  py::list out;
  for (std::size_t i = 0; i < p::kTelemetryColumnCount; ++i)
    if ((mask >> i) & 1u) out.append(p::kTelemetryColumns[i].name);
  return out;
}

void bind_interface(py::module_& m) {
  py::list messages;
  std::size_t n = 0;
  const p::MessageInfo* rows = p::messages(&n);
  for (std::size_t k = 0; k < n; ++k) {
    const p::MessageInfo& r = rows[k];
    py::dict d;
    d["name"] = r.name;
    d["id"] = static_cast<int>(r.type);
    d["payload"] = r.payload;
    d["size"] = r.size;
    const p::MessageInfo* answer = p::message_info(r.answer);
    d["answer"] = answer == nullptr ? py::object(py::none()) : py::object(py::str(answer->name));
    d["rules"] = rule_names(r.rules);
    d["meaning"] = r.meaning;
    d["fields"] = field_list(r.fields, r.field_count);
    messages.append(d);
  }
  m.attr("MESSAGES") = py::tuple(messages);

  py::list columns;
  for (std::size_t i = 0; i < p::kTelemetryColumnCount; ++i) {
    const p::TelemetryColumnInfo& c = p::kTelemetryColumns[i];
    py::dict d;
    d["name"] = c.name;
    d["bit"] = static_cast<int>(i);
    d["wire"] = wire_name(c.wire);
    d["scale"] = static_cast<double>(c.scale);
    d["bytes"] = static_cast<int>(p::wire_pair_bytes(c.wire));
    d["unit"] = c.unit;
    d["frame"] = c.frame;
    d["default"] = c.in_default;
    d["meaning"] = c.meaning;
    columns.append(d);
  }
  m.attr("TELEMETRY_COLUMNS") = py::tuple(columns);
  m.attr("TELEMETRY_HEADER_SIZE") = p::kTelemetryHeaderSize;
  m.attr("DEFAULT_TELEMETRY") = telemetry_names(p::kDefaultTelemetryColumns);
  m.def("telemetry_payload_size", [](const py::object& columns) {
    return p::telemetry_payload_size(telemetry_mask(columns, "columns"));
  }, py::arg("columns") = py::none(),
     "Payload bytes of a telemetry frame with these columns (None: the default set).");
  m.def("wire_bytes", &p::wire_bytes, py::arg("payload"),
        "Bytes one frame of this payload takes on the wire at most (COBS, CRC, delimiters).");
}

}  // namespace qdd::py_bind
