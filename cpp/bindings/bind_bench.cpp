// _core.bench_core_steps(n): times the core's hot paths with std::chrono inside C++, so
// `qddhand bench` can report core figures without Google Benchmark installed. The workloads are
// the ones cpp/bench/bench_core.cpp runs under Google Benchmark.
#include <chrono>
#include <string>

#include "../bench/core_workloads.hpp"
#include "common.hpp"

namespace qdd::py_bind {

namespace {

// Mean ns per call of step(i) over n calls, after a short warm-up.
template <class F>
double ns_per_step(std::uint32_t n, F&& step) {
  using Clock = std::chrono::steady_clock;
  volatile double sink = 0;
  for (std::uint32_t i = 0; i < 1000u; ++i) sink = sink + static_cast<double>(step(i));
  const Clock::time_point t0 = Clock::now();
  double acc = 0;
  for (std::uint32_t i = 0; i < n; ++i) acc += static_cast<double>(step(i));
  const Clock::time_point t1 = Clock::now();
  sink = sink + acc;
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / n;
}

template <class T>
void time_scalar(std::uint32_t n, const std::string& suffix, py::dict& out) {
  bench::FocWorkload<T> foc;
  bench::ImpedanceWorkload<T> imp;
  bench::ControllerWorkload<T> ctl;
  bench::ControllerWorkload<T> ctl_cog(true);
  out[("foc_step_" + suffix + "_ns").c_str()] = ns_per_step(n, [&](std::uint32_t i) { return foc.step(i); });
  out[("joint_impedance_" + suffix + "_ns").c_str()] =
      ns_per_step(n, [&](std::uint32_t i) { return imp.joint_step(i); });
  out[("cartesian_impedance_" + suffix + "_ns").c_str()] =
      ns_per_step(n, [&](std::uint32_t i) { return imp.cartesian_step(i); });
  out[("controller_tick_" + suffix + "_ns").c_str()] =
      ns_per_step(n, [&](std::uint32_t i) { return ctl.step(i); });
  out[("controller_tick_cogging_" + suffix + "_ns").c_str()] =
      ns_per_step(n, [&](std::uint32_t i) { return ctl_cog.step(i); });
}

}  // namespace

void bind_bench(py::module_& m) {
  m.def("bench_core_steps", [](long long n) {
        if (n < 1 || n > 100000000LL)
          throw py::value_error("n: expected a step count in [1, 1e8], got " + std::to_string(n));
        const auto steps = static_cast<std::uint32_t>(n);
        py::dict out;
        out["n"] = n;
        time_scalar<float>(steps, "float", out);
        time_scalar<double>(steps, "double", out);
        return out;
      },
      py::arg("n") = 100000,
      "Times n steps each of foc_step, joint and Cartesian impedance, and "
      "FingerController.tick, in float and double, with std::chrono inside C++. Returns a dict "
      "of mean ns per step: foc_step_float_ns, foc_step_double_ns, joint_impedance_float_ns, "
      "..., controller_tick_double_ns, plus n.");
}

}  // namespace qdd::py_bind
