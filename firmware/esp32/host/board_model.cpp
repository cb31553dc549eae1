// The host board model (see board_model.hpp): the back ends of the Arduino/SPI/serial stubs,
// SimpleFOC's weak hardware functions and platform.hpp, on one virtual clock over the plant.
#include "board_model.hpp"

#include <Arduino.h>
#include <Preferences.h>
#include <SPI.h>
#include <Wire.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "board.hpp"
#include "current_sense/hardware_api.h"
#include "drivers/hardware_api.h"
#include "platform.hpp"

namespace hostboard {

namespace {
constexpr double kTwoPi = 6.283185307179586;
constexpr std::uint32_t kCpr = 16384;
constexpr double kAdcFullScale = 3.3;
constexpr double kAdcLevels = 4095.0;

struct MotorParams {
  int motor;
};
MotorParams motor_params[2] = {{0}, {1}};

bool even_parity(std::uint16_t v) {
  int ones = 0;
  for (int b = 0; b < 16; ++b) ones += (v >> b) & 1;
  return (ones & 1) == 0;
}
std::uint16_t with_parity(std::uint16_t v) {
  v &= 0x7FFF;
  return even_parity(v) ? v : static_cast<std::uint16_t>(v | 0x8000);
}
}  // namespace

Board& Board::get() {
  static Board board;
  return board;
}

void Board::reset(const BoardOptions& options) {
  opt_ = options;
  qdd::HandConfig<double> config;  // the documented defaults, as the firmware boots with
  qdd::sim::PlantOptions po = opt_.plant;
  po.substeps = 4;  // 50 us electrical sub-steps: a quarter of the 200 us FOC period
  po.mechanical_ratio = 2;
  plant_ = std::make_unique<qdd::sim::FingerPlant>(config, qdd::Side::kLeft, opt_.seed, po);
  if (opt_.start_q_offset.norm() > 0.0) plant_->set_motor_angles(plant_->q() + opt_.start_q_offset);
  h_ = plant_->substep();
  rng_ = qdd::sim::Rng(opt_.seed + 1);
  t_ = plant_t_ = 0.0;
  for (int m = 0; m < 2; ++m) {
    en_[m] = false;
    duty_[m] = qdd::PhaseValues<double>{0.5, 0.5, 0.5};
    enc_[m] = Encoder{};
  }
  duty_writes_ = 0;
  peak_spread_ = 0.0;
  for (int& p : pin_state_) p = HIGH;  // inputs float high through their pull-ups
  for (int m = 0; m < 2; ++m) pin_state_[board::kMotor[m].enable] = LOW;  // pull-downs
  nfault_low_ = false;
  isr_ = nullptr;
  wdt_on_ = wdt_reset_ = false;
  rx_.clear();
  tx_.clear();
  // The flash outlives the power cycle: read it back from its file (none yet: empty).
  nvs_.clear();
  nvs_writes_ = 0;
  std::ifstream in(opt_.nvs_path, std::ios::binary);
  std::string key;
  std::uint32_t n = 0;
  while (!opt_.nvs_path.empty() && std::getline(in, key, '\0') &&
         in.read(reinterpret_cast<char*>(&n), sizeof(n))) {
    std::vector<std::uint8_t> bytes(n);
    if (!in.read(reinterpret_cast<char*>(bytes.data()), n)) break;
    nvs_[key] = bytes;
  }
}

void Board::nvs_written() {
  ++nvs_writes_;
  advance(opt_.nvs_write_s);  // the loop task waits for the flash; the timer runs on
  if (opt_.nvs_path.empty()) return;
  std::ofstream out(opt_.nvs_path, std::ios::binary | std::ios::trunc);
  for (const auto& kv : nvs_) {
    const std::uint32_t n = static_cast<std::uint32_t>(kv.second.size());
    out.write(kv.first.c_str(), static_cast<std::streamsize>(kv.first.size() + 1));
    out.write(reinterpret_cast<const char*>(&n), sizeof(n));
    out.write(reinterpret_cast<const char*>(kv.second.data()), n);
  }
}

void Board::step_plant() {
  qdd::FingerDuties<double> d;
  for (int m = 0; m < 2; ++m)
    d.motor[m] = en_[m] ? duty_[m] : qdd::PhaseValues<double>{0.5, 0.5, 0.5};
  plant_->apply(d);
  plant_->advance(h_);
  // EN_GATE low: all six FETs off, the phases float. Below the bus voltage the back-EMF drives
  // no current through the body diodes, so the winding currents are zero.
  for (int m = 0; m < 2; ++m)
    if (!en_[m]) plant_->motors().motor(m).set_currents(0.0, 0.0);
  plant_t_ += h_;
}

void Board::advance(double seconds) {
  const double target = t_ + seconds;
  while (t_ < target) {
    double next = target;
    if (plant_t_ + h_ < next) next = plant_t_ + h_;
    if (isr_ != nullptr && next_mark_ < next) next = next_mark_;
    t_ = next;
    if (t_ >= plant_t_ + h_ - 1e-12) step_plant();
    if (isr_ != nullptr && t_ >= next_mark_ - 1e-12) {
      next_mark_ += period_s_;
      isr_();
    }
    if (wdt_on_ && !wdt_reset_ && t_ - last_feed_ > wdt_timeout_) {
      // The task watchdog's panic resets the chip: its pins go high-impedance, EN_GATE's
      // pull-down turns the gates off, the timer stops.
      wdt_reset_ = true;
      wdt_reset_t_ = t_;
      for (int m = 0; m < 2; ++m) en_[m] = false;
      isr_ = nullptr;
    }
  }
}

int Board::motor_of_enable(int pin) const {
  for (int m = 0; m < 2; ++m)
    if (board::kMotor[m].enable == pin) return m;
  return -1;
}

void Board::pin_mode(int, int) {}

void Board::digital_write(int pin, int value) {
  if (pin < 0 || pin >= 64) return;
  pin_state_[pin] = value;
  const int m = motor_of_enable(pin);
  if (m >= 0) {
    const bool on = value != LOW && !wdt_reset_;
    if (on && !en_[m]) en_since_[m] = t_;
    en_[m] = on;
  }
}

int Board::digital_read(int pin) const {
  if (pin == board::kFaultPin) return nfault_low_ ? LOW : HIGH;
  if (pin == board::kWarningPin) return HIGH;
  return (pin >= 0 && pin < 64) ? pin_state_[pin] : LOW;
}

std::uint32_t Board::sensor_counts(int m) const {
  const double angle = opt_.encoder_direction[m] * plant_->q()[m] + opt_.encoder_offset_rad[m];
  const double turns = angle / kTwoPi - std::floor(angle / kTwoPi);
  return static_cast<std::uint32_t>(turns * kCpr) % kCpr;
}

std::uint16_t Board::spi_transfer16(std::uint16_t out, std::uint32_t clock_hz) {
  advance(16.0 / static_cast<double>(clock_hz) + 0.3e-6);
  int selected = -1, count = 0;
  for (int m = 0; m < 2; ++m)
    if (pin_state_[board::kMotor[m].encoder_cs] == LOW) {
      selected = m;
      ++count;
    }
  if (count != 1) return 0xFFFF;  // nobody (or two chips) driving MISO: the line floats high
  Encoder& e = enc_[selected];
  const std::uint16_t answer = e.answer;
  // Decode the command; its answer comes with the next frame (AS5048A pipelining).
  if (!even_parity(out)) {
    e.error = true;
    e.answer = with_parity(0x4000);
    return answer;
  }
  const bool read = (out & 0x4000) != 0;
  const std::uint16_t address = out & 0x3FFF;
  std::uint16_t data = 0;
  if (read && address == 0x3FFF) data = static_cast<std::uint16_t>(sensor_counts(selected));
  if (read && address == 0x0001) e.error = false;  // CLEAR ERROR FLAG
  e.answer = with_parity(static_cast<std::uint16_t>(data | (e.error ? 0x4000 : 0)));
  return answer;
}

void* Board::configure_pwm(int pin_a, int pin_b, int pin_c) {
  for (int m = 0; m < 2; ++m)
    if (board::kMotor[m].pwm_a == pin_a && board::kMotor[m].pwm_b == pin_b &&
        board::kMotor[m].pwm_c == pin_c)
      return &motor_params[m];
  return SIMPLEFOC_DRIVER_INIT_FAILED;
}

void Board::write_duty(void* params, double a, double b, double c) {
  const int m = static_cast<MotorParams*>(params)->motor;
  advance(opt_.cpu_us_per_duty_write * 1e-6);
  duty_[m] = qdd::PhaseValues<double>{a, b, c};
  ++duty_writes_;
  if (en_[m])
    peak_spread_ = std::fmax(peak_spread_, std::fmax(a, std::fmax(b, c)) - std::fmin(a, std::fmin(b, c)));
}

void* Board::configure_adc(const void* driver_params) {
  return const_cast<void*>(driver_params);  // the motor's params: the ADC pins follow from it
}

float Board::adc_volts(int pin) {
  for (int m = 0; m < 2; ++m) {
    for (int phase = 0; phase < 2; ++phase) {
      if ((phase == 0 ? board::kMotor[m].sense_a : board::kMotor[m].sense_b) != pin) continue;
      const bool powered = en_[m] && !opt_.amps_never_power && t_ - en_since_[m] >= opt_.settle_s;
      double v = opt_.dead_volts;
      if (powered) {
        const qdd::PhaseValues<double> i = plant_->motors().motor(m).phase_currents();
        v = opt_.amp_mid_volts[m][phase] - opt_.amp_gain * opt_.shunt_ohm * (phase == 0 ? i.a : i.b);
      }
      v += opt_.adc_noise_volts * rng_.normal();
      double code = std::nearbyint(v / kAdcFullScale * kAdcLevels);
      code = code < 0.0 ? 0.0 : (code > kAdcLevels ? kAdcLevels : code);
      return static_cast<float>(code / kAdcLevels * kAdcFullScale);
    }
  }
  return 0.0f;
}

void Board::start_timer(std::uint32_t period_us, void (*isr)()) {
  period_s_ = period_us * 1e-6;
  next_mark_ = t_ + period_s_;
  isr_ = isr;
}

void Board::start_watchdog(std::uint32_t timeout_ms) {
  wdt_timeout_ = timeout_ms * 1e-3;
  last_feed_ = t_;
  wdt_on_ = true;
}

}  // namespace hostboard

