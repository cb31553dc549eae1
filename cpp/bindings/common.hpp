#pragma once
// Shared helpers for the bindings: the one place where core status codes become exceptions,
// and numpy <-> fixed-size vector conversions with shape checks that name the argument.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>
#include <vector>

#include "finger_app.hpp"
#include "qdd/core.hpp"
#include "qdd/trajectory.hpp"
#include "record/recorder.hpp"

namespace qdd::py_bind {

namespace py = pybind11;
using Vec2d = Vec2<double>;
using Mat2d = Mat2<double>;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

//! Raises ValueError "<what>: <reason>" when s is not kOk.
void throw_if_error(Status s, const std::string& what);

//! A number as Python writes it (repr: the shortest text that reads back the same).
std::string number_text(double v);

//! v as float32; ValueError naming `name` when a finite v lies beyond float32's range.
float to_float32(double v, const char* name);

//! A human reason for a status, e.g. "must be finite (got NaN or inf)".
std::string status_reason(Status s);

//! A (2,) array from any array-like; TypeError/ValueError naming `name` otherwise.
Vec2d to_vec2(const py::object& obj, const char* name);

//! A (2,) pair from a scalar (used for both entries) or a pair; errors name `name`.
Vec2d pair_from(const py::object& obj, const char* name);

//! Side::kLeft / kRight from "left" / "right"; ValueError otherwise.
Side side_from(const std::string& side);

//! ValueError naming the first invalid field of a hand description (after `prefix`), what it
//! broke (its rule, its bound or a relation: the core's tables) and its value (bind_config.cpp).
void check_config(const HandConfig<double>& cfg, const std::string& prefix = "config.");

//! A validated joint impedance command (gains as scalars or pairs); ValueError naming the argument.
JointImpedanceCommand<double> joint_command(const py::object& theta_d, const py::object& k,
                                            const py::object& b);

//! A validated Cartesian impedance command; force_limit None means no limit.
CartesianImpedanceCommand<double> cartesian_command(const py::object& x_d, const py::object& k,
                                                    const py::object& b,
                                                    const py::object& force_limit);

//! Commands for the firmware application (float) from Python arguments, for the backends that
//! call it in-process. Kept cheap (a Python control loop's hot path): a float64 (2,) array is
//! read in place, anything else goes through to_vec2 / pair_from, whose errors name the
//! argument. Validation is the app's (its status says what is wrong).
Vec2<float> vec2f(const py::handle& h, const char* name, bool pair = false);
JointImpedanceCommand<float> joint_command_f(const py::handle& theta_d, const py::handle& k,
                                             const py::handle& b);
//! force_limit None means no limit.
CartesianImpedanceCommand<float> cartesian_command_f(const py::handle& x_d, const py::handle& k,
                                                     const py::handle& b, const py::handle& fl);
firmware::TrajectoryGains trajectory_gains_f(const py::handle& k, const py::handle& b,
                                             const py::handle& fl);

//! A path (qddhand.paths: an (N, 7) array, N >= 1) as validated firmware segments; ValueError
//! naming the first bad row (each segment must pass TrajectorySegment::check()).
std::vector<TrajectorySegment<float>> path_segments(const py::object& path);

//! A register id (index into HandConfig.field_names()); ValueError outside the table.
std::uint16_t register_id(int reg);

//! Outputs as numpy arrays.
Array from_vec2(const Vec2d& v);
Array from_mat2(const Mat2d& m);

//! Applies f to every row of an (..., 2) array (or a single (2,) vector) and returns an array
//! of the same shape: how the kinematics and transmission maps accept batches.
template <class F>
Array map_rows2(const py::object& obj, const char* name, F&& f) {
  Array a = Array::ensure(obj);
  if (!a) throw py::type_error(std::string(name) + ": expected an array of floats");
  if (a.ndim() < 1 || a.shape(a.ndim() - 1) != 2)
    throw py::value_error(std::string(name) + ": expected shape (2,) or (N, 2), got a last axis of " +
                          (a.ndim() < 1 ? std::string("none") : std::to_string(a.shape(a.ndim() - 1))));
  Array out(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
  const double* in = a.data();
  double* o = out.mutable_data();
  const py::ssize_t rows = a.size() / 2;
  for (py::ssize_t r = 0; r < rows; ++r) {
    const Vec2d y = f(Vec2d(in[2 * r], in[2 * r + 1]));
    o[2 * r] = y[0];
    o[2 * r + 1] = y[1];
  }
  return out;
}

void bind_kinematics(py::module_& m);
void bind_foc(py::module_& m);
void bind_config(py::module_& m);
void bind_controller(py::module_& m);
void bind_port(py::module_& m);     //!< FingerPort, every backend's command port (bind_port.cpp)
void bind_plant(py::module_& m);
void bind_finger_drive(py::module_& m);  //!< FingerDrive (called by bind_plant)
void bind_bench(py::module_& m);    //!< core step timings (bench_core_steps)
void bind_serial(py::module_& m);   //!< serial client (issue 4)
void bind_virtual(py::module_& m);  //!< virtual hand (issue 4)

void bind_record(py::module_& m);   //!< the state and recording schema
void bind_interface(py::module_& m);  //!< the interface table (MESSAGES, TELEMETRY_COLUMNS)

//! Telemetry column names (None: the default set) as a mask; errors name `name` and list the
//! columns.
std::uint32_t telemetry_mask(const py::object& columns, const char* name);
//! The names of the columns in a mask, in table order.
py::list telemetry_names(std::uint32_t mask);
void bind_calibration(py::module_& m);  //!< HandTruth, calibration texts (docs/calibration.md)

//! qddhand.CommandRefusedError (a ValueError): the firmware application refused a command, on
//! any backend. Set up by bind_record; the serial DeviceRefusedError derives from it.
PyObject* command_refused_error();
//! What a refusal means for a command, with the remedy, e.g. "refused: fault (a latched fault
//! blocks motion: watchdog; call clear_faults())"; the reasons are port/refusals.hpp's rows.
//! faults: the finger's latched fault byte.
std::string refusal_message(const std::string& command, Status s, std::uint8_t faults);
//! The serial link's exceptions (bind_serial): DeviceRefusedError, and the LinkError subtype of
//! a port::Failure (kLost FingerLostError, kDisconnected DisconnectedError, kTimeout
//! LinkTimeoutError, kVersion VersionMismatchError, else LinkError).
PyObject* device_refused_error();
PyObject* link_error_type(int failure);
//! Raises CommandRefusedError with refusal_message() when s is not kOk.
void check_command(const std::string& command, Status s, std::uint8_t faults);

//! One finger's state as every backend returns it (qddhand.FingerState): the report after the
//! latest impedance tick, the truth where a simulator has it, and which backend produced it.
//! Its attributes are the schema's columns (record/schema.hpp); asking for a column the
//! backend does not produce raises AttributeError saying so.
struct StateView {
  double t = 0;                       //!< hand time (s)
  FingerReport report{};              //!< the firmware application's report
  record::PlantTruth truth{};         //!< simulator truth (valid when the backend has it)
  std::uint8_t backend = record::kInternal;  //!< record::Backend bit
  double age = 0;                     //!< s since the report was received (serial); 0 otherwise
  //! The columns it holds: a simulator's all; over serial those its telemetry carries.
  record::ColumnSet columns = record::backend_columns(record::kInternal);
};

//! A hand recording as a dict of numpy arrays: "t" (N,) and "<side>.<column>" ((N,) or (N, 2))
//! for each column the recorders' backend produces; rows beyond the shorter finger's are cut
//! (serial fingers report independently). Over serial "<side>.t" holds each finger's own time.
py::dict recording_dict(const record::FingerRecorder& left, const record::FingerRecorder& right);

//! The controller state as a dict of numpy arrays (shared by every backend that reports it).
py::dict controller_state_dict(const FingerControlState<double>& s);

//! A calibration report as a dict: state, phase, error, motor, value, reference, message (the
//! error's sentence when failed), stored, steps, motors (direction, electrical_offset, ...).
py::dict calibration_dict(const firmware::CalibrationReport& r);
//! The settings of a run of these steps (bits: 1 sense offsets, 2 alignment, 4 homing, 8
//! cogging; the firmware's defaults otherwise); ValueError naming steps outside 1..15.
firmware::CalibrationSettings calibration_settings(int steps);
//! The calibration report of an app as the backends return it: calibration_dict of its report
//! plus applied_steps (the steps of the record in use).
py::dict app_calibration_dict(const firmware::FingerApp& app);

}  // namespace qdd::py_bind
