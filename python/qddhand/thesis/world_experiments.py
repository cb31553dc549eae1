"""Results R7-R13 (docs/hand.md section 6): grasps and in-hand manipulation in the MuJoCo world.

Each ``run(plot=None, quick=False, seed=0)`` builds its world (``seed``: the sensor noise), runs a grasp of :mod:`qddhand.grasps` on
the hand's own motors and controllers (``Hand.simulated(world="mujoco")``), judges the measured
outcome against its criterion (docs/hand.md) and optionally draws it. Tolerances come from physics: a
held object may sag by the fingers' compliance, a force-limited finger may press harder than its
limit by the Coulomb friction of its motors reflected to the fingertip.

Geometry of the default hand (l1 = 55 mm, l2 = 45 mm, bases 80 mm apart and 30 mm above the
palm, ``hand.elbows_out``: theta2 > 0 bends the elbows outward): fingertip grasps happen at
hand Y = ``GRASP_Y`` = 90 mm, mid-workspace (the tips 60 mm from their bases), where objects up
to about 60 mm across fit between the tips.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from ..api import core
from ..library import grasps
from ..api.config import HandConfig
from ..api.hand import Hand
from .results import Result, register
from ..world import objects as ob
from ..world import make_hand
from ..world.model import TIP_RADIUS, Table

__all__ = ["make_hand", "tip_friction_force", "finger_weight_at_tip", "GRASP_Y"]

GRASP_Y = 0.09  #: hand-frame Y of the fingertip grasp zone (m), see above
def _on_stand(o: ob.WorldObject, y: float, half_height: float, half_width: float = 0.012,
              **kw: Any) -> Hand:
    """Object ``o`` at hand (0, y), fingers down, resting on a narrow stand (the fingertips
    reach past its sides)."""
    top = 0.0
    return make_hand([o.at(0.0, y)], table=Table(top, -half_width, half_width),
                     height=top + half_height + y, **kw)


def tip_friction_force(config: HandConfig, x_finger: Sequence[float], *, cogging: bool = False,
                       axis: int = 0) -> float:
    """Largest fingertip force along X (``axis`` 0; Y: 1) (N) that the motors' Coulomb friction can hold at the
    finger-frame point ``x_finger`` (m): friction torques +-f_c on both motors, through the
    transmission (tau_theta = G^-T tau_q) and the Jacobian (F = J^-T tau_theta). ``cogging``:
    the cogging ripple's amplitude too (motor.cogging_amplitude; the controller does not
    compensate it, so the force a finger delivers differs from its command by up to both)."""
    finger = core.Finger2R.from_config(config)
    theta = np.asarray(finger.inverse(list(x_finger)), dtype=float)
    j = np.asarray(finger.jacobian(theta), dtype=float)
    g_inv = np.asarray(core.Transmission(config.transmission.n1, config.transmission.n2).G_inv)
    fc = config.motor.coulomb_friction + (config.motor.cogging_amplitude if cogging else 0.0)
    best = 0.0
    for s1 in (-1, 1):
        for s2 in (-1, 1):
            tau = g_inv.T @ np.array([s1 * fc, s2 * fc])
            best = max(best, abs(float(np.linalg.solve(j.T, tau)[axis])))
    return best


def finger_weight_at_tip(hand: Hand, side: int) -> float:
    """|F_x| (N) the finger's own weight adds at its fingertip in its present pose: the links'
    gravity torques (MuJoCo's bias forces with the finger at rest) through J^-T. The impedance
    law neglects gravity (docs/hand.md section 4), so a force-limited finger presses by this much more
    or less than its limit."""
    b = hand.backend
    th = b.data.qpos[b._qadr[side]]
    finger = core.Finger2R.from_config(hand.config)
    tau = b.data.qfrc_bias[b._dadr[side]]
    j = np.asarray(finger.jacobian(list(th)), dtype=float)
    return abs(float(np.linalg.solve(j.T, tau)[0]))


def _figure(hand: Hand, title: str, plot: str, panels: Sequence[tuple],
            xlim=(-85, 85), ylim=(-10, 180)) -> str:
    """The world at the end of the run (hand frame, mm, palm at the bottom) beside one panel
    per quantity, each with its own unit (qddhand.plot.world_figure)."""
    from ..library.plot import save, world_figure

    save(world_figure(hand.backend, title, panels, xlim=xlim, ylim=ylim), plot)
    return plot


def _obj_force(data: Dict[str, np.ndarray], name: str) -> tuple:
    f = data.get(f"{name}.force")
    if f is None or not len(f):
        return np.zeros(0), np.zeros(0), np.zeros(0)
    return data["t"], f[:, 0], f[:, 1]


# ------------------------------------------------------------------------------------------ R7
@register("R7")
def run_r7(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Force-closure grasps (desired points inside the object) hold objects against gravity by
    friction while the hand lifts them 30 mm."""
    cases = [ob.ball(0.02, 0.03), ob.box(0.015, 0.015, 0.015, 0.03)]
    if not quick:  # a bar standing along Y (a marker pen, 24 x 60 mm)
        cases.append(ob.box(0.012, 0.03, 0.01, 0.02, name="bar", friction=0.7))
    metrics: Dict[str, Any] = {}
    ok = True
    last = None
    for o in cases:
        half_h = o.size[1] if o.kind in ("box", "ellipsoid") else o.size[0]
        hand = _on_stand(o, GRASP_Y, half_h, seed=seed)
        res = grasps.force_closure_grasp(hand, (0.0, GRASP_Y), o.half_width, obj=o.name)
        weight = o.mass * 9.81
        # Sag allowed: the object rests where the two fingertips' Y springs (ky = 400 N/m each)
        # carry its weight to within what the motors' friction and cogging hold at each tip
        # (the world's Coulomb friction plus the uncompensated ripple, along Y):
        # |2 ky sag - W| <= 2 F_band, so sag <= W / (2 ky) + F_band / ky.
        band = max(tip_friction_force(hand.config, f.state.x, cogging=True, axis=1)
                   for f in (hand.left, hand.right))
        sag_tol = weight / (2 * 400.0) + band / 400.0
        held = bool(res.held and abs(res.object_shift[1]) <= sag_tol)
        metrics[o.name] = {"held": held, "shift_mm": float(res.object_shift[1] * 1e3),
                           "sag_tolerance_mm": sag_tol * 1e3, "peak_force_n": res.peak_force,
                           "weight_n": weight, "tips_blocked": res.tips_blocked}
        ok &= held
        last = (hand, res, o.name)
    out = Result("R7", ok, metrics, "each object held (both fingers in contact, off the stand) with "
                 "sag <= weight/(2 ky) + the motors' friction and cogging at the tip over ky, during a "
                 "30 mm lift")
    if plot and last:
        hand, res, name = last
        t, fl, fr = _obj_force(res.data, name)
        lift = (res.data["hand_pose"][:, 1] - res.data["hand_pose"][0, 1]) * 1e3
        out.plot = _figure(hand, "R7 force-closure grasp and lift", plot,
                           [("contact force (N)", [(t, fl, f"{name}: left normal force"),
                                                   (t, fr, "right normal force", "--")]),
                            ("hand lift (mm)", [(res.data["t"], lift, "hand base, world up")])])
    return out


# ------------------------------------------------------------------------------------------ R8
#: Fingertip speed (m/s) at which the force-limited set points close on a fragile object. The
#: force limit caps the commanded force, not the fingertip's momentum: at 25 mm/s the impact
#: alone put the egg's peak 1.2 N over its 1.5 N limit; at 10 mm/s it is within the tolerance.
_FRAGILE_CLOSE_SPEED = 0.01
_FRAGILE = {  # factory, half height on the stand, force limit (N)
    "card": (ob.card, 0.00015, 0.3),
    "chip": (ob.chip, 0.00075, 0.5),
    "egg": (ob.egg, 0.022, 1.5),
}


@register("R8")
def run_r8(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Fragile objects (card, chip, egg) grasped with a closing-force limit: the peak contact
    force stays at the limit (within the motors' friction and cogging at the tip) and nothing
    breaks, while the same grasp without the limit breaks the chip and the egg."""
    metrics: Dict[str, Any] = {}
    ok = True
    shown = None
    names = ["card", "chip", "egg"] if not quick else ["chip", "egg"]
    cfg = HandConfig.thesis()
    for name in names:
        make, half_h, limit = _FRAGILE[name]
        o = make()
        hand = _on_stand(o, GRASP_Y, half_h, seed=seed)
        x_tip = core.HandFrame.from_config(cfg).to_finger(
            "left", [-(o.half_width + TIP_RADIUS), GRASP_Y])
        # The delivered force differs from the limited command by the motors' friction and
        # cogging ripple at the tip (neither is compensated) and the finger's weight.
        tol = tip_friction_force(cfg, x_tip, cogging=True)
        res = grasps.fragile_grasp(hand, (0.0, GRASP_Y), o.half_width, limit, obj=o.name,
                                  close_speed=_FRAGILE_CLOSE_SPEED)
        tol += finger_weight_at_tip(hand, 0)
        hand2 = _on_stand(make(), GRASP_Y, half_h, seed=seed)
        raw = grasps.force_closure_grasp(hand2, (0.0, GRASP_Y), o.half_width, obj=o.name,
                                         depth=o.half_width + TIP_RADIUS - 0.002)
        within = res.peak_force <= limit + tol
        good = bool(within and not res.broken and res.held)
        must_break = name in ("chip", "egg")
        metrics[name] = {"limit_n": limit, "peak_force_n": res.peak_force, "tolerance_n": tol,
                         "settled_force_n": float(np.mean(res.data[f"{o.name}.force"][-200:, :2])),
                         "broken": res.broken, "held": res.held,
                         "unlimited_peak_force_n": raw.peak_force, "unlimited_broken": raw.broken,
                         "break_force_n": o.break_force}
        ok &= good and (raw.broken or not must_break)
        if name == "egg" or shown is None:
            shown = (hand, res, name, limit, tol)
    out = Result("R8", ok, metrics, "with the limit: peak <= limit + (motor friction and cogging + "
                 "finger weight) at the tip, not broken, held; without it the chip and the egg break")
    if plot and shown:
        hand, res, name, limit, tol = shown
        t, fl, fr = _obj_force(res.data, name)
        # Left and right press alike (the object is in equilibrium): one panel each, so
        # neither curve hides the other.
        lines = [(limit, f"force limit {limit:.1f} N"),
                 (limit + tol, f"limit + friction, cogging, weight ({limit + tol:.2f} N)")]
        out.plot = _figure(hand, f"R8 force-limited grasp of the {name}", plot,
                           [("left tip force (N)", [(t, fl, "left normal force")], lines),
                            ("right tip force (N)", [(t, fr, "right normal force", dict(color="C1"))],
                             lines)])
    return out


# ------------------------------------------------------------------------------------------ R9
@register("R9")
def run_r9(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Form closure in joint space: with the fingers up, both fingers close over a
    low-friction 60 mm ball (mu = 0.1) lying on the palm (distal links over it, proximal links beside it); pulled away from the palm and sideways
    harder than friction could resist, it stays enclosed."""
    r = 0.03  # a 60 mm ball: it fills the space between the proximal links
    hand = make_hand([ob.ball(r, 0.05, friction=0.1).at(0.0, r)], height=0.1, phi=0.0, seed=seed)
    # Set far past the contacts: the distal links close over the ball's top and press it onto
    # the palm (the joints stop ~0.7 rad short of theta_d), the proximal links flank its sides.
    theta_d = [2.1, 2.0]
    res = grasps.form_closure_grasp(hand, theta_d, obj="ball", stiffness=1.0, damping=0.03,
                                    lift=0.0, center=(0.0, r), half_width=r)
    b = hand.backend
    p0 = b.object_pose_hand("ball")
    c0 = b.contact_force("ball")
    # What friction alone could resist: mu times all the normal forces on the ball.
    friction_cap = 0.1 * (c0["left"] + c0["right"] + c0["palm"])
    pull = 1.5 * friction_cap + 0.5
    pulls = [(0.0, pull), (pull, 0.0), (-pull, 0.0)]
    if quick:
        pulls = pulls[:2]
    moves: List[float] = []
    back: List[float] = []
    with hand.record() as rec:
        for f in pulls:
            b.apply_wrench("ball", f, 0.0, 0.4)
            hand.run(0.4)
            moves.append(float(np.linalg.norm(b.object_pose_hand("ball")[:2] - p0[:2])))
            hand.run(0.3)
            back.append(float(np.linalg.norm(b.object_pose_hand("ball")[:2] - p0[:2])))
    # Enclosed: pulled harder than friction could hold, the ball moves only by the links'
    # compliance (under a third of its radius) and returns when released (within 1 mm).
    ok = bool(max(moves) < r / 3 and max(back) < 0.001 and res.tips_blocked)
    metrics = {"max_move_mm": max(moves) * 1e3, "moves_mm": [m * 1e3 for m in moves],
               "returned_within_mm": max(back) * 1e3,
               "pulls_n": [list(p) for p in pulls], "friction": 0.1,
               "friction_could_hold_n": friction_cap,
               "contact_n": {k: float(v) for k, v in b.contact_force("ball").items()},
               "joint_error_rad": res.metrics.get("joint_error")}
    out = Result("R9", ok, metrics, "pulled by 1.5 x what friction could hold (mu = 0.1), the ball "
                 "moves < r/3 and returns within 1 mm: held by the links' faces and the palm")
    if plot:
        t = rec.data["t"]
        p = rec.data["ball.pose"] * 1e3
        out.plot = _figure(hand, "R9 form closure in joint space (fingers up)", plot,
                           [("ball X (mm)", [(t, p[:, 0], "ball centre, hand X")]),
                            ("ball Y (mm)", [(t, p[:, 1], "ball centre, hand Y")])], ylim=(-10, 130))
    return out


# ------------------------------------------------------------------------------------------ R10
@register("R10")
def run_r10(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """External wrench on pliers held in a fingertip grasp: pushed sideways and twisted, the
    pliers roll on the fingertips but the grasp is kept."""
    p = ob.pliers()
    half_len, r = p.size[1], p.size[2]
    yc = GRASP_Y + half_len - 0.012  # grasped near the ends of the handles
    top = 0.0
    height = top + yc + half_len + 3 * r
    hand = make_hand([p.at(0.0, yc)], table=Table(top, -0.05, 0.05), height=height, seed=seed)
    res = grasps.force_closure_grasp(hand, (0.0, GRASP_Y), p.half_width, obj="pliers", depth=0.008,
                                     lift=0.03)
    b = hand.backend
    wrenches = [((1.0, 0.0), 0.0), ((0.0, 0.0), 0.02), ((-1.0, 0.0), 0.0)]
    if quick:
        wrenches = wrenches[:2]
    kept = True
    with hand.record() as rec:
        for f, tq in wrenches:
            b.apply_wrench("pliers", f, tq, 0.4)
            for _ in range(8):
                hand.run(0.05)
                c = b.contact_force("pliers")
                kept &= bool(c["left"] > 0 and c["right"] > 0 and c["table"] == 0)
            hand.run(0.4)
    pose = b.object_pose_hand("pliers")
    c = b.contact_force("pliers")
    kept &= bool(c["left"] > 0 and c["right"] > 0 and c["table"] == 0)
    ok = bool(res.held and kept)
    out = Result("R10", ok, {"held_before": res.held, "kept_throughout": kept,
                             "wrenches": [[list(f), tq] for f, tq in wrenches],
                             "final_shift_mm": ((pose[:2] - np.array([0.0, yc])) * 1e3).tolist(),
                             "final_turn_rad": float(pose[2])},
                 "both fingertips keep contact and the pliers stay off the table through each wrench")
    if plot:
        t = rec.data["t"]
        out.plot = _figure(hand, "R10 external wrench on pliers", plot,
                           [("contact force (N)", [(t, rec.data["pliers.force"][:, 0], "left normal"),
                                                   (t, rec.data["pliers.force"][:, 1], "right normal", "--")]),
                            ("pliers turn (rad)", [(t, rec.data["pliers.pose"][:, 2], "in the finger plane")])],
                           ylim=(-10, 260))
    return out


# ------------------------------------------------------------------------------------------ R11
def _dwell(data: Dict[str, np.ndarray], speed: float = 0.01) -> float:
    """Time (s) the hand base actually moves slower than ``speed`` (m/s) between the start and
    the end of its stroke (the commanded stroke never stops; the base can be held up briefly
    when the fingers are pressed into the table)."""
    z = data["hand_pose"][:, 1]
    t = data["t"]
    v = np.abs(np.gradient(z, t))
    moving = np.nonzero(v > speed)[0]
    if len(moving) < 2:
        return float("inf")
    seg = v[moving[0]:moving[-1]]
    return float(np.count_nonzero(seg <= speed) * (t[1] - t[0]))


# long: one thesis experiment: its run, its metrics and its criteria together
@register("R11")
def run_r11(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Smack-and-snatch: with zero stiffness the fingertips hit the table, the controller's own
    displacement trigger closes them, and the hand goes straight back up -- a ball at table
    heights the controller is not told, and a hen's egg at a third of the speed with a force
    limit, unbroken (its peak, the closing impact, is reported against its break force)."""
    metrics: Dict[str, Any] = {}
    ok = True
    tops = [0.0, 0.005] if quick else [0.0, 0.005, 0.010]
    shown = None
    for top in tops:
        o = ob.ball(0.015, 0.02)
        h = make_hand([o.at(0.0, 0.15 - (top + 0.015))], table=Table(top), height=0.15, seed=seed)
        res = grasps.smack_and_snatch(h, obj="ball", stroke=0.038, rise=0.0, close=0.0, spread=0.027,
                                      stiffness=200.0, speed=0.3)
        dwell = _dwell(res.data)
        fired = [t for t in res.metrics["t_fired"] if t is not None]
        # Without pausing: both triggers fire while the hand is still on its way down.
        on_the_way = bool(len(fired) == 2 and max(fired) < res.metrics["t_bottom"])
        good = bool(res.held and res.time_to_trigger is not None and res.time_to_trigger < 0.03 and on_the_way)
        metrics[f"ball_table_{top * 1e3:.0f}mm"] = {
            "held": res.held, "time_to_trigger_s": res.time_to_trigger,
            "fired_before_bottom": on_the_way, "t_fired_s": max(fired) if fired else None,
            "t_bottom_s": res.metrics["t_bottom"], "base_dwell_s": dwell,
            "peak_force_n": res.peak_force, "speed_m_s": 0.3}
        ok &= good
        shown = shown or (h, res)
    for top in tops[:2] if not quick else tops[:1]:
        o = ob.egg()  # a hen's egg, 44 x 57 mm, lying
        r = o.size[1]
        h = make_hand([o.at(0.0, 0.15 - (top + r))], table=Table(top), height=0.15, seed=seed)
        # The tips wait 6 mm clear of the egg's sides and, once triggered on the table, close
        # at its equator (rise = egg half height - tip radius). With the spring at the 1.5 N
        # limit the damping sets the closing speed, about limit / B: B = 25 N s/m closes fast
        # enough to catch the egg before the hand has risen past it (B >= 35 misses it) and
        # slowly enough that the impact stays well under the break (B <= 10 breaks it).
        res = grasps.smack_and_snatch(h, obj="egg", stroke=0.038, rise=r - TIP_RADIUS, close=0.0,
                                      spread=r + TIP_RADIUS + 0.006, stiffness=200.0, damping=25.0,
                                      speed=0.1, force_limit=1.5)
        fired = [t for t in res.metrics["t_fired"] if t is not None]
        on_the_way = bool(len(fired) == 2 and max(fired) < res.metrics["t_bottom"])
        good = bool(res.held and not res.broken and res.time_to_trigger is not None and on_the_way)
        metrics[f"egg_table_{top * 1e3:.0f}mm"] = {
            "held": res.held, "broken": res.broken, "time_to_trigger_s": res.time_to_trigger,
            "fired_before_bottom": on_the_way, "peak_force_n": res.peak_force,
            "break_force_n": o.break_force, "force_limit_n": 1.5, "speed_m_s": 0.1,
            "base_dwell_s": _dwell(res.data), "egg_mm": [2e3 * o.size[0], 2e3 * o.size[2]]}
        ok &= good
    out = Result("R11", ok, metrics, "ball held at every table height, trigger < 30 ms after contact "
                 "and before the bottom of the (unpaused) stroke; hen's egg held unbroken at 0.1 m/s, 1.5 N limit, "
                 "triggers before the bottom")
    if plot and shown:
        h, res = shown
        t = res.data["t"]
        d = res.data
        out.plot = _figure(h, "R11 smack-and-snatch of a ball", plot,
                           [("hand height (mm)", [(t, (d["hand_pose"][:, 1] - d["hand_pose"][0, 1]) * 1e3,
                                                   "hand base, from its start")]),
                            ("contact force (N)", [(t, d["ball.force"][:, 0], "left normal force"),
                                                   (t, d["ball.force"][:, 1], "right normal force", "--")]),
                            ("trigger fired (0/1)", [(t, d["left.trigger_fired"] * 1.0, "left"),
                                                     (t, d["right.trigger_fired"] * 1.0, "right", "--")])],
                           ylim=(-10, 200))
    return out


# ------------------------------------------------------------------------------------------ R12
# long: one thesis experiment: its run, its metrics and its criteria together
@register("R12")
def run_r12(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """In-hand rotation and translation of a ball by rolling contact: set points moving in
    opposite directions turn it, moving together translate it, and it stays held."""
    r, y = 0.015, GRASP_Y
    metrics: Dict[str, Any] = {}
    ok = True
    shown = None
    cases = [("rotate", 0.4), ("rotate", -0.4), ("translate", 0.006)]
    if quick:
        cases = [("rotate", 0.4), ("translate", 0.006)]
    for kind, amount in cases:
        h = _on_stand(ob.ball(r, 0.02), y, r, half_width=0.008, seed=seed)
        g = grasps.force_closure_grasp(h, (0.0, y), r, obj="ball", depth=0.008, lift=0.03)
        c = h.backend.object_pose_hand("ball")[:2]
        if kind == "rotate":
            res = grasps.rotate_ball(h, c, r, angle=amount, obj="ball", depth=0.008)
            dy = res.metrics["tip_moves"]
            rolling = (dy[1] - dy[0]) / (2 * r)  # the tip centres' share of the no-slip angle
            ratio = res.metrics["rotation"] / rolling if abs(rolling) > 1e-6 else 0.0
            # No slip at both contacts (tip radius rho, tips turning by psi with their distal
            # links, in the hand frame): 2 r phi = dy_right - dy_left - rho (psi_left + psi_right).
            frame = core.HandFrame.from_config(h.config)
            psi = sum(frame.mirror(sd) * float(res.data[f"{sd}.theta_true"][-1].sum()
                                               - res.data[f"{sd}.theta_true"][0].sum())
                      for sd in ("left", "right"))
            no_slip = rolling - grasps.TIP_RADIUS * psi / (2 * r)
            slip = 1.0 - res.metrics["rotation"] / no_slip if abs(no_slip) > 1e-6 else 1.0
            # Rolling contact: the ball turns by the no-slip angle to within a tenth (slip).
            good = bool(g.held and res.held and abs(slip) <= 0.1
                        and abs(res.metrics["translation"]) < 0.003)
            metrics[f"rotate_{amount:+.1f}rad"] = {"rotation_rad": res.metrics["rotation"],
                                                  "rolling_estimate_rad": rolling, "ratio": ratio,
                                                  "no_slip_rad": no_slip, "slip": slip,
                                                  "centre_move_mm": res.metrics["translation"] * 1e3,
                                                  "held": res.held}
        else:
            res = grasps.translate_ball(h, c, r, distance=amount, obj="ball", depth=0.008)
            moved = res.metrics["translation"]
            # No slip: the ball's centre moves with the two contact points, each the tip centre's
            # move plus its surface's roll as the tip turns with its distal link (the rotation's
            # no-slip formula above, summed instead of differenced):
            # dy = (dy_left + dy_right) / 2 + rho (psi_left - psi_right) / 2. Within a tenth, as
            # the rotation; the tips lag their set points by the impedance's own error, so the
            # commanded distance is no measure of slip.
            frame = core.HandFrame.from_config(h.config)
            turn = {sd: frame.mirror(sd) * float(res.data[f"{sd}.theta_true"][-1].sum()
                                                 - res.data[f"{sd}.theta_true"][0].sum())
                    for sd in ("left", "right")}
            tips = float(np.mean(res.metrics["tip_moves"])
                         + grasps.TIP_RADIUS * (turn["left"] - turn["right"]) / 2)
            slip = 1.0 - moved / tips if abs(tips) > 1e-6 else 1.0
            good = bool(g.held and res.held and abs(slip) <= 0.1 and abs(res.metrics["rotation"]) < 0.1)
            metrics[f"translate_{amount * 1e3:+.0f}mm"] = {"translation_mm": moved * 1e3,
                                                          "commanded_mm": amount * 1e3,
                                                          "no_slip_mm": tips * 1e3,
                                                          "slip": slip,
                                                          "rotation_rad": res.metrics["rotation"],
                                                          "held": res.held}
        ok &= good
        shown = shown or (h, res)
    out = Result("R12", ok, metrics, "rotation within 10 % of the no-slip angle (the tip centres' "
                 "rolling plus the tips' own turn) with the centre within 3 mm; translation within 10 % "
                 "of the tips' move (no slip); held throughout")
    if plot and shown:
        h, res = shown
        t = res.data["t"]
        out.plot = _figure(h, "R12 in-hand rotation of a ball", plot,
                           [("ball angle (rad)", [(t, res.data["ball.pose"][:, 2], "in the finger plane")]),
                            ("ball Y (mm)", [(t, res.data["ball.pose"][:, 1] * 1e3, "ball centre, hand Y")])])
    return out


def _no_slip_turn(hand: Hand, data: Dict[str, np.ndarray], obj: str, radius: float) -> float:
    """The angle (rad) a round object between the fingertips turns by if neither contact slips:
    over the records where both tips touch it, 2 r dphi = dy_right - dy_left - rho (dpsi_left +
    dpsi_right) (tip centres' Y in the hand frame; tip radius rho; psi each tip's turn with its
    distal link, theta1 + theta2 signed by the frame's mirror)."""
    frame = core.HandFrame.from_config(hand.config)
    f = data[f"{obj}.force"]
    both = (f[:, 0] > 0) & (f[:, 1] > 0)
    step = both[1:] & both[:-1]
    dy = {sd: np.diff(data[f"{sd}.x_true"][:, 1]) for sd in ("left", "right")}
    dpsi = sum(frame.mirror(sd) * np.diff(data[f"{sd}.theta_true"].sum(axis=1))
               for sd in ("left", "right"))
    return float(np.sum((dy["right"] - dy["left"] - grasps.TIP_RADIUS * dpsi)[step]) / (2 * radius))


# ------------------------------------------------------------------------------------------ R13
@register("R13")
def run_r13(plot: Optional[str] = None, quick: bool = False, seed: int = 0) -> Result:
    """Turning a cylinder on a fixed axis (a 40 mm screwdriver handle; a bottle cap alike): the
    fingertips' set-point rectangles cut its cross-section and the rolling contacts turn it."""
    metrics: Dict[str, Any] = {}
    ok = True
    cases = [("screwdriver", 0.02, 0.002)] + ([] if quick else [("bottle_cap", 0.02, 0.006)])
    cycles = 2 if quick else 3
    shown = None
    for name, radius, axis_friction in cases:
        y = GRASP_Y
        h = make_hand([ob.cylinder(radius, axis_friction=axis_friction, name=name).at(0.0, y)], seed=seed)
        res = grasps.turn_cylinder(h, (0.0, y), radius, obj=name, stroke=0.008, depth=0.005,
                                   cycles=cycles, stiffness=500.0)
        turn = res.metrics["turn"]
        est = res.metrics["rolling_estimate"]
        no_slip = _no_slip_turn(h, res.data, name, radius)
        slip = 1.0 - turn / no_slip if abs(no_slip) > 1e-6 else 1.0
        # Rolling contact: it turns the way the strokes roll it, by the no-slip angle to within
        # a tenth (slip), and by more than 0.1 rad a cycle.
        good = bool(abs(turn) > 0.1 * cycles and turn * est > 0 and abs(slip) <= 0.1)
        metrics[name] = {"turn_rad": turn, "rolling_estimate_rad": res.metrics["rolling_estimate"],
                         "no_slip_rad": no_slip, "slip": slip,
                         "cycles": cycles, "axis_friction_n_m": axis_friction,
                         "peak_force_n": res.peak_force}
        ok &= good
        shown = shown or (h, res, name)
    out = Result("R13", ok, metrics, "turns the way the pressing strokes roll it, |turn| > 0.1 rad per "
                 "cycle and within 10 % of the no-slip angle of the tips' motion while both touch")
    if plot and shown:
        h, res, name = shown
        t = res.data["t"]
        out.plot = _figure(h, "R13 turning a screwdriver handle", plot,
                           [("handle turn (rad)", [(t, res.data[f"{name}.pose"][:, 2], name)]),
                            ("contact force (N)", [(t, res.data[f"{name}.force"][:, 0], "left normal"),
                                                   (t, res.data[f"{name}.force"][:, 1], "right normal", "--")])])
    return out
