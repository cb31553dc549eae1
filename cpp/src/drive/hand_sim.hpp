#pragma once
//! The simulated two-finger hand (Hand.simulated()): two copies of the finger firmware
//! application (qdd::firmware::FingerApp, float: the code the ESP32 runs), each over a HAL
//! backed by its FingerPlant (double). Commands go to the app's command API directly (no
//! bytes); each impedance period the host side of the loop does what the PC does over serial
//! -- feeds the watchdog (heartbeat) and keeps the trajectory ring topped up from the rest of
//! a path -- then runs the app's FOC ticks, re-reading its FOC period before each one, so a
//! SetParam of control.impedance_rate takes effect at once. One record row per impedance
//! period per finger (record::FingerRecorder, the internal backend's columns).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "finger_app.hpp"
#include "drive/direct_host.hpp"
#include "plant/finger_plant.hpp"
#include "plant/hand_truth.hpp"
#include "record/recorder.hpp"

namespace qdd::sim {

//! A finger's HAL over its plant: the plant's clock, its sensors (converted to float), its
//! PWM input; no serial port (the app is driven through its command API).
class PlantHal final : public firmware::Hal {
 public:
  explicit PlantHal(FingerPlant* plant) : plant_(plant) {}
  std::uint32_t micros() override;                            //!< plant time (us, wraps)
  void read_sensors(FingerSensors<float>* sensors) override;  //!< FingerPlant::sense()
  void write_duties(const FingerDuties<float>& duties) override;  //!< FingerPlant::apply()
  std::size_t serial_read(std::uint8_t*, std::size_t) override { return 0; }  //!< no link
  std::size_t serial_write(const std::uint8_t*, std::size_t n) override { return n; }  //!< discarded
  //! The simulated hand's store is memory: it outlives a reboot of the app, not the HandSim.
  bool store_calibration(const std::uint8_t* data, std::size_t n) override;
  std::size_t load_calibration(std::uint8_t* buf, std::size_t cap) override;  //!< see above
  //! The stored record's bytes (empty when none).
  std::vector<std::uint8_t>& store() { return store_; }

 private:
  FingerPlant* plant_;
  std::vector<std::uint8_t> store_;
};

class HandSim {
 public:
  //! Both fingers at rest at theta = (pi/2, pi/4), apps idle, encoders referenced there.
  //! Precondition: config passed validate() (the binding checks it).
  HandSim(const HandConfig<double>& config, std::uint64_t seed, const PlantOptions& options = {});
  //! The same with a hidden truth (hand_truth.hpp): the plants are built from truth.plant and
  //! truth.motor, the apps are told config (docs/calibration.md). Precondition: both valid.
  HandSim(const HandConfig<double>& config, const HandTruth& truth, std::uint64_t seed,
          const PlantOptions& options = {});
  HandSim(const HandSim&) = delete;             // the HALs point into this object
  HandSim& operator=(const HandSim&) = delete;  //!< not copyable

  FingerPlant& plant(int side) { return plant_[side]; }               //!< side 0 left, 1 right
  const FingerPlant& plant(int side) const { return plant_[side]; }  //!< read only
  firmware::FingerApp& app(int side) { return app_[side]; }          //!< commands go here
  const firmware::FingerApp& app(int side) const { return app_[side]; }  //!< read only

  //! Puts a finger at rest at theta (rad) and re-references its encoders there (homing).
  void place(int side, const Vec2<double>& theta);
  //! Restarts a finger's app as a power cycle does (the description it was told, the record
  //! its store holds), the finger at rest where it is and referenced from the homing pose:
  //! exact with a stored joint zero or with no record (the nominal encoders read zero at
  //! q = 0), the homing pose itself with a record that has no joint zero.
  void reboot(int side);
  PlantHal& hal(int side) { return hal_[side]; }  //!< the app's HAL (its calibration store)
  const HandTruth& hidden_truth() const { return truth_; }  //!< what the plants really are

  //! Plays a path of n segments through the app's ring: validates every segment (nothing
  //! changes on error), loads what fits, starts the ring from the fingertip with these gains,
  //! and keeps the rest here; run() appends it as slots free. A looping path must fit the
  //! ring (kBufferTooSmall otherwise). The app's status otherwise.
  Status follow(int side, const TrajectorySegment<float>* segments, std::size_t n,
                const firmware::TrajectoryGains& gains, bool loop);
  //! Stops the ring where it is and drops the rest of the path.
  Status stop_trajectory(int side);
  //! Segments of a path not yet handed to the ring.
  std::size_t path_pending(int side) const { return host_[side].pending(); }

  //! Feeds (true, the default) or starves both apps' watchdogs each impedance period.
  void set_heartbeat(bool on) {
    for (DirectHost& h : host_) h.set_heartbeat(on);
  }
  bool heartbeat() const { return host_[0].heartbeat(); }  //!< heartbeat on

  //! Runs `periods` impedance periods of each finger at its app's current rate. Stops early
  //! when a plant diverges; returns the fault (kNone when all ran) and its side in *side.
  PlantFault run(long periods, int* side = nullptr);

  //! Starts both recorders with room for `capacity` rows (more rows still fit, by growing).
  void start_recording(std::size_t capacity);
  void stop_recording();                                   //!< rows stay readable
  bool recording() const { return rec_[0].recording(); }  //!< between start and stop
  const record::FingerRecorder& recorder(int side) const { return rec_[side]; }  //!< rows

  //! What only the simulator knows about a finger now.
  record::PlantTruth truth(int side) const;
  double time() const { return plant_[0].time(); }  //!< hand time (s)
  //! The left app's impedance period now (s), 1 / control.impedance_rate in double.
  double period() const {
    return 1.0 / static_cast<double>(app_[0].config().control.impedance_rate);
  }
  const HandConfig<double>& config() const { return config_; }  //!< description at start

 private:
  HandConfig<double> config_;
  HandTruth truth_;
  FingerPlant plant_[2];
  PlantHal hal_[2];
  firmware::FingerApp app_[2];
  record::FingerRecorder rec_[2]{record::FingerRecorder(record::kInternal),
                                 record::FingerRecorder(record::kInternal)};
  DirectHost host_[2];  // path feeder and heartbeat per finger
};

}  // namespace qdd::sim
