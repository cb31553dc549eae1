"""Simulation benchmarks (``qddhand bench``): how fast the internal simulated hand runs.

Figures (numbers, not pass/fail):

* ``realtime_factor``: simulated seconds per wall-clock second of the whole two-finger hand
  (4 motors with the full electrical model, sensors, both finger dynamics, both controllers at
  5 kHz / 1 kHz), advanced by one Python call (goal >= 200 on one core);
  ``realtime_factor_two_substeps`` the same hand with two electrical sub-steps per FOC period
  (the default until one was shown exact), measured in the same run: before and after.
* ``step_overhead_us``: what ``hand.step()`` costs beyond the C++ work of one period (goal
  <= 5 us): the time of one ``hand.step()`` minus the time per period inside a long run
  (not clamped, so timing noise can make it slightly negative).
* ``state_read_us``: one ``finger.state`` read from Python (goal <= 3 us); ``state_x_us`` the
  same plus reading ``.x`` from it.
* ``cartesian_command_us``: one ``finger.cartesian_impedance(x_d, k, b)`` from Python through
  the Hand API's argument checks (goal <= 3 us); ``backend_cartesian_command_us`` the backend
  call alone with checked arrays (what the Hand API adds is the difference).
* ``live_*``: the Jupyter live plot (:mod:`qddhand.live`) beside a recording, the hand paced
  to real time (``bench_live``).
* ``core_*``: the core figures from ``qddhand.core.bench_core_steps`` when it is built in.
"""

from __future__ import annotations

import time
from typing import Any, Dict

import numpy as np

from ..api.core import bench_core_steps
from ..api import paths
from ..api.config import HandConfig
from ..api.hand import Hand
from ..thesis.results import register_bench

__all__ = ["bench_sim", "bench_record", "bench_live"]


def _busy_hand(**options: Any) -> Hand:
    """Both fingers following circles on the firmware's trajectory ring under Cartesian
    impedance (every part of the plant and of the application works)."""
    hand = Hand.simulated(HandConfig.thesis(), **options)
    for f in hand.fingers:
        f.follow(paths.circle((0.0, 0.06), 0.02, 0.0, 20.0, 20.0), stiffness=300.0, damping=2.0)
    return hand


def _per_call_us(fn, n: int, repeats: int) -> float:
    """Best of ``repeats`` runs of ``n`` calls, in us per call."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6


@register_bench("sim")
def bench_sim(seconds: float = 5.0, repeats: int = 3) -> Dict[str, Any]:
    """Real-time factor of the simulated hand, the Python overhead of ``hand.step()``, and the
    cost of reading a finger's state and sending it a Cartesian command."""
    # Before and after in one run: the plant split each FOC period into two electrical
    # sub-steps until its integrator was shown exact for one (tests/python/backends/test_physics.py).
    best_two = np.inf
    for _ in range(repeats):
        two = _busy_hand(substeps=2, mechanical_ratio=2)
        periods = int(round(seconds / two.period))
        t0 = time.perf_counter()
        two.backend.step(periods)
        best_two = min(best_two, time.perf_counter() - t0)
        two.close()
    hand = _busy_hand()
    periods = int(round(seconds / hand.period))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        hand.backend.step(periods)
        best = min(best, time.perf_counter() - t0)
    per_period_us = best / periods * 1e6
    step_us = _per_call_us(hand.step, 3000, repeats)
    finger = hand.left
    x_d, k, b, inf = np.array([0.0, 0.07]), np.array([300.0, 300.0]), np.array([2.0, 2.0]), np.array([np.inf, np.inf])
    state_us = _per_call_us(lambda: finger.state, 20000, repeats)
    state_x_us = _per_call_us(lambda: finger.state.x, 20000, repeats)
    cmd_us = _per_call_us(lambda: finger.cartesian_impedance(x_d, 300.0, 2.0), 20000, repeats)
    backend = hand.backend
    raw_cmd_us = _per_call_us(lambda: backend.port(0).set_cartesian_impedance(x_d, k, b, inf), 20000, repeats)
    out: Dict[str, Any] = {
        "realtime_factor": seconds / best,
        "realtime_factor_two_substeps": seconds / best_two,
        "period_cpp_us": per_period_us,
        "hand_step_us": step_us,
        "step_overhead_us": step_us - per_period_us,  # raw: may read slightly < 0 (noise)
        "state_read_us": state_us,
        "state_x_us": state_x_us,
        "cartesian_command_us": cmd_us,
        "backend_cartesian_command_us": raw_cmd_us,
        "substeps_per_foc_period": int(hand.backend.options["substeps"]),
        "electrical_steps_per_mechanical_step": int(hand.backend.options["mechanical_ratio"]),
        "foc_rate_hz": 1.0 / hand.backend.sim.foc_period,  # the app's, live
        "impedance_rate_hz": 1.0 / hand.period,
    }
    hand.close()
    if bench_core_steps is not None:
        core = bench_core_steps(100000)
        if isinstance(core, dict):
            out.update({f"core_{k}": v for k, v in core.items()})
        else:
            out["core"] = core
    return out


