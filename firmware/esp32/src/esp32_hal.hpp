#pragma once
// The ESP32 HAL of the finger firmware over SimpleFOC's hardware classes: BLDCDriver3PWM for
// the DRV8302 gates, MagneticSensorSPI for the AS5048A, LowsideCurrentSense for the DRV8302's
// shunt amplifiers. SimpleFOC's own BLDCMotor/FOC loop is not used: the core's
// FingerController (the same code as the host and the virtual hand) closes every loop.

#include <Arduino.h>
#include <SimpleFOC.h>

#include "board.hpp"
#include "hal.hpp"

class Esp32Hal final : public qdd::firmware::Hal {
 public:
  Esp32Hal();
  //! Initialises SPI, encoders, drivers and current sensing; false if any part failed.
  bool begin(float bus_voltage, float pwm_frequency);
  //! Turns the gate drivers off (duties 0.5 = no voltage first).
  void disable();
  //! Encoder zero calibration: counts subtracted from motor m's reading, so that the HAL
  //! reports counts whose zero is q = 0 (the core's trackers assume absolute encoders zeroed
  //! at q = 0; set from the homing pose at boot).
  void set_count_offset(int m, std::uint32_t counts) { count_offset_[m & 1] = counts & 0x3FFF; }
  //! The sensor's own count of motor m, without the offset (for calibration).
  std::uint32_t sensor_counts(int m);
  //! Applies a voltage vector of magnitude u_volts at electrical angle theta_e to motor m
  //! (used by the alignment run before the controller takes over).
  void apply_voltage(int m, float u_volts, float theta_e);

  std::uint32_t micros() override { return static_cast<std::uint32_t>(::micros()); }
  void read_sensors(qdd::FingerSensors<float>* sensors) override;
  void write_duties(const qdd::FingerDuties<float>& duties) override;
  std::size_t serial_read(std::uint8_t* buf, std::size_t cap) override;
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override;

 private:
  SPIClass spi_;
  BLDCDriver3PWM driver0_, driver1_;
  MagneticSensorSPI sensor0_, sensor1_;
  LowsideCurrentSense sense0_, sense1_;
  BLDCDriver3PWM* driver_[2];
  MagneticSensorSPI* sensor_[2];
  LowsideCurrentSense* sense_[2];
  float bus_voltage_ = 12.0f;
  std::uint32_t count_offset_[2] = {0, 0};
};
