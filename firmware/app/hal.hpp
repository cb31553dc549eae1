#pragma once
//! The only door between the portable finger firmware and hardware: PWM duties out, phase
//! currents and encoder counts in, serial bytes both ways, and a microsecond clock. The ESP32
//! build implements it over SimpleFOC's driver/sensor/current-sense classes
//! (firmware/esp32/src/esp32_hal.*); the virtual hand over the simulated plant (firmware/host/).

#include <cstddef>
#include <cstdint>

#include "qdd/controller.hpp"

namespace qdd::firmware {

class Hal {
 public:
  //! Microseconds since boot (wraps at 2^32; the app only takes differences).
  virtual std::uint32_t micros() = 0;
  //! Raw single-turn encoder counts and phase currents (A) of both motors, sampled now.
  virtual void read_sensors(FingerSensors<float>* sensors) = 0;
  //! Applies three PWM duties in [0, 1] per motor.
  virtual void write_duties(const FingerDuties<float>& duties) = 0;
  //! Non-blocking: copies up to cap received bytes into buf, returns how many.
  virtual std::size_t serial_read(std::uint8_t* buf, std::size_t cap) = 0;
  //! Non-blocking: queues up to n bytes for sending, returns how many were accepted.
  virtual std::size_t serial_write(const std::uint8_t* buf, std::size_t n) = 0;
  //! Persists a calibration record (bytes from serialise_calibration): NVS on the ESP32, a
  //! file for the virtual hand, memory for the simulated hand. False: not stored (the default:
  //! no store).
  virtual bool store_calibration(const std::uint8_t* data, std::size_t n) {
    (void)data;
    (void)n;
    return false;
  }
  //! Reads the stored record into buf (at most cap bytes); the bytes read, 0 when none.
  virtual std::size_t load_calibration(std::uint8_t* buf, std::size_t cap) {
    (void)buf;
    (void)cap;
    return 0;
  }

 protected:
  ~Hal() = default;  // never deleted through the interface (no heap on the MCU)
};

}  // namespace qdd::firmware
