// Google Benchmark figures for the core's hot paths, in float (the MCU's type) and double (the
// host's): one FOC step, one joint and one Cartesian impedance evaluation, one
// FingerController::tick. Each reports ns per step; nothing is asserted.
// Run: build/<dir>/cpp/bench/bench_core   (configure with -DQDD_BUILD_BENCH=ON)
#include <benchmark/benchmark.h>

#include "core_workloads.hpp"

namespace {

using namespace qdd::bench;

template <class T>
void BM_FocStep(benchmark::State& state) {
  FocWorkload<T> w;
  std::uint32_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(w.step(i++));
}

template <class T>
void BM_JointImpedance(benchmark::State& state) {
  ImpedanceWorkload<T> w;
  std::uint32_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(w.joint_step(i++));
}

template <class T>
void BM_CartesianImpedance(benchmark::State& state) {
  ImpedanceWorkload<T> w;
  std::uint32_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(w.cartesian_step(i++));
}

template <class T>
void BM_ControllerTick(benchmark::State& state) {
  ControllerWorkload<T> w;
  std::uint32_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(w.step(i++));
}

BENCHMARK_TEMPLATE(BM_FocStep, float);
BENCHMARK_TEMPLATE(BM_FocStep, double);
BENCHMARK_TEMPLATE(BM_JointImpedance, float);
BENCHMARK_TEMPLATE(BM_JointImpedance, double);
BENCHMARK_TEMPLATE(BM_CartesianImpedance, float);
BENCHMARK_TEMPLATE(BM_CartesianImpedance, double);
BENCHMARK_TEMPLATE(BM_ControllerTick, float);
BENCHMARK_TEMPLATE(BM_ControllerTick, double);

}  // namespace
