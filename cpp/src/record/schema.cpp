#include "record/schema.hpp"

#include <cstring>

namespace qdd::record {

namespace {

constexpr std::uint8_t kAll = kAllBackends;
constexpr std::uint8_t kSim = kSimulated;
using C = Column;
using S = Source;
// The telemetry column bit a row's `telemetry` names.
#define T(column) protocol::column_bit(protocol::TelemetryColumn::column)

// Where each row's source puts it (QDD_STATE_COLUMNS).
#define QDD_SOURCE_report(field) S::kReport
#define QDD_SOURCE_flag(bit) S::kReport
#define QDD_SOURCE_header(field) S::kReport
#define QDD_SOURCE_truth(field) S::kTruth
#define QDD_STATE_ROW(id, name, width, unit, frame, source, backends, telemetry, meaning) \
  {C::id, #name, width, unit, frame, QDD_SOURCE_##source, backends, telemetry, meaning},

// The schema. Meaning, unit and frame are what users read in docs/state.md.
constexpr ColumnInfo kColumns[] = {QDD_STATE_COLUMNS(QDD_STATE_ROW)};
#undef QDD_STATE_ROW
static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "one row per Column");

constexpr bool in_order() {
  for (std::size_t i = 0; i < kColumnCount; ++i)
    if (static_cast<std::size_t>(kColumns[i].id) != i) return false;
  return true;
}
static_assert(in_order(), "kColumns is in Column order");

void put(const Vec2<float>& v, double out[2]) {
  out[0] = static_cast<double>(v[0]);
  out[1] = static_cast<double>(v[1]);
}
void put(const Vec2<double>& v, double out[2]) {
  out[0] = v[0];
  out[1] = v[1];
}
void flag(const FingerReport& r, std::uint8_t bit, double out[2]) {
  out[0] = (r.flags & bit) != 0 ? 1.0 : 0.0;
}

}  // namespace

const ColumnInfo* columns() { return kColumns; }

ColumnSet serial_columns(std::uint32_t telemetry) {
  ColumnSet out = 0;
  for (const ColumnInfo& c : kColumns)
    if ((c.backends & kSerial) != 0 && (c.telemetry & ~telemetry) == 0) out |= column_bit(c.id);
  return out;
}

namespace {
constexpr ColumnSet columns_of(std::uint8_t backend) {
  ColumnSet out = 0;
  for (const ColumnInfo& c : kColumns)
    if ((c.backends & backend) != 0) out |= column_bit(c.id);
  return out;
}
// Every state view and recorder asks for these: computed once, at compile time.
constexpr ColumnSet kInternalColumns = columns_of(kInternal);
constexpr ColumnSet kMujocoColumns = columns_of(kMujoco);
}  // namespace

ColumnSet backend_columns(std::uint8_t backend) {
  if (backend == kInternal) return kInternalColumns;
  if (backend == kMujoco) return kMujocoColumns;
  if (backend == kSerial) return serial_columns(protocol::kAllTelemetryColumns);
  return columns_of(backend);
}

// One row's value, by its source.
#define QDD_VALUE_report(field) return put(r.field, out);
#define QDD_VALUE_flag(bit) return flag(r, bit, out);
#define QDD_VALUE_header(field) \
  out[0] = static_cast<double>(r.field); \
  return;
#define QDD_VALUE_truth(field) \
  if (t == nullptr) {          \
    out[0] = out[1] = 0.0;     \
    return;                    \
  }                            \
  return put(t->field, out);
#define QDD_STATE_VALUE(id, name, width, unit, frame, source, backends, telemetry, meaning) \
  case C::id: {                                                                             \
    QDD_VALUE_##source                                                                      \
  }

void column_values(Column c, const FingerReport& r, const PlantTruth* t, double out[2]) {
  switch (c) {
    QDD_STATE_COLUMNS(QDD_STATE_VALUE)
    case C::kCount: break;
  }
  out[0] = out[1] = 0.0;
}
#undef QDD_STATE_VALUE

void fault_names(std::uint8_t faults, char* out, std::size_t cap) {
  if (cap == 0) return;
  out[0] = '\0';
  std::size_t used = 0;
  for (const FaultName& f : kFaultNames) {
    if ((faults & f.bit) == 0) continue;
    const char* parts[2] = {used ? ", " : "", f.name};
    for (const char* p : parts)
      for (; *p != '\0' && used + 1 < cap; ++p) out[used++] = *p;
  }
  out[used] = '\0';
}

}  // namespace qdd::record
