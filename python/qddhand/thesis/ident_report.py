"""Result I1: identification on a simulated hand whose truth differs from the defaults, and
the identified description reproducing held-out runs (docs/identification.md, "Measured").

    qddhand reproduce I1 --json --plot i1.png

A truth hand runs the motor-bench excitation (finger detached) and two held-out runs with the
finger attached (the thesis circle, R4's base gains, and a Cartesian step); the fit sees only
the bench recordings. The held-out runs are then simulated with the identified description
and with the default one; the criterion is the mean tracking error |x - x_d| of each
simulation against the held-out recording's.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from ..api import core
from ..library import plot
from ..api.config import HandConfig
from ..api.hand import Hand
from .results import Result, register
from ..studies.ident import excite, identify

__all__ = ["TRUTHS", "truth_config", "truth_values", "held_out", "i1_identification", "BOUNDS",
           "HIDDEN", "hidden_truth", "hidden_truth_run"]

#: Hidden truths (factors on the defaults of docs/hand.md section 5): kt, R, L, rotor inertia,
#: viscous, Coulomb and static friction, cogging amplitude.
TRUTHS: Dict[str, Dict[str, float]] = {
    "T1": {"kt": 1.15, "R": 1.30, "L": 1.35, "J": 1.33, "b": 2.0, "c": 1.5, "static": 1.6, "A": 1.5},
    "T2": {"kt": 0.85, "R": 0.80, "L": 0.75, "J": 0.80, "b": 0.6, "c": 0.7, "static": 0.75, "A": 0.6},
}

#: Relative accuracy (fraction) each parameter is held to, with where it comes from
#: (docs/identification.md, "What is identifiable"): 5 % where the data resolves it.
BOUNDS: Dict[str, tuple] = {
    "kt": (0.05, "back-EMF at speeds to 90 rad/s"),
    "R": (0.05, "voltage equation, currents to 3 A"),
    "L": (0.05, "the w_e L i speed couplings, at electrical speeds to 630 rad/s"),
    "J": (0.05, "torque balance, accelerations to about 2500 rad/s^2"),
    "b": (0.25, "viscous drag at the 90 rad/s a +-3 rad travel allows is at most 1.8 mN m, of "
                "the order of the Coulomb friction and of the fit's 45 mA (1.2 mN m) residual"),
    "c": (0.05, "torque balance while slipping, fast runs and sweeps"),
    "static": (0.30, "breakaway of a detached rotor (1-2 mN m) against the true-current jitter "
                     "the 0.05 A sense noise leaves through the current loop (0.4-0.9 mN m per "
                     "trial; the median of 40 trials)"),
    "A": (0.05, "slow sweeps: ripple below 200 Hz"),
}


#: A hidden truth per motor (the plant's deviations the firmware is not told, qh.HandTruth):
#: factors on the defaults, the cogging phase (rad) and the electrical offset (rad) that the
#: calibration finds before the bench runs.
HIDDEN: Dict[int, Dict[str, float]] = {
    0: {"kt_scale": 0.87, "resistance_scale": 1.25, "inductance_scale": 1.3,
        "coulomb_scale": 1.5, "viscous_scale": 1.6, "cogging_scale": 1.4, "cogging_phase": 0.8,
        "inertia_scale": 1.3, "electrical_offset": 0.6},
    1: {"kt_scale": 0.93, "resistance_scale": 1.1, "inductance_scale": 1.15,
        "coulomb_scale": 1.25, "viscous_scale": 1.3, "cogging_scale": 1.2, "cogging_phase": -1.1,
        "inertia_scale": 1.2, "electrical_offset": -1.0},
}


def hidden_truth(side: str = "left") -> Any:
    """:data:`HIDDEN` on one finger's motors, as a ``qh.HandTruth`` over the defaults."""
    from ..backends.truth import HandTruth

    truth = HandTruth(HandConfig.thesis())
    for k, fields in HIDDEN.items():
        for name, value in fields.items():
            truth.set(side, k, name, value)
    return truth


