// WorldStepper: the MuJoCo world's per-physics-step work in C++ -- both FingerDrives, mj_step,
// the hand pose, and the contact scan (net force on each finger, normal forces on each object,
// their peaks) -- so that a step costs little more than a bare mj_step (its user:
// python/qddhand/backends/mujoco.py; `qddhand bench` reports world_step_cost_ratio). It is the
// world's only step. MuJoCo is not linked: its functions come as addresses from the library the
// mujoco Python package has loaded, its structs from the headers that package ships
// (QDD_MUJOCO_INCLUDE at build time, required); a runtime library of another version is refused
// (the backend says so first, naming the fix).
#include <pybind11/stl.h>

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "common.hpp"
#include "drive/finger_drive.hpp"

namespace qdd::py_bind {

//! The FingerDrive binding's object (bind_drive.cpp).
struct Bound;
//! Advances both coupled drives by dt and writes their torques; impedance ticks run.
int step_drive_pair(Bound& left, Bound& right, double dt);
//! Sets a drive's truth contact force (N, finger frame).
void set_drive_contact_force(Bound& b, double fx, double fy);
//! The Bound behind a Python FingerDrive (TypeError otherwise).
Bound* bound_from(py::handle drive);

namespace {

using StepFn = void (*)(const mjModel*, mjData*);
using VersionFn = int (*)();

class WorldStepper {
 public:
  WorldStepper(py::object left, py::object right, std::uintptr_t model, std::uintptr_t data,
               std::uintptr_t mj_step, std::uintptr_t mj_version, std::vector<int> owner,
               int objects, std::vector<int> hand_qadr, std::vector<double> pose0,
               std::vector<double> mirror, double dt)
      : left_(std::move(left)), right_(std::move(right)), owner_(std::move(owner)),
        objects_(objects), pose0_(std::move(pose0)), mirror_(std::move(mirror)), dt_(dt) {
    if (model == 0 || data == 0 || mj_step == 0 || mj_version == 0)
      throw py::value_error("model, data, mj_step, mj_version: expected non-null addresses");
    const int v = reinterpret_cast<VersionFn>(mj_version)();
    if (v != mjVERSION_HEADER)
      throw py::value_error("mj_version: the MuJoCo library is version " + std::to_string(v) +
                            ", qddhand was built against " + std::to_string(mjVERSION_HEADER) +
                            " (mujoco " QDD_MUJOCO_RELEASE ")");
    if (hand_qadr.size() != 2 || pose0_.size() != 3 || mirror_.size() != 2 || objects < 0 ||
        !(dt > 0.0))
      throw py::value_error("hand_qadr (2), pose0 (3), mirror (2), objects >= 0, dt > 0 expected");
    m_ = reinterpret_cast<const mjModel*>(model);
    d_ = reinterpret_cast<mjData*>(data);
    if (static_cast<int>(owner_.size()) != m_->ngeom)
      throw py::value_error("owner: expected one entry per geom (" + std::to_string(m_->ngeom) + ")");
    step_ = reinterpret_cast<StepFn>(mj_step);
    qx_ = hand_qadr[0];
    qz_ = hand_qadr[1];
    pose_ = pose0_;
    force_.assign(static_cast<std::size_t>(objects) * 5, 0.0);
    peak_.assign(static_cast<std::size_t>(objects), 0.0);
    peak_finger_.assign(static_cast<std::size_t>(objects), 0.0);
    c_ = std::cos(pose0_[2]);
    s_ = std::sin(pose0_[2]);
    left_b_ = bound_from(left_);
    right_b_ = bound_from(right_);
  }

  //! n physics steps; returns the impedance ticks of the last one.
  int run(long n, bool contacts) {
    int ticks = 0;
    for (long k = 0; k < n; ++k) {
      ticks = step_drive_pair(*left_b_, *right_b_, dt_);
      step_(m_, d_);
      pose_[0] = pose0_[0] + d_->qpos[qx_];
      pose_[1] = pose0_[1] + d_->qpos[qz_];
      if (contacts) scan();
    }
    return ticks;
  }

  std::vector<double> pose_, force_, peak_, peak_finger_;
  double tip_[4] = {0, 0, 0, 0};

