#pragma once
//! Electrical alignment of one motor that cannot be fooled (portable: the ESP32's boot, the
//! calibration run of every backend, docs/calibration.md): a d-axis voltage sweeps the
//! electrical angle forward by several turns and back; the encoder's motion gives the direction
//! (counts rising or falling as the field turns forward), the pole pairs (electrical angle swept
//! over mechanical angle moved) and the electrical offset (the mean of forward and back, which
//! cancels the lag from friction). The run is refused, with a code and the numbers seen, when
//! the rotor did not move (blocked, an open phase, a stuck encoder), moved by the wrong amount
//! (pole pairs), did not come back, or did not follow the field smoothly.
//!
//! Float only, no heap, no text (the MCU build links no double routine): calibration_text.hpp
//! words the codes on the host and the ESP32.

#include <cstdint>

namespace qdd::firmware {

//! Why a calibration step failed (kNone: it did not).
enum class CalibrationError : std::uint8_t {
  kNone = 0,
  kBadSettings = 1,    //!< too few samples or a sweep longer than the buffer
  kDidNotMove = 2,     //!< the encoder moved less than half the expected angle
  kPolePairs = 3,      //!< the motion implies another pole-pair count than the register's
  kDidNotReturn = 4,   //!< the backward sweep did not bring the rotor back
  kNotSmooth = 5,      //!< a sample's offset deviated beyond max_spread_rad
  kNoCurrent = 6,      //!< the sweep's current was far below V / R: a disconnected winding
  kSenseOffset = 7,    //!< a current-sense offset beyond what a healthy amplifier shows
  kHomingTimeout = 8,  //!< the joints did not come to rest against their stops in time
  kFault = 9,          //!< a fault latched during the run
  kAborted = 10,       //!< the host stopped it (idle, or a new command)
  kNotAligned = 11,    //!< homing asked for without a valid electrical alignment
};

//! How the sweep runs.
struct AlignmentSettings {
  float voltage = 1.0f;          //!< d-axis voltage (V): 5 A in a 0.2 ohm winding
  float ramp_s = 0.2f;           //!< voltage ramp at angle 0 (s)
  float turns = 2.0f;            //!< electrical turns sampled each way
  float turns_per_s = 2.0f;      //!< sweep speed (electrical turns/s)
  int samples_per_turn = 32;     //!< encoder samples per electrical turn
  float max_spread_rad = 0.5f;   //!< largest sample's offset deviation (electrical rad)
  float pole_pair_tolerance = 0.1f;  //!< |measured - register| / register
  float settle_s = 0.1f;         //!< zero voltage after the sweep (s)
};

//! Samples one sweep may hold (both ways): turns x samples_per_turn + 1, twice.
constexpr int kMaxAlignmentSamples = 2 * (4 * 32 + 1);

//! What the sweep found.
struct AlignmentResult {
  bool ok = false;
  CalibrationError error = CalibrationError::kBadSettings;  //!< why not ok
  int direction = 1;             //!< +1: sensor counts rise as the electrical angle rises
  float pole_pairs = 0.0f;       //!< measured (electrical turns swept / mechanical turns moved)
  float offset_rad = 0.0f;       //!< electrical angle offset at sensor count 0 (direction applied)
  float spread_rad = 0.0f;       //!< largest deviation of one sample from its sweep's mean
  float moved_rad = 0.0f;        //!< mechanical angle moved on the forward sweep (signed)
  float back_rad = 0.0f;         //!< mechanical angle moved on the way back (signed)
  float expected_rad = 0.0f;     //!< mechanical angle the forward sweep should move
  float swept_rad = 0.0f;        //!< electrical angle swept forward
};

//! The analysis alone, on recorded samples: theta_e[k] commanded electrical angles, counts[k]
//! sensor counts of a cpr-count encoder, n_forward of them on the forward sweep, the rest on
//! the way back. The electrical angle is pole_pairs x angle(directed count) - offset_rad.
AlignmentResult analyse_alignment(const float* theta_e, const std::uint32_t* counts, int n,
                                  int n_forward, int pole_pairs_register, std::uint32_t cpr,
                                  const AlignmentSettings& settings);

//! a wrapped to [-pi, pi).
float wrap_pi(float a);

}  // namespace qdd::firmware
