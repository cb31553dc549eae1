"""Reports built on many trials (docs/sweeps.md), run by ``qddhand reproduce S1`` ... like the
thesis results: each ``run(plot=None, quick=False, seed=0)`` returns a :class:`Result` with
its measured metrics and optionally writes its figure.

* **S1** smack-and-snatch success rate over randomised trials per object (ball, hen's egg,
  30 mm box), with 95 % Wilson intervals, against table height and object position.
* **S2** circle gains tuned by Optuna against the thesis's (R4's base run): error and current.
* **S3** the stability map (:mod:`qddhand.stability`).

Trials run on all cores (:func:`qddhand.sweep.run`); ``quick`` runs a few of each (tests).
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .results import Result, register

__all__ = ["wilson", "SMACK_SPACE", "run_s1", "run_s2"]


def wilson(successes: int, n: int, z: float = 1.959964) -> Tuple[float, float]:
    """The Wilson score interval (default 95 %) of a success rate ``successes / n``: unlike
    p +- z sqrt(p (1 - p) / n) it stays inside [0, 1] and is not empty at 0 or n successes."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


#: S1's randomisation (uniform): the table top up to 15 mm above R11's (unknown to the
#: controller), the object up to 12 mm off the centre line and turned +-0.2 rad, its size
#: +-10 %, its mass +-20 %, its friction coefficient 0.5-1.0, and each trial's noise seed.
SMACK_SPACE: Dict[str, Any] = {"table": (0.0, 0.015), "x": (-0.012, 0.012), "angle": (-0.2, 0.2),
                               "size": (0.9, 1.1), "mass": (0.8, 1.2), "friction": (0.5, 1.0)}
_OBJECTS = ("ball", "egg", "box")


def _rates(df: Any, column: str, edges: Sequence[float]) -> List[Dict[str, Any]]:
    """Success rate with its Wilson interval per bin of ``column``."""
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        g = df[(df[column] >= lo) & (df[column] <= hi)]
        k, n = int(g["success"].sum()), len(g)
        out.append({"from": lo, "to": hi, "n": n, "rate": k / n if n else None, "ci95": list(wilson(k, n))})
    return out


