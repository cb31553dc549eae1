#pragma once
//! Fingertip trajectories executed on the MCU at the impedance rate: a small fixed ring of
//! hold / line / circle segments (the thesis's circle R4 and rectangle R5 are one circle and
//! four lines). The PC uploads segments once; the MCU samples x_d(t) every impedance period, so
//! the link carries no per-period setpoints. Fixed-size, no heap.

#include <cstddef>
#include <cstdint>

#include "qdd/types.hpp"

namespace qdd {

//! What a segment does with the fingertip target (finger frame, SI units).
enum class TrajectorySegmentKind : std::uint8_t {
  kHold = 0,    //!< stay at `point` for `duration`
  kLine = 1,    //!< straight line from the previous end point to `point`, constant speed
  kCircle = 2,  //!< arc about centre `point`, radius, from angle0 to angle1 at constant rate
};

//! Shortest accepted segment (s): keeps the per-period work bounded (found by fuzzing: a
//! looping ring of 1e-38 s segments would spin forever inside one impedance period).
constexpr double kMinSegmentDuration = 1e-4;

//! One segment.
template <class T>
struct TrajectorySegment {
  TrajectorySegmentKind kind = TrajectorySegmentKind::kHold;  //!< kind
  T duration = T(0);                 //!< s, > 0
  Vec2<T> point{T(0), T(0)};         //!< hold point / line end / circle centre (m)
  T radius = T(0);                   //!< circle radius (m), > 0 for circles
  T angle0 = T(0);                   //!< circle start angle (rad)
  T angle1 = T(0);                   //!< circle end angle (rad)

  //! kOk, or why the segment is unusable.
  Status check() const {
    if (!is_finite(point) || !is_finite(radius) || !is_finite(angle0) || !is_finite(angle1))
      return Status::kNotFinite;
    const Status s = check_positive(duration);
    if (s != Status::kOk) return s;
    if (duration < T(kMinSegmentDuration)) return Status::kOutOfRange;
    if (kind == TrajectorySegmentKind::kCircle) return check_positive(radius);
    if (kind != TrajectorySegmentKind::kHold && kind != TrajectorySegmentKind::kLine)
      return Status::kOutOfRange;
    return Status::kOk;
  }

  //! Where the segment ends, given where it starts (m).
  Vec2<T> end(const Vec2<T>& start) const { return at(start, duration); }

  //! Target at time t in [0, duration] after the segment began at `start` (m).
  Vec2<T> at(const Vec2<T>& start, T t) const {
    const T s = duration > T(0) ? (t < T(0) ? T(0) : (t > duration ? T(1) : t / duration)) : T(1);
    switch (kind) {
      case TrajectorySegmentKind::kHold: return point;
      case TrajectorySegmentKind::kLine: return start + (point - start) * s;
      case TrajectorySegmentKind::kCircle: {
        const T a = angle0 + (angle1 - angle0) * s;
        return point + Vec2<T>(std::cos(a), std::sin(a)) * radius;
      }
    }
    return point;
  }
};

//! Plays a ring of up to Capacity segments. Usage: clear(); append() x n; start(x_now); then
//! sample(dt) once per impedance period. Without looping the ring streams: a segment's slot
//! frees when it has played, and append() may add segments while it runs (the host keeps it
//! topped up, so a path of any length plays through a small ring). A ring that runs dry stops
//! at its last point.
template <class T, std::size_t Capacity = 8>
class TrajectoryPlayer {
 public:
  //! Appends a segment (validated first). kBufferTooSmall when full, kWrongMode while a
  //! looping ring runs.
  Status append(const TrajectorySegment<T>& seg) {
    if (running_ && loop_) return Status::kWrongMode;
    const Status s = seg.check();
    if (s != Status::kOk) return s;
    if (count_ >= Capacity) return Status::kBufferTooSmall;
    segments_[(head_ + count_) % Capacity] = seg;
    ++count_;
    return Status::kOk;
  }
  //! Stops and empties the ring.
  void clear() {
    count_ = 0;
    head_ = 0;
    index_ = 0;
    running_ = false;
  }
  //! Starts at the first segment; `from` is where the fingertip target is now (lines start
  //! there). kOutOfRange when the ring is empty.
  Status start(const Vec2<T>& from, bool loop) {
    if (count_ == 0) return Status::kOutOfRange;
    if (!is_finite(from)) return Status::kNotFinite;
    segment_start_ = from;
    index_ = 0;
    t_ = T(0);
    loop_ = loop;
    running_ = true;
    current_ = from;
    return Status::kOk;
  }
  //! Stops where it is (the target stays at the last sample).
  void stop() { running_ = false; }

  //! Advances dt (s) and returns the target (m). After the last segment: holds its end point
  //! (or restarts from the first when looping).
  Vec2<T> sample(T dt) {
    if (!running_) return current_;
    t_ += dt;
    // Bounded: at most two passes over the ring per sample, whatever dt is.
    for (std::size_t guard = 0; running_ && t_ >= playing().duration; ++guard) {
      if (guard > 2 * Capacity + 2) {
        t_ = T(0);
        break;
      }
      t_ -= playing().duration;
      segment_start_ = playing().end(segment_start_);
      if (loop_) {
        if (++index_ >= count_) index_ = 0;
        continue;
      }
      head_ = (head_ + 1) % Capacity;  // played: its slot is free
      --count_;
      if (count_ == 0) {
        running_ = false;
        current_ = segment_start_;
        return current_;
      }
    }
    current_ = playing().at(segment_start_, t_);
    return current_;
  }

  bool running() const { return running_; }         //!< a trajectory is playing
  std::size_t size() const { return count_; }       //!< segments stored (the playing one too)
  std::size_t free() const { return Capacity - count_; }  //!< segments append() can still take
  bool looping() const { return loop_; }            //!< started with loop
  Vec2<T> target() const { return current_; }       //!< last sampled target (m)
  static constexpr std::size_t capacity() { return Capacity; }  //!< ring size

 private:
  const TrajectorySegment<T>& playing() const { return segments_[(head_ + index_) % Capacity]; }

  TrajectorySegment<T> segments_[Capacity]{};
  std::size_t head_ = 0;   // slot of the first stored segment
  std::size_t count_ = 0;  // stored segments
  std::size_t index_ = 0;  // playing segment, relative to head_ (0 unless looping)
  T t_ = T(0);
  Vec2<T> segment_start_{T(0), T(0)};
  Vec2<T> current_{T(0), T(0)};
  bool loop_ = false;
  bool running_ = false;
};

}  // namespace qdd
