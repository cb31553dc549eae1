#pragma once
//! The host side of a firmware application driven in-process (the internal plant, the MuJoCo
//! world): what the PC does over serial, without bytes. It keeps the app's trajectory ring
//! topped up from a path of any length, and feeds the app's watchdog each impedance period
//! (the heartbeat). The serial client does the same over the link (cpp/src/serial).

#include <cstddef>
#include <vector>

#include "finger_app.hpp"

namespace qdd::sim {

class DirectHost {
 public:
  //! Plays n segments from the fingertip's position: validates them all (nothing changes on
  //! error), loads what fits into the app's ring, starts it with these gains and keeps the
  //! rest. A looping path must fit the ring (kBufferTooSmall). The app's status otherwise.
  Status follow(firmware::FingerApp& app, const TrajectorySegment<float>* segments,
                std::size_t n, const firmware::TrajectoryGains& gains, bool loop);
  //! Stops the ring where it is and drops the rest of the path.
  Status stop(firmware::FingerApp& app);
  //! Before each impedance tick: the heartbeat (when on), then the ring topped up. A ring
  //! stopped by another command, a fault or a trip ends the path.
  void period_start(firmware::FingerApp& app);

  std::size_t pending() const { return path_.size() - next_; }  //!< segments not yet sent
  //! Feeds (true, the default) or starves the app's watchdog.
  void set_heartbeat(bool on) { heartbeat_ = on; }
  bool heartbeat() const { return heartbeat_; }  //!< see set_heartbeat

 private:
  std::vector<TrajectorySegment<float>> path_;
  std::size_t next_ = 0;
  bool heartbeat_ = true;
};

}  // namespace qdd::sim
