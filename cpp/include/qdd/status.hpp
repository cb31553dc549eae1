#pragma once
//! Status codes returned by every fallible core function (the core never throws).

#include <cstdint>

namespace qdd {

//! Result of a core call. kOk is zero so `if (status != Status::kOk)` reads naturally.
enum class Status : std::uint8_t {
  kOk = 0,
  kNotFinite,        //!< an argument is NaN or infinite
  kNegative,         //!< an argument that must be >= 0 is negative
  kNotPositive,      //!< an argument that must be > 0 is zero or negative
  kOutOfRange,       //!< an argument lies outside its documented range
  kUnreachable,      //!< a Cartesian target lies outside the finger's reach
  kJointLimit,       //!< a solution exists only outside the joint limits
  kBufferTooSmall,   //!< a caller-owned buffer cannot hold the result
  kUnknownField,     //!< a parameter name or register id is not known
  kBadFrame,         //!< a protocol frame is malformed (framing, length)
  kCrcMismatch,      //!< a protocol frame failed its CRC
  kVersionMismatch,  //!< peers speak different protocol versions
  kWrongMode,        //!< the request is not valid in the current mode
  kFault,            //!< a latched fault blocks the request
  kTimeout,          //!< no answer within the allowed time
};

//! A short constant name for a status, e.g. "not_finite"; never null.
constexpr const char* status_name(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNotFinite: return "not_finite";
    case Status::kNegative: return "negative";
    case Status::kNotPositive: return "not_positive";
    case Status::kOutOfRange: return "out_of_range";
    case Status::kUnreachable: return "unreachable";
    case Status::kJointLimit: return "joint_limit";
    case Status::kBufferTooSmall: return "buffer_too_small";
    case Status::kUnknownField: return "unknown_field";
    case Status::kBadFrame: return "bad_frame";
    case Status::kCrcMismatch: return "crc_mismatch";
    case Status::kVersionMismatch: return "version_mismatch";
    case Status::kWrongMode: return "wrong_mode";
    case Status::kFault: return "fault";
    case Status::kTimeout: return "timeout";
  }
  return "unknown";
}

}  // namespace qdd