using hostboard::Board;

// ---- Arduino core ------------------------------------------------------------------------
void pinMode(std::uint8_t pin, std::uint8_t mode) { Board::get().pin_mode(pin, mode); }
void digitalWrite(std::uint8_t pin, std::uint8_t value) { Board::get().digital_write(pin, value); }
int digitalRead(std::uint8_t pin) { return Board::get().digital_read(pin); }
int analogRead(std::uint8_t pin) {
  return static_cast<int>(Board::get().adc_volts(pin) / 3.3f * 4095.0f + 0.5f);
}
void analogWrite(std::uint8_t, int) {}
unsigned long micros() { return static_cast<unsigned long>(Board::get().now() * 1e6); }
unsigned long millis() { return static_cast<unsigned long>(Board::get().now() * 1e3); }
void delay(unsigned long ms) { Board::get().advance(static_cast<double>(ms) * 1e-3); }
void delayMicroseconds(unsigned int us) { Board::get().advance(static_cast<double>(us) * 1e-6); }
void noInterrupts() {}
void interrupts() {}

HardwareSerial Serial;
SPIClass SPI;
TwoWire Wire;

void HardwareSerial::begin(unsigned long) {}
int HardwareSerial::available() { return static_cast<int>(Board::get().serial_rx().size()); }
int HardwareSerial::read() {
  auto& rx = Board::get().serial_rx();
  if (rx.empty()) return -1;
  const int c = rx.front();
  rx.pop_front();
  return c;
}
int HardwareSerial::peek() {
  auto& rx = Board::get().serial_rx();
  return rx.empty() ? -1 : rx.front();
}
int HardwareSerial::availableForWrite() { return 1024; }
std::size_t HardwareSerial::write(std::uint8_t c) {
  Board::get().serial_tx().push_back(c);
  return 1;
}

