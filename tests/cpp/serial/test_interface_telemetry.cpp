// Tests derived from the interface table's telemetry columns (qdd/interface.hpp) and the state
// schema (record/schema.hpp), issue 22; the message rows are test_interface.cpp's:
//  - telemetry: every column set round-trips within half a count, sizes, the default set's rate;
//  - the serial schema: a column is produced exactly when the telemetry columns it needs are.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "finger_app.hpp"
#include "qdd/controller.hpp"
#include "qdd/protocol.hpp"
#include "record/schema.hpp"
#include "serial/finger_link.hpp"

namespace p = qdd::protocol;
using qdd::Status;
using qdd::Vec2;
using qdd::firmware::FingerApp;
using TC = p::TelemetryColumn;
using Bytes = std::vector<std::uint8_t>;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// ---- Telemetry helpers -----------------------------------------------------------------------


// Column sets: default, all, each single column, and random masks (fixed seed).
std::vector<std::uint32_t> column_sets() {
  std::vector<std::uint32_t> sets = {p::kDefaultTelemetryColumns, p::kAllTelemetryColumns, 0u};
  for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) sets.push_back(1u << c);
  std::mt19937 rng(22);
  for (int k = 0; k < 64; ++k) sets.push_back(static_cast<std::uint32_t>(rng()) & p::kAllTelemetryColumns);
  return sets;
}

// A finite report at a regular pose (theta = (1.0, 0.8)), every field a distinct value.
qdd::FingerReport finite_report(qdd::ControlMode mode) {
  const qdd::HandConfig<float> cfg{};
  qdd::Transmission<float> tr;
  EXPECT_EQ(qdd::Transmission<float>::create(cfg.transmission.n1, cfg.transmission.n2, &tr),
            Status::kOk);
  qdd::FingerReport r;
  r.time_us = 123456;
  r.mode = mode;
  r.flags = 0x05;
  r.trajectory_free = 7;
  r.q = tr.motor_angles(Vec2<float>(1.0f, 0.8f));
  r.q_dot = Vec2<float>(0.3f, -0.2f);
  r.i_q = Vec2<float>(1.2f, -0.7f);
  r.i_d = Vec2<float>(0.05f, -0.04f);
  r.iq_ref = Vec2<float>(1.3f, -0.8f);
  r.u_q = Vec2<float>(2.1f, -1.6f);
  r.u_d = Vec2<float>(0.2f, -0.1f);
  r.tau_joint_desired = Vec2<float>(0.06f, -0.05f);
  r.tau_joint = Vec2<float>(0.05f, -0.03f);
  r.tau_motor = Vec2<float>(0.011f, -0.009f);
  r.temperature = Vec2<float>(80.0f, 81.5f);
  r.force_command = Vec2<float>(0.4f, -0.3f);
  r.theta_desired = Vec2<float>(1.05f, 0.75f);
  r.x_desired = Vec2<float>(0.05f, 0.07f);
  return r;
}

}  // namespace

// ---- Telemetry --------------------------------------------------------------------------------

