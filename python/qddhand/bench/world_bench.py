"""Benchmark of the MuJoCo world: real-time factor with one object, on one core.

Two figures: the hand holding a ball (contacts active, both FingerDrives -- the firmware
application -- sub-stepping their FOC and impedance loops every 1 ms physics step) and the same
world with nothing touching. ``world_step_cost_ratio``: the backend's time per physics step over
a bare ``mujoco.mj_step`` on the same model from the same state (the world's own cost is the
rest: the drives, the contact scan, Python); the goal is <= 1.5.
"""

from __future__ import annotations

import copy
import math
import time
from typing import Any, Dict

import mujoco

from ..api import core
from ..api.config import HandConfig
from ..thesis.results import register_bench
from ..world import objects as ob
from ..world.model import Table

__all__ = ["world_bench"]

_SIDES = (("left", -1.0), ("right", 1.0))


def _rtf(hand: Any, seconds: float) -> tuple:
    """(wall-clock, CPU-time) real-time factors: on a shared machine the CPU figure is the one
    that says what one core does."""
    t0, c0 = time.perf_counter(), time.process_time()
    hand.run(seconds)
    return seconds / (time.perf_counter() - t0), seconds / (time.process_time() - c0)


def step_cost_ratio(hand: Any, steps: int = 2000, repeats: int = 3) -> Dict[str, float]:
    """Backend time per physics step / bare mj_step time, on the same model from the same
    state (best of ``repeats`` runs of ``steps`` steps each, so a busy machine biases neither)."""
    b = hand.backend
    per_period = max(1, int(round(hand.period / b.dt)))
    best_b = best_m = math.inf
    for _ in range(repeats):
        bare = copy.copy(b.data)  # the state the backend is about to step from
        t0 = time.perf_counter()
        b.step(steps // per_period)
        best_b = min(best_b, (time.perf_counter() - t0) / steps)
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(b.model, bare)
        best_m = min(best_m, (time.perf_counter() - t0) / steps)
    return {"ratio": best_b / best_m, "backend_us": best_b * 1e6, "mj_step_us": best_m * 1e6}


@register_bench("world")
def world_bench(seconds: float = 3.0) -> Dict[str, Any]:
    """Real-time factors (simulated s per wall-clock s) of the MuJoCo world with one object."""
    from ..api.hand import Hand
    from ..thesis.world_experiments import GRASP_Y

    r = 0.02
    cfg = HandConfig.thesis()
    frame = core.HandFrame.from_config(cfg)
    finger = core.Finger2R.from_config(cfg)
    # Start with the tips 2 mm off the ball's sides, then squeeze: desired points 12 mm inside
    # the ball, a steady force-closure grasp.
    start = [finger.inverse(frame.to_finger(side, [x * (r + 0.01), GRASP_Y])) for side, x in _SIDES]
    hand = Hand.simulated(cfg, world="mujoco", objects=[ob.ball(r).at(0.0, GRASP_Y)], theta0=start,
                          table=Table(0.0, -0.012, 0.012), hand_pose=(0.0, r + GRASP_Y, math.pi))
    for f, (side, x) in zip(hand.fingers, _SIDES):
        f.cartesian_impedance(frame.to_finger(side, [x * (r + 0.008 - 0.012), GRASP_Y]), 400.0, 6.0)
    hand.run(0.5)
    holding = _rtf(hand, seconds)
    contacts = int(hand.backend.data.ncon)
    force = hand.backend.contact_force("ball")
    cost = step_cost_ratio(hand)
    free = Hand.simulated(world="mujoco", objects=[ob.ball(r).at(0.0, 0.3)])
    for f in free.fingers:
        f.cartesian_impedance([0.0, 0.085], 300.0, 4.0)
    free.run(0.2)
    idle = _rtf(free, seconds)
    cost_free = step_cost_ratio(free)
    return {
        "rtf_holding_ball": round(holding[0], 1),
        "rtf_holding_ball_cpu": round(holding[1], 1),
        "rtf_no_contact": round(idle[0], 1),
        "rtf_no_contact_cpu": round(idle[1], 1),
        "physics_step_s": hand.backend.dt,
        "contacts_while_holding": contacts,
        "tip_forces_while_holding_n": [round(float(force["left"]), 2), round(float(force["right"]), 2)],
        "cpu_us_per_simulated_ms": round(1e3 / holding[1], 1),
        "goal_rtf": 20,
        "world_step_cost_ratio": round(cost["ratio"], 2),
        "world_step_us": round(cost["backend_us"], 1),
        "bare_mj_step_us": round(cost["mj_step_us"], 1),
        "world_step_cost_ratio_no_contact": round(cost_free["ratio"], 2),
        "world_step_in_cpp": hand.backend._stepper is not None,
        "goal_world_step_cost_ratio": 1.5,
    }
