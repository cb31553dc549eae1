#pragma once
// The host model of one finger board, under the ESP32 layer compiled against SimpleFOC's real
// sources: it defines SimpleFOC's weak hardware functions (_configure3PWM, _writeDutyCycle3PWM,
// _configureADCLowSide, _readADCVoltageLowSide, ...), the Arduino/SPI/serial stubs' back ends
// and platform.hpp (tick timer, task watchdog), all on one virtual clock that steps the
// project's simulated plant (cpp/src/plant: qdd::sim::FingerPlant, the real motor, driver and
// finger physics). Modelled parts:
//  - AS5048A on SPI: 16-bit frames, the answer to the previous command (pipelined), even
//    parity, the error flag after a bad-parity command; each mounted with an offset and a
//    direction the test chooses.
//  - DRV8302: EN_GATE enables the bridge (off: the phases float, no current) and powers the
//    shunt amplifiers (off: their outputs sit at dead_volts, valid settle_s after enable); the
//    amplifier SO = mid - GAIN x R_shunt x i with a per-amplifier mid-rail error; nFAULT/nOCTW
//    pins the test can pull low.
//  - The ESP32: a 12-bit ADC at 3.3 V full scale; a hardware timer; a task watchdog whose
//    timeout "resets" the chip (gates off, the firmware stops).
// Costs charged to the clock: SPI frames at their bit clock plus 0.3 us, delay(), an idle loop
// pass of 2 us, and cpu_us_per_duty_write per motor per PWM write as an estimate of the
// controller's maths on the ESP32 (an assumption: the host cannot measure the chip's CPU time).

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "plant/finger_plant.hpp"

namespace hostboard {

struct BoardOptions {
  double encoder_offset_rad[2] = {1.234, 4.321};  //!< sensor angle = dir * q + offset (mech)
  int encoder_direction[2] = {1, 1};              //!< +1 / -1 per motor
  double amp_gain = 40.0;                          //!< DRV8302 GAIN pin (V/V)
  double shunt_ohm = 0.002;                        //!< shunt (ohm)
  double amp_mid_volts[2][2] = {{1.662, 1.641}, {1.655, 1.637}};  //!< SO at zero current
  double dead_volts = 0.30;                        //!< SO while the amplifiers are unpowered
  double settle_s = 0.005;                         //!< EN_GATE high to valid SO
  bool amps_never_power = false;                   //!< a board whose amplifiers stay dead
  double adc_noise_volts = 0.002;                  //!< rms at the ADC pin
  double cpu_us_per_duty_write = 20.0;             //!< assumed ESP32 compute per motor per tick
  qdd::Vec2<double> start_q_offset{0.0, 0.0};      //!< rotor start relative to the homing pose
  qdd::sim::PlantOptions plant{};                  //!< e.g. hold = kLocked
  std::uint64_t seed = 7;
  bool log_to_serial = false;  //!< boot log also on the serial port, as on the chip
  //! The flash's NVS: "" keeps it in memory for this power-up only; a path keeps it in that
  //! file, read at reset and written at every change (a power cycle is the next process).
  std::string nvs_path;
  //! Time one NVS write holds the loop task (s): an assumption (ESP-IDF's NVS writes a small
  //! blob in milliseconds, tens when it must erase a page); the timer interrupt runs on.
  double nvs_write_s = 0.03;
};

class Board {
 public:
  //! The one board the stubs talk to.
  static Board& get();
  //! A fresh board: plant at the homing pose (+ start_q_offset), t = 0, gates off.
  void reset(const BoardOptions& options);

  // ---- clock ----
  double now() const { return t_; }  //!< s since reset
  void advance(double seconds);      //!< steps the plant, fires timer marks, checks the watchdog
  void idle_pass() { advance(2e-6); }  //!< one loop pass that found nothing to do

