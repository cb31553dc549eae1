#pragma once
//! The virtual hand (host only): the finger firmware (firmware/app, float, unchanged) running on
//! this machine, its HAL backed by the simulated plant (qdd::sim::FingerPlant, double), one
//! pseudo-terminal per finger in raw mode. Bytes cross the "wire" at the configured baud rate
//! (10 bits per byte, both directions), optionally late, dropped or corrupted. Firmware time is
//! the plant's time; a thread per finger paces it against the wall clock (real time).

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "finger_app.hpp"
#include "plant/finger_plant.hpp"
#include "plant/hand_truth.hpp"

namespace qdd::virtual_hand {

//! Link impairments and pacing.
struct VirtualOptions {
  double baud = 921600;        //!< bits/s; a byte takes 10 bits (8N1)
  double latency = 0;          //!< extra one-way delay per byte (s), e.g. a USB bridge's 1 ms
  double drop_rate = 0;        //!< probability that a byte is lost, each direction
  double corrupt_rate = 0;     //!< probability that a byte gets one bit flipped, each direction
  double realtime_factor = 1;  //!< simulated seconds per wall second (1 = real time)
  std::uint64_t seed = 1;      //!< plant noise and impairment draws
  std::size_t uart_buffer = 1024;  //!< device-side UART transmit buffer (bytes)
  sim::PlantOptions plant{};   //!< plant options (gravity, surface, ...)
  //! The plant's hidden truth (docs/calibration.md), used when has_truth: the firmware is told
  //! the description given to VirtualHand, the plant is built from this.
  bool has_truth = false;
  sim::HandTruth truth{};
  //! The fingers' calibration store: files "<calibration_file>.left" and ".right" (the ESP32's
  //! NVS); empty: none (a calibration is not persisted).
  std::string calibration_file;
};

//! The range each of VirtualOptions' link values may take (the bindings refuse others, naming
//! the option and quoting its range).
struct VirtualOptionRange {
  const char* name;  //!< the VirtualOptions member (and the Python argument)
  double lo, hi;     //!< inclusive, in the member's unit
};
inline constexpr VirtualOptionRange kVirtualOptionRanges[] = {
    {"baud", 1200, 1e8},            // bits/s: slower than any UART in use to far past USB
    {"latency", 0, 1},              // s per byte
    {"drop_rate", 0, 1},            // probabilities
    {"corrupt_rate", 0, 1},
    {"realtime_factor", 1e-3, 100},  // simulated s per wall s
};

//! The range of option `name`, or nullptr.
inline const VirtualOptionRange* find_virtual_option_range(const std::string& name) {
  for (const VirtualOptionRange& r : kVirtualOptionRanges)
    if (name == r.name) return &r;
  return nullptr;
}

//! What one virtual finger has seen (firmware counters + link counters).
struct VirtualStats {
  firmware::AppCounters app{};      //!< firmware counters
  std::uint64_t bytes_to_host = 0;  //!< bytes written to the pty
  std::uint64_t bytes_from_host = 0;  //!< bytes read from the pty
  std::uint64_t bytes_dropped = 0;  //!< bytes lost by impairment or a full pty
  std::uint64_t bytes_corrupted = 0;  //!< bytes with a flipped bit
  std::uint64_t late_periods = 0;   //!< impedance periods the thread fell behind real time
  double time = 0;                  //!< simulated time (s)
  std::uint8_t firmware_faults = 0;  //!< latched firmware faults
  std::uint32_t controller_faults = 0;  //!< latched controller faults
  int mode = 0;                     //!< ControlMode
  double theta[2] = {0, 0};         //!< true joint angles (rad)
  firmware::CalibrationReport calibration{};  //!< the firmware's calibration report
};

class VirtualFinger;

//! Two virtual fingers. start() opens the ptys and starts the threads; stop() closes them (to a
//! client this looks like the device vanishing).
class VirtualHand {
 public:
  VirtualHand(const HandConfig<double>& config, const VirtualOptions& options);
  ~VirtualHand();
  VirtualHand(const VirtualHand&) = delete;
  VirtualHand& operator=(const VirtualHand&) = delete;

  //! Opens the pseudo-terminals and starts both fingers; false with *error on failure.
  bool start(std::string* error);
  //! Stops the threads and closes the ptys. Safe to call twice.
  void stop();
  //! Slave path of finger side (0 left, 1 right), e.g. "/dev/pts/7"; empty before start().
  std::string port(int side) const;
  //! Counters of one finger.
  VirtualStats stats(int side) const;
  //! True while the threads run.
  bool running() const;
  //! Applies an external fingertip force (N, finger frame) to one finger's plant.
  void set_external_force(int side, const Vec2<double>& force);

 private:
  std::unique_ptr<VirtualFinger> fingers_[2];
};

}  // namespace qdd::virtual_hand