TEST(InterfaceTelemetry, EveryColumnSetRoundTripsWithinHalfACount) {
  for (std::uint32_t columns : column_sets()) {
    SCOPED_TRACE("columns 0x" + std::to_string(columns));
    for (qdd::ControlMode mode : {qdd::ControlMode::kJoint, qdd::ControlMode::kCartesian}) {
      // Distinct finite values, a fraction of a count off the grid of the scaled columns.
      qdd::FingerReport r = finite_report(mode);
      for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
        if (p::report_field(static_cast<TC>(c)) == nullptr) continue;
        const float scale = p::kTelemetryColumns[c].scale;
        for (int k = 0; k < 2; ++k) {
          const float counts = static_cast<float>(100 + 37 * static_cast<int>(c) + 13 * k) + 0.3f;
          (r.*p::report_field(static_cast<TC>(c)))[k] =
              p::kTelemetryColumns[c].wire == p::Wire::kF32 ? 0.25f * counts : counts * scale;
        }
      }
      p::Telemetry t;
      p::telemetry_from_report(r, 0x1234, &t);
      t.columns = columns;
      t.layout = 0x5A;
      t.at(TC::kLink)[0] = 4321.0f;
      t.at(TC::kLink)[1] = 17.0f;
      p::Frame f;
      ASSERT_TRUE(p::pack(p::MsgType::kTelemetry, 1, t, &f));
      EXPECT_EQ(f.length, p::telemetry_payload_size(columns));
      EXPECT_EQ(f.payload[10], 0x5A) << "the layout tag at payload offset 10";
      p::Telemetry back;
      back.columns = columns;
      ASSERT_TRUE(p::unpack(f, &back));
      EXPECT_EQ(back.time_us, t.time_us);
      EXPECT_EQ(back.ack_seq, t.ack_seq);
      EXPECT_EQ(back.mode, t.mode);
      EXPECT_EQ(back.flags, t.flags);
      EXPECT_EQ(back.trajectory_free, t.trajectory_free);
      EXPECT_EQ(back.layout, t.layout);
      for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
        const p::TelemetryColumnInfo& info = p::kTelemetryColumns[c];
        for (int k = 0; k < 2; ++k) {
          if (((columns >> c) & 1u) == 0) {
            EXPECT_TRUE(std::isnan(back.value[c][k])) << info.name << " not carried";
            continue;
          }
          ASSERT_TRUE(std::isfinite(t.value[c][k])) << info.name;
          const float tol = info.wire == p::Wire::kI16 ? 0.5f * info.scale * (1.0f + 1e-4f) : 0.0f;
          EXPECT_LE(std::fabs(back.value[c][k] - t.value[c][k]), tol) << info.name << "[" << k << "]";
        }
      }
      // Exactly its size: one byte more or less does not decode.
      for (int d : {-1, 1}) {
        p::Frame g = f;
        g.length = static_cast<std::uint8_t>(f.length + d);
        p::Telemetry x;
        x.columns = columns;
        EXPECT_FALSE(p::unpack(g, &x)) << "length " << static_cast<int>(g.length);
      }
    }
  }
}

TEST(InterfaceTelemetry, SizesFollowTheColumns) {
  std::size_t full = p::kTelemetryHeaderSize;
  for (std::size_t c = 0; c < p::kTelemetryColumnCount; ++c) {
    const std::size_t pair = p::kTelemetryColumns[c].wire == p::Wire::kF32 ? 8 : 4;
    EXPECT_EQ(p::telemetry_payload_size(1u << c), p::kTelemetryHeaderSize + pair);
    full += pair;
  }
  EXPECT_EQ(p::kFullTelemetrySize, full);
  EXPECT_EQ(p::telemetry_payload_size(p::kAllTelemetryColumns), full);
  EXPECT_EQ(p::kDefaultTelemetrySize, p::telemetry_payload_size(p::kDefaultTelemetryColumns));
  EXPECT_EQ(p::telemetry_payload_size(0), p::kTelemetryHeaderSize);
  EXPECT_LE(p::kFullTelemetrySize, p::kMaxPayload);
}

TEST(InterfaceTelemetry, TheDefaultColumnsFitOneKilohertzAt921600Baud) {
  // 8N1: 10 bits per byte; telemetry may take 80 % of the line (the client's rule).
  const double frames = 0.8 * 921600.0 / 10.0 / static_cast<double>(p::wire_bytes(p::kDefaultTelemetrySize));
  EXPECT_GE(frames, 1000.0);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_capacity(921600.0, p::kDefaultTelemetryColumns), frames);
  EXPECT_DOUBLE_EQ(qdd::serial::telemetry_rate_for(1000.0, 921600.0, p::kDefaultTelemetryColumns), 1000.0);
}

// ---- The serial schema: a column is present exactly when its telemetry is ---------------------

