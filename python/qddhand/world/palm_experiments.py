"""Results R14-R15 (SPEC section 5): pushing an object against the palm, and picking a coin
off a table edge, in the MuJoCo world. Shared helpers live in :mod:`.experiments`."""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional


from .. import _core, grasps
from ..config import HandConfig
from ..hand import Hand
from ..results import Result, register
from . import objects as ob
from .experiments import _figure, make_hand
from .model import LINK_RADII, TIP_RADIUS, Table


# ------------------------------------------------------------------------------------------ R14
def _ik_elbow_out(config: HandConfig, x: float, y: float) -> List[float]:
    l1, l2 = config.finger.l1, config.finger.l2
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    t2 = -math.acos(max(-1.0, min(1.0, c2)))
    t1 = math.atan2(y, x) - math.atan2(l2 * math.sin(t2), l1 + l2 * math.cos(t2))
    return [t1, t2]


def _card_reach(config: HandConfig) -> Dict[str, Any]:
    """Why the card cannot be pushed against the palm by this hand (R14), from the hand
    description: a card standing on the palm (88 mm along hand Y, pinched on its faces) ends
    88 mm from the palm, but the fingertip centres cannot come that close.

    - Elbow-out (theta2 <= 0): |tip - base| >= sqrt(l1^2 + l2^2 + 2 l1 l2 cos(theta2_min)),
      so at the face pinch (tip centres at X = +-(t/2 + r_tip)) the tips stay above
      ``tip_y_min_elbow_out_mm``; a face pinch then leaves the card's near end at least
      ``palm_gap_face_pinch_mm`` from the palm. Pinching the far edge with the lower half of
      the tips (their centres at least r_tip from the mid-plane, since the tips cannot overlap)
      still leaves ``palm_gap_edge_pinch_mm``.
    - Elbow-in (theta2 > 0): the elbow points at the other finger; keeping it (link radius
      included) on its own side of the card's plane keeps the tips above
      ``tip_y_min_elbow_in_clear_mm``."""
    f, hd = config.finger, config.hand
    c = ob.card(upright=True)
    t2, length = c.size[0], 2.0 * c.size[1]
    r1 = LINK_RADII[0]
    d_out = math.sqrt(f.l1 ** 2 + f.l2 ** 2 + 2 * f.l1 * f.l2 * math.cos(f.theta2_min))

    def lowest_out(x_tip: float) -> float:  # finger-frame distance along X from the base
        return hd.base_height + math.sqrt(max(d_out ** 2 - x_tip ** 2, 0.0))

    face_x = hd.base_spacing / 2 - t2 - TIP_RADIUS
    y_face = lowest_out(face_x)
    edge_x = hd.base_spacing / 2 - TIP_RADIUS  # tip centres TIP_RADIUS from the mid-plane
    y_edge = lowest_out(edge_x)
    below = math.sqrt(TIP_RADIUS ** 2 - (TIP_RADIUS - t2) ** 2)  # the far edge's corner under a tip
    y_in = None
    for i in range(1, 1501):  # elbow-in, tip at the face pinch, elbow clear of the card plane
        y = i * 1e-4 - hd.base_height
        c2 = (face_x ** 2 + y ** 2 - f.l1 ** 2 - f.l2 ** 2) / (2 * f.l1 * f.l2)
        if abs(c2) > 1:
            continue
        th2 = math.acos(c2)
        th1 = math.atan2(y, face_x) - math.atan2(f.l2 * math.sin(th2), f.l1 + f.l2 * math.cos(th2))
        if (f.theta1_min < th1 < f.theta1_max and th2 < f.theta2_max
                and f.l1 * math.cos(th1) <= hd.base_spacing / 2 - t2 - r1):
            y_in = y + hd.base_height
            break
    gap_face = y_face - length
    gap_edge = y_edge - below - length
    return {"reachable": bool(min(gap_face, gap_edge) <= 0.0 or (y_in is not None and y_in <= length)),
            "card_length_along_y_mm": length * 1e3,
            "tip_y_min_elbow_out_mm": y_face * 1e3, "theta2_min_rad": f.theta2_min,
            "palm_gap_face_pinch_mm": gap_face * 1e3, "palm_gap_edge_pinch_mm": gap_edge * 1e3,
            "tip_y_min_elbow_in_clear_mm": None if y_in is None else y_in * 1e3,
            "why": "the fingertips cannot come within a card's length (88 mm) of the palm: elbow-out "
                   "theta2 reaches its limit first, elbow-in the elbow would cross the card"}


