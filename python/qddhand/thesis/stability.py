"""S3, the stability map (docs/sweeps.md): where does the Cartesian impedance loop go unstable
when it runs on the host over a slow link instead of on the finger's MCU?

The thesis's first design ("Original plan for control architecture", its section on the
electrical hardware and control architecture) closed the impedance loop on a central
controller that exchanged motor angles and torques with one MCU per motor over UART, and the
finger "oscillated uncontrollably" from that lag. This design runs the loop in the firmware
(1 kHz, beside the current loops). :func:`trial` runs the thesis circle (R4) both ways:

* ``loop="mcu"``: the firmware's own Cartesian impedance; the host streams set points over the
  link, each one arriving ``delay`` late (the link delays the path, not the loop).
* ``loop="host"``: the host polls the finger: it reads the state (sampled when the exchange
  began), computes the Cartesian impedance torque with the core's own law
  (``_core.cartesian_impedance_torque``, the firmware's function), maps it to the two motors'
  i_q (``_core.Transmission``, the torque constant) and commands them in the motor current
  mode (``Finger.motor_currents``); the currents land ``delay`` later, and the next exchange
  starts then -- a polled link's loop period is its round trip.

The thesis gives no baud rate or loop rate for that link; :data:`UART_BAUD` = 115200 (the
ESP32 Arduino core's customary rate, and SimpleFOC's examples') is an assumption, and with
SimpleFOC's ASCII monitor/Commander format (:func:`simplefoc_ascii_bytes`:
one motor's angle and velocity up, its torque down) one exchange takes :func:`uart_cycle_s`
= 2.3 ms. The map sweeps the delay from one impedance period (1 ms) to 20 ms around it.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Optional, Sequence

import numpy as np

from .results import Result, register

__all__ = ["trial", "simplefoc_ascii_bytes", "uart_cycle_s", "binary_cycle_s", "UART_BAUD", "OSCILLATION_LIMIT_M", "run_s3"]

UART_BAUD = 115200.0  #: assumed baud rate of the thesis's first design's UART links (8N1)
#: R4's oscillation index above which a run counts as unstable (m): 10x what the stable
#: circle runs of R4 score (~0.1 mm), below R4's oscillating k = 5000 N/m (7.6 mm).
OSCILLATION_LIMIT_M = 0.001


def _ascii_number(v: float, decimals: int = 4) -> str:
    """How Arduino's ``Serial.print`` renders a value: ints as ints, floats with 4 decimals."""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{v:.{decimals}f}"


def simplefoc_ascii_bytes(command: Sequence[float], telemetry: Sequence[float],
                          command_ids: str = "ABCDEF") -> Dict[str, int]:
    """Bytes SimpleFOC's ASCII tools would use for the same values.

    Commander: one line ``<id><value>\\n`` per value (its parser takes one value per command
    letter), values printed with 4 decimals. Monitor (``motor.monitor()``): values separated by
    ``\\t`` with ``monitor_decimals = 4``, one ``\\r\\n``-terminated line per motor; we put the
    finger's values on the two motors' lines, half each.
    """
    cmd = "".join(f"{command_ids[i % len(command_ids)]}{_ascii_number(v)}\n"
                  for i, v in enumerate(command))
    half = (len(telemetry) + 1) // 2
    lines = [telemetry[:half], telemetry[half:]]
    mon = "".join("\t".join(_ascii_number(v) for v in line) + "\r\n" for line in lines)
    return {"command": len(cmd.encode()), "telemetry": len(mon.encode())}


def uart_cycle_s(baud: float = UART_BAUD) -> float:
    """One polled exchange over a UART at ``baud`` (8N1: 10 bits a byte): one motor's angle
    and velocity in SimpleFOC's ASCII monitor format up, its torque as a Commander line down."""
    b = simplefoc_ascii_bytes(command=[0.1234], telemetry=[1.2345, -12.3456])
    return (b["command"] + b["telemetry"]) * 10.0 / float(baud)


