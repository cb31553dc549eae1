// ESP32 HAL over SimpleFOC's driver, sensor and current-sense classes (see esp32_hal.hpp).
#include "esp32_hal.hpp"

#include <cmath>

namespace {
constexpr float kTwoPi = 6.28318530718f;
}

Esp32Hal::Esp32Hal()
    : spi_(VSPI),
      driver0_(board::kMotor[0].pwm_a, board::kMotor[0].pwm_b, board::kMotor[0].pwm_c,
               board::kMotor[0].enable),
      driver1_(board::kMotor[1].pwm_a, board::kMotor[1].pwm_b, board::kMotor[1].pwm_c,
               board::kMotor[1].enable),
      sensor0_(AS5048_SPI, board::kMotor[0].encoder_cs),
      sensor1_(AS5048_SPI, board::kMotor[1].encoder_cs),
      sense0_(board::kShuntOhm, board::kAmpGain, board::kMotor[0].sense_a,
              board::kMotor[0].sense_b, _NC),
      sense1_(board::kShuntOhm, board::kAmpGain, board::kMotor[1].sense_a,
              board::kMotor[1].sense_b, _NC),
      driver_{&driver0_, &driver1_},
      sensor_{&sensor0_, &sensor1_},
      sense_{&sense0_, &sense1_} {}

bool Esp32Hal::begin(float bus_voltage, float pwm_frequency) {
  bus_voltage_ = bus_voltage;
  spi_.begin(board::kSpiSck, board::kSpiMiso, board::kSpiMosi);
  for (int m = 0; m < 2; ++m) {
    sensor_[m]->init(&spi_);
    driver_[m]->voltage_power_supply = bus_voltage;
    driver_[m]->voltage_limit = bus_voltage;
    driver_[m]->pwm_frequency = static_cast<long>(pwm_frequency);
    if (!driver_[m]->init()) return false;
    // Low-side sampling is synchronised to the PWM of its own driver (MCPWM unit m).
    sense_[m]->linkDriver(driver_[m]);
    if (!sense_[m]->init()) return false;
    driver_[m]->setPwm(0.5f * bus_voltage, 0.5f * bus_voltage, 0.5f * bus_voltage);
    driver_[m]->enable();
  }
  return true;
}

void Esp32Hal::disable() {
  for (int m = 0; m < 2; ++m) {
    driver_[m]->setPwm(0.5f * bus_voltage_, 0.5f * bus_voltage_, 0.5f * bus_voltage_);
    driver_[m]->disable();
  }
}

void Esp32Hal::apply_voltage(int m, float u_volts, float theta_e) {
  // Inverse Park/Clarke of (u_d = u, u_q = 0), centred on half the bus.
  const float a = u_volts * std::cos(theta_e);
  const float b = u_volts * std::cos(theta_e - kTwoPi / 3.0f);
  const float c = u_volts * std::cos(theta_e + kTwoPi / 3.0f);
  const float mid = 0.5f * bus_voltage_;
  driver_[m & 1]->setPwm(mid + a, mid + b, mid + c);
}

std::uint32_t Esp32Hal::sensor_counts(int m) {
  sensor_[m & 1]->update();
  // Mechanical angle in [0, 2 pi) back to the AS5048A's 14-bit count.
  const float angle = sensor_[m & 1]->getMechanicalAngle();
  const long counts = static_cast<long>(angle * (16384.0f / kTwoPi) + 0.5f);
  return static_cast<std::uint32_t>(counts & 0x3FFF);
}

void Esp32Hal::read_sensors(qdd::FingerSensors<float>* s) {
  for (int m = 0; m < 2; ++m) {
    s->encoder_raw[m] = (sensor_counts(m) + 16384u - count_offset_[m]) & 0x3FFFu;
    const PhaseCurrent_s i = sense_[m]->getPhaseCurrents();
    s->currents[m].a = i.a;
    s->currents[m].b = i.b;
    s->currents[m].c = -(i.a + i.b);  // two shunts: the third phase from Kirchhoff
  }
}

void Esp32Hal::write_duties(const qdd::FingerDuties<float>& d) {
  for (int m = 0; m < 2; ++m)
    driver_[m]->setPwm(d.motor[m].a * bus_voltage_, d.motor[m].b * bus_voltage_,
                       d.motor[m].c * bus_voltage_);
}

std::size_t Esp32Hal::serial_read(std::uint8_t* buf, std::size_t cap) {
  const int avail = Serial.available();
  if (avail <= 0) return 0;
  const std::size_t n = static_cast<std::size_t>(avail) < cap ? static_cast<std::size_t>(avail) : cap;
  return Serial.readBytes(reinterpret_cast<char*>(buf), n);
}

std::size_t Esp32Hal::serial_write(const std::uint8_t* buf, std::size_t n) {
  const int space = Serial.availableForWrite();
  if (space <= 0) return 0;
  const std::size_t k = static_cast<std::size_t>(space) < n ? static_cast<std::size_t>(space) : n;
  return Serial.write(buf, k);
}