def _card_attempt(config: HandConfig) -> Dict[str, Any]:
    """Simulated: the pencil's run with an upright card standing 1.5 mm off the palm and the
    pinch commanded 10 mm below the card's far end. The fingertips stop at theta2's limit,
    above the card's end; the palm never touches it."""
    o = ob.card(upright=True)
    half = o.size[1]
    yc = half + 0.0015
    frame = _core.HandFrame.from_config(config)
    th = [_ik_elbow_out(config, *frame.to_finger(s, [(-1 if s == "left" else 1) * 0.02, 0.105]))
          for s in ("left", "right")]
    height = 0.2
    h = make_hand([o.at(0.0, yc)], config=config, table=Table(height - yc - half), height=height, theta0=th)
    res = grasps.push_against_palm(h, (0.0, yc + half - 0.01), o.size[0], obj="card", travel=0.01, depth=0.004)
    d = res.data
    tip_y = 0.5 * (d["left.x"][:, 1] + d["right.x"][:, 1]) + config.hand.base_height
    return {"attempt_tip_y_lowest_mm": float(tip_y.min()) * 1e3,
            "attempt_theta2_lowest_rad": float(min(d["left.theta"][:, 1].min(), d["right.theta"][:, 1].min())),
            "attempt_palm_force_max_n": float(d["card.force"][:, 2].max()),
            "attempt_slide_mm": res.metrics.get("slide", 0.0) * 1e3}


@register("R14")
def run_r14(plot: Optional[str] = None, quick: bool = False) -> Result:
    """Pushing a held pencil against the palm with the X stiffness halved: the palm stops it and
    it slides relative to the fingertips. Runs elbow-out with the tau* special case off (the
    default hand's elbow-in branch cannot bring the tips near the palm, see the module notes).
    A card is too short to reach the palm from where this hand can pinch it: ``_card_reach``
    works out the numbers from the hand description, and a simulated attempt shows the
    fingertips stopping at theta2's limit above the card."""
    cfg = HandConfig.thesis()
    cfg.control.special_case = 0
    o = ob.pencil()
    half = o.size[1] + o.size[0]
    yc = half + 0.0015
    yt = 0.105
    frame = _core.HandFrame.from_config(cfg)
    th = [_ik_elbow_out(cfg, *frame.to_finger(s, [(-1 if s == "left" else 1) * 0.02, yt]))
          for s in ("left", "right")]
    height = 0.2
    h = make_hand([o.at(0.0, yc)], config=cfg, table=Table(height - yc - half), height=height, theta0=th)
    res = grasps.push_against_palm(h, (0.0, yt), o.size[0], obj="pencil", travel=0.01, depth=0.004)
    slide = res.metrics.get("slide", 0.0)
    ok = bool(res.held and slide > 0.003 and res.metrics.get("palm_force", 0.0) >= 0.0)
    metrics = {"slide_mm": slide * 1e3, "tip_move_mm": res.metrics["tip_move"] * 1e3,
               "object_move_mm": res.metrics.get("object_move", 0.0) * 1e3,
               "palm_force_n": res.metrics.get("palm_force"), "held": res.held,
               "branch": "elbow-out, special_case=0", "card": dict(_card_reach(cfg), **_card_attempt(cfg))}
    out = Result("R14", ok, metrics, "the pencil slides > 3 mm relative to the fingertips and stays held")
    if plot:
        t = res.data["t"]
        tip_y = 0.5 * (res.data["left.x"][:, 1] + res.data["right.x"][:, 1]) + cfg.hand.base_height
        out.plot = _figure(h, res.data, "R14 pushing a pencil against the palm (X stiffness halved)", plot,
                           [(t, (res.data["pencil.pose"][:, 1] - res.data["pencil.pose"][0, 1]) * 1e3,
                             "pencil Y change (mm)"),
                            (t, (tip_y - tip_y[0]) * 1e3, "fingertips' Y change (mm)"),
                            (t, res.data["pencil.force"][:, 2], "palm force (N)")], "mm / N",
                           ylim=(200, -10))
    return out


