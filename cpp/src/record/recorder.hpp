#pragma once
//! One finger's recording (host only): a time column and the schema's columns a backend
//! produces, one row per impedance period (per telemetry frame over serial). Columns grow as
//! rows arrive (capacity reserved up front, so a run within it never allocates).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "record/schema.hpp"

namespace qdd::record {

class FingerRecorder {
 public:
  //! Records the columns `backend` (one Backend bit) produces: a simulator's all, a serial
  //! link's those its telemetry carries (serial_columns()).
  explicit FingerRecorder(std::uint8_t backend = kInternal)
      : FingerRecorder(backend, backend_columns(backend)) {}
  FingerRecorder(std::uint8_t backend, ColumnSet columns) : backend_(backend), set_(columns) {}

  //! Clears and starts; reserves room for `capacity` rows.
  void start(std::size_t capacity);
  //! Stops (the rows stay readable until the next start()).
  void stop() { recording_ = false; }
  bool recording() const { return recording_; }  //!< between start() and stop()
  //! Appends one row when recording (time in s; truth may be null on a backend without it).
  void add(double t, const FingerReport& report, const PlantTruth* truth);
  //! Moves the first min(max_rows, rows()) rows into `out` (its earlier rows are dropped) and
  //! goes on recording after the rest: how a recording streams to disk with bounded memory
  //! (max_rows lets two fingers' recorders give up the same number of rows). Keeps this
  //! recorder's capacity, so a steady chunk size never allocates here.
  void take(FingerRecorder* out, std::size_t max_rows = SIZE_MAX);
  std::size_t rows() const { return t_.size(); }        //!< rows recorded
  std::uint8_t backend() const { return backend_; }     //!< which backend's columns
  ColumnSet column_set() const { return set_; }          //!< the columns it records
  bool has(Column c) const { return (set_ & column_bit(c)) != 0; }  //!< records c
  const std::vector<double>& time() const { return t_; }  //!< s, rows() values
  //! A column, row-major (rows(), width); empty when it is not recorded (has(c) false).
  const std::vector<double>& values(Column c) const {
    return columns_[static_cast<std::size_t>(c)];
  }

 private:
  std::uint8_t backend_;
  ColumnSet set_;
  bool recording_ = false;
  std::vector<double> t_;
  std::vector<double> columns_[kColumnCount];
};

}  // namespace qdd::record
