// The serial client's trajectory feeder (see finger_link.hpp): follow() loads what the MCU's
// ring takes and queues the rest, which feed() streams from the reader thread as telemetry
// shows room.
#include "serial/finger_link.hpp"

#include "serial/link_detail.hpp"

namespace qdd::serial {

namespace p = qdd::protocol;
using detail::kFeedResend;
using detail::reached;

LinkStatus FingerLink::follow(const std::vector<p::TrajSegmentMsg>& path,
                              const p::TrajStartMsg& start, Status* device_status,
                              std::string* error, int* failed_segment) {
  *failed_segment = -1;
  *device_status = Status::kOk;
  if (path.empty()) {
    *device_status = Status::kOutOfRange;
    *error = "the path has no segments";
    return LinkStatus::kRefused;
  }
  std::uint16_t clear_seq = 0;
  LinkStatus s = request(p::MsgType::kTrajClear, nullptr, 0, nullptr, device_status, error,
                         &clear_seq);  // also stops the feeder of an earlier path
  if (s != LinkStatus::kOk) return s;
  // The ring's room, from the first telemetry that shows the clear (-1: no telemetry).
  int room = -1;
  if (options_.telemetry_rate != 0) {
    FingerSample after;
    if (wait_ack_seq(clear_seq, options_.timeout, &after) == LinkStatus::kOk)
      room = after.report.trajectory_free;
  }
  if (start.loop && room >= 0 && path.size() > static_cast<std::size_t>(room)) {
    *device_status = Status::kBufferTooSmall;
    *error = "a looping path must fit the ring: " + std::to_string(path.size()) +
             " segments, the ring takes " + std::to_string(room);
    return LinkStatus::kRefused;
  }
  std::size_t sent = 0;
  for (; sent < path.size() && (room < 0 || sent < static_cast<std::size_t>(room)); ++sent) {
    s = request_msg(p::MsgType::kTrajAppend, path[sent], nullptr, device_status, error);
    if (s == LinkStatus::kRefused && *device_status == Status::kBufferTooSmall && room < 0 &&
        sent > 0 && !start.loop)
      break;  // ring full (room unknown without telemetry): the feeder takes the rest
    if (s != LinkStatus::kOk) {
      *failed_segment = static_cast<int>(sent);
      return s;
    }
  }
  if (sent < path.size() && options_.telemetry_rate == 0) {
    *device_status = Status::kBufferTooSmall;
    *error = "a path longer than the ring needs telemetry to stream (telemetry_rate is 0)";
    return LinkStatus::kRefused;
  }
  std::uint16_t start_seq = 0;
  s = request_msg(p::MsgType::kTrajStart, start, nullptr, device_status, error, &start_seq);
  if (s != LinkStatus::kOk) return s;
  std::lock_guard<std::mutex> lock(mutex_);
  feed_queue_.assign(path.begin() + static_cast<std::ptrdiff_t>(sent), path.end());
  feed_pending_ = false;
  feed_frame_.seq = start_seq;  // "the previous append" for the first room check
  feed_start_seq_ = start_seq;
  feeding_ = !feed_queue_.empty();
  return LinkStatus::kOk;
}

std::size_t FingerLink::feed_queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return feed_queue_.size();
}

// The feeder, stop-and-wait: one TrajAppend in flight at a time, so the segments reach the ring
// in order. It is sent when telemetry that has seen the previous one (its ack_seq) shows a free
// slot, and sent again, with the same seq, when neither its Ack nor telemetry showing it
// applied came within kFeedResend (the device applies a repeat only once).
void FingerLink::feed(const p::Telemetry& t, bool can_feed, std::vector<p::Frame>* out) {
  if (!reached(t.ack_seq, feed_start_seq_)) return;  // this frame predates the start
  if (feed_pending_ && t.ack_seq == feed_frame_.seq) feed_pending_ = false;  // Ack lost
  if ((t.flags & kReportTrajectory) == 0) {
    // The ring stopped: another command, a fault, or it ran dry before we caught up.
    if (!feed_queue_.empty() || feed_pending_) ++stats_.feed_underruns;
    feed_queue_.clear();
    feed_pending_ = false;
    feeding_ = false;
    return;
  }
  if (!can_feed) return;
  const double now = now_seconds();
  if (feed_pending_) {
    if (now - feed_sent_at_ >= kFeedResend) {
      out->push_back(feed_frame_);
      feed_sent_at_ = now;
      ++stats_.resends;
      ++stats_.commands;
    }
    return;
  }
  if (feed_queue_.empty()) {
    feeding_ = false;
    return;
  }
  // Room only from a frame taken after the last append was applied (an older snapshot does
  // not count its slot yet).
  if (t.trajectory_free == 0 || !reached(t.ack_seq, feed_frame_.seq)) return;
  feed_segment_ = feed_queue_.front();
  feed_queue_.pop_front();
  p::pack(p::MsgType::kTrajAppend, take_seq(), feed_segment_, &feed_frame_);
  feed_pending_ = true;
  feed_sent_at_ = now;
  out->push_back(feed_frame_);
  ++stats_.feed_sent;
  ++stats_.commands;
}

}  // namespace qdd::serial
