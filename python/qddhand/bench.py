"""Simulation benchmarks (``qddhand bench``): how fast the internal simulated hand runs.

Figures (numbers, not pass/fail):

* ``realtime_factor``: simulated seconds per wall-clock second of the whole two-finger hand
  (4 motors with the full electrical model, sensors, both finger dynamics, both controllers at
  5 kHz / 1 kHz), advanced by one Python call (goal >= 200 on one core).
* ``step_overhead_us``: what ``hand.step()`` costs beyond the C++ work of one period (goal
  <= 5 us): the time of one ``hand.step()`` minus the time per period inside a long run
  (not clamped, so timing noise can make it slightly negative).
* ``core_*``: the core figures from ``qddhand._core.bench_core_steps`` when it is built in.
"""

from __future__ import annotations

import time
from typing import Any, Dict

import numpy as np

from . import _core
from .config import HandConfig
from .hand import Hand
from .results import register_bench

__all__ = ["bench_sim"]


def _busy_hand() -> Hand:
    """Both fingers tracking circles under Cartesian impedance (every part of the plant works)."""
    hand = Hand.simulated(HandConfig.thesis())
    path = np.c_[0.02 * np.cos(np.arange(20000) * 1e-3), 0.02 * np.sin(np.arange(20000) * 1e-3) + 0.06]
    for f in hand.fingers:
        f.cartesian_impedance(path[0], stiffness=300.0, damping=2.0)
    for s in (0, 1):
        hand.backend.set_trajectory(s, path)
    return hand


@register_bench("sim")
def bench_sim(seconds: float = 5.0, repeats: int = 3) -> Dict[str, Any]:
    """Real-time factor of the simulated hand and the Python overhead of ``hand.step()``."""
    hand = _busy_hand()
    periods = int(round(seconds / hand.period))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        hand.backend.step(periods)
        best = min(best, time.perf_counter() - t0)
    per_period_us = best / periods * 1e6
    n = 3000
    step_best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            hand.step()
        step_best = min(step_best, time.perf_counter() - t0)
    step_us = step_best / n * 1e6
    out: Dict[str, Any] = {
        "realtime_factor": seconds / best,
        "period_cpp_us": per_period_us,
        "hand_step_us": step_us,
        "step_overhead_us": step_us - per_period_us,  # raw: may read slightly < 0 (noise)
        "substeps_per_foc_period": int(hand.backend.options["substeps"]),
        "electrical_steps_per_mechanical_step": int(hand.backend.options["mechanical_ratio"]),
        "foc_rate_hz": 1.0 / hand.backend.sim.foc_period,
        "impedance_rate_hz": 1.0 / hand.period,
    }
    hand.close()
    if hasattr(_core, "bench_core_steps"):
        core = _core.bench_core_steps(100000)
        if isinstance(core, dict):
            out.update({f"core_{k}": v for k, v in core.items()})
        else:
            out["core"] = core
    return out
