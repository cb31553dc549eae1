#pragma once
// Electrical alignment of one motor at boot: the sweep runs here on the board; its analysis,
// which cannot be fooled (direction, pole pairs, offset, and a refusal naming the motor when the
// rotor did not follow), is the portable one every backend's calibration uses
// (firmware/app/motor_alignment.hpp), worded by firmware/app/calibration_text.hpp.

#include <cstdint>

#include "motor_alignment.hpp"  // firmware/app: AlignmentSettings, the portable analysis

class Esp32Hal;

using qdd::firmware::AlignmentSettings;

//! What the sweep found: the portable result and, when refused, why (names the motor).
struct AlignmentResult : qdd::firmware::AlignmentResult {
  char reason[200] = "";
};

//! The analysis on recorded samples (14-bit counts), with its reason worded.
AlignmentResult analyse_alignment(int motor, const float* theta_e, const std::uint32_t* counts,
                                  int n, int n_forward, int pole_pairs_register,
                                  const AlignmentSettings& settings);

//! Runs the sweep on motor m (gates on) and analyses it.
AlignmentResult align_motor(Esp32Hal& hal, int m, int pole_pairs_register,
                            const AlignmentSettings& settings);