def binary_cycle_s(baud: float = 921600.0) -> float:
    """The same exchange over this project's link (docs/protocol.md): a MotorCurrents command
    down and one telemetry frame up, at ``baud`` (default the ESP32 boards' 921600)."""
    from ..backends.serial import PROTOCOL_WIRE_SIZES as w

    return (w["motor_currents"] + w["telemetry"]) * 10.0 / float(baud)


_KEYS = {"loop", "stiffness", "damping", "delay", "seconds", "seed"}


# long: one trial: the MCU and the host loops share its setup, its run and its outcomes
def trial(p: Mapping[str, Any]) -> Dict[str, Any]:
    """One run of the thesis circle (2 cm radius, 1 rad/s) with the loop on the MCU or the host.
    Parameters: ``loop`` ("mcu" / "host"), ``stiffness`` (N/m, 200), ``damping`` (N s/m,
    1.5), ``delay`` (s, one way of the link and the host loop's period, >= one impedance
    period), ``seconds`` (2 pi), ``seed``.

    Outcomes (error against the path as the link delivers it, ``delay`` late):
    ``mean_error_m``, ``max_error_m``, ``oscillation_m`` (R4's index), ``faulted`` (a finger
    fault stopped the run: joint limit, over-current...), ``stable`` (no fault and oscillation
    under :data:`OSCILLATION_LIMIT_M`), ``saturated`` (share of host commands at the motors'
    current limit, where the host clips them as a current-limited driver would)."""
    from ..api import core
    from ..api.hand import FingerFaultError, Hand
    from ..studies.trials import _known, _seed, _take

    _known(p, _KEYS, "stability.trial")
    loop = p.get("loop", "mcu")
    if loop not in ("mcu", "host"):
        raise ValueError(f"loop: expected 'mcu' or 'host', got {loop!r}")
    k = _take(p, "stiffness", 200.0, low=0.0, high=1e5)
    b = _take(p, "damping", 1.5, low=0.0, high=1e3)
    delay = _take(p, "delay", 0.001, low=0.0, high=1.0)
    seconds = _take(p, "seconds", 2 * math.pi, low=0.1, high=600.0)
    centre, r = np.array([0.0, 0.06]), 0.02

    def path(t: float) -> np.ndarray:
        t = max(t, 0.0)  # before the first set point arrives the finger holds the start
        return centre + r * np.array([math.cos(t), math.sin(t)])

    with Hand.simulated(seed=_seed(p)) as hand:
        cfg, f = hand.config, hand.left
        dt = hand.period
        lag = max(1, int(round(delay / dt)))  # periods: the link's one-way delay = host period
        fk = core.Finger2R.from_config(cfg)
        tr = core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
        kt, i_max = cfg.torque_constant, cfg.motor.max_current
        sc = dict(special_case=cfg.control.special_case > 0.5, theta2_threshold=cfg.control.theta2_threshold,
                  tau_star=cfg.control.tau_star)
        K, B = np.array([k, k]), np.array([b, b])
        f.place(fk.inverse(path(0.0)))
        f.cartesian_impedance(path(0.0), K, B)
        hand.step()
        n = int(round(seconds / dt))
        xs, refs = np.empty((n, 2)), np.empty((n, 2))
        sampled: Optional[Any] = None
        clipped = ticks = 0
        faulted = False
        try:
            for i in range(n):
                t = i * dt
                if i % lag == 0:
                    ticks += 1
                    if loop == "mcu":
                        f.cartesian_impedance(path(t - delay), K, B)
                    else:
                        if sampled is not None:  # the reply to the exchange begun lag periods ago
                            st, ts = sampled
                            out = core.cartesian_impedance_torque(fk, path(ts - delay), K, B, st.theta,
                                                                   st.theta_dot, None, **sc)
                            i_q = np.asarray(tr.motor_torques(out["tau_joint"])) / kt
                            if np.any(np.abs(i_q) > i_max):
                                clipped += 1
                                i_q = np.clip(i_q, -i_max, i_max)
                            f.motor_currents(i_q)
                        sampled = (f.state, t)
                hand.step()
                xs[i] = f.state.x
                refs[i] = path(t - delay)
        except FingerFaultError:
            faulted = True
            xs, refs = xs[:i], refs[:i]
    e = xs - refs
    err = np.linalg.norm(e, axis=1) if len(e) else np.array([np.inf])
    w = 50  # R4's oscillation window (50 periods)
    if len(e) > 3 * w:
        ker = np.ones(w) / w
        hp = np.stack([e[:, j] - np.convolve(e[:, j], ker, "same") for j in range(2)], axis=1)[w:-w]
        osc = float(np.sqrt(np.mean(np.sum(hp ** 2, axis=1))))
    else:
        osc = float("inf")
    return {"mean_error_m": float(err.mean()), "max_error_m": float(err.max()), "oscillation_m": osc,
            "faulted": faulted, "stable": bool(not faulted and osc < OSCILLATION_LIMIT_M),
            "saturated": clipped / max(ticks, 1)}


