"""Results R14-R15 (docs/hand.md section 6): pushing an object against the palm, and picking a coin
off a table edge, in the MuJoCo world, with the default hand: ``hand.elbows_out`` (each finger's
X points away from the other finger), the preferred theta2 > 0 branch, the tau* special case
on. Shared helpers live in :mod:`.experiments`.

R14 holds the hand upright (palm down, fingers up, as the thesis's hand stands on its base):
the object stands on the palm, the fingertips pinch it, raise it off the palm, then move toward
the palm with the X stiffness halved, so the palm stops it and it slides up in the fingertips.
The playing card stands on its short edge, pinched on its faces; the palm compresses the part
between its end and the pinch, which buckles at that span's Euler load
(:func:`.objects.card_buckling_load`, its break force here). With the X stiffness halved the
palm force stays below it; the same push at full X stiffness bends the card (R14 reports both).
"""

from __future__ import annotations

import copy
import math
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ..api import core
from ..library import grasps
from ..api.config import HandConfig
from ..api.hand import Hand
from .results import Result, register
from ..world import objects as ob
from .world_experiments import _figure, make_hand
from ..world.model import TIP_RADIUS, Table

_UPRIGHT = 0.0  #: hand pose angle with the palm down and the fingers up


def _hand_metrics(config: HandConfig) -> Dict[str, Any]:
    """The hand description's choices these results depend on (the defaults)."""
    return {"elbows_out": bool(config.hand.elbows_out), "special_case": bool(config.control.special_case),
            "theta2_threshold_rad": config.control.theta2_threshold}


def _finger(config: HandConfig) -> Any:
    return core.Finger2R.from_config(config)


# ------------------------------------------------------------------------------------------ R14
#: Per object: pinch height above the palm (m), closing squeeze (N) = stiffness_x x depth,
#: stiffness and damping (X, Y), lift off the palm and travel toward it (m), push time (s).
#: The card's squeeze has a narrow window. While a finger moves, its motors' Coulomb friction
#: and cogging push its tip along X by up to about 0.4 N (friction alone adds ~0.15 N inward
#: while the tips move toward the palm), on top of the commanded force: squeezed with 0.45 N
#: the tips stand off the card after the push; with 0.6 N the palm force (2 mu N, mu = 0.7)
#: comes within 1-5 % of the card's Euler load. Stiff, damped Y tracking lowers the stick-slip
#: peaks; the card is pinched low, so the span the palm compresses is short (load ~ 1/span^2).
_PUSH: Dict[str, Dict[str, Any]] = {
    "pencil": dict(y=0.075, squeeze=1.6, stiffness=(400.0, 400.0), damping=(6.0, 6.0),
                   lift=0.003, travel=0.012, seconds=1.0),
    "card": dict(y=0.060, squeeze=0.5, stiffness=(400.0, 1000.0), damping=(6.0, 15.0),
                 lift=0.002, travel=0.007, seconds=2.0),
}


def _palm_object(name: str, p: Dict[str, Any]) -> ob.WorldObject:
    """The R14 object standing on the palm at hand X = 0."""
    if name == "card":
        # The palm compresses the card between its end and the pinch: at most the pinch height
        # after the lift, whose Euler load is the card's break force.
        o = ob.card(upright=True, span=p["y"] + p["lift"])
        return o.at(0.0, o.size[1])
    o = ob.pencil()
    return o.at(0.0, o.size[1] + o.size[0])  # a rod: half length plus its end cap's radius


def _palm_hand(o: ob.WorldObject, y: float, config: HandConfig, gap: float = 0.003, seed: int = 0) -> Hand:
    """The hand upright with ``o`` standing on the palm, the fingertips (default branch)
    ``gap`` (m) outside its faces at the pinch height ``y`` (m)."""
    frame = core.HandFrame.from_config(config)
    finger = _finger(config)
    reach = o.half_width + TIP_RADIUS + gap
    th = [list(finger.inverse(frame.to_finger(s, [sign * reach, y])))
          for s, sign in (("left", -1.0), ("right", 1.0))]
    return make_hand([o], config=config, table=None, height=0.0, phi=_UPRIGHT, theta0=th, seed=seed)