 private:
  void scan() {
    const int n = d_->ncon;
    std::fill(force_.begin(), force_.end(), 0.0);
    if (n == 0) {
      if (touching_) {
        touching_ = false;
        std::fill(tip_, tip_ + 4, 0.0);
        set_drive_contact_force(*left_b_, 0.0, 0.0);
        set_drive_contact_force(*right_b_, 0.0, 0.0);
      }
      return;
    }
    std::fill(tip_, tip_ + 4, 0.0);
    for (int i = 0; i < n; ++i) {
      const mjContact& con = d_->contact[i];
      if (con.efc_address < 0 || con.geom[0] < 0 || con.geom[1] < 0) continue;
      const int a = owner_[static_cast<std::size_t>(con.geom[0])];
      const int b = owner_[static_cast<std::size_t>(con.geom[1])];
      const bool finger = (a >= 0 && a <= 1) || (b >= 0 && b <= 1);
      if (!(finger || a >= 4 || b >= 4)) continue;
      const mjtNum* f = d_->efc_force + con.efc_address;
      const double fn = f[0];
      if (a >= 4) force_[static_cast<std::size_t>(a - 4) * 5 + static_cast<std::size_t>(b >= 0 && b < 4 ? b : 4)] += fn;
      if (b >= 4) force_[static_cast<std::size_t>(b - 4) * 5 + static_cast<std::size_t>(a >= 0 && a < 4 ? a : 4)] += fn;
      if (!finger) continue;
      // Force on geom[1] in world (x, z): normal frame[0..2], tangents frame[3..5], [6..8]
      // (the elliptic cone's efc rows are the contact-frame force).
      const mjtNum* fr = con.frame;
      const double t1 = con.dim >= 3 ? f[1] : 0.0, t2 = con.dim >= 3 ? f[2] : 0.0;
      const double fx = fn * fr[0] + t1 * fr[3] + t2 * fr[6];
      const double fz = fn * fr[2] + t1 * fr[5] + t2 * fr[8];
      const double hx = c_ * fx - s_ * fz, hy = s_ * fx + c_ * fz;  // hand frame
      if (a >= 0 && a <= 1) {
        tip_[2 * a] -= hx;
        tip_[2 * a + 1] -= hy;
      }
      if (b >= 0 && b <= 1) {
        tip_[2 * b] += hx;
        tip_[2 * b + 1] += hy;
      }
    }
    set_drive_contact_force(*left_b_, mirror_[0] * tip_[0], tip_[1]);
    set_drive_contact_force(*right_b_, mirror_[1] * tip_[2], tip_[3]);
    touching_ = true;
    for (int k = 0; k < objects_; ++k) {
      const double* row = &force_[static_cast<std::size_t>(k) * 5];
      double fmax = row[0];
      for (int j = 1; j < 5; ++j) fmax = row[j] > fmax ? row[j] : fmax;
      if (fmax > peak_[static_cast<std::size_t>(k)]) peak_[static_cast<std::size_t>(k)] = fmax;
      const double ff = row[0] > row[1] ? row[0] : row[1];
      if (ff > peak_finger_[static_cast<std::size_t>(k)]) peak_finger_[static_cast<std::size_t>(k)] = ff;
    }
  }

  py::object left_, right_;  // keep the drives alive
  Bound* left_b_ = nullptr;
  Bound* right_b_ = nullptr;
  std::vector<int> owner_;
  int objects_;
  std::vector<double> pose0_, mirror_;
  double dt_;
  const mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  StepFn step_ = nullptr;
  int qx_ = 0, qz_ = 0;
  double c_ = 1.0, s_ = 0.0;
  bool touching_ = false;
};

// A numpy view of a stepper-owned buffer (the stepper stays alive while the view does).
py::array view(std::vector<double>& v, std::vector<py::ssize_t> shape, py::handle owner) {
  return py::array_t<double>(shape, v.data(), owner);
}

}  // namespace

void bind_world_stepper(py::module_& m) {
  py::class_<WorldStepper>(m, "WorldStepper",
      "The MuJoCo world's per-step work in C++ (both FingerDrives, mj_step, the hand pose, the "
      "contact scan): see python/qddhand/backends/mujoco.py. Refuses a MuJoCo library of another "
      "version than the headers it was built with (WORLD_STEPPER_MUJOCO_VERSION, from the "
      "mujoco package WORLD_STEPPER_MUJOCO_RELEASE).")
      .def(py::init<py::object, py::object, std::uintptr_t, std::uintptr_t, std::uintptr_t,
                    std::uintptr_t, std::vector<int>, int, std::vector<int>, std::vector<double>,
                    std::vector<double>, double>(),
           py::arg("left"), py::arg("right"), py::arg("model"), py::arg("data"),
           py::arg("mj_step"), py::arg("mj_version"), py::arg("owner"), py::arg("objects"),
           py::arg("hand_qadr"), py::arg("pose0"), py::arg("mirror"), py::arg("dt"))
      .def("run", &WorldStepper::run, py::arg("steps"), py::arg("contacts"),
           "Runs physics steps (drives, mj_step, pose, contacts when asked); returns the "
           "impedance ticks of the last step.")
      .def_property_readonly("pose", [](py::object self) {
             WorldStepper& w = self.cast<WorldStepper&>();
             return view(w.pose_, {3}, self); }, "Hand pose (x, z, phi) (m, m, rad), live view.")
      .def_property_readonly("force", [](py::object self) {
             WorldStepper& w = self.cast<WorldStepper&>();
             return view(w.force_, {static_cast<py::ssize_t>(w.force_.size() / 5), 5}, self); },
             "Normal force (N) on object k from left, right, palm, table, other objects; live.")
      .def_property_readonly("peak_force", [](py::object self) {
             WorldStepper& w = self.cast<WorldStepper&>();
             return view(w.peak_, {static_cast<py::ssize_t>(w.peak_.size())}, self); },
             "Peak normal force (N) on each object; live, writable (reset).")
      .def_property_readonly("peak_finger_force", [](py::object self) {
             WorldStepper& w = self.cast<WorldStepper&>();
             return view(w.peak_finger_, {static_cast<py::ssize_t>(w.peak_finger_.size())}, self); },
             "Peak normal force (N) of a finger on each object; live, writable (reset).")
      .def_property_readonly("tip_force", [](const WorldStepper& w) {
             Array a({2, 2});
             std::copy(w.tip_, w.tip_ + 4, a.mutable_data());
             return a; }, "Net contact force on each finger (N, hand frame), (2, 2).");
  m.attr("WORLD_STEPPER_MUJOCO_VERSION") = mjVERSION_HEADER;
  m.attr("WORLD_STEPPER_MUJOCO_RELEASE") = QDD_MUJOCO_RELEASE;
}

}  // namespace qdd::py_bind