@register("S1")
def run_s1(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """S1: smack-and-snatch over randomised trials (:data:`SMACK_SPACE`) per object, 200 each
    (quick: 6), on all cores. Metrics per object: trials, successes, the rate and its 95 %
    Wilson interval, how many broke, rates by table height and by |x| (three bins each),
    mean peak force and time to grasp of the successes. Passes when every trial ran."""
    from . import sweep, trials

    n = 6 if quick else 200
    ps = []
    for i, name in enumerate(_OBJECTS):
        ps += [dict(p, object=name) for p in sweep.sample(n, SMACK_SPACE, seed=1000 * seed + i)]
    df = sweep.run(trials.smack, ps, progress=not quick)
    metrics: Dict[str, Any] = {"trials_per_object": n}
    t_edges, x_edges = [0.0, 0.005, 0.010, 0.015], [0.0, 0.004, 0.008, 0.012]
    df = df.assign(abs_x=df["x"].abs())
    for name in _OBJECTS:
        g = df[(df["object"] == name) & df["error"].isna()]
        k = int(g["success"].sum())
        ok = g[g["success"].astype(bool)]
        metrics[name] = {
            "trials": len(g), "successes": k, "rate": k / len(g) if len(g) else None,
            "ci95": list(wilson(k, len(g))), "broken": int(g["broken"].sum()),
            "by_table_height_m": _rates(g, "table", t_edges), "by_abs_x_m": _rates(g, "abs_x", x_edges),
            "mean_peak_force_n": float(ok["peak_force_n"].mean()) if len(ok) else None,
            "mean_time_to_grasp_s": float(ok["time_to_grasp_s"].mean()) if len(ok) else None}
    errors = int(df["error"].notna().sum())
    metrics["errors"] = errors
    metrics["mean_trial_wall_s"] = float(df["wall_s"].mean())
    passed = errors == 0 and all(metrics[o]["trials"] == n for o in _OBJECTS)
    out = Result("S1", passed, metrics, f"{n} randomised trials per object ran (rates are measured, "
                 "not judged)")
    if plot:
        out.plot = _s1_figure(metrics, t_edges, x_edges, plot)
    return out


def _s1_figure(m: Dict[str, Any], t_edges: Sequence[float], x_edges: Sequence[float], path: str) -> str:
    from . import plots

    fig, ax = plots.figure(ncols=2, size=(4.6, 3.6))
    for col, (key, edges, label) in enumerate((("by_table_height_m", t_edges, "table height above R11's (mm)"),
                                               ("by_abs_x_m", x_edges, "object off the centre line |x| (mm)"))):
        a = ax[0, col]
        for j, name in enumerate(_OBJECTS):
            bins = m[name][key]
            mid = np.array([0.5 * (b["from"] + b["to"]) for b in bins]) * 1e3 + (j - 1) * 0.25
            rate = np.array([np.nan if b["rate"] is None else b["rate"] for b in bins])
            lo = rate - np.array([b["ci95"][0] for b in bins])
            hi = np.array([b["ci95"][1] for b in bins]) - rate
            a.errorbar(mid, rate, yerr=[lo, hi], marker="o", capsize=3,
                       label=f"{name}: {m[name]['rate']:.2f} of {m[name]['trials']}")
        a.set_xlabel(label)
        a.set_ylabel("success rate (95 % Wilson interval)")
        a.set_ylim(-0.05, 1.05)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    ax[0, 0].set_title("S1 smack-and-snatch, randomised")
    return plots.save(fig, path)


@register("S2")
def run_s2(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """S2: the thesis circle (one lap, R4) with gains tuned by Optuna (:func:`qddhand.tune.tune`,
    60 trials; quick: 10 on half a lap) against the thesis's gains (200 N/m, 1.5 N s/m): mean
    error the cost; overshoot <= 2 mm, peak current <= 2 A, peak commanded force <= 5 N the
    constraints. Passes when the tuned gains are feasible and track with less error."""
    from . import trials, tune

    fixed = {"seconds": math.pi if quick else 2 * math.pi, "seed": seed}
    space = {"stiffness": (100.0, 6000.0, "log"), "damping": (0.3, 12.0, "log")}
    limits = {"max_overshoot": 0.002, "max_current": 2.0, "max_force": 5.0}
    task = tune.circle_task(**limits)
    res = tune.tune(trials.circle, space, *task, n_trials=10 if quick else 60, fixed=fixed,
                    start=[trials.THESIS_CIRCLE_GAINS], seed=seed, progress=not quick)
    thesis = trials.circle({**fixed, **trials.THESIS_CIRCLE_GAINS})
    keys = ("mean_error_m", "max_error_m", "overshoot_m", "oscillation_m", "peak_current_a", "peak_force_n")
    metrics = {"thesis_gains": dict(trials.THESIS_CIRCLE_GAINS), "tuned_gains":
               {k: res.params[k] for k in ("stiffness", "damping")},
               "thesis": {k: thesis[k] for k in keys}, "tuned": {k: res.outcome[k] for k in keys},
               "error_ratio": thesis["mean_error_m"] / res.cost, "trials": res.n_trials,
               "limits": limits, "seconds": fixed["seconds"]}
    passed = bool(res.cost < thesis["mean_error_m"] and all(c <= 0 for c in res.constraints))
    out = Result("S2", passed, metrics, "tuned gains feasible (overshoot, current, force) and below the "
                 "thesis gains' mean error")
    if plot:
        out.plot = _s2_figure(res, fixed, plot)
    return out


def _s2_figure(res: Any, fixed: Dict[str, Any], path: str) -> str:
    import optuna

    from . import plots

    fig, ax = plots.figure(ncols=2, size=(4.4, 3.8))
    done = [t for t in res.study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    feas = [all(c <= 0 for c in t.constraints.values()) for t in done]
    ks = np.array([t.params["stiffness"] for t in done])
    bs = np.array([t.params["damping"] for t in done])
    err = np.array([t.value for t in done]) * 1e3
    a = ax[0, 0]
    sc = a.scatter(ks, bs, c=np.log10(err), cmap="viridis", marker="o", s=22,
                   edgecolors=["k" if f else "r" for f in feas])
    a.set_xscale("log")
    a.set_yscale("log")
    a.plot([200.0], [1.5], "k*", ms=12, label="thesis 200 N/m, 1.5 N s/m")
    a.plot([res.params["stiffness"]], [res.params["damping"]], "r*", ms=12, label="tuned")
    a.set_xlabel("stiffness (N/m)")
    a.set_ylabel("damping (N s/m)")
    a.set_title("S2 trials (red edge: infeasible)")
    a.legend(fontsize=8)
    fig.colorbar(sc, ax=a, label="log10 mean error (mm)")
    a = ax[0, 1]
    best = np.minimum.accumulate(np.where(feas, err, np.inf))
    a.plot(np.arange(1, len(err) + 1), err, ".", label="trial")
    a.plot(np.arange(1, len(err) + 1), best, "-", label="best feasible so far")
    a.axhline(err[0], color="k", ls="--", lw=1, label="thesis gains")
    a.set_yscale("log")
    a.set_xlabel("trial")
    a.set_ylabel("mean error (mm)")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    return plots.save(fig, path)