#: S3's grid: stiffness (N/m) x damping (N s/m) x one-way delay (s), both loops.
GRID = {"stiffness": [200.0, 500.0, 1000.0, 2000.0], "damping": [0.5, 1.5, 3.0, 6.0],
        "delay": [0.001, 0.002, 0.003, 0.005, 0.008, 0.012, 0.02]}
_QUICK = {"stiffness": [200.0, 1000.0], "damping": [1.5], "delay": [0.001, 0.012]}


def _largest_stable_delay(g: Any) -> Optional[float]:
    """The largest delay (s) up to which every delay of a (stiffness, damping) cell is stable."""
    best = None
    for d, ok in zip(g["delay"], g["stable"]):
        if not ok:
            break
        best = d
    return best


@register("S3")
def run_s3(plot: Optional[str] = None, quick: bool = False, seed: int = 0, *, workers: Optional[int] = None,
           client: Any = None) -> Result:
    """S3: the stability map. Every (stiffness, damping, delay) of :data:`GRID` (quick: 4
    cells) with the loop on the MCU and on the host (:func:`trial`, one lap of the circle;
    quick: 1.5 s). Metrics per loop: stable cells of all, and for each (stiffness, damping)
    the largest delay up to which it stays stable. Passes when the MCU loop is stable in
    every cell and the host loop is not (it goes unstable within the swept delays).
    ``workers`` / ``client`` choose the engine (:func:`qddhand.sweep.run`)."""
    from ..studies import sweep

    grid = _QUICK if quick else GRID
    ps = sweep.grid(loop=["mcu", "host"], **grid, seconds=1.5 if quick else 2 * math.pi, seed=seed)
    df = sweep.run(trial, ps, progress=not quick, workers=workers, client=client).sort_values(["loop", "stiffness", "damping", "delay"])
    metrics: Dict[str, Any] = {"uart_baud_assumed": UART_BAUD, "uart_cycle_s": uart_cycle_s(),
                               "binary_921600_cycle_s": binary_cycle_s(),
                               "oscillation_limit_m": OSCILLATION_LIMIT_M, "grid": grid,
                               "errors": int(df["error"].notna().sum())}
    for loop in ("mcu", "host"):
        d = df[df["loop"] == loop]
        cells = {}
        for (k, b), g in d.groupby(["stiffness", "damping"]):
            cells[f"k{k:g}_b{b:g}"] = {"largest_stable_delay_s": _largest_stable_delay(g),
                                       "oscillation_m": [min(v, 1.0) for v in g["oscillation_m"]],
                                       "mean_error_m": [min(v, 1.0) for v in g["mean_error_m"]]}
        metrics[loop] = {"stable": int(d["stable"].sum()), "cells": len(d), "by_gains": cells}
    at_uart = df[(df["loop"] == "host") & (df["delay"] >= uart_cycle_s())]
    metrics["host_unstable_at_or_beyond_uart_cycle"] = int((~at_uart["stable"].astype(bool)).sum())
    passed = bool(metrics["errors"] == 0 and metrics["mcu"]["stable"] == metrics["mcu"]["cells"]
                  and metrics["host"]["stable"] < metrics["host"]["cells"])
    out = Result("S3", passed, metrics, "MCU loop stable in every cell; the host loop over the link "
                 "goes unstable within the swept delays")
    if plot:
        out.plot = _figure(df, grid, plot)
    return out