def _rss_mb() -> float:
    """This process's resident set size (MB; Linux /proc, NaN elsewhere)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


@register_bench("record")
def bench_record(seconds: float = 60.0, rss_minutes: float = 5.0) -> Dict[str, Any]:
    """Recordings on disk (docs/recordings.md), internal backend, both fingers busy at 1 kHz:
    ``disk_mb_per_min`` of Parquet per simulated minute, ``memory_mb_per_min`` of the same rows
    held in memory (``rec.data``), ``write_ms_per_sim_s`` what streaming adds to the run per
    simulated second (taking rows from C++ and compressing them), ``rss_first_min_mb`` what a
    streamed recording adds to RSS in its first minute (one chunk of rows in C++, the
    writer's buffers) and ``rss_growth_mb_per_hour`` its growth after that, over
    ``rss_minutes``, scaled to an hour (the file's footer: one entry per column and row
    group)."""
    import os
    import tempfile

    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return {"skipped": "pyarrow is not installed (pip install 'qddhand[record]')"}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.parquet")
        with _busy_hand() as hand:
            hand.run(1.0)
            t0 = time.perf_counter()
            hand.run(seconds)
            plain = time.perf_counter() - t0
            with hand.record() as rec:
                hand.run(seconds)
            memory = sum(a.nbytes for a in rec.data.values())
            del rec
            t0 = time.perf_counter()
            with hand.record(path):
                hand.run(seconds)
            streamed = time.perf_counter() - t0
            disk = os.path.getsize(path)
            rss0 = _rss_mb()
            with hand.record(path):
                hand.run(60.0)
                rss1 = _rss_mb()
                hand.run(60.0 * rss_minutes)
                grown = _rss_mb() - rss1
    per_min = 60.0 / seconds
    return {
        "disk_mb_per_min": round(disk / 1e6 * per_min, 2),
        "memory_mb_per_min": round(memory / 1e6 * per_min, 2),
        "write_ms_per_sim_s": round((streamed - plain) / seconds * 1e3, 2),
        "run_ms_per_sim_s": round(plain / seconds * 1e3, 2),
        "rss_first_min_mb": round(rss1 - rss0, 1),
        "rss_growth_mb_per_hour": round(grown * 60.0 / rss_minutes, 1),
    }


@register_bench("live")
def bench_live(seconds: float = 5.0, fps: float = 30.0) -> Dict[str, Any]:
    """The Jupyter live plot (:mod:`qddhand.live`, bqplot) while the simulated hand runs in
    real time at 1 kHz (``hand.run`` in 1 ms steps, paced to the wall clock) with a recording
    beside it: ``live_fps`` frames drawn per wall second (target ``fps``; goal >= 20),
    ``live_draw_ms`` the kernel's time per frame (decimating and serialising four lines of
    2 s), ``live_rows_missing_from_recording`` rows the recording lacks (goal 0: expected
    rows, counted by period, minus rows recorded, plus gaps in seq) and
    ``live_rows_not_plotted`` the rows the recording has and the plot did not receive."""
    try:
        import bqplot  # noqa: F401
    except ImportError:
        return {"skipped": "bqplot is not installed (pip install 'qddhand[notebook]')"}
    from ..library.live import LivePlot

    with _busy_hand() as hand:
        hand.run(0.5)
        live = LivePlot(hand, signals=["left.x", "left.force"], window=2.0, fps=fps)
        n = int(round(seconds / hand.period))
        with hand.record() as rec:
            t0 = time.monotonic()
            for i in range(n):  # real time: never ahead of the wall clock
                hand.run(hand.period)
                ahead = (i + 1) * hand.period - (time.monotonic() - t0)
                if ahead > 0:
                    time.sleep(ahead)
            wall = time.monotonic() - t0
        live.close()
    st = live.stats()
    seq = rec.data["left.seq"]
    gaps = int(np.sum(np.diff(seq) != 1))
    return {
        "live_fps": round(st["frames"] / wall, 1),
        "live_target_fps": fps,
        "live_draw_ms": round(st["draw_ms"], 2),
        "live_realtime_lag_ms": round((wall - seconds) * 1e3, 1),
        "live_rows_missing_from_recording": int(n - len(seq)) + gaps,
        "live_rows_not_plotted": int(len(seq) - st["rows"]),
    }
