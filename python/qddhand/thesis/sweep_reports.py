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

__all__ = ["wilson", "SMACK_SPACE", "run_s1", "run_s2", "render", "BEGIN", "END"]


def wilson(successes: int, n: int, z: float = 1.959964) -> Tuple[float, float]:
    """The Wilson score interval (default 95 %) of a success rate ``successes / n``: unlike
    p +- z sqrt(p (1 - p) / n) it stays inside [0, 1] and is not empty at 0 or n successes."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / d
    # At 0 or n successes one bound is exact (0 or 1); rounding must not move it past p.
    return (0.0 if successes == 0 else max(0.0, c - h), 1.0 if successes == n else min(1.0, c + h))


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
def run_s1(plot: Optional[str] = None, quick: bool = False, seed: int = 0, *, workers: Optional[int] = None,
           client: Any = None) -> Result:
    """S1: smack-and-snatch over randomised trials (:data:`SMACK_SPACE`) per object, 200 each
    (quick: 6), on all cores. Metrics per object: trials, successes, the rate and its 95 %
    Wilson interval, how many broke, rates by table height and by |x| (three bins each),
    mean peak force and time to grasp of the successes. Passes when every trial ran.
    ``workers`` / ``client`` choose the engine (:func:`qddhand.sweep.run`: a Dask cluster)."""
    from ..studies import sweep, trials

    n = 6 if quick else 200
    ps = []
    for i, name in enumerate(_OBJECTS):
        ps += [dict(p, object=name) for p in sweep.sample(n, SMACK_SPACE, seed=1000 * seed + i)]
    df = sweep.run(trials.smack, ps, progress=not quick, workers=workers, client=client)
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
    from ..library import plot

    fig, ax = plot.figure(ncols=2, size=(4.6, 3.6))
    for col, (key, edges, label) in enumerate((("by_table_height_m", t_edges, "table height above R11's (mm)"),
                                               ("by_abs_x_m", x_edges, "object off the centre line |x| (mm)"))):
        a = ax[0, col]
        for j, name in enumerate(_OBJECTS):
            bins = m[name][key]
            mid = np.array([0.5 * (b["from"] + b["to"]) for b in bins]) * 1e3 + (j - 1) * 0.25
            rate = np.array([np.nan if b["rate"] is None else b["rate"] for b in bins])
            lo = np.maximum(rate - np.array([b["ci95"][0] for b in bins]), 0.0)
            hi = np.maximum(np.array([b["ci95"][1] for b in bins]) - rate, 0.0)
            a.errorbar(mid, rate, yerr=[lo, hi], marker="o", capsize=3,
                       label=f"{name}: {m[name]['successes']} of {m[name]['trials']} held")
        a.set_xlabel(label)
        a.set_ylabel("success rate (95 % Wilson interval)")
        a.set_ylim(-0.05, 1.05)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    ax[0, 0].set_title("S1 smack-and-snatch, randomised")
    return plot.save(fig, path)


@register("S2")
def run_s2(plot: Optional[str] = None, quick: bool = False, seed: int = 0, *, workers: Optional[int] = None,
           client: Any = None) -> Result:
    """S2: the thesis circle (one lap, R4) with gains tuned by Optuna (:func:`qddhand.tune.tune`,
    60 trials; quick: 10 on half a lap) against the thesis's gains (200 N/m, 1.5 N s/m): mean
    error the cost; overshoot <= 2 mm, peak current <= 2 A, peak commanded force <= 5 N the
    constraints. Passes when the tuned gains are feasible and track with less error.
    ``workers`` / ``client`` as for :func:`run_s1`; the study is the same on any engine
    (batches of 2 trials)."""
    from ..studies import trials, tune

    fixed = {"seconds": math.pi if quick else 2 * math.pi, "seed": seed}
    space = {"stiffness": (100.0, 6000.0, "log"), "damping": (0.3, 12.0, "log")}
    limits = {"max_overshoot": 0.002, "max_current": 2.0, "max_force": 5.0}
    task = tune.circle_task(**limits)
    res = tune.tune(trials.circle, space, *task, n_trials=10 if quick else 60, fixed=fixed,
                    start=[trials.THESIS_CIRCLE_GAINS], seed=seed, progress=not quick, workers=workers,
                    client=client, batch=2)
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

    from ..library import plot

    fig, ax = plot.figure(ncols=2, size=(4.4, 3.8))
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
    return plot.save(fig, path)


# ------------------------------------------------------------------ docs/sweeps.md's table
BEGIN = "<!-- sweeps table: python -m qddhand.sweep_reports (from qddhand reproduce S1 S2 S3 --json) -->"
END = "<!-- end of sweeps table -->"


def _ci(r: Dict[str, Any]) -> str:
    return f"{r['rate']:.2f} ({r['ci95'][0]:.2f}-{r['ci95'][1]:.2f})" if r["n" if "n" in r else "trials"] else "-"


def _row_s1(m: Dict[str, Any]) -> str:
    parts = []
    for name in _OBJECTS:
        r = m[name]
        tb = " / ".join(f"{b['rate']:.2f}" if b["n"] else "-" for b in r["by_table_height_m"])
        xb = " / ".join(f"{b['rate']:.2f}" if b["n"] else "-" for b in r["by_abs_x_m"])
        parts.append(f"{name} {r['successes']} of {r['trials']} = {_ci(r)}, {r['broken']} broken; by table "
                     f"height 0-5 / 5-10 / 10-15 mm: {tb}; by abs(x) 0-4 / 4-8 / 8-12 mm: {xb}")
    return "; ".join(parts)


def _row_s2(m: Dict[str, Any]) -> str:
    th, tu, g = m["thesis"], m["tuned"], m["tuned_gains"]
    return (f"thesis 200 N/m, 1.5 N s/m: mean error {1e3 * th['mean_error_m']:.2f} mm (max "
            f"{1e3 * th['max_error_m']:.1f}, overshoot {1e3 * th['overshoot_m']:.1f} mm), peak current "
            f"{th['peak_current_a']:.2f} A; tuned ({m['trials']} trials) {g['stiffness']:.0f} N/m, "
            f"{g['damping']:.2f} N s/m: {1e3 * tu['mean_error_m']:.2f} mm (max {1e3 * tu['max_error_m']:.1f}, "
            f"overshoot {1e3 * tu['overshoot_m']:.1f} mm), {tu['peak_current_a']:.2f} A; "
            f"{m['error_ratio']:.1f}x less error")


def _row_s3(m: Dict[str, Any]) -> str:
    host = m["host"]["by_gains"]
    worst = [(k, v["largest_stable_delay_s"]) for k, v in host.items()]
    never = [k for k, d in worst if d is None]
    th = host.get("k200_b1.5", {}).get("largest_stable_delay_s")
    return (f"MCU loop stable in {m['mcu']['stable']} of {m['mcu']['cells']} cells (to "
            f"{1e3 * max(m['grid']['delay']):g} ms); host loop in {m['host']['stable']} of "
            f"{m['host']['cells']}, {m['host_unstable_at_or_beyond_uart_cycle']} unstable at delays of "
            f"one {m['uart_baud_assumed']:.0f} baud exchange ({1e3 * m['uart_cycle_s']:.2f} ms) or more; "
            f"the thesis gains stay stable up to {'-' if th is None else f'{1e3 * th:g} ms'}; "
            f"{len(never)} of {len(worst)} gain pairs unstable even at 1 ms")


_ROWS = {"S1": ("smack-and-snatch, randomised (table, place, size, mass, friction, noise)", _row_s1,
                "every trial ran"),
         "S2": ("circle gains tuned by Optuna vs the thesis's", _row_s2,
                "tuned feasible (overshoot <= 2 mm, <= 2 A, <= 5 N) and better"),
         "S3": ("stability map: stiffness x damping x link delay, MCU vs host loop", _row_s3,
                "MCU stable everywhere, host not")}


def render(runs: Sequence[Dict[str, Any]]) -> str:
    """docs/sweeps.md's table of measured figures from ``qddhand reproduce S1 S2 S3 --json``."""
    lines = [BEGIN, "| # | report | measured | criterion |", "|---|---|---|---|"]
    for r in runs:
        what, row, crit = _ROWS[r["id"]]
        lines.append(f"| {r['id']} | {what} | {row(r['metrics'])} | {crit}{'' if r['passed'] else ' (FAILED)'} |")
    lines.append(END)
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m qddhand.sweep_reports s.json [--write]``: prints (or writes into
    docs/sweeps.md) the table from the reports' JSON."""
    import argparse
    import json
    from pathlib import Path

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("json", help="output of qddhand reproduce S1 S2 S3 --json")
    ap.add_argument("--write", action="store_true", help="replace the table in docs/sweeps.md")
    args = ap.parse_args(argv)
    runs = json.loads(Path(args.json).read_text())
    table = render(runs if isinstance(runs, list) else [runs])
    if not args.write:
        print(table)
        return 0
    doc = Path(__file__).resolve().parents[3] / "docs" / "sweeps.md"
    text = doc.read_text()
    a, b = text.index(BEGIN), text.index(END) + len(END)
    doc.write_text(text[:a] + table + text[b:])
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