def hidden_truth_run(seed: int = 0, quick: bool = False) -> Dict[str, Any]:
    """The bench on the hidden-truth plant (firmware told the defaults; calibrated first: sense
    offsets and electrical alignment), identified per motor and compared with :data:`HIDDEN`;
    then the held-out runs recorded on the calibrated truth hand, simulated with the identified
    hand as a truth under the same told defaults (:meth:`Identification.to_truth`), and with
    the defaults alone."""
    told = HandConfig.thesis()
    with Hand.simulated(told, seed=seed + 1, truth=hidden_truth(), finger_attached=False,
                        gravity=False) as bench:
        bench.calibrate(steps=("sense_offset", "align"))
        runs = excite.bench_runs(bench, "left")
    fit = identify(*runs, config=told)
    base = truth_values(told)
    scale = {"kt": "kt_scale", "R": "resistance_scale", "L": "inductance_scale",
             "J": "inertia_scale", "b": "viscous_scale", "c": "coulomb_scale",
             "static": "coulomb_scale", "A": "cogging_scale"}
    params: Dict[str, Any] = {}
    for name, field in scale.items():
        truths = [base[name] * HIDDEN[k][field] for k in (0, 1)]
        fitted = [fit.motors[("left", k)][name].value for k in (0, 1)]
        params[name] = {"truth": truths, "fitted": fitted,
                        "rel_error": [f / t - 1.0 for f, t in zip(fitted, truths)],
                        "bound": BOUNDS[name][0]}
    # The fit sees the ripple in the encoder's angle, which is the rotor's plus
    # electrical_offset / p (qh.HandTruth's convention): phase - (N / p) offset there.
    n_p = told.motor.cogging_periods / told.motor.pole_pairs
    seen = [HIDDEN[k]["cogging_phase"] - n_p * HIDDEN[k]["electrical_offset"] for k in (0, 1)]
    fitted = [fit.motors[("left", k)]["phi"].value for k in (0, 1)]
    params["phi"] = {"truth_in_encoder_angle": seen, "fitted": fitted,
                     "error_rad": [float(np.angle(np.exp(1j * (f - t)))) for f, t in zip(fitted, seen)]}
    params["offset_error"] = {"fitted": [fit.motors[("left", k)]["offset_error"].value
                                         for k in (0, 1)]}

    def run(truth: Any, s: int) -> Dict[str, Any]:
        # every hand calibrated, as the recorded one: they differ in their plants alone
        return held_out(told, s, quick=quick, truth=truth, calibrate=True)

    recorded = run(hidden_truth(), seed + 2)
    sims = {"identified": run(fit.to_truth(), seed + 3), "default": run(None, seed + 3),
            "truth": run(hidden_truth(), seed + 3)}
    repro = {}
    for name in ("circle", "step"):
        e_rec = float(recorded[f"{name}_error"].mean())
        repro[name] = {"recorded_mean_error_m": e_rec}
        for k, sim in sims.items():
            e = float(sim[f"{name}_error"].mean())
            repro[name][f"{k}_mean_error_m"] = e
            repro[name][f"{k}_difference"] = _rel(e, e_rec)
    return {"parameters": params, "held_out": repro, "fit": fit}


def truth_config(factors: Dict[str, float]) -> HandConfig:
    """The default description with the motor parameters scaled by ``factors``."""
    cfg = HandConfig.thesis()
    m = cfg.motor
    m.kv = m.kv / factors.get("kt", 1.0)
    m.phase_resistance *= factors.get("R", 1.0)
    m.phase_inductance *= factors.get("L", 1.0)
    m.rotor_inertia *= factors.get("J", 1.0)
    m.viscous_friction *= factors.get("b", 1.0)
    m.coulomb_friction *= factors.get("c", 1.0)
    m.static_friction *= factors.get("static", 1.0)
    m.cogging_amplitude *= factors.get("A", 1.0)
    cfg.validate()
    return cfg


def truth_values(cfg: HandConfig) -> Dict[str, float]:
    """A description's motor parameters under the names :func:`qddhand.identify` uses."""
    m = cfg.motor
    return {"kt": cfg.torque_constant, "R": m.phase_resistance, "L": m.phase_inductance,
            "J": m.rotor_inertia, "b": m.viscous_friction, "c": m.coulomb_friction,
            "static": m.static_friction, "A": m.cogging_amplitude}