def _snapshot(backend: Any) -> Any:
    """A copy of the world as it stands (for drawing it later)."""
    import mujoco

    snap = copy.copy(backend)
    snap.data = copy.copy(backend.data)
    snap._pose = backend.hand_pose
    mujoco.mj_forward(snap.model, snap.data)
    return snap


def _push(name: str, cfg: HandConfig, cycles: int, x_scale: float = 0.5, seed: int = 0,
          shots: Optional[List[Any]] = None) -> Tuple[Hand, ob.WorldObject, List[grasps.GraspResult]]:
    """Runs ``cycles`` pushes of object ``name`` on a fresh hand (each: grasp, lift, push with
    the X stiffness scaled by ``x_scale``, gravity reset); ``shots`` collects a copy of the
    world at the end of each push."""
    p = _PUSH[name]
    o = _palm_object(name, p)
    h = _palm_hand(o, p["y"], cfg, seed=seed)
    kx = p["stiffness"][0]
    shoot = None if shots is None else (lambda: shots.append(_snapshot(h.backend)))
    runs = [grasps.push_against_palm(
        h, (0.0, p["y"]), o.half_width, obj=o.name, depth=p["squeeze"] / kx, stiffness=p["stiffness"],
        damping=p["damping"], lift=p["lift"], travel=p["travel"], seconds=p["seconds"], reset=True,
        x_scale=x_scale, after_push=shoot) for _ in range(cycles)]
    return h, o, runs


def _bend_ratio(o: ob.WorldObject, res: grasps.GraspResult, base_height: float) -> float:
    """Largest palm force over the Euler load of the card between the palm and the lower
    fingertip at that instant, during the push and hold (< 1: not bent)."""
    d, ph = res.data, res.metrics["phases"]
    t = d["t"]
    during = (t >= ph["push"]) & (t < ph.get("reset", np.inf))
    tip_y = np.minimum(d["left.x"][:, 1], d["right.x"][:, 1]) + base_height
    loads = np.array([ob.card_buckling_load(max(y, 1e-3)) for y in tip_y[during]])
    return float(np.max(d[f"{o.name}.force"][during, 2] / loads))


def _push_case(name: str, cfg: HandConfig, cycles: int, seed: int = 0) -> Tuple[Dict[str, Any], bool, Dict[str, Any]]:
    p = _PUSH[name]
    shots: List[Any] = []
    h, o, runs = _push(name, cfg, cycles, shots=shots, seed=seed)
    weight = o.mass * 9.81
    need = max(0.003, 0.5 * (p["travel"] - p["lift"]))  # half of the travel past the palm
    card = o.break_force is not None
    out: Dict[str, Any] = {}
    ok = True
    for i, res in enumerate(runs):
        m = res.metrics
        d = res.data
        row = {"slide_mm": m["slide"] * 1e3, "tip_move_mm": m["tip_move"] * 1e3,
               "object_move_mm": m["object_move"] * 1e3, "palm_force_n": m["palm_force"],
               "palm_force_peak_n": m["palm_force_peak"], "held": res.held,
               "lift_held": m["lift_held"], "reset_error_mm": m["reset_error"] * 1e3,
               "finger_force_peak_n": res.peak_force,
               "theta2_min_rad": float(min(d["left.theta"][:, 1].min(), d["right.theta"][:, 1].min())),
               "tau_star_engaged": bool(max(d["left.special_case_active"].max(),
                                            d["right.special_case_active"].max()) > 0)}
        good = bool(res.held and m["lift_held"] and m["slide"] > need
                    and m["palm_force_peak"] > weight and abs(m["reset_error"]) < 0.002)
        if card:
            row.update(broken=bool(res.broken), peak_force_n=m["peak_contact_force"],
                       break_force_n=o.break_force,
                       palm_over_buckling_load=_bend_ratio(o, res, cfg.hand.base_height))
            good &= bool(not res.broken and m["peak_contact_force"] < o.break_force)
        out[f"push{i + 1}"] = row
        ok &= good
    # The thesis's heuristic, checked: the same push with the X stiffness NOT halved.
    _, _, (full,) = _push(name, cfg, 1, x_scale=1.0, seed=seed)
    fm = full.metrics
    out["full_x_stiffness"] = {"slide_mm": fm["slide"] * 1e3, "palm_force_peak_n": fm["palm_force_peak"]}
    if card:
        out["full_x_stiffness"].update(broken=bool(full.broken), peak_force_n=fm["peak_contact_force"])
    ok &= bool(runs[0].metrics["palm_force_peak"] < fm["palm_force_peak"])
    out["criteria"] = {"slide_min_mm": need * 1e3, "palm_force_min_n": weight, "reset_error_max_mm": 2.0,
                       "x_stiffness_push": p["stiffness"][0] / 2, "x_stiffness_grasp": p["stiffness"][0],
                       "squeeze_n": p["squeeze"], "pinch_height_mm": p["y"] * 1e3,
                       "lift_mm": p["lift"] * 1e3, "travel_mm": p["travel"] * 1e3}
    return out, ok, {"hand": h, "shot": shots[0], "data": runs[0].data, "metrics": runs[0].metrics,
                     "object": o, "full": full}