void SPIClass::begin(std::int8_t, std::int8_t, std::int8_t, std::int8_t) {}
void SPIClass::beginTransaction(SPISettings settings) {
  settings_ = settings;
  in_transaction_ = true;
}
void SPIClass::endTransaction() { in_transaction_ = false; }
std::uint8_t SPIClass::transfer(std::uint8_t data) {
  return static_cast<std::uint8_t>(Board::get().spi_transfer16(data, settings_.clock_hz) & 0xFF);
}
std::uint16_t SPIClass::transfer16(std::uint16_t data) {
  return Board::get().spi_transfer16(data, settings_.clock_hz);
}

// ---- Preferences (NVS) -----------------------------------------------------------------------
bool Preferences::begin(const char* name, bool read_only, const char*) {
  ns_ = name != nullptr ? name : "";
  read_only_ = read_only;
  open_ = false;
  if (ns_.empty() || ns_.size() > 15) return false;  // NVS names: 1..15 characters
  if (read_only) {  // a namespace never written cannot be opened read-only
    bool any = false;
    for (const auto& kv : Board::get().nvs()) any = any || kv.first.rfind(ns_ + "/", 0) == 0;
    if (!any) return false;
  }
  open_ = true;
  return true;
}
void Preferences::end() { open_ = false; }
std::size_t Preferences::putBytes(const char* key, const void* value, std::size_t len) {
  if (!open_ || read_only_ || key == nullptr || std::strlen(key) > 15 || value == nullptr || len == 0)
    return 0;
  const auto* p = static_cast<const std::uint8_t*>(value);
  Board::get().nvs()[ns_ + "/" + key] = std::vector<std::uint8_t>(p, p + len);
  Board::get().nvs_written();
  return len;
}
std::size_t Preferences::getBytesLength(const char* key) {
  if (!open_ || key == nullptr) return 0;
  const auto it = Board::get().nvs().find(ns_ + "/" + key);
  return it == Board::get().nvs().end() ? 0 : it->second.size();
}
std::size_t Preferences::getBytes(const char* key, void* buf, std::size_t max_len) {
  const std::size_t n = getBytesLength(key);
  if (n == 0 || buf == nullptr || n > max_len) return 0;  // too small a buffer: nothing read
  std::memcpy(buf, Board::get().nvs()[ns_ + "/" + key].data(), n);
  return n;
}
bool Preferences::remove(const char* key) {
  if (!open_ || read_only_ || key == nullptr) return false;
  const bool had = Board::get().nvs().erase(ns_ + "/" + key) != 0;
  if (had) Board::get().nvs_written();
  return had;
}

