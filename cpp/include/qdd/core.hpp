#pragma once
//! Everything in the portable core, for users who want one include.

#include "qdd/controller.hpp"
#include "qdd/encoder.hpp"
#include "qdd/foc.hpp"
#include "qdd/hand_config.hpp"
#include "qdd/impedance.hpp"
#include "qdd/kinematics.hpp"
#include "qdd/status.hpp"
#include "qdd/transmission.hpp"
#include "qdd/types.hpp"
