// ESP32 HAL over SimpleFOC's driver, sensor and current-sense classes (see esp32_hal.hpp).
#include "esp32_hal.hpp"

#include <Preferences.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "calibration.hpp"
#include "platform.hpp"

namespace {
constexpr float kTwoPi = 6.28318530718f;
constexpr std::uint32_t kCpr = 16384;  // AS5048A, 14 bits
}  // namespace

const char* board_fault_name(std::uint32_t faults) {
  static const char* const kNames[] = {"current-sense offsets", "nFAULT", "nOCTW",
                                       "implausible current", "encoder", "alignment",
                                       "FOC overrun", "loop stalled", "register mismatch",
                                       "init", "app fault"};
  for (unsigned b = 0; b < sizeof(kNames) / sizeof(kNames[0]); ++b)
    if (faults & (1u << b)) return kNames[b];
  return "none";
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
  duty_cap_ = 1.0f - board::kLowSideWindowS * pwm_frequency;
  if (!(duty_cap_ > 0.6f)) {  // the window would leave almost no voltage
    trip(kBoardFaultInit, "PWM frequency too high for the low-side sampling window");
    return false;
  }
  for (int m = 0; m < 2; ++m) {  // gates off before anything else drives the bridge
    pinMode(board::kMotor[m].enable, OUTPUT);
    digitalWrite(board::kMotor[m].enable, LOW);
  }
  pinMode(board::kFaultPin, INPUT_PULLUP);
  pinMode(board::kWarningPin, INPUT_PULLUP);
  spi_.begin(board::kSpiSck, board::kSpiMiso, board::kSpiMosi);
  for (int m = 0; m < 2; ++m) {
    sensor_[m]->init(&spi_);
    encoder_[m].init(&spi_, board::kMotor[m].encoder_cs, board::kEncoderSpiHz);
    driver_[m]->voltage_power_supply = bus_voltage;
    driver_[m]->voltage_limit = bus_voltage;
    driver_[m]->pwm_frequency = static_cast<long>(pwm_frequency);
    if (!driver_[m]->init()) {
      trip(kBoardFaultInit, "BLDCDriver3PWM::init failed");
      return false;
    }
    driver_[m]->disable();  // init() leaves EN_GATE as it was; make "off" explicit
  }
  gates_on_ = false;
  return true;
}

void Esp32Hal::set_mid(int m) {
  const float mid = 0.5f * bus_voltage_;
  driver_[m]->setPwm(mid, mid, mid);
}

void Esp32Hal::gates(bool on) {
  for (int m = 0; m < 2; ++m) {
    if (!driver_[m]->initialized) {  // before init(): the pin alone, never a PWM write
      digitalWrite(board::kMotor[m].enable, LOW);
      continue;
    }
    if (on) {
      driver_[m]->enable();  // EN_GATE high, then SimpleFOC writes 0 V on all phases
      set_mid(m);            // 50 % duty: no voltage across the windings
    } else {
      set_mid(m);
      driver_[m]->disable();
    }
  }
  gates_on_ = on && driver_[0]->initialized && driver_[1]->initialized;
}

bool Esp32Hal::enable_and_calibrate() {
  if (faults_ != kBoardFaultNone) return false;
  gates(true);
  // EN_GATE powers the DRV8302's shunt amplifiers and charge pump: offsets measured before
  // they settle are the dead amplifiers' output, which the current loops would then chase.
  delay(board::kGateSettleMs);
  check_fault_pins();
  if (faults_ != kBoardFaultNone) return false;
  for (int m = 0; m < 2; ++m) {
    sense_[m]->linkDriver(driver_[m]);
    if (!sense_[m]->init()) {  // SimpleFOC: ADC setup, PWM sync, 2000-sample offset average
      trip(kBoardFaultInit, "LowsideCurrentSense::init failed");
      return false;
    }
    set_mid(m);  // init() ends with setPwm(0, 0, 0)
    for (int phase = 0; phase < 2; ++phase) {
      const float v = offset_volts(m, phase);
      if (std::fabs(v - board::kOffsetMidVolts) > board::kOffsetToleranceVolts) {
        char msg[120];
        std::snprintf(msg, sizeof(msg),
                      "motor %d phase %c current-sense offset %.3f V, expected %.2f +- %.2f V",
                      m, phase == 0 ? 'A' : 'B', static_cast<double>(v),
                      static_cast<double>(board::kOffsetMidVolts),
                      static_cast<double>(board::kOffsetToleranceVolts));
        trip(kBoardFaultOffsets, msg);
        return false;
      }
    }
  }
  return true;
}

