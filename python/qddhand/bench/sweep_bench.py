"""Sweep benchmark (``qddhand bench --only sweep``; optional: about two minutes): how trials
scale over local worker processes (docs/sweeps.md).

Figures (numbers, not pass/fail; ``os.getloadavg`` before and after says how busy the machine
was, since other work on the same cores lowers every rate):

* ``<plant>_trials_per_s_{1,2}_workers`` and ``<plant>_scaling_efficiency_2``: trials per
  second through :func:`qddhand.sweep.run` with 1 and 2 local processes, on the internal plant
  (the thesis circle, 2 s of hand time) and in the MuJoCo world (smack-and-snatch of the ball,
  1.15 s); efficiency = rate(2) / (2 rate(1)) (goal >= 0.9).
* ``<plant>_trial_ms_1_worker_vs_2``: one trial's own wall time inside each sweep: when it
  grows with 2 workers, the cores were not free (shared with other work).
* ``<plant>_worker_busy_1_vs_2``: the share of the sweep's wall time the workers spent inside
  trials (sum of the trials' wall times / (workers x the sweep's)): what the engine itself
  loses (pool start, queues, results), whatever the load.
* ``circle_wall_s_per_trial``: the cost of one trial as it gets longer (0.25-8 s of hand
  time), in this process.
* ``overhead_ms_per_trial_{inline,1_worker}``: what the sweep adds per trial over calling the
  trial function itself -- inline (workers=0: hashing, the store's JSON line, the DataFrame)
  and through one worker process (plus pickling and the pool's queues), one trial per task and
  ten (``chunk=10``).
"""

from __future__ import annotations

import os
import tempfile
import time
from typing import Any, Dict, List

from ..thesis.results import register_bench

__all__ = ["bench_sweep"]


def _rate(trial: Any, ps: List[Dict[str, Any]], workers: int, store: Any = None, chunk: int = 1) -> tuple:
    """(trials per second of the whole sweep, mean wall time of one trial inside it (s), the
    share of the workers' time spent in trials)."""
    from ..studies import sweep

    t0 = time.perf_counter()
    df = sweep.run(trial, ps, workers=workers, progress=False, store=store, chunk=chunk)
    dt = time.perf_counter() - t0
    if df["error"].notna().any():
        raise RuntimeError(f"bench: a trial failed: {df['error'].dropna().iloc[0]}")
    return len(ps) / dt, float(df["wall_s"].mean()), float(df["wall_s"].sum()) / (dt * max(workers, 1))


@register_bench("sweep", optional=True)
def bench_sweep(n_internal: int = 60, n_world: int = 40) -> Dict[str, Any]:
    """Trials per second on 1 and 2 workers, the cost per trial against its length and the
    sweep's overhead per trial (see the module docstring)."""
    try:
        from ..studies import sweep, trials
    except ImportError as exc:  # pragma: no cover - the sweep extra is missing
        return {"skipped": f"{exc} (pip install 'qddhand[sweep]')"}
    out: Dict[str, Any] = {"cores": os.cpu_count(), "loadavg_before": list(os.getloadavg())}
    plants = {"internal": (trials.circle, [{"seconds": 2.0, "seed": i, "stiffness": 300.0 + i} for i in range(n_internal)]),
              "mujoco": (trials.smack, [{"object": "ball", "seed": i, "x": 1e-4 * i} for i in range(n_world)])}
    for name, (trial, ps) in plants.items():
        # Warm: the trial's imports and MuJoCo's first model, and the sweep's own (pandas:
        # about half a second, once per process), so the 1-worker run does not pay them.
        sweep.run(trial, ps[:1], workers=0, progress=False)
        (r1, w1, u1), (r2, w2, u2) = _rate(trial, ps, 1), _rate(trial, ps, 2)
        out[f"{name}_trials_per_s_1_worker"] = round(r1, 2)
        out[f"{name}_trials_per_s_2_workers"] = round(r2, 2)
        out[f"{name}_scaling_efficiency_2"] = round(r2 / (2 * r1), 3)
        # A trial that takes longer beside another one: the cores are shared (or contended),
        # which no scheduler can hide.
        out[f"{name}_trial_ms_1_worker_vs_2"] = [round(w1 * 1e3, 1), round(w2 * 1e3, 1)]
        out[f"{name}_worker_busy_1_vs_2"] = [round(u1, 3), round(u2, 3)]
    lengths = [0.25, 1.0, 4.0, 8.0]
    cost = {}
    for s in lengths:
        t0 = time.perf_counter()
        trials.circle({"seconds": s})
        cost[f"{s:g}"] = round(time.perf_counter() - t0, 4)
    out["circle_wall_s_per_trial"] = cost
    out["circle_wall_s_per_hand_s"] = round((cost["8"] - cost["1"]) / 7.0, 4)
    ps = [{"seconds": 0.25, "seed": i} for i in range(40)]
    t0 = time.perf_counter()
    for p in ps:
        trials.circle(dict(p))
    bare = (time.perf_counter() - t0) / len(ps)
    with tempfile.TemporaryDirectory() as tmp:
        inline = 1.0 / _rate(trials.circle, ps, 0, store=os.path.join(tmp, "a.jsonl"))[0]
        one = 1.0 / _rate(trials.circle, ps, 1, store=os.path.join(tmp, "b.jsonl"))[0]
        ten = 1.0 / _rate(trials.circle, ps, 1, store=os.path.join(tmp, "c.jsonl"), chunk=10)[0]
    out["bare_trial_ms"] = round(bare * 1e3, 2)
    out["overhead_ms_per_trial_inline"] = round((inline - bare) * 1e3, 3)
    out["overhead_ms_per_trial_1_worker"] = round((one - bare) * 1e3, 3)
    out["overhead_ms_per_trial_1_worker_chunk_10"] = round((ten - bare) * 1e3, 3)
    out["loadavg_after"] = list(os.getloadavg())
    return out