namespace {

// The report a closed FingerLink shows after one telemetry frame with these columns (the real
// client path: layout tag -> columns -> report_from_telemetry -> thermal budget).
qdd::FingerReport through_link(std::uint32_t columns, qdd::ControlMode mode) {
  qdd::serial::FingerLink link;
  EXPECT_EQ(link.set_config(qdd::HandConfig<float>{}), Status::kOk);
  Status device = Status::kOk;
  std::string why;
  // Closed: the request fails, but tag 1 already stands for these columns.
  EXPECT_EQ(link.set_telemetry(0.0, columns, &device, &why), qdd::serial::LinkStatus::kDisconnected);
  p::Telemetry t;
  p::telemetry_from_report(finite_report(mode), 3, &t);
  t.columns = columns;
  t.layout = 1;
  t.at(TC::kLink)[0] = 10.0f;
  t.at(TC::kLink)[1] = 1.0f;
  p::Frame f;
  EXPECT_TRUE(p::pack(p::MsgType::kTelemetry, 1, t, &f));
  std::uint8_t w[p::kMaxWire];
  std::size_t n = 0;
  EXPECT_EQ(p::encode_frame(f, w, sizeof(w), &n), Status::kOk);
  link.ingest(w, n);
  qdd::serial::FingerSample s;
  EXPECT_TRUE(link.latest(&s));
  EXPECT_EQ(link.stats().telemetry, 1u);
  EXPECT_EQ(s.columns, columns);
  return s.report;
}

qdd::ControlMode mode_for(qdd::record::Column c) {
  return c == qdd::record::Column::kXDesired ? qdd::ControlMode::kCartesian : qdd::ControlMode::kJoint;
}

// Schema columns the serial client fills although a telemetry column they need is absent
// (FINDINGS, reported to the lead; cpp/src/serial is not changed here). Each entry must stay a
// finding: once the value is NaN, this test fails and asks for the entry to be removed.
// None now (the first run found thermal_budget +inf without the temperature column: fixed in
// FingerLink::on_telemetry).
const qdd::record::Column kFilledWhenAbsent[] = {qdd::record::Column::kCount};

}  // namespace

TEST(InterfaceSchema, ASerialColumnIsNeverASilentValue) {
  using qdd::record::Column;
  const qdd::record::ColumnInfo* cols = qdd::record::columns();
  int serial = 0;
  for (std::size_t i = 0; i < qdd::record::kColumnCount; ++i) {
    const qdd::record::ColumnInfo& c = cols[i];
    if ((c.backends & qdd::record::kSerial) == 0) {
      EXPECT_EQ(qdd::record::serial_columns(p::kAllTelemetryColumns) & qdd::record::column_bit(c.id), 0u)
          << c.name << ": not a serial column, yet produced over serial";
      continue;
    }
    SCOPED_TRACE(c.name);
    ++serial;
    EXPECT_EQ(c.telemetry & ~p::kAllTelemetryColumns, 0u) << "telemetry columns that do not exist";
    // Subscribed: produced, and finite.
    EXPECT_NE(qdd::record::serial_columns(c.telemetry) & qdd::record::column_bit(c.id), 0u);
    {
      const qdd::FingerReport r = through_link(c.telemetry, mode_for(c.id));
      double v[2] = {kNaN, kNaN};
      qdd::record::column_values(c.id, r, nullptr, v);
      for (int k = 0; k < c.width; ++k) {
        EXPECT_TRUE(std::isfinite(v[k])) << "[" << k << "] = " << v[k];
      }
    }
    // Any one of its telemetry columns removed: absent, and NaN in the report.
    for (std::size_t b = 0; b < p::kTelemetryColumnCount; ++b) {
      const std::uint32_t bit = 1u << b;
      if ((c.telemetry & bit) == 0) continue;
      SCOPED_TRACE(std::string("without ") + p::kTelemetryColumns[b].name);
      const std::uint32_t fewer = c.telemetry & ~bit;
      EXPECT_EQ(qdd::record::serial_columns(fewer) & qdd::record::column_bit(c.id), 0u)
          << "produced without a column it needs";
      // Also with every other column subscribed.
      for (std::uint32_t others : {fewer, p::kAllTelemetryColumns & ~bit}) {
        const qdd::FingerReport r = through_link(others, mode_for(c.id));
        double v[2] = {0.0, 0.0};
        qdd::record::column_values(c.id, r, nullptr, v);
        const bool nan = std::isnan(v[0]) && (c.width < 2 || std::isnan(v[1]));
        const bool known = std::find(std::begin(kFilledWhenAbsent), std::end(kFilledWhenAbsent),
                                     c.id) != std::end(kFilledWhenAbsent);
        if (known) {
          EXPECT_FALSE(nan) << "now NaN: remove it from kFilledWhenAbsent";
          if (!nan) std::printf("  finding (kFilledWhenAbsent): %s without %s reads %g\n", c.name,
                                p::kTelemetryColumns[b].name, v[0]);
        } else {
          EXPECT_TRUE(nan) << "a value (" << v[0] << ", " << v[1]
                           << ") where the telemetry it needs is absent";
        }
      }
    }
  }
  EXPECT_GT(serial, 20);
}