float Esp32Hal::offset_volts(int m, int phase) const {
  return phase == 0 ? sense_[m & 1]->offset_ia : sense_[m & 1]->offset_ib;
}

void Esp32Hal::trip(std::uint32_t fault, const char* reason) {
  if (faults_ == kBoardFaultNone && reason != nullptr)
    std::snprintf(why_, sizeof(why_), "%s", reason);
  faults_ |= fault;
  gates(false);
}

void Esp32Hal::follow_app_faults(std::uint8_t app_faults) {
  if (app_faults != 0) {
    if (gates_on_) gates(false);
    return;
  }
  // Cleared by the host: back on at zero voltage. EN_GATE also powers the amplifiers again, so
  // for kGateSettleMs the duties stay at 0.5 and the (meaningless) readings are taken as zero.
  if (!gates_on_ && faults_ == kBoardFaultNone) {
    gates(true);
    settle_until_us_ = static_cast<std::uint32_t>(::micros()) + board::kGateSettleMs * 1000u;
    settling_ = true;
  }
}

void Esp32Hal::check_fault_pins() {
  if (digitalRead(board::kFaultPin) == LOW) trip(kBoardFaultDriver, "DRV8302 nFAULT low");
  if (digitalRead(board::kWarningPin) == LOW) trip(kBoardFaultWarning, "DRV8302 nOCTW low");
}

void IRAM_ATTR Esp32Hal::stall_from_isr() {
  for (int m = 0; m < 2; ++m) platform::pin_low_from_isr(board::kMotor[m].enable);
  gates_on_ = false;
  faults_ |= kBoardFaultStall;
}

bool Esp32Hal::sensor_counts(int m, std::uint32_t* counts) {
  // The first frame answers whatever was asked before (a stale angle, or SimpleFOC's NOP,
  // whose answer 0x0000 passes the parity check): only a frame after one of ours is fresh.
  std::uint16_t c = 0;
  encoder_[m & 1].read(&c);
  for (int attempt = 0; attempt < 4; ++attempt) {
    if (encoder_[m & 1].read(&c)) {
      *counts = c;
      return true;
    }
  }
  return false;
}

std::uint32_t Esp32Hal::simplefoc_counts(int m) {
  sensor_[m & 1]->update();
  const float angle = sensor_[m & 1]->getMechanicalAngle();
  return static_cast<std::uint32_t>(static_cast<long>(angle * (kCpr / kTwoPi) + 0.5f)) % kCpr;
}

void Esp32Hal::apply_voltage(int m, float u_volts, float theta_e) {
  // Inverse Park/Clarke of (u_d = u, u_q = 0), centred on half the bus.
  const float a = u_volts * std::cos(theta_e);
  const float b = u_volts * std::cos(theta_e - kTwoPi / 3.0f);
  const float c = u_volts * std::cos(theta_e + kTwoPi / 3.0f);
  const float mid = 0.5f * bus_voltage_;
  if (gates_on_) driver_[m & 1]->setPwm(mid + a, mid + b, mid + c);
}

