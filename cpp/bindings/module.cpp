// qddhand._core: the compiled half of the qddhand package. Each area binds itself.
#include "common.hpp"

#ifndef QDD_VERSION
#define QDD_VERSION "dev"
#endif

PYBIND11_MODULE(_core, m) {
  using namespace qdd::py_bind;
  m.doc() = "qddhand C++ core: kinematics, transmission, impedance, FOC, plant and protocol";
  m.attr("__version__") = QDD_VERSION;
  bind_kinematics(m);
  bind_foc(m);
  bind_config(m);
  bind_controller(m);
  bind_record(m);
  bind_interface(m);
  bind_calibration(m);
  bind_port(m);
  bind_plant(m);
  bind_bench(m);
  bind_serial(m);
  bind_virtual(m);
  // Areas added by the host libraries register below (plant, serial, virtual hand).
}
