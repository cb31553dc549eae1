#include "drive/direct_host.hpp"

namespace qdd::sim {

Status DirectHost::follow(firmware::FingerApp& app, const TrajectorySegment<float>* segments,
                          std::size_t n, const firmware::TrajectoryGains& gains, bool loop) {
  if (n == 0) return Status::kOutOfRange;
  for (std::size_t i = 0; i < n; ++i) {
    const Status s = segments[i].check();
    if (s != Status::kOk) return s;
  }
  if (loop && n > app.trajectory().capacity()) return Status::kBufferTooSmall;
  // What trajectory_start would refuse, checked before the ring is touched.
  if (app.faults() != 0) return Status::kFault;
  CartesianImpedanceCommand<float> c;
  c.stiffness = gains.stiffness;
  c.damping = gains.damping;
  c.force_limit = gains.force_limit;
  Status s = c.check();
  if (s != Status::kOk) return s;
  app.trajectory_clear();
  std::size_t k = 0;
  for (; k < n && app.trajectory().free() > 0; ++k) {
    s = app.trajectory_append(segments[k]);
    if (s != Status::kOk) return s;  // checked above: cannot happen
  }
  s = app.trajectory_start(gains, loop);
  path_.assign(segments + (s == Status::kOk ? k : n), segments + n);
  next_ = 0;
  return s;
}

Status DirectHost::stop(firmware::FingerApp& app) {
  path_.clear();
  next_ = 0;
  return app.trajectory_clear();
}

void DirectHost::period_start(firmware::FingerApp& app) {
  if (heartbeat_) app.heartbeat();
  if (next_ >= path_.size()) return;
  if (!app.trajectory().running()) {
    path_.clear();
    next_ = 0;
    return;
  }
  while (next_ < path_.size() && app.trajectory().free() > 0)
    if (app.trajectory_append(path_[next_++]) != Status::kOk) break;  // validated in follow()
}

}  // namespace qdd::sim