// ---- SimpleFOC's hardware functions (strong definitions over its weak generic ones) -------
void* _configure3PWM(long, const int pinA, const int pinB, const int pinC) {
  return Board::get().configure_pwm(pinA, pinB, pinC);
}
void _writeDutyCycle3PWM(float dc_a, float dc_b, float dc_c, void* params) {
  Board::get().write_duty(params, dc_a, dc_b, dc_c);
}
void* _configureADCLowSide(const void* driver_params, const int, const int, const int) {
  return Board::get().configure_adc(driver_params);
}
void _startADC3PinConversionLowSide() {}
float _readADCVoltageLowSide(const int pin, const void*) { return Board::get().adc_volts(pin); }
void* _driverSyncLowSide(void*, void* cs_params) { return cs_params; }

// ---- platform.hpp --------------------------------------------------------------------------
namespace platform {
bool start_tick_timer(std::uint32_t period_us, void (*on_tick)()) {
  Board::get().start_timer(period_us, on_tick);
  return true;
}
void set_tick_period(std::uint32_t period_us) { Board::get().set_timer_period(period_us); }
bool start_task_watchdog(std::uint32_t timeout_ms) {
  Board::get().start_watchdog(timeout_ms);
  return true;
}
void feed_task_watchdog() { Board::get().feed_watchdog(); }
void pin_low_from_isr(int pin) { Board::get().digital_write(pin, LOW); }
void log(const char* line) {
  std::printf("  [esp32 %8.4f s] %s\n", Board::get().now(), line);
  if (Board::get().options().log_to_serial) {
    Serial.print(line);
    Serial.print("\r\n");
  }
}
}  // namespace platform
