// Telemetry by the columns a client subscribed to, and the report it stands for: packed on the
// device, rebuilt on the host (qdd/protocol.hpp; the columns are the interface table's).
#include <cmath>
#include <limits>

#include "qdd/protocol.hpp"

namespace qdd::protocol {

namespace {

using C = TelemetryColumn;

bool has(std::uint32_t columns, C c) { return (columns & column_bit(c)) != 0; }

void put_pair(Writer& w, const TelemetryColumnInfo& info, const float* v) {
  for (int k = 0; k < 2; ++k) {
    switch (info.wire) {
      case Wire::kF32: w.f32(v[k]); break;
      case Wire::kI16: w.scaled(v[k], info.scale); break;
      case Wire::kU16: {
        const float c = v[k];
        w.u16(c >= 0.0f && c <= 65535.0f ? static_cast<std::uint16_t>(c) : 0);
        break;
      }
    }
  }
}

void get_pair(Reader& r, const TelemetryColumnInfo& info, float* v) {
  for (int k = 0; k < 2; ++k) {
    switch (info.wire) {
      case Wire::kF32: v[k] = r.f32(); break;
      case Wire::kI16: v[k] = r.scaled(info.scale); break;
      case Wire::kU16: v[k] = static_cast<float>(r.u16()); break;
    }
  }
}


void put_vec(const Vec2<float>& v, float* out) {
  out[0] = v[0];
  out[1] = v[1];
}
Vec2<float> get_vec(const float* v) { return Vec2<float>(v[0], v[1]); }

}  // namespace

void Telemetry::encode(Writer& w) const {
  w.u32(time_us);
  w.u16(ack_seq);
  w.u8(mode);
  w.u8(flags);
  w.u8(faults);
  w.u8(trajectory_free);
  w.u8(layout);
  for (std::size_t i = 0; i < kTelemetryColumnCount; ++i)
    if ((columns >> i) & 1u) put_pair(w, kTelemetryColumns[i], value[i]);
}

bool Telemetry::decode(Reader& r) {
  time_us = r.u32();
  ack_seq = r.u16();
  mode = r.u8();
  flags = r.u8();
  faults = r.u8();
  trajectory_free = r.u8();
  layout = r.u8();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < kTelemetryColumnCount; ++i) {
    if ((columns >> i) & 1u) {
      get_pair(r, kTelemetryColumns[i], value[i]);
    } else {
      value[i][0] = value[i][1] = nan;
    }
  }
  return r.ok() && mode <= static_cast<std::uint8_t>(ControlMode::kCurrent);
}

void telemetry_from_report(const FingerReport& rep, std::uint16_t ack_seq, Telemetry* t) {
  t->time_us = rep.time_us;
  t->ack_seq = ack_seq;
  t->mode = static_cast<std::uint8_t>(rep.mode);
  t->flags = rep.flags;
  t->faults = rep.faults;
  t->trajectory_free = rep.trajectory_free;
  for (std::size_t i = 0; i < kTelemetryColumnCount; ++i)
    if (const auto f = report_field(static_cast<TelemetryColumn>(i))) put_vec(rep.*f, t->value[i]);
  put_vec(rep.mode == ControlMode::kJoint ? rep.theta_desired : rep.x_desired,
          t->at(C::kDesired));
}

void report_from_telemetry(const Telemetry& t, const Transmission<float>& tr,
                           const Finger2R<float>& finger, FingerReport* rep) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Vec2<float> none(nan, nan);
  rep->time_us = t.time_us;
  rep->mode = static_cast<ControlMode>(t.mode);
  rep->flags = t.flags;
  rep->faults = t.faults;
  rep->trajectory_free = t.trajectory_free;
  // Every carried field as it came (NaN where the column is not subscribed: Telemetry::decode).
  for (std::size_t i = 0; i < kTelemetryColumnCount; ++i)
    if (const auto f = report_field(static_cast<TelemetryColumn>(i))) rep->*f = get_vec(t.value[i]);
  // What is an exact map of them, with the same core functions the firmware uses. A NaN input
  // gives NaN outputs, so a field rebuilt from a column not carried is NaN, never a guess.
  rep->theta = tr.joint_angles(rep->q);
  rep->theta_dot = tr.joint_velocities(rep->q_dot);
  rep->x = has(t.columns, C::kQ) ? finger.forward(rep->theta) : none;
  rep->x_dot = has(t.columns, C::kQ) && has(t.columns, C::kQDot)
                   ? Vec2<float>(finger.jacobian(rep->theta) * rep->theta_dot)
                   : none;
  rep->force = none;
  if (has(t.columns, C::kQ) && has(t.columns, C::kTauJoint))
    finger.tip_force(rep->theta, rep->tau_joint, &rep->force);
  const Vec2<float> desired = get_vec(t.at(C::kDesired));
  rep->theta_desired = rep->mode == ControlMode::kJoint ? desired : none;
  rep->x_desired = rep->mode == ControlMode::kCartesian ? desired : none;
  rep->thermal_budget = none;  // the host fills it from the temperature and its description
}

}  // namespace qdd::protocol