def _figure(df: Any, grid: Dict[str, Any], path: str) -> str:
    from ..library import plot

    fig, ax = plot.figure(ncols=3, size=(4.0, 4.2))
    b0 = 1.5 if 1.5 in grid["damping"] else grid["damping"][0]
    delays_ms = np.array(grid["delay"]) * 1e3
    for col, loop in enumerate(("mcu", "host")):
        a = ax[0, col]
        d = df[(df["loop"] == loop) & (df["damping"] == b0)]
        z = np.array([[float(d[(d["stiffness"] == k) & (d["delay"] == dl)]["oscillation_m"].iloc[0])
                       for dl in grid["delay"]] for k in grid["stiffness"]])
        im = a.imshow(np.log10(np.clip(z, 1e-5, 1.0) * 1e3), origin="lower", aspect="auto",
                      cmap="magma", vmin=-2, vmax=2)
        for i, k in enumerate(grid["stiffness"]):
            for j, dl in enumerate(grid["delay"]):
                if not bool(d[(d["stiffness"] == k) & (d["delay"] == dl)]["stable"].iloc[0]):
                    a.text(j, i, "x", ha="center", va="center", color="c", fontsize=12)
        a.set_xticks(range(len(delays_ms)), [f"{v:g}" for v in delays_ms])
        a.set_yticks(range(len(grid["stiffness"])), [f"{k:g}" for k in grid["stiffness"]])
        a.set_xlabel("link delay = loop period (ms)")
        a.set_ylabel("stiffness (N/m)")
        a.set_title(f"{'MCU loop (this design)' if loop == 'mcu' else 'host loop over the link'}, b = {b0:g}")
        fig.colorbar(im, ax=a, label="log10 oscillation (mm); x: unstable")
    a = ax[0, 2]
    floor = 0.5 * delays_ms[0]  # drawn for "unstable even at the shortest delay"
    for b, mk in zip(grid["damping"], "o^vD<>"):  # markers tell apart lines that coincide
        d = df[(df["loop"] == "host") & (df["damping"] == b)]
        best = [_largest_stable_delay(d[d["stiffness"] == k]) for k in grid["stiffness"]]
        a.plot(grid["stiffness"], [floor if v is None else v * 1e3 for v in best], mk + "-",
               ms=9 - 1.5 * grid["damping"].index(b), label=f"host loop, b = {b:g} N s/m")
    d = df[df["loop"] == "mcu"]
    worst = [min((_largest_stable_delay(d[(d["stiffness"] == k) & (d["damping"] == b)]) or 0.0)
                 for b in grid["damping"]) * 1e3 for k in grid["stiffness"]]
    a.plot(grid["stiffness"], [v if v > 0 else floor for v in worst], "ks--", lw=2,
           label="MCU loop, every b (stable to the\nlongest delay swept)")
    a.axhline(uart_cycle_s() * 1e3, color="k", ls=":", lw=1, label=f"one {UART_BAUD:.0f} baud exchange")
    a.axhline(binary_cycle_s() * 1e3, color="k", ls="-.", lw=1, label="one binary exchange at 921600 baud")
    a.axhline(floor, color="0.6", lw=0.8)
    a.text(grid["stiffness"][0], floor * 1.08, f"unstable at {delays_ms[0]:g} ms", fontsize=7, color="0.4")
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel("stiffness (N/m)")
    a.set_ylabel("largest stable delay (ms)")
    a.set_xticks(grid["stiffness"], [f"{k:g}" for k in grid["stiffness"]])
    a.minorticks_off()
    a.set_title("S3 stability boundary")
    a.grid(True, alpha=0.3)
    a.set_ylim(floor * 0.8, 2.5 * delays_ms[-1])
    a.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    return plot.save(fig, path)