def _r14_figure(cases: Dict[str, Dict[str, Any]], path: str) -> str:
    from ..library.plot import draw_world, hand_axes, new_figure

    fig = new_figure(figsize=(11, 8.5))
    axes = fig.subplots(2, 2)
    for ax, (name, c) in zip(axes[0], cases.items()):
        draw_world(ax, c["shot"])
        ax.set_xlim(-75, 75)
        ax.set_ylim(-12, 180)
        hand_axes(ax, palm=False, title=f"{name} at the end of the push (hand frame, palm at Y = 0)")
    slide_ax, force_ax = axes[1]
    for name, c in cases.items():
        d, m, o = c["data"], c["metrics"], c["object"]
        t = d["t"] - d["t"][0]
        t_push = m["phases"]["push"] - d["t"][0]
        i0 = int(np.searchsorted(t, t_push))
        tip_y = 0.5 * (d["left.x"][:, 1] + d["right.x"][:, 1])
        obj_y = d[f"{o.name}.pose"][:, 1]
        t_reset = m["phases"].get("reset", np.inf) - d["t"][0]
        pushing = (t >= t_push) & (t < t_reset)
        slide = ((obj_y - obj_y[i0]) - (tip_y - tip_y[i0])) * 1e3
        slide_ax.plot(t, np.where(pushing, slide, np.nan), label=f"{name}: slide in the fingertips")
        slide_ax.plot(t, (tip_y - tip_y[0]) * 1e3, ls=":", label=f"{name}: fingertips' Y change")
        f = d[f"{o.name}.force"]
        force_ax.plot(t, f[:, 2], label=f"{name}: palm force")
        if o.break_force is not None:
            fd = c["full"].data
            force_ax.plot(fd["t"] - fd["t"][0], fd[f"{o.name}.force"][:, 2], color="0.55", lw=0.8,
                          label=f"{name}: palm force, X stiffness not halved")
            force_ax.plot(t, f[:, 0], lw=0.8, label=f"{name}: left fingertip force")
            force_ax.axhline(o.break_force, color="r", ls="--", lw=1,
                             label=f"{name}: break force {o.break_force:.2f} N (Euler, longest span)")
            low = np.minimum(d["left.x"][:, 1], d["right.x"][:, 1]) + c["hand"].config.hand.base_height
            euler = np.array([ob.card_buckling_load(max(v, 1e-3)) for v in low])
            force_ax.plot(t, np.where(pushing, euler, np.nan), color="r", ls=":", lw=1,
                          label=f"{name}: Euler load of the span palm-pinch")
        for ax in (slide_ax, force_ax):
            ax.axvline(t_push, color="0.6", lw=0.8)
    slide_ax.set_ylabel("hand Y (mm)")
    force_ax.set_ylabel("force (N)")
    for ax in (slide_ax, force_ax):
        ax.set_xlabel("time (s): grasp, lift, push (grey line: start), reset")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("R14 pushing against the palm with the X stiffness halved: pencil and card slide")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


