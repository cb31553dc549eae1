"""The grasp library: the thesis's grasps and manipulations (chapter 4, R7-R15 in docs/hand.md)
written once against the public Hand/Finger API, so they run on any backend -- the MuJoCo world,
the virtual hand or the real fingers.

Every grasp returns a :class:`GraspResult` with what it measured. Proprioceptive measurements
(the fingertips held apart by the object, the commanded force, the trigger time) come from the
finger states and exist on every backend; object measurements (object pose, contact forces,
break events) come from the world backend's extras (``object_pose_hand``, ``contact_force``,
``peak_finger_force``, ``events``, ``move_hand``) and are None where the backend has none.

Geometry is given in the hand frame (docs/hand.md section 3; m): ``center`` is where the object is,
``half_width`` its half extent along the grip direction X. Desired points for the Cartesian
impedance lie *inside* the object (force closure): the spring between the desired and the actual
fingertip position is the grip force.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..api import core
from ..api.hand import Hand

__all__ = ["GraspResult", "force_closure_grasp", "fragile_grasp", "form_closure_grasp",
           "smack_and_snatch", "rotate_ball", "translate_ball", "turn_cylinder", "push_against_palm",
           "pick_coin", "TIP_RADIUS"]

TIP_RADIUS = 0.008  #: fingertip radius (m) of the thesis-sized finger (the world uses the same)
_CMD_DT = 0.005  #: interval between streamed impedance set points (s): 200 Hz, like a PC script


@dataclasses.dataclass
class GraspResult:
    """What a grasp did. Forces in N, lengths in m, angles in rad, times in s; None = not
    measurable on this backend."""

    name: str  #: the grasp
    held: Optional[bool]  #: object still held at the end (world), else from proprioception
    peak_force: Optional[float]  #: peak contact force of a finger on the object (world)
    #: peak |F_x| of the commanded force ``state.force_command`` (the Cartesian law's output
    #: after the force limit; every backend) -- not a measured contact force
    command_peak_force: float
    object_shift: Optional[np.ndarray]  #: object (X, Y, angle) change in the hand frame
    broken: Optional[bool]  #: a fragile object broke (world)
    tips_blocked: bool  #: the fingertips stopped short of their set points (something between)
    time_to_trigger: Optional[float] = None  #: smack-and-snatch: contact to trigger (s)
    duration: float = 0.0  #: time the grasp took (s)
    metrics: Dict[str, Any] = dataclasses.field(default_factory=dict)  #: grasp-specific figures
    events: List[Dict[str, Any]] = dataclasses.field(default_factory=list)  #: world events
    data: Dict[str, np.ndarray] = dataclasses.field(default_factory=dict, repr=False)  #: recording


# ------------------------------------------------------------------------------------ helpers
def _frame(hand: Hand) -> Any:
    return core.HandFrame.from_config(hand.config)


_SIDE = ("left", "right")


def _to_finger(hand: Hand, side: int, p_hand: Sequence[float]) -> np.ndarray:
    return np.asarray(_frame(hand).to_finger(_SIDE[side], list(p_hand)), dtype=float)


def _to_hand(hand: Hand, side: int, p_finger: Sequence[float]) -> np.ndarray:
    return np.asarray(_frame(hand).to_hand(_SIDE[side], list(p_finger)), dtype=float)


def _tips_hand(hand: Hand) -> np.ndarray:
    """Both fingertips in the hand frame, (2, 2) (m)."""
    return np.array([_to_hand(hand, s, hand.fingers[s].state.x) for s in (0, 1)])


def _check_center(center: Any, half_width: float) -> Tuple[np.ndarray, float]:
    c = np.asarray(center, dtype=float)
    if c.shape != (2,) or not np.isfinite(c).all():
        raise ValueError(f"center: expected a finite hand-frame (X, Y) (m), got {center!r}")
    w = float(half_width)
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"half_width: must be finite and > 0 (m), got {half_width!r}")
    return c, w


def _world(hand: Hand, obj: Optional[str]) -> Any:
    """The backend if it can measure object ``obj``, else None."""
    b = hand.backend
    if obj is None or "world" not in hand.capabilities:
        return None
    try:
        b.object_pose_hand(obj)
    except ValueError:
        return None
    return b


class _Tracker:
    """Follows the peak |F_x| of the commanded force (``state.force_command``: the Cartesian
    law's output after the force limit) while a grasp runs (any backend)."""

    def __init__(self, hand: Hand):
        self.hand = hand
        self.peak = 0.0

    def sample(self) -> None:
        for f in self.hand.fingers:
            self.peak = max(self.peak, abs(float(f.state.force_command[0])))


def _stream(hand: Hand, path: Callable[[float], Tuple[np.ndarray, np.ndarray]], duration: float,
            stiffness: Any, damping: Any, force_limit: Any, tracker: _Tracker,
            each: Optional[Callable[[], None]] = None) -> None:
    """Streams Cartesian set points path(s) -> (x_d left, x_d right) (hand frame) for s in
    [0, 1] over ``duration`` (s), one every _CMD_DT."""
    ks = stiffness if isinstance(stiffness, list) else [stiffness, stiffness]  # a list: per finger
    n = max(1, int(round(duration / _CMD_DT)))
    for i in range(1, n + 1):
        targets = path(i / n)
        for s in (0, 1):
            hand.fingers[s].cartesian_impedance(_to_finger(hand, s, targets[s]), ks[s], damping, force_limit)
        hand.run(_CMD_DT)
        tracker.sample()
        if each is not None:
            each()


def _hold(hand: Hand, seconds: float, tracker: _Tracker) -> None:
    n = max(1, int(round(seconds / _CMD_DT)))
    for _ in range(n):
        hand.run(_CMD_DT)
        tracker.sample()


def _lerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    s = s * s * (3.0 - 2.0 * s)  # smoothstep: set points start and stop gently
    return a + s * (b - a)


def _lift(hand: Hand, height: float, seconds: float, tracker: _Tracker) -> bool:
    """Lifts the hand (world backends with a movable base); False where the base cannot move."""
    b = hand.backend
    if height <= 0 or "world" not in hand.capabilities:
        return False
    b.move_hand(0.0, height, seconds)
    _hold(hand, seconds + 0.2, tracker)
    return True


def _finish(name: str, hand: Hand, world: Any, obj: Optional[str], tracker: _Tracker,
            pose0: Optional[np.ndarray], t0: float, setpoint_gap: float, w: float,
            tol: float = 0.01, **metrics: Any) -> GraspResult:
    tips = _tips_hand(hand)
    gap = float(tips[1, 0] - tips[0, 0])
    # The object keeps the tips apart: their gap stays wider than the set points' gap by more
    # than half of the squeeze (set points inside the object: surface gap 2 (w + r_tip)).
    surface_gap = 2.0 * (w + TIP_RADIUS)
    blocked = gap > setpoint_gap + 0.5 * max(surface_gap - setpoint_gap, 0.0)
    held: Optional[bool]
    shift = peak = broken = None
    events: List[Dict[str, Any]] = []
    if world is not None:
        pose = world.object_pose_hand(obj)
        shift = pose - pose0
        f = world.contact_force(obj)
        touching = f["left"] > 0 and f["right"] > 0
        held = bool(touching and abs(shift[0]) < tol and abs(shift[1]) < tol and f["table"] == 0.0)
        peak = float(world.peak_finger_force[obj])
        broken = bool(world.broken(obj))
        events = [e for e in world.events if e["object"] == obj]
        if broken:
            held = False
    else:
        held = bool(blocked)
    return GraspResult(name, held, peak, tracker.peak, shift, broken, bool(blocked),
                       duration=hand.t - t0, metrics=dict(metrics, tip_gap=gap), events=events)


def _pinch_points(c: np.ndarray, w: float, inset: float, tip_radius: float) -> Tuple[np.ndarray, np.ndarray]:
    """Left and right fingertip-centre points (hand frame) at the object's surface moved
    ``inset`` (m) into it (negative: outside)."""
    reach = w + tip_radius - inset
    return np.array([c[0] - reach, c[1]]), np.array([c[0] + reach, c[1]])


# ------------------------------------------------------------------------------------ grasps
def force_closure_grasp(hand: Hand, center: Any, half_width: float, *, obj: Optional[str] = None,
                        depth: float = 0.012, stiffness: Any = (400.0, 400.0), damping: Any = (6.0, 6.0),
                        force_limit: Any = None, gap: float = 0.008, approach_time: float = 0.3,
                        close_time: float = 0.4, hold_time: float = 0.3, lift: float = 0.03,
                        lift_time: float = 0.5, tip_radius: float = TIP_RADIUS, settle_time: float = 0.15,
                        close_speed: Optional[float] = None,
                        name: str = "force_closure") -> GraspResult:
    """Force-closure grasp: the desired fingertip points lie ``depth`` (m) inside the object at
    its centre height, so each finger squeezes with about stiffness_x x depth (N); friction holds
    the object. Sequence: approach to ``gap`` outside, close, hold, lift by ``lift`` (m, world
    backends with a movable base; elsewhere the arm lifts)."""
    c, w = _check_center(center, half_width)
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    start = _tips_hand(hand)
    pre_l, pre_r = _pinch_points(c, w, -gap, tip_radius)
    in_l, in_r = _pinch_points(c, w, depth, tip_radius)
    with hand.record() as rec:
        # Approach without the limit (quickly), settle, then close with it.
        _stream(hand, lambda s: (_lerp(start[0], pre_l, s), _lerp(start[1], pre_r, s)),
                approach_time, stiffness, damping, None, tracker)
        _hold(hand, settle_time, tracker)
        if world is not None:
            world.reset_peaks()
        tracker.peak = 0.0
        if close_speed is None:
            _stream(hand, lambda s: (_lerp(pre_l, in_l, s), _lerp(pre_r, in_r, s)),
                    close_time, stiffness, damping, force_limit, tracker)
        else:  # constant slow speed all the way in: the tips meet the object at that speed
            dist = float(in_l[0] - pre_l[0])
            _stream(hand, lambda s: (pre_l + [s * dist, 0.0], pre_r - [s * dist, 0.0]),
                    dist / close_speed, stiffness, damping, force_limit, tracker)
        _hold(hand, hold_time, tracker)
        pose0 = world.object_pose_hand(obj) if world is not None else None
        lifted = _lift(hand, lift, lift_time, tracker)
        _hold(hand, 0.1, tracker)
    res = _finish(name, hand, world, obj, tracker, pose0, t0, float(in_r[0] - in_l[0]), w, lifted=lifted)
    res.data = rec.data
    return res


def fragile_grasp(hand: Hand, center: Any, half_width: float, force_limit: float, *,
                  obj: Optional[str] = None, stiffness: Any = (400.0, 400.0), damping: Any = (15.0, 15.0),
                  close_speed: float = 0.025, close_time: float = 0.2, **kw: Any) -> GraspResult:
    """Force-limited grasp of a fragile object of unknown size: the desired points lie at the
    object's centre (deep inside), and the controller caps the closing force |F_x| at
    ``force_limit`` (N), so the squeeze is the limit whatever the size. The set points cross the
    approach gap at ``close_speed`` (m/s) so that the fingertips arrive with little momentum."""
    if not (math.isfinite(force_limit) and force_limit > 0):
        raise ValueError(f"force_limit: must be finite and > 0 (N), got {force_limit!r}")
    c, w = _check_center(center, half_width)
    return force_closure_grasp(hand, c, w, obj=obj, depth=w + TIP_RADIUS - 0.002, stiffness=stiffness,
                               damping=damping, force_limit=(force_limit, 1e3), close_time=close_time,
                               close_speed=close_speed, name="fragile", **kw)


def form_closure_grasp(hand: Hand, theta_d: Any, *, obj: Optional[str] = None,
                       stiffness: float = 2.0, damping: float = 0.05, close_time: float = 0.5,
                       hold_time: float = 0.3, lift: float = 0.03, lift_time: float = 0.5,
                       center: Any = (0.0, 0.03), half_width: float = 0.01) -> GraspResult:
    """Form-closure grasp in joint space: both fingers go to joint angles ``theta_d`` ((2,) for
    both or (2, 2) per finger, rad) with joint stiffness (N m/rad), so the links' faces close
    around the object and hold it by its shape. Then lift (world backends)."""
    th = np.asarray(theta_d, dtype=float)
    th = np.broadcast_to(th, (2, 2)) if th.shape == (2,) else th
    if th.shape != (2, 2) or not np.isfinite(th).all():
        raise ValueError(f"theta_d: expected (2,) or (2, 2) finite joint angles (rad), got {theta_d!r}")
    c, w = _check_center(center, half_width)
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    start = np.array([np.asarray(f.state.theta, dtype=float) for f in hand.fingers])
    n = max(1, int(round(close_time / _CMD_DT)))
    with hand.record() as rec:
        if world is not None:
            world.reset_peaks()
        for i in range(1, n + 1):
            s = i / n
            for k in (0, 1):
                hand.fingers[k].joint_impedance(_lerp(start[k], th[k], s), stiffness, damping)
            hand.run(_CMD_DT)
        _hold(hand, hold_time, tracker)
        pose0 = world.object_pose_hand(obj) if world is not None else None
        lifted = _lift(hand, lift, lift_time, tracker)
        _hold(hand, 0.1, tracker)
    err = np.array([np.asarray(f.state.theta) for f in hand.fingers]) - th
    res = _finish("form_closure", hand, world, obj, tracker, pose0, t0, 0.0, w, lifted=lifted,
                  joint_error=np.abs(err).max())
    # In joint space the links, not the tips, hold the object: blocked = joints held off theta_d.
    res.tips_blocked = bool(np.abs(err).max() > 0.02)
    if world is None:
        res.held = res.tips_blocked
    res.data = rec.data
    return res


# long: the thesis's sequence (section 4.4) in order: wait, stroke, triggered grasp, lift, verdict
def smack_and_snatch(hand: Hand, *, spread: float = 0.034, reach: float = 0.12, close: float = 0.03,
                     rise: float = 0.01, displacement: float = 0.004, stiffness: Any = (400.0, 400.0),
                     damping: Any = (6.0, 6.0), force_limit: Any = None, speed: float = 0.3,
                     stroke: float = 0.06, lift: float = 0.06, obj: Optional[str] = None,
                     free_damping: float = 0.5, smooth: bool = False) -> GraspResult:
    """Smack-and-snatch (thesis section 4.4): the fingertips wait ``spread`` (m) either side of
    the centre line at ``reach`` (m) from the palm with zero stiffness; the hand comes down at
    ``speed`` (m/s) and goes straight back up without pausing (world backends move the base;
    elsewhere the arm does). When a fingertip is displaced by ``displacement`` (m) -- the table or
    the object pushing it -- the trigger, run by the controller, switches it to a grasp: set points
    ``close`` (m) inward past the centre line and ``rise`` (m) toward the palm. ``smooth``: the
    base's strokes start and end at rest (minimum jerk) instead of at constant speed."""
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    rest = [np.array([-spread, reach]), np.array([spread, reach])]
    start = _tips_hand(hand)
    fl = None if force_limit is None else (float(force_limit), 1e3)
    with hand.record() as rec:
        _stream(hand, lambda s: (_lerp(start[0], rest[0], s), _lerp(start[1], rest[1], s)),
                0.3, stiffness, damping, None, tracker)
        _hold(hand, 0.2, tracker)
        pose0 = world.object_pose_hand(obj) if world is not None else None
        for k in (0, 1):
            f = hand.fingers[k]
            x_now = np.asarray(f.state.x, dtype=float)
            f.cartesian_impedance(x_now, 0.0, free_damping)
            target = _to_finger(hand, k, rest[k] + np.array([(close + spread) * (1 if k == 0 else -1), -rise]))
            f.arm_trigger(displacement, target, stiffness, damping, fl)
        if world is not None:
            world.reset_peaks()
        t_smack = hand.t
        fired: List[Optional[float]] = [None, None]
        contact: List[Optional[float]] = [None]
        down = stroke / speed

        def watch() -> None:
            for k in (0, 1):
                st = hand.fingers[k].state
                if fired[k] is None and st.trigger_fired:
                    fired[k] = hand.t
                if contact[0] is None and truth and np.linalg.norm(st.contact_force) > 0:
                    contact[0] = hand.t

        truth = "truth" in hand.capabilities  # a simulator sees the first touch
        moved = "world" in hand.capabilities
        if moved:
            hand.backend.move_hand(0.0, -stroke, down, smooth=smooth)
        for _ in range(int(round(down / _CMD_DT))):
            hand.run(_CMD_DT)
            tracker.sample()
            watch()
        if moved:  # straight back up: no pause at the bottom
            hand.backend.move_hand(0.0, stroke + lift, (stroke + lift) / speed, smooth=smooth)
        for _ in range(int(round(((stroke + lift) / speed + 0.2) / _CMD_DT))):
            hand.run(_CMD_DT)
            tracker.sample()
            watch()
    first = [t for t in fired if t is not None]
    ttt = None
    if first:
        ref = contact[0] if contact[0] is not None else t_smack
        ttt = max(first) - ref
    res = _finish("smack_and_snatch", hand, world, obj, tracker, pose0, t0, 0.0, 0.0,
                  tol=stroke + lift + 0.05, fired=[t is not None for t in fired],
                  t_contact=None if contact[0] is None else contact[0] - t_smack,
                  t_fired=[None if t is None else t - t_smack for t in fired], t_bottom=down)
    if world is not None and pose0 is not None:
        # Held: the object went up with the hand (it no longer touches the table).
        res.held = bool(world.contact_force(obj)["table"] == 0.0 and not world.broken(obj)
                        and world.contact_force(obj)["left"] > 0 and world.contact_force(obj)["right"] > 0)
    res.time_to_trigger = ttt
    res.data = rec.data
    return res


def _manipulate(name: str, hand: Hand, center: Any, half_width: float, dy_left: float,
                dy_right: float, *, obj: Optional[str], depth: float, stiffness: Any, damping: Any,
                seconds: float, tip_radius: float = TIP_RADIUS) -> GraspResult:
    c, w = _check_center(center, half_width)
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    in_l, in_r = _pinch_points(c, w, depth, tip_radius)
    pose0 = world.object_pose_hand(obj) if world is not None else None
    tips0 = _tips_hand(hand)
    # Start from where the tips are along Y (a held object need not be centred between them).
    in_l[1], in_r[1] = tips0[0, 1], tips0[1, 1]
    with hand.record() as rec:
        _stream(hand, lambda s: (_lerp(in_l, in_l + [0, dy_left], s), _lerp(in_r, in_r + [0, dy_right], s)),
                seconds, stiffness, damping, None, tracker)
        _hold(hand, 0.2, tracker)
    tips1 = _tips_hand(hand)
    res = _finish(name, hand, world, obj, tracker, pose0, t0, float(in_r[0] - in_l[0]), w, tol=1.0,
                  tip_moves=(tips1 - tips0)[:, 1])
    if world is not None:
        res.metrics["rotation"] = float(res.object_shift[2])
        res.metrics["translation"] = float(res.object_shift[1])
    res.data = rec.data
    return res


def rotate_ball(hand: Hand, center: Any, radius: float, *, angle: float = 0.6, obj: Optional[str] = None,
                depth: float = 0.01, stiffness: Any = (400.0, 400.0), damping: Any = (6.0, 6.0),
                seconds: float = 1.0) -> GraspResult:
    """In-hand rotation of a held ball by rolling contact: the fingertips' set points move
    radius x angle (m) in opposite directions along Y, so that a ball rolling without slip turns
    by ``angle`` (rad, positive from hand X toward hand Y) while its centre stays."""
    d = radius * angle  # the left tip moves -d, the right +d: the ball turns 2d / 2r
    return _manipulate("rotate_ball", hand, center, radius, -d, +d, obj=obj, depth=depth,
                       stiffness=stiffness, damping=damping, seconds=seconds)


def translate_ball(hand: Hand, center: Any, radius: float, *, distance: float = 0.015,
                   obj: Optional[str] = None, depth: float = 0.01, stiffness: Any = (400.0, 400.0),
                   damping: Any = (6.0, 6.0), seconds: float = 1.0) -> GraspResult:
    """In-hand translation of a held ball: both set points move ``distance`` (m) along hand Y."""
    return _manipulate("translate_ball", hand, center, radius, distance, distance, obj=obj,
                       depth=depth, stiffness=stiffness, damping=damping, seconds=seconds)


def turn_cylinder(hand: Hand, center: Any, radius: float, *, cycles: int = 3, stroke: float = 0.012,
                  depth: float = 0.006, gap: float = 0.006, obj: Optional[str] = None,
                  stiffness: Any = (500.0, 500.0), damping: Any = (6.0, 6.0),
                  cycle_time: float = 0.8) -> GraspResult:
    """Turns a cylinder on a fixed axis (screwdriver, bottle cap) with the fingertips: each
    cycle the set points press ``depth`` (m) into its cross-section, slide ``stroke`` (m) along
    Y in opposite directions (rolling frictional contact turns it), lift off ``gap`` (m) outside
    and return. The set-point path is a rectangle that cuts the cross-section."""
    c, w = _check_center(center, radius)
    if int(cycles) < 1:
        raise ValueError(f"cycles: must be >= 1, got {cycles!r}")
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    turn0 = world.object_turn(obj) if world is not None else None
    start = _tips_hand(hand)
    out_l, out_r = _pinch_points(c, w, -gap, TIP_RADIUS)
    in_l, in_r = _pinch_points(c, w, depth, TIP_RADIUS)
    h = stroke / 2
    corners = [  # press at one end, slide, release at the other end, return
        (in_l + [0, -h], in_r + [0, +h]), (in_l + [0, +h], in_r + [0, -h]),
        (out_l + [0, +h], out_r + [0, -h]), (out_l + [0, -h], out_r + [0, +h])]
    q = cycle_time / 4
    with hand.record() as rec:
        first = corners[3]
        _stream(hand, lambda s: (_lerp(start[0], first[0], s), _lerp(start[1], first[1], s)), 0.3,
                stiffness, damping, None, tracker)
        for _ in range(int(cycles)):
            prev = corners[3]
            for cnr in corners:
                a, b = prev, cnr
                _stream(hand, lambda s, a=a, b=b: (_lerp(a[0], b[0], s), _lerp(a[1], b[1], s)), q,
                        stiffness, damping, None, tracker)
                prev = cnr
    turn = None if turn0 is None else world.object_turn(obj) - turn0
    # Rolling without slip: each cycle turns it by about stroke / radius, negative (from hand Y
    # toward hand X): while pressing, the left tip (at -X) moves +Y and the right one -Y.
    res = GraspResult("turn_cylinder", None, None if world is None else float(world.peak_finger_force[obj]),
                      tracker.peak, None, None, False, duration=hand.t - t0,
                      metrics={"turn": turn, "rolling_estimate": -cycles * stroke / w})
    res.data = rec.data
    return res


def _touching(world: Any, obj: Optional[str]) -> bool:
    f = world.contact_force(obj)
    return bool(f["left"] > 0 and f["right"] > 0)


def _leg(a: Tuple[np.ndarray, np.ndarray], b: Tuple[np.ndarray, np.ndarray]
         ) -> Callable[[float], Tuple[np.ndarray, np.ndarray]]:
    """Both set points from a = (left, right) to b, smoothly (a path for :func:`_stream`)."""
    return lambda s: (_lerp(a[0], b[0], s), _lerp(a[1], b[1], s))


# long: its docstring's three steps (grasp, push, reset) in order, then their metrics
def push_against_palm(hand: Hand, center: Any, half_width: float, *, travel: float = 0.02,
                      obj: Optional[str] = None, depth: float = 0.006, stiffness: Any = (400.0, 400.0),
                      damping: Any = (6.0, 6.0), seconds: float = 1.0, grasp: bool = True,
                      lift: float = 0.005, reset: bool = False, gap: float = 0.003,
                      lift_time: float = 0.3, x_scale: float = 0.5,
                      after_push: Optional[Callable[[], None]] = None) -> GraspResult:
    """Extrinsic dexterity with the palm (thesis section 4.5). ``center`` is the hand-frame
    point where the fingertips pinch the object (its X centre; the pinch height Y, m),
    ``half_width`` the object's half extent along X there (m).

    1. ``grasp``: the fingertips close on the object from ``gap`` (m) outside it, their set
       points ``depth`` (m) inside it (force closure: a squeeze of about stiffness_x x depth),
       and raise it ``lift`` (m) away from the palm (off its support: with the hand upright the
       object stands on the palm). Without ``grasp`` the fingertips already hold it.
    2. The push: both set points move ``travel`` (m) toward the palm in ``seconds`` (s) with the
       X stiffness scaled by ``x_scale`` -- the thesis's heuristic halves it: half the squeeze,
       so half the friction to overcome -- so the palm stops the object and it slides relative
       to the fingertips; then the set points hold there with the full stiffness for 0.3 s.
    3. ``reset``: the fingertips open by ``gap``, go back to the pinch height and close again;
       gravity keeps the object on the palm meanwhile, so it ends where it sat in the fingertips
       after step 1 and the push can be repeated. ``after_push()`` is called between 2 and 3
       (e.g. to take a picture of the world).

    ``metrics`` (world backends measure the object): ``slide`` (m; > 0: the object moved that
    much less toward the palm than the fingertips did), ``tip_move`` and ``object_move`` (hand Y
    change during the push and hold, m), ``palm_force`` (N, at the end of the hold) and
    ``palm_force_peak``, ``peak_contact_force`` (N: any contact on the object, the palm's
    included, from the approach on; ``peak_force`` is the fingers' alone), ``lift_held`` (off
    the palm in both fingertips, risen with them, before the push), ``held_after_push``,
    ``reset_error`` (m: the object's place in the fingertips after the reset minus after the
    grasp) and ``phases`` (hand time at the start of each step, s). ``held``: lifted, still
    pinched after the push (and after the reset), not broken."""
    c, w = _check_center(center, half_width)
    for name, v in (("travel", travel), ("lift", lift), ("gap", gap), ("seconds", seconds),
                    ("x_scale", x_scale)):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
    k = np.broadcast_to(np.asarray(stiffness, dtype=float), (2,))
    full = (float(k[0]), float(k[1]))
    half = (full[0] * x_scale, full[1])
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    in_l, in_r = _pinch_points(c, w, depth, TIP_RADIUS)
    out_l, out_r = _pinch_points(c, w, -gap, TIP_RADIUS)
    up = np.array([0.0, lift])
    down = np.array([0.0, travel])
    phases: Dict[str, float] = {}
    palm_peak = [0.0]

    def relative() -> float:  # the object's place along Y relative to the fingertips (m)
        return float(world.object_pose_hand(obj)[1] - np.mean(_tips_hand(hand)[:, 1]))

    def watch() -> None:
        palm_peak[0] = max(palm_peak[0], float(world.contact_force(obj)["palm"]))

    each = watch if world is not None else None
    if world is not None:
        world.reset_peaks()
    rel0 = lift_held = None
    with hand.record() as rec:
        if grasp:
            phases["grasp"] = hand.t
            start = _tips_hand(hand)
            _stream(hand, lambda s: (_lerp(start[0], out_l, s), _lerp(start[1], out_r, s)), 0.2,
                    full, damping, None, tracker)
            _stream(hand, lambda s: (_lerp(out_l, in_l, s), _lerp(out_r, in_r, s)), 0.3, full,
                    damping, None, tracker)
            _hold(hand, 0.2, tracker)
            rel0 = relative() if world is not None else None
            y_grasp = float(world.object_pose_hand(obj)[1]) if world is not None else 0.0
            phases["lift"] = hand.t
            _stream(hand, lambda s: (_lerp(in_l, in_l + up, s), _lerp(in_r, in_r + up, s)), lift_time,
                    full, damping, None, tracker)
            _hold(hand, 0.2, tracker)
            if world is not None:  # off the palm, in both fingertips, risen with them
                rise = float(world.object_pose_hand(obj)[1]) - y_grasp
                lift_held = bool(_touching(world, obj) and world.contact_force(obj)["palm"] == 0.0
                                 and rise > 0.5 * lift)
        else:
            up = np.zeros(2)
        # The push, from where the tips hold it.
        a_l, a_r = in_l + up, in_r + up
        pose0 = world.object_pose_hand(obj) if world is not None else None
        tips0 = _tips_hand(hand)
        phases["push"] = hand.t
        _stream(hand, lambda s: (_lerp(a_l, a_l - down, s), _lerp(a_r, a_r - down, s)), seconds,
                [half, half], damping, None, tracker, each)
        b_l, b_r = a_l - down, a_r - down
        # Full X stiffness again (the halving is for the push only), holding where it ended.
        _stream(hand, lambda s: (b_l, b_r), 0.3, full, damping, None, tracker, each)
        tips1 = _tips_hand(hand)
        pose1 = world.object_pose_hand(obj) if world is not None else None
        palm_end = float(world.contact_force(obj)["palm"]) if world is not None else None
        held_push = None
        if world is not None:
            held_push = bool(_touching(world, obj) and not world.broken(obj)  # still upright, between
                             and abs(pose1[0] - pose0[0]) < w + TIP_RADIUS and abs(pose1[2] - pose0[2]) < 0.2)
        if after_push is not None:
            after_push()
        if reset:
            phases["reset"] = hand.t
            o_l, o_r = b_l - [depth + gap, 0.0], b_r + [depth + gap, 0.0]
            g_l, g_r = in_l - [depth + gap, 0.0], in_r + [depth + gap, 0.0]
            legs = [((b_l, b_r), (o_l, o_r), 0.2), ((o_l, o_r), (g_l, g_r), 0.4),  # open, go back,
                    ((g_l, g_r), (in_l, in_r), 0.3)]  # close at the pinch height
            for p, q, dur in legs:
                _stream(hand, _leg(p, q), dur, full, damping, None, tracker)
            _hold(hand, 0.2, tracker)
    tip_move = float(np.mean(tips1[:, 1] - tips0[:, 1]))
    res = _finish("push_against_palm", hand, world, obj, tracker, pose0, t0, float(in_r[0] - in_l[0]), w,
                  tol=1.0, tip_move=tip_move, phases=phases)
    if world is not None:
        move = float(pose1[1] - pose0[1])
        peak_all = float(world.peak_force[obj]) if world is not None else None
        res.metrics.update(object_move=move, slide=move - tip_move, palm_force=palm_end,
                           palm_force_peak=palm_peak[0], lift_held=lift_held, held_after_push=held_push,
                           peak_contact_force=peak_all,
                           reset_error=None if not (reset and rel0 is not None) else relative() - rel0)
        res.held = bool(held_push and (lift_held is not False)
                        and (not reset or _touching(world, obj)) and not world.broken(obj))
    res.data = rec.data
    return res


def pick_coin(hand: Hand, *, press: float = 0.004, slide: float = 0.04, stiffness: Any = (300.0, 300.0),
              damping: Any = (5.0, 5.0), seconds: float = 1.5, obj: Optional[str] = None,
              coin_center: Any = None, coin_radius: float = 0.012, coin_half_thickness: float = 0.000875,
              catch: Any = None, retreat: float = 0.03) -> GraspResult:
    """Picking a coin off a table edge (thesis section 4.6). The hand is turned so that hand X
    is normal to the table top, pointing away from it, with the right fingertip above the coin
    and the left one below the table's level, past its edge. The right fingertip presses the
    coin onto the table with a constant force (its set point ``press`` (m) below the coin's top
    face, along -X: the spring's stretch is the force) while its set point slides ``slide`` (m)
    toward the palm (-Y), over the edge; the left fingertip waits below the edge at ``catch``
    (hand frame) and closes on the coin as it comes off, so the coin ends pinched between the
    fingertips; then the hand backs away ``retreat`` (m) from the table (world backends;
    elsewhere the arm does). With ``hand.elbows_out`` (the default) both fingers stay on the
    preferred theta2 > 0 branch throughout (R15)."""
    world = _world(hand, obj)
    tracker = _Tracker(hand)
    t0 = hand.t
    if coin_center is None:
        if world is None:
            raise ValueError("coin_center: needed on a backend that cannot see the coin")
        coin_center = world.object_pose_hand(obj)[:2]
    c = np.asarray(coin_center, dtype=float)
    # Right finger: its tip on the coin's upper face (hand X > coin X), pressing toward -X.
    top = np.array([c[0] + coin_half_thickness + TIP_RADIUS - press, c[1]])
    catch_pt = np.asarray(catch if catch is not None else [c[0] - 0.02, c[1] - slide], dtype=float)
    start = _tips_hand(hand)
    pose0 = world.object_pose_hand(obj) if world is not None else None
    with hand.record() as rec:
        # Right tip onto the coin; left tip to its waiting point below the edge.
        _stream(hand, lambda s: (_lerp(start[0], catch_pt, s), _lerp(start[1], top, s)), 0.5,
                stiffness, damping, None, tracker)
        _hold(hand, 0.2, tracker)
        _stream(hand, lambda s: (catch_pt, _lerp(top, top - [0, slide], s)), seconds, stiffness,
                damping, None, tracker)
        # Close the left finger up against the coin's lower face (pinch).
        end_r = top - [0, slide]
        pinch_l = np.array([end_r[0] - 2 * TIP_RADIUS - 2 * coin_half_thickness + press, end_r[1]])
        _stream(hand, lambda s: (_lerp(catch_pt, pinch_l, s), end_r), 0.6, stiffness, damping, None, tracker)
        _hold(hand, 0.3, tracker)
        b = hand.backend
        if retreat > 0 and "world" in hand.capabilities:  # take it away from the table (toward the palm)
            phi = float(b.hand_pose[2])
            b.move_hand(-retreat * math.sin(phi), -retreat * math.cos(phi), 0.5)
            _hold(hand, 0.7, tracker)
    tips = _tips_hand(hand)
    res = GraspResult("pick_coin", None, None, tracker.peak, None, None, False, duration=hand.t - t0)
    if world is not None:
        pose = world.object_pose_hand(obj)
        f = world.contact_force(obj)
        res.object_shift = pose - pose0
        res.peak_force = float(world.peak_finger_force[obj])
        between = bool(min(tips[0, 0], tips[1, 0]) <= pose[0] <= max(tips[0, 0], tips[1, 0]))
        res.held = bool(f["left"] > 0 and f["right"] > 0 and f["table"] == 0.0 and between)
        res.metrics.update(left_force=float(f["left"]), right_force=float(f["right"]),
                           table_force=float(f["table"]), between=between)
    res.data = rec.data
    return res
