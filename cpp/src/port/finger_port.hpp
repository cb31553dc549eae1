#pragma once
//! One finger's command port (host only): the firmware application's command API as every
//! backend serves it. The internal plant and the MuJoCo world call a FingerApp in process
//! (AppPort); the serial link encodes each command as its message and waits for the answer
//! (LinkPort, link_port.hpp). The bindings bind this interface once (_core.FingerPort): a
//! command's arguments, its refusal reasons (the status table) and its bounds (the app's
//! rules) are the same on every backend.

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "finger_app.hpp"
#include "qdd/trajectory.hpp"

namespace qdd::port {

//! Why a command did not go through (beyond the firmware's status).
enum class Failure : std::uint8_t {
  kNone = 0,      //!< it went through
  kRefused,       //!< the firmware application refused it (Outcome::status says why)
  kLink,          //!< the link failed otherwise (a malformed answer, a port that would not open)
  kLost,          //!< the finger went silent
  kDisconnected,  //!< the finger vanished (hang-up) or the link is closed
  kTimeout,       //!< no answer in time (the command may still have been applied)
  kVersion,       //!< the device speaks another protocol version
};

//! What became of a command.
struct Outcome {
  Status status = Status::kOk;        //!< the firmware's status (kOk unless refused)
  Failure failure = Failure::kNone;   //!< kNone: done
  std::string error;                  //!< a sentence saying what went wrong (link failures)
  int segment = -1;                   //!< follow: the path segment that failed (-1: none)
  bool ok() const { return failure == Failure::kNone; }
  //! An app's status as an outcome.
  static Outcome of(Status s) {
    Outcome o;
    o.status = s;
    if (s != Status::kOk) o.failure = Failure::kRefused;
    return o;
  }
};

//! The command API of one finger.
class FingerPort {
 public:
  virtual ~FingerPort() = default;

  virtual Outcome set_idle() = 0;
  virtual Outcome set_joint_impedance(const JointImpedanceCommand<float>& c) = 0;
  virtual Outcome set_cartesian_impedance(const CartesianImpedanceCommand<float>& c) = 0;
  virtual Outcome set_motor_currents(const Vec2<float>& i_q) = 0;
  virtual Outcome arm_trigger(const StiffnessTrigger<float>& t) = 0;
  virtual Outcome disarm_trigger() = 0;
  virtual Outcome clear_faults() = 0;
  //! Plays n segments from the fingertip's position, the host topping up the ring.
  virtual Outcome follow(const TrajectorySegment<float>* segments, std::size_t n,
                         const firmware::TrajectoryGains& gains, bool loop) = 0;
  virtual Outcome stop_trajectory() = 0;
  //! Reads / writes (idle only) a register; *value holds what the finger holds.
  virtual Outcome get_param(std::uint16_t reg, float* value) = 0;
  virtual Outcome set_param(std::uint16_t reg, float* value) = 0;
  virtual Outcome start_calibration(const firmware::CalibrationSettings& settings) = 0;

  //! The latched fault bits as last known (a refusal's message names them).
  virtual std::uint8_t faults() const = 0;
  //! Whose port this is for messages, e.g. "left finger (/dev/ttyUSB0)"; empty in process.
  virtual std::string who() const { return {}; }
  //! True over a link (a refusal is the device's; registers are named in messages).
  virtual bool remote() const { return false; }
};

//! The port of a firmware application in this process. Paths go through the owner's host-side
//! feeder (sim::DirectHost in HandSim and FingerDrive), given as two calls.
class AppPort final : public FingerPort {
 public:
  using Follow = std::function<Status(const TrajectorySegment<float>*, std::size_t,
                                      const firmware::TrajectoryGains&, bool)>;
  using Stop = std::function<Status()>;

  AppPort(firmware::FingerApp* app, Follow follow, Stop stop)
      : app_(app), follow_(std::move(follow)), stop_(std::move(stop)) {}

  Outcome set_idle() override { return Outcome::of(app_->set_idle()); }
  Outcome set_joint_impedance(const JointImpedanceCommand<float>& c) override {
    return Outcome::of(app_->set_joint_impedance(c));
  }
  Outcome set_cartesian_impedance(const CartesianImpedanceCommand<float>& c) override {
    return Outcome::of(app_->set_cartesian_impedance(c));
  }
  Outcome set_motor_currents(const Vec2<float>& i_q) override {
    return Outcome::of(app_->set_motor_currents(i_q));
  }
  Outcome arm_trigger(const StiffnessTrigger<float>& t) override {
    return Outcome::of(app_->arm_trigger(t));
  }
  Outcome disarm_trigger() override { return Outcome::of(app_->disarm_trigger()); }
  Outcome clear_faults() override { return Outcome::of(app_->clear_faults()); }
  Outcome follow(const TrajectorySegment<float>* segments, std::size_t n,
                 const firmware::TrajectoryGains& gains, bool loop) override {
    return Outcome::of(follow_(segments, n, gains, loop));
  }
  Outcome stop_trajectory() override { return Outcome::of(stop_()); }
  Outcome get_param(std::uint16_t reg, float* value) override {
    return Outcome::of(app_->get_param(reg, value));
  }
  Outcome set_param(std::uint16_t reg, float* value) override {
    return Outcome::of(app_->set_param(reg, value));
  }
  Outcome start_calibration(const firmware::CalibrationSettings& settings) override {
    return Outcome::of(app_->start_calibration(settings));
  }
  std::uint8_t faults() const override { return app_->faults(); }

  firmware::FingerApp& app() { return *app_; }

 private:
  firmware::FingerApp* app_;
  Follow follow_;
  Stop stop_;
};

}  // namespace qdd::port