@register("R14")
def run_r14(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Pushing a held pencil and a playing card (upright, pinched on its faces) against the palm
    with the X stiffness halved: the palm stops each, it slides up in the fingertips, stays held,
    and the card does not buckle (every contact force on it stays below the Euler load of the
    part the palm compresses). Then the fingertips open, return and close again while gravity
    keeps the object on the palm: back where it sat after the grasp. The full run repeats the
    push once more. Each object is also pushed once with the X stiffness not halved, for
    comparison (higher palm force; the card bends)."""
    cfg = HandConfig.thesis()
    metrics: Dict[str, Any] = {}
    ok = True
    shown: Dict[str, Dict[str, Any]] = {}
    metrics["hand"] = _hand_metrics(cfg)
    for name in ("pencil", "card"):
        m, good, shown[name] = _push_case(name, cfg, 1 if quick else 2, seed=seed)
        metrics[name] = m
        ok &= good
    out = Result("R14", ok, metrics, "pencil and card: held off the palm, then slide in the fingertips "
                 "by more than half the travel past the palm (and 3 mm), palm force above the weight, "
                 "still held; the card's peak contact force below its break force (Euler load); "
                 "gravity resets it (< 2 mm); the palm force is lower than with the full X stiffness")
    if plot:
        out.plot = _r14_figure(shown, plot)
    return out


# ------------------------------------------------------------------------------------------ R15
def _coin_hand(edge: float, wait_x: float, config: HandConfig, seed: int = 0) -> Hand:
    """The hand turned a quarter turn (phi = -pi/2: hand X up, fingers toward -x) beside a table
    whose top is level with the hand frame's origin: the right finger above the top, the left
    one below it, past the edge at hand Y = ``edge`` (m). Both fingers on the default branch
    (elbows out: the right one's above the table, the left one's below its top)."""
    finger = _finger(config)
    frame = core.HandFrame.from_config(config)
    c = ob.coin(friction=0.9)  # a rubber fingertip on the coin; the table top decides the rest
    y0 = 0.115
    start_r = [2 * c.size[0] + TIP_RADIUS + 0.003, y0]
    th = [list(finger.inverse(frame.to_finger("left", [wait_x, 0.09]))),
          list(finger.inverse(frame.to_finger("right", start_r)))]
    height = 0.2
    return make_hand([c.at(c.size[0], y0)], config=config, table=Table(height, -0.3, -edge, friction=0.3),
                     height=height, phi=-math.pi / 2, theta0=th, seed=seed)


@register("R15")
def run_r15(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Picking a coin off a table edge: the upper fingertip presses the coin onto the table with
    a constant force (its set point below the coin's face) and drags it over the edge; the lower
    fingertip, waiting below the edge, closes on it; the hand backs away with the coin pinched."""
    cfg = HandConfig.thesis()
    metrics: Dict[str, Any] = {"hand": _hand_metrics(cfg)}
    ok = True
    shown = None
    for wait_x in ([-0.015] if quick else [-0.015, -0.012]):
        h = _coin_hand(0.105, wait_x, cfg, seed=seed)
        res = grasps.pick_coin(h, obj="coin", slide=0.023, catch=[wait_x, 0.09])
        m = dict(res.metrics)
        d = res.data
        good = bool(res.held and m["between"])
        metrics[f"wait_{-wait_x * 1e3:.0f}mm_below"] = {
            "held": res.held, "between_tips": m["between"], "left_force_n": m["left_force"],
            "right_force_n": m["right_force"], "table_force_n": m["table_force"],
            "coin_moved_mm": (res.object_shift[:2] * 1e3).tolist(), "peak_force_n": res.peak_force,
            "coin_turn_rad": float(res.object_shift[2]),
            "theta2_min_rad": float(min(d["left.theta"][:, 1].min(), d["right.theta"][:, 1].min())),
            "tau_star_engaged": bool(max(d["left.special_case_active"].max(),
                                         d["right.special_case_active"].max()) > 0)}
        ok &= good
        shown = shown or (h, res)
    out = Result("R15", ok, metrics, "after the hand backs away the coin is pinched by both fingertips, "
                 "between them, off the table")
    if plot and shown:
        h, res = shown
        t = res.data["t"]
        out.plot = _figure(h, "R15 picking a coin off a table edge (hand turned: X up)", plot,
                           [("contact force (N)", [(t, res.data["coin.force"][:, 0], "left (lower) tip"),
                                                   (t, res.data["coin.force"][:, 1], "right (upper) tip", "--"),
                                                   (t, res.data["coin.force"][:, 3], "table", ":")])])
    return out