def held_out(config: HandConfig, seed: int, *, quick: bool = False,
             truth: Any = None, calibrate: bool = False) -> Dict[str, Any]:
    """The held-out runs on a simulated hand with ``config`` (finger attached, gravity on),
    each from rest: the thesis circle (2 cm around (0, 6) cm at 1 rad/s, 200 N/m, 1.5 N s/m;
    R4's base run; one lap, two without ``quick``) and a step of the Cartesian setpoint from
    (0, 6) cm by :data:`STEP`. ``truth``: a hidden truth for the plant (the firmware is
    told ``config``); ``calibrate``: ``Hand.calibrate()`` first (offsets, alignment, cogging
    feedforward, joint zero). Returns paths and errors."""
    from .experiments import circle_path, circle_segments

    seconds = 2 * np.pi * (1.0 if quick else 2.0)
    path = circle_path(seconds)
    out: Dict[str, Any] = {}
    fk = core.Finger2R.from_config(config)
    for run, start in (("circle", path[0]), ("step", np.array([0.0, 0.06]))):
        extra = {} if truth is None else {"truth": truth}
        with Hand.simulated(config, seed=seed, **extra) as hand:
            if calibrate:
                hand.calibrate()
            f = hand.left
            f.place(fk.inverse(start))
            hand.step()
            f.cartesian_impedance(start, 200.0, 1.5)
            hand.run(0.5)  # settle at the start, gravity on
            with hand.record() as rec:
                if run == "circle":
                    f.follow(circle_segments(seconds), 200.0, 1.5)
                    hand.run(seconds)
                else:
                    f.cartesian_impedance(np.asarray(f.state.x) + np.asarray(STEP[0]), STEP[1], STEP[2])
                    hand.run(STEP[3])
        d = rec.data
        out[f"{run}_t"] = d["t"] - d["t"][0]
        out[f"{run}_x"] = d["left.x"]
        out[f"{run}_error"] = np.linalg.norm(d["left.x"] - d["left.x_desired"], axis=1)
    out["desired"] = path
    return out


#: The held-out step: setpoint offset (m), stiffness (N/m), damping (N s/m) and the window (s)
#: recorded: its transient, where the inertia and friction shape the response; after it the
#: tip rests wherever stick-slip friction and the cogging detents hold it, a position that
#: noise alone moves by millimetres.
STEP = ((0.015, 0.010), 200.0, 1.5, 0.25)


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


@register("I1")
def i1_identification(plot: Optional[str] = None, quick: bool = False, seed: int = 0,
                      truth: str = "T1") -> Result:
    """I1: identify a truth hand's motors from bench recordings; each parameter within its
    bound (:data:`BOUNDS`); the identified description reproduces the held-out circle's and
    step's mean tracking error within 10 %, where the default description misses by more."""
    if truth not in TRUTHS:
        raise ValueError(f"truth: expected one of {sorted(TRUTHS)}, got {truth!r}")
    true_cfg = truth_config(TRUTHS[truth])
    with Hand.simulated(true_cfg, seed=seed + 1, finger_attached=False, gravity=False) as bench:
        # the bench runs stay full-length under ``quick`` (a few seconds here): shorter ones
        # would not hold the statistical bounds (breakaway trials, current-step swings)
        runs = excite.bench_runs(bench, "left")
    fit = identify(*runs, config=HandConfig.thesis())
    tv = truth_values(true_cfg)
    errors: Dict[str, Any] = {}
    within = True
    for name, t in tv.items():
        per_motor = [ps[name].value for ps in fit.motors.values()]
        rel = [float(v / t - 1.0) for v in per_motor]
        errors[name] = {"truth": t, "fitted": per_motor, "rel_error": rel,
                        "bound": BOUNDS[name][0]}
        within &= max(abs(r) for r in rel) <= BOUNDS[name][0]
    recorded = held_out(true_cfg, seed + 2, quick=quick)
    # "truth" is the floor: the truth's own description, simulated with other sensor noise
    sims = {"identified": held_out(fit.config, seed + 3, quick=quick),
            "default": held_out(HandConfig.thesis(), seed + 3, quick=quick),
            "truth": held_out(true_cfg, seed + 3, quick=quick)}
    metrics: Dict[str, Any] = {"truth": truth, "factors": TRUTHS[truth], "parameters": errors}
    repro = {}
    for run in ("circle", "step"):
        e_rec = float(recorded[f"{run}_error"].mean())
        row = {"recorded_mean_error_m": e_rec}
        for name, sim in sims.items():
            e = float(sim[f"{run}_error"].mean())
            n = min(len(sim[f"{run}_x"]), len(recorded[f"{run}_x"]))
            row[f"{name}_mean_error_m"] = e
            row[f"{name}_difference"] = _rel(e, e_rec)
            row[f"{name}_path_rms_m"] = float(np.sqrt(np.mean(np.sum(
                (sim[f"{run}_x"][:n] - recorded[f"{run}_x"][:n]) ** 2, axis=1))))
        repro[run] = row
    metrics["held_out"] = repro
    reproduces = all(r["identified_difference"] < 0.10 for r in repro.values())
    default_worse = all(r["default_difference"] > 2 * r["identified_difference"]
                        for r in repro.values())
    passed = bool(within and reproduces and default_worse)
    if plot:
        _figure(plot, fit, tv, recorded, sims, repro, truth)
    return Result("I1", passed, metrics,
                  criteria="each parameter within its bound (5 % where resolved); held-out "
                           "circle and step mean tracking error within 10 % with the identified "
                           "description, the default description at least twice as far",
                  plot=plot)


