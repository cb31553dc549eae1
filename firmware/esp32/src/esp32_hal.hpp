#pragma once
// The ESP32 HAL of the finger firmware over SimpleFOC's hardware classes: BLDCDriver3PWM for
// the DRV8302 gates, LowsideCurrentSense for its shunt amplifiers, MagneticSensorSPI for the
// AS5048A at boot and the pipelined As5048a read in the loop. SimpleFOC's own BLDCMotor/FOC
// loop is not used: the core's FingerController (the code the host and the virtual hand run)
// closes every loop. Here live the board's safety duties: enable, settle, then calibrate the
// current offsets (EN_GATE powers the amplifiers) with a plausibility check; the duty cap of
// the low-side window; the board fault latch, which disables the gates; the calibration
// record in NVS (Arduino-ESP32's Preferences), written without tripping the stall guard.

#include <Arduino.h>
#include <SimpleFOC.h>

#include "as5048a.hpp"
#include "board.hpp"
#include "hal.hpp"

//! Why the board disabled the gates. Latched until reset, except kBoardFaultApp, which follows
//! FingerApp's faults (the host clears those).
enum BoardFault : std::uint32_t {
  kBoardFaultNone = 0,
  kBoardFaultOffsets = 1u << 0,    //!< current-sense offsets not near mid-rail at boot
  kBoardFaultDriver = 1u << 1,     //!< nFAULT low
  kBoardFaultWarning = 1u << 2,    //!< nOCTW low (over-temperature / over-current warning)
  kBoardFaultCurrent = 1u << 3,    //!< implausible phase current or a saturated ADC
  kBoardFaultEncoder = 1u << 4,    //!< AS5048A frames bad several times in a row
  kBoardFaultAlignment = 1u << 5,  //!< the rotor did not follow the alignment sweep
  kBoardFaultOverrun = 1u << 6,    //!< the loop missed more than 1 % of its FOC ticks
  kBoardFaultStall = 1u << 7,      //!< the loop stopped; the timer interrupt dropped the gates
  kBoardFaultConfig = 1u << 8,     //!< registers disagree with what alignment measured
  kBoardFaultInit = 1u << 9,       //!< a SimpleFOC init() failed
  kBoardFaultApp = 1u << 10,       //!< FingerApp reports a fault (watchdog, temperature, ...)
};

//! A short name of the lowest set bit of a BoardFault mask ("none" for 0).
const char* board_fault_name(std::uint32_t faults);

class Esp32Hal final : public qdd::firmware::Hal {
 public:
  Esp32Hal();
  //! SPI, encoders, fault inputs, drivers (gates still off). False if SimpleFOC's init failed.
  bool begin(float bus_voltage, float pwm_frequency);
  //! Enables the gates at zero voltage, waits board::kGateSettleMs, then calibrates the current
  //! offsets and checks them (and nFAULT). On failure the gates are off again, the fault is
  //! latched and why() says which motor and phase.
  bool enable_and_calibrate();
  //! Latches `fault` and disables both gates (duties 0.5 first). reason (may be null) is kept.
  void trip(std::uint32_t fault, const char* reason);
  //! Gates follow FingerApp's faults: off while app_faults != 0, back on when cleared (only
  //! if no board fault is latched).
  void follow_app_faults(std::uint8_t app_faults);
  //! Reads nFAULT and nOCTW; trips on either.
  void check_fault_pins();
  //! Disables the gates from the timer interrupt (no SimpleFOC call: pins only).
  void stall_from_isr();
  bool gates_on() const { return gates_on_; }  //!< EN_GATE high
  std::uint32_t faults() const { return faults_; }  //!< BoardFault bits latched
  const char* why() const { return why_; }     //!< the first trip's reason

  //! The sensor's own count of motor m now (direction not applied): a flushing frame, then up
  //! to four for a good one; false if none came.
  bool sensor_counts(int m, std::uint32_t* counts);
  //! The count SimpleFOC's MagneticSensorSPI reads (boot cross-check of the fast read).
  std::uint32_t simplefoc_counts(int m);
  //! A voltage vector of magnitude u_volts at electrical angle theta_e on motor m (alignment).
  void apply_voltage(int m, float u_volts, float theta_e);
  //! The calibrated zero-current voltages of motor m's phases a and b (V).
  float offset_volts(int m, int phase) const;
  //! The duty cap of the low-side window at this PWM frequency.
  float duty_cap() const { return duty_cap_; }
  //! Duties scaled about 0.5 so that none exceeds cap (the vector's direction kept).
  static qdd::PhaseValues<float> cap_duties(const qdd::PhaseValues<float>& d, float cap);

  std::uint32_t micros() override { return static_cast<std::uint32_t>(::micros()); }
  //! The sensors' own counts (FingerApp's calibration record directs and zeroes them) and the
  //! phase currents; while a board fault is latched the currents read NaN, so the controller
  //! latches kFaultSensor and the host sees the fault in telemetry.
  void read_sensors(qdd::FingerSensors<float>* sensors) override;
  //! Duties, capped for the low-side window; ignored while the gates are off.
  void write_duties(const qdd::FingerDuties<float>& duties) override;
  std::size_t serial_read(std::uint8_t* buf, std::size_t cap) override;
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override;
  //! Writes the record to NVS (namespace board::kNvsNamespace, key board::kNvsKey) and reads
  //! it back; true only when the bytes read back are the bytes given. A flash write stops this
  //! task for milliseconds (tens when NVS erases a page) while the timer interrupt runs on
  //! from IRAM: the bridges rest at zero voltage meanwhile and flash_paused() tells the stall
  //! guard (FingerApp stores only at the end of a run, idle).
  bool store_calibration(const std::uint8_t* data, std::size_t n) override;
  //! The record NVS holds (0 bytes when none, or when it does not fit in cap).
  std::size_t load_calibration(std::uint8_t* buf, std::size_t cap) override;
  //! A flash write is under way or has just ended (until end_flash_pause()): the loop stood
  //! still on purpose, so its timer marks are neither a stall nor an overrun. In IRAM: the
  //! timer interrupt asks while the flash (and so its code cache) is busy.
  bool IRAM_ATTR flash_paused() const { return flash_pause_; }
  void end_flash_pause() { flash_pause_ = false; }  //!< the loop has resynchronised

 private:
  void set_mid(int m);
  void gates(bool on);

  SPIClass spi_;
  BLDCDriver3PWM driver0_, driver1_;
  MagneticSensorSPI sensor0_, sensor1_;
  LowsideCurrentSense sense0_, sense1_;
  BLDCDriver3PWM* driver_[2];
  MagneticSensorSPI* sensor_[2];
  LowsideCurrentSense* sense_[2];
  As5048a encoder_[2];
  float bus_voltage_ = 12.0f;
  float duty_cap_ = 0.84f;
  std::uint32_t last_counts_[2] = {0, 0};
  int bad_frames_[2] = {0, 0};
  std::uint32_t settle_until_us_ = 0;  // after a re-enable: amplifiers powering up until then
  bool settling_ = false;
  std::uint32_t faults_ = kBoardFaultNone;
  bool gates_on_ = false;
  volatile bool flash_pause_ = false;  // read by the timer interrupt
  char why_[120] = "";
};