# ------------------------------------------------------------------------------------------ R15
def _coin_hand(edge: float, wait_x: float, config: HandConfig) -> Hand:
    """The hand turned a quarter turn (phi = -pi/2: hand X up, fingers toward -x) beside a table
    whose top is level with the hand frame's origin: the right finger above the top, the left
    one below it, past the edge at hand Y = ``edge`` (m)."""
    finger = _core.Finger2R(config.finger.l1, config.finger.l2,
                            [config.finger.theta1_min, config.finger.theta2_min],
                            [config.finger.theta1_max, config.finger.theta2_max])
    frame = _core.HandFrame.from_config(config)
    c = ob.coin(friction=0.9)  # a rubber fingertip on the coin; the table top decides the rest
    y0 = 0.115
    start_r = [2 * c.size[0] + TIP_RADIUS + 0.003, y0]
    th = [list(finger.inverse(frame.to_finger("left", [wait_x, 0.09]))),
          _ik_elbow_out(config, *frame.to_finger("right", start_r))]
    height = 0.2
    return make_hand([c.at(c.size[0], y0)], config=config, table=Table(height, -0.3, -edge, friction=0.3),
                     height=height, phi=-math.pi / 2, theta0=th)


@register("R15")
def run_r15(plot: Optional[str] = None, quick: bool = False) -> Result:
    """Picking a coin off a table edge: the upper fingertip presses the coin onto the table with
    a constant force (its set point below the coin's face) and drags it over the edge; the lower
    fingertip, waiting below the edge, closes on it; the hand backs away with the coin pinched.
    The pressing finger runs elbow-out (special case off) so it can reach toward the palm."""
    cfg = HandConfig.thesis()
    cfg.control.special_case = 0
    metrics: Dict[str, Any] = {}
    ok = True
    shown = None
    for wait_x in ([-0.015] if quick else [-0.015, -0.012]):
        h = _coin_hand(0.105, wait_x, cfg)
        res = grasps.pick_coin(h, obj="coin", slide=0.023, catch=[wait_x, 0.09])
        m = dict(res.metrics)
        good = bool(res.held and m["between"])
        metrics[f"wait_{-wait_x * 1e3:.0f}mm_below"] = {
            "held": res.held, "between_tips": m["between"], "left_force_n": m["left_force"],
            "right_force_n": m["right_force"], "table_force_n": m["table_force"],
            "coin_moved_mm": (res.object_shift[:2] * 1e3).tolist(), "peak_force_n": res.peak_force}
        ok &= good
        shown = shown or (h, res)
    metrics["branch"] = "pressing finger elbow-out, special_case=0"
    out = Result("R15", ok, metrics, "after the hand backs away the coin is pinched by both fingertips, "
                 "between them, off the table")
    if plot and shown:
        h, res = shown
        t = res.data["t"]
        out.plot = _figure(h, res.data, "R15 picking a coin off a table edge (hand turned: X up)", plot,
                           [(t, res.data["coin.force"][:, 0], "left (lower) tip force (N)"),
                            (t, res.data["coin.force"][:, 1], "right (upper) tip force (N)"),
                            (t, res.data["coin.force"][:, 3], "table force (N)")], "force (N)",
                           ylim=(180, -10))
    return out