def _figure(path: str, fit: Any, tv: Dict[str, float], recorded: Dict[str, Any],
            sims: Dict[str, Any], repro: Dict[str, Any], truth: str) -> None:
    fig, ax = plot.figure(ncols=2, nrows=2, size=(5.0, 4.0))
    names = list(tv)
    for k, (key, ps) in enumerate(fit.motors.items()):
        vals = [100 * (ps[n].value / tv[n] - 1) for n in names]
        errs = [100 * (ps[n].std or 0) / tv[n] for n in names]
        ax[0, 0].errorbar(np.arange(len(names)) + 0.15 * (k - 0.5), vals, yerr=errs, fmt="o",
                          capsize=2, label=f"{key[0]} motor {key[1] + 1}")
    bounds = [100 * BOUNDS[n][0] for n in names]
    ax[0, 0].bar(np.arange(len(names)), bounds, color="0.9", width=0.6, label="bound")
    ax[0, 0].bar(np.arange(len(names)), [-b for b in bounds], color="0.9", width=0.6)
    ax[0, 0].set_xticks(np.arange(len(names)), names)
    ax[0, 0].set_ylabel("fit / truth - 1 (%)")
    ax[0, 0].set_title(f"I1 ({truth}): identified vs hidden truth")
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].grid(True, alpha=0.3)
    plot.draw_path(ax[0, 1], HandConfig.thesis(), recorded["desired"],
                   [("recorded (truth)", recorded["circle_x"])] +
                   [(f"sim, {k} description", s["circle_x"]) for k, s in sims.items()
                    if k != "truth"],
                   "held-out circle (hand frame, mm)")
    t = recorded["step_t"]
    series = [("recorded (truth)", 1000 * recorded["step_error"])]
    series += [(f"sim, {k}", 1000 * s["step_error"][:len(t)]) for k, s in sims.items()
               if k != "truth"]
    plot.line_plot(ax[1, 0], t, series, "t (s)", "|x - x_d| (mm)", "held-out step")
    labels = ["circle", "step"]
    for j, name in enumerate(("identified", "default", "truth")):
        ax[1, 1].bar(np.arange(2) + 0.27 * j, [100 * repro[r][f"{name}_difference"] for r in labels],
                     width=0.27, color=f"C{j + 1}" if j < 2 else "0.6",  # as the lines
                     label=f"{name} description" + (" (noise floor)" if j == 2 else ""))
    ax[1, 1].axhline(10, color="k", ls="--", lw=1, label="10 %")
    ax[1, 1].set_xticks(np.arange(2) + 0.27, labels)
    ax[1, 1].set_ylabel("mean tracking error vs recorded (%)")
    ax[1, 1].set_title("reproducing the held-out runs")
    ax[1, 1].legend(fontsize=7)
    plot.save(fig, path)
