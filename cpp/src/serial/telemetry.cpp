// The serial client's telemetry (see finger_link.hpp): every frame the reader decodes goes to
// on_frame(), replies to their waiters and telemetry, by its layout's columns, into the latest
// sample (a FingerReport) and the recorder; the recordings; a hand's two recordings paired.
#include "serial/finger_link.hpp"

#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "serial/link_detail.hpp"

namespace qdd::serial {

namespace p = qdd::protocol;
using detail::kAppliedSeenMax;
using detail::kRecordMaxRows;
using detail::kRecordReserve;

bool FingerLink::latest(FingerSample* out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!have_latest_) return false;
  *out = latest_;
  return true;
}

void FingerLink::start_recording() {
  std::lock_guard<std::mutex> lock(mutex_);
  recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(telemetry_columns_));
  recorder_.start(kRecordReserve);
}

record::FingerRecorder FingerLink::stop_recording() {
  std::lock_guard<std::mutex> lock(mutex_);
  recorder_.stop();
  record::FingerRecorder out = std::move(recorder_);
  recorder_ = record::FingerRecorder(record::kSerial, record::serial_columns(telemetry_columns_));
  return out;
}

record::FingerRecorder FingerLink::take_recording(std::size_t max_rows) {
  std::lock_guard<std::mutex> lock(mutex_);
  record::FingerRecorder out(record::kSerial, recorder_.column_set());
  recorder_.take(&out, max_rows);
  return out;
}

void stop_recordings(FingerLink& left, FingerLink& right, record::FingerRecorder out[2]) {
  const double rate = std::fmin(left.telemetry_rate(), right.telemetry_rate());
  const double wait = std::fmin(0.1, std::fmax(0.005, rate > 0.0 ? 3.0 / rate : 0.0));
  const double until = now_seconds() + wait;
  while (left.recorded_rows() != right.recorded_rows() && now_seconds() < until)
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  out[0] = left.stop_recording();
  out[1] = right.stop_recording();
}

std::size_t FingerLink::recorded_rows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return recorder_.rows();
}

LinkStats FingerLink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void FingerLink::on_telemetry(const p::Frame& f, bool can_feed, std::vector<p::Frame>* out) {
  p::Telemetry t;
  // The frame's layout tag says which columns it holds (offset 10 of the payload).
  const std::uint8_t layout = f.length > 10 ? f.payload[10] : 0;
  if (!layout_known_[layout]) {
    ++stats_.telemetry_unknown_layout;
    return;
  }
  t.columns = layout_columns_[layout];
  if (!p::unpack(f, &t)) {
    ++stats_.bad_frames;
    return;
  }
  ++stats_.telemetry;
  if (have_latest_) {
    const std::uint16_t gap = static_cast<std::uint16_t>(f.seq - last_tel_seq_ - 1);
    if (gap < 0x8000u) stats_.telemetry_lost += gap;
    telemetry_count_ += gap < 0x8000u ? gap + 1u : 1u;  // unwraps the u16 seq
    if (t.time_us < last_time_us_ && last_time_us_ - t.time_us > 0x80000000u) ++time_wraps_;
  } else {
    telemetry_count_ = f.seq;
  }
  last_tel_seq_ = f.seq;
  last_time_us_ = t.time_us;
  // A command waited for whose seq this frame shows applied: its Ack may be lost, the
  // request still succeeds (request_sends).
  for (std::uint16_t w : waiting_)
    if (w == t.ack_seq) {
      if (applied_seen_.size() >= kAppliedSeenMax) applied_seen_.erase(applied_seen_.begin());
      applied_seen_.push_back(w);
      break;
    }
  FingerSample& s = latest_;
  p::report_from_telemetry(t, transmission_, finger_, &s.report);
  // Not carried: the thermal budget, a function of the temperature and the description (NaN
  // when the temperature is unknown: not subscribed, or sent as NaN).
  for (int m = 0; m < 2; ++m)
    s.report.thermal_budget[m] = thermal_budget(config_, s.report.temperature[m]);
  s.report.tick = telemetry_count_;  // telemetry has no tick: the frame count stands for it
  s.device_time = (static_cast<double>(time_wraps_) * 4294967296.0 + t.time_us) * 1e-6;
  s.host_time = now_seconds();
  s.seq = f.seq;
  s.ack_seq = t.ack_seq;
  const float* link = t.at(p::TelemetryColumn::kLink);
  s.rx_ok = std::isnan(link[0]) ? 0 : static_cast<std::uint16_t>(link[0]);
  s.rx_bad = std::isnan(link[1]) ? 0 : static_cast<std::uint16_t>(link[1]);
  s.columns = t.columns;
  have_latest_ = true;
  if (recorder_.recording() && recorder_.rows() < kRecordMaxRows)
    recorder_.add(s.device_time, s.report, nullptr);
  if (feeding_) feed(t, can_feed, out);
  cv_.notify_all();
}

void FingerLink::on_frame(const p::Frame& f, bool can_feed, std::vector<p::Frame>* out) {
  if (f.type == p::MsgType::kTelemetry) return on_telemetry(f, can_feed, out);
  for (std::uint16_t w : waiting_)
    if (w == f.seq) {
      replies_.push_back(f);
      if (replies_.size() > 64) replies_.pop_front();
      cv_.notify_all();
      return;
    }
  if (f.type == p::MsgType::kPong) return;  // heartbeats expect none
  p::AckMsg a;
  if (feed_pending_ && f.seq == feed_frame_.seq && f.type == p::MsgType::kAck &&
      p::unpack(f, &a)) {
    feed_pending_ = false;  // answered: the next segment may go
    if (a.status == static_cast<std::uint8_t>(Status::kBufferTooSmall)) {
      feed_queue_.push_front(feed_segment_);  // no room after all: it goes again later
    } else if (a.status != 0) {
      ++stats_.feed_refused;  // a bad segment: dropped, the ring plays on
    }
    return;
  }
  ++stats_.unmatched_replies;
}

}  // namespace qdd::serial