  // ---- back ends of the stubs and of SimpleFOC's hardware functions ----
  void pin_mode(int pin, int mode);
  void digital_write(int pin, int value);
  int digital_read(int pin) const;
  std::uint16_t spi_transfer16(std::uint16_t out, std::uint32_t clock_hz);
  void* configure_pwm(int pin_a, int pin_b, int pin_c);
  void write_duty(void* params, double a, double b, double c);
  void* configure_adc(const void* driver_params);
  float adc_volts(int pin);
  void start_timer(std::uint32_t period_us, void (*isr)());
  void set_timer_period(std::uint32_t period_us) { period_s_ = period_us * 1e-6; }
  void start_watchdog(std::uint32_t timeout_ms);
  void feed_watchdog() { last_feed_ = t_; }
  std::deque<std::uint8_t>& serial_rx() { return rx_; }  //!< bytes the firmware will read
  std::vector<std::uint8_t>& serial_tx() { return tx_; }  //!< bytes the firmware wrote
  //! NVS: the flash's key-value store, "namespace/key" -> bytes (Preferences' back end).
  std::map<std::string, std::vector<std::uint8_t>>& nvs() { return nvs_; }
  //! A write to NVS: charges nvs_write_s to the clock and persists the file (if any).
  void nvs_written();
  std::uint32_t nvs_writes() const { return nvs_writes_; }  //!< since reset

  // ---- what the test sees and does ----
  bool gate(int m) const { return en_[m]; }  //!< EN_GATE of motor m
  //! Latest duties written to motor m (phases a, b, c).
  qdd::PhaseValues<double> duty(int m) const { return duty_[m]; }
  std::uint32_t duty_writes() const { return duty_writes_; }  //!< PWM writes since reset
  //! Largest spread max(d) - min(d) of one motor's three duties written while its gates were
  //! on, since reset: the line voltage over the bus; 0 means no winding ever saw a voltage.
  double peak_duty_spread() const { return peak_spread_; }
  void set_fault_pin(bool low) { nfault_low_ = low; }        //!< DRV8302 nFAULT
  bool watchdog_reset() const { return wdt_reset_; }          //!< the task watchdog fired
  double watchdog_reset_time() const { return wdt_reset_t_; }  //!< when (s)
  //! The sensor's count of motor m now (noise-free: the model's truth).
  std::uint32_t sensor_counts(int m) const;
  //! True zero-current amplifier output (V) of motor m, phase 0 (a) or 1 (b).
  double amp_mid(int m, int phase) const { return opt_.amp_mid_volts[m][phase]; }
  qdd::sim::FingerPlant& plant() { return *plant_; }  //!< the simulated finger
  const BoardOptions& options() const { return opt_; }  //!< as reset

 private:
  struct Encoder {
    std::uint16_t answer = 0;  // what the next frame returns
    bool error = false;
  };
  void step_plant();
  int motor_of_enable(int pin) const;

  BoardOptions opt_{};
  std::unique_ptr<qdd::sim::FingerPlant> plant_;
  qdd::sim::Rng rng_{1};
  double t_ = 0.0, plant_t_ = 0.0, h_ = 5e-5;
  bool en_[2] = {false, false};
  double en_since_[2] = {0.0, 0.0};
  qdd::PhaseValues<double> duty_[2]{};
  std::uint32_t duty_writes_ = 0;
  double peak_spread_ = 0.0;
  int pin_state_[64] = {};
  bool nfault_low_ = false;
  Encoder enc_[2]{};
  void (*isr_)() = nullptr;
  double period_s_ = 2e-4, next_mark_ = 0.0;
  double wdt_timeout_ = 0.0, last_feed_ = 0.0, wdt_reset_t_ = 0.0;
  bool wdt_on_ = false, wdt_reset_ = false;
  std::map<std::string, std::vector<std::uint8_t>> nvs_;
  std::uint32_t nvs_writes_ = 0;
  std::deque<std::uint8_t> rx_;
  std::vector<std::uint8_t> tx_;
};

}  // namespace hostboard