void Esp32Hal::read_sensors(qdd::FingerSensors<float>* s) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (settling_ && static_cast<std::int32_t>(static_cast<std::uint32_t>(::micros()) - settle_until_us_) >= 0)
    settling_ = false;
  for (int m = 0; m < 2; ++m) {
    std::uint16_t c = 0;
    if (encoder_[m].read(&c)) {
      last_counts_[m] = c;
      bad_frames_[m] = 0;
    } else if (++bad_frames_[m] >= board::kEncoderMaxBadFrames) {
      trip(kBoardFaultEncoder, m == 0 ? "motor 0 encoder: bad SPI frames"
                                      : "motor 1 encoder: bad SPI frames");
    }
    s->encoder_raw[m] = last_counts_[m];
    PhaseCurrent_s i = sense_[m]->getPhaseCurrents();
    if (settling_) i.a = i.b = 0.0f;  // amplifiers powering up after a re-enable
    if (gates_on_ && (std::fabs(i.a) > board::kImplausibleCurrentA ||
                      std::fabs(i.b) > board::kImplausibleCurrentA || !std::isfinite(i.a) ||
                      !std::isfinite(i.b)))
      trip(kBoardFaultCurrent, m == 0 ? "motor 0: implausible phase current"
                                      : "motor 1: implausible phase current");
    const bool board_fault = (faults_ & ~static_cast<std::uint32_t>(kBoardFaultApp)) != 0;
    s->currents[m].a = board_fault ? nan : i.a;
    s->currents[m].b = board_fault ? nan : i.b;
    s->currents[m].c = board_fault ? nan : -(i.a + i.b);  // two shunts: Kirchhoff for c
  }
}

qdd::PhaseValues<float> Esp32Hal::cap_duties(const qdd::PhaseValues<float>& d, float cap) {
  // Scale the vector about 0.5 so that the highest duty is at most the cap: the voltage
  // vector keeps its direction (clipping one phase alone would turn it).
  // Only the high side matters: a low duty leaves the low-side FET on longer.
  const float hi = std::fmax(d.a, std::fmax(d.b, d.c)) - 0.5f;
  const float room = cap - 0.5f;
  if (!(hi > room)) return d;
  const float k = room / hi;
  return {0.5f + (d.a - 0.5f) * k, 0.5f + (d.b - 0.5f) * k, 0.5f + (d.c - 0.5f) * k};
}

void Esp32Hal::write_duties(const qdd::FingerDuties<float>& d) {
  if (!gates_on_ || settling_) return;
  for (int m = 0; m < 2; ++m) {
    const qdd::PhaseValues<float> c = cap_duties(d.motor[m], duty_cap_);
    driver_[m]->setPwm(c.a * bus_voltage_, c.b * bus_voltage_, c.c * bus_voltage_);
  }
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

static_assert(qdd::firmware::kCalibrationRecordBytes <= board::kNvsRecordMax,
              "board::kNvsRecordMax must hold a calibration record");

bool Esp32Hal::store_calibration(const std::uint8_t* data, std::size_t n) {
  std::uint8_t back[board::kNvsRecordMax];
  if (data == nullptr || n == 0 || n > sizeof(back)) return false;
  flash_pause_ = true;  // before the write: the interrupt must not count these marks
  for (int m = 0; m < 2; ++m)
    if (gates_on_) set_mid(m);
  platform::feed_task_watchdog();
  Preferences nvs;
  bool ok = nvs.begin(board::kNvsNamespace, false);
  ok = ok && nvs.putBytes(board::kNvsKey, data, n) == n;
  ok = ok && nvs.getBytes(board::kNvsKey, back, sizeof(back)) == n &&
       std::memcmp(back, data, n) == 0;
  nvs.end();
  platform::feed_task_watchdog();
  return ok;
}

std::size_t Esp32Hal::load_calibration(std::uint8_t* buf, std::size_t cap) {
  Preferences nvs;
  if (buf == nullptr || !nvs.begin(board::kNvsNamespace, true)) return 0;  // none yet
  const std::size_t n = nvs.getBytesLength(board::kNvsKey);
  const std::size_t got = n != 0 && n <= cap ? nvs.getBytes(board::kNvsKey, buf, n) : 0;
  nvs.end();
  return got == n ? got : 0;
}
