"""Ready-made trials for :mod:`qddhand.sweep` and :mod:`qddhand.tune` (docs/sweeps.md).

Each is a plain function of a parameter dict (every key optional, SI units) that builds its own
hand, runs one experiment and returns a flat dict of outcomes; bad parameters raise
ValueError/TypeError naming the key, which the sweep records as that trial's error.

* :func:`circle` -- the thesis circle (2 cm radius about (0, 6) cm, 1 rad/s, R4) on the
  internal plant, played by the firmware's trajectory ring under its own Cartesian impedance.
* :func:`smack` -- smack-and-snatch (R11) in the MuJoCo world, with the object, the table
  height, the object's place, size, mass and friction and the sensor-noise seed perturbed.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Mapping

import numpy as np

__all__ = ["circle", "smack", "SMACK_OBJECTS", "THESIS_CIRCLE_GAINS"]

#: R4's base run, the thesis circle's gains ("Fig. circle-A", docs/hand.md section 6).
THESIS_CIRCLE_GAINS = {"stiffness": 200.0, "damping": 1.5}


def _take(p: Mapping[str, Any], key: str, default: float, *, low: float = -math.inf,
          high: float = math.inf) -> float:
    v = p.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise TypeError(f"{key}: expected a number, got {v!r}")
    v = float(v)
    if not (math.isfinite(v) and low <= v <= high):
        raise ValueError(f"{key}: expected a finite number in [{low:g}, {high:g}], got {v!r}")
    return v


def _seed(p: Mapping[str, Any]) -> int:
    s = p.get("seed", 0)
    if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {s!r}")
    return int(s)


def _known(p: Mapping[str, Any], keys: set, who: str) -> None:
    extra = sorted(set(p) - keys)
    if extra:
        raise ValueError(f"{who}: unknown parameters {extra}; known: {sorted(keys)}")


_CIRCLE_KEYS = {"stiffness", "damping", "stiffness_y", "damping_y", "force_limit", "seconds",
                "radius", "seed"}


def circle(p: Mapping[str, Any]) -> Dict[str, Any]:
    """The thesis circle on the internal plant. Parameters: ``stiffness`` (N/m, 200),
    ``damping`` (N s/m, 1.5), ``stiffness_y``/``damping_y`` (default: the same as X),
    ``force_limit`` (N, none), ``seconds`` (one lap: 2 pi), ``radius`` (m, 0.02), ``seed``.

    Outcomes (errors as the encoders see them, like R4): ``mean_error_m``, ``max_error_m``,
    ``oscillation_m`` (R4's index: the error's RMS above ~20 Hz), ``overshoot_m`` (farthest
    the tip swings outside the circle, m), ``peak_current_a`` (largest |i_q| of either
    motor), ``peak_force_n`` (largest |commanded force| component)."""
    from ..api import paths
    from ..api.hand import Hand

    _known(p, _CIRCLE_KEYS, "circle")
    k = _take(p, "stiffness", THESIS_CIRCLE_GAINS["stiffness"], low=0.0, high=1e5)
    b = _take(p, "damping", THESIS_CIRCLE_GAINS["damping"], low=0.0, high=1e3)
    ky, by = _take(p, "stiffness_y", k, low=0.0, high=1e5), _take(p, "damping_y", b, low=0.0, high=1e3)
    seconds = _take(p, "seconds", 2 * math.pi, low=0.05, high=600.0)
    r = _take(p, "radius", 0.02, low=1e-4, high=0.03)
    lim = p.get("force_limit")
    lim = None if lim is None else _take(p, "force_limit", 0.0, low=0.0)
    centre = np.array([0.0, 0.06])
    with Hand.simulated(seed=_seed(p)) as hand:
        f = hand.left
        start = centre + [r, 0.0]
        f.place(_inverse(hand, start))
        f.cartesian_impedance(start, (k, ky), (b, by), lim)
        hand.step()
        f.follow(paths.circle(centre, r, 0.0, seconds, seconds), (k, ky), (b, by), lim)
        with hand.record() as rec:
            hand.run(seconds)
    d = rec.data
    e = d["left.x"] - d["left.x_desired"]
    err = np.linalg.norm(e, axis=1)
    w = 50  # R4's window: 50 periods (20 Hz at 1 kHz)
    ker = np.ones(w) / w
    hp = np.stack([e[:, j] - np.convolve(e[:, j], ker, "same") for j in range(2)], axis=1)[w:-w]
    radial = np.linalg.norm(d["left.x"] - centre, axis=1) - r
    return {"mean_error_m": float(err.mean()), "max_error_m": float(err.max()),
            "oscillation_m": float(np.sqrt(np.mean(np.sum(hp ** 2, axis=1)))) if len(hp) else float("nan"),
            "overshoot_m": float(max(0.0, radial.max())),
            "peak_current_a": float(np.abs(d["left.i_q"]).max()),
            "peak_force_n": float(np.abs(d["left.force_command"]).max())}


def _inverse(hand: Any, x: np.ndarray) -> np.ndarray:
    from ..api import core

    return core.Finger2R.from_config(hand.config).inverse(np.asarray(x, dtype=float))


# --------------------------------------------------------------------------- smack-and-snatch
#: The objects :func:`smack` knows and how R11 snatches them (docs/hand.md section 6): the tips
#: wait ``gap`` (m) clear of the object's sides and close ``rise`` (m, a fraction of its half
#: height here) above the table; the egg comes down slower, force-limited and damped (R11).
SMACK_OBJECTS: Dict[str, Dict[str, Any]] = {
    "ball": {"gap": 0.004, "rise": 0.0, "stiffness": 200.0, "damping": 6.0, "speed": 0.3, "force_limit": None},
    "egg": {"gap": 0.006, "rise": 1.0, "stiffness": 200.0, "damping": 25.0, "speed": 0.1, "force_limit": 1.5},
    "box": {"gap": 0.004, "rise": 0.0, "stiffness": 200.0, "damping": 6.0, "speed": 0.3, "force_limit": None},
}
_SMACK_KEYS = {"object", "table", "x", "angle", "size", "mass", "friction", "seed", "stiffness",
               "damping", "speed", "force_limit"}
_HAND_HEIGHT = 0.15  # m: R11's hand frame above the nominal table top


def _smack_object(p: Mapping[str, Any]) -> Any:
    from ..world import objects as ob

    name = p.get("object", "ball")
    if name not in SMACK_OBJECTS:
        raise ValueError(f"object: expected one of {sorted(SMACK_OBJECTS)}, got {name!r}")
    scale = _take(p, "size", 1.0, low=0.5, high=1.5)
    mass = _take(p, "mass", 1.0, low=0.1, high=10.0)
    if name == "ball":  # R11's ball: 30 mm, 20 g
        o = ob.ball(0.015 * scale, 0.02 * mass)
    elif name == "egg":  # a hen's egg lying, 44 x 57 mm, 58 g, breaks at 3 N
        e = ob.egg()
        o = ob.WorldObject("egg", e.kind, tuple(s * scale for s in e.size), e.mass * mass,
                           friction=e.friction, break_force=e.break_force, rgba=e.rgba)
    else:  # a 30 mm cube of 30 g
        o = ob.box(0.015 * scale, 0.015 * scale, 0.015 * scale, 0.03 * mass)
    if "friction" in p:
        import dataclasses

        o = dataclasses.replace(o, friction=_take(p, "friction", 0.0, low=0.0, high=3.0))
    return o


def smack(p: Mapping[str, Any]) -> Dict[str, Any]:
    """Smack-and-snatch (R11) in the MuJoCo world. Parameters: ``object`` ("ball", "egg",
    "box"), ``table`` (m: how far the table top is above where R11 puts it, unknown to the
    controller), ``x`` (m: the object's offset along hand X from the centre line), ``angle``
    (rad: its turn in the plane), ``size`` and ``mass`` (scale factors, 1), ``friction``
    (its own coefficient by default), ``seed``; ``stiffness``, ``damping``, ``speed`` (m/s)
    and ``force_limit`` (N) override the object's recipe (:data:`SMACK_OBJECTS`).

    Outcomes: ``success`` (held above the table, unbroken), ``broken``, ``triggered`` (both
    triggers fired), ``time_to_trigger_s`` (first contact to the second trigger),
    ``time_to_grasp_s`` (start of the stroke to both tips on the object), ``peak_force_n``
    (peak finger contact force), ``holding_force_n`` (mean of both tips' force at the end),
    ``slip_m`` (the object's travel relative to the hand over the last 0.2 s, while held)."""
    from ..library import grasps
    from ..world import make_hand
    from ..world.model import TIP_RADIUS, Table

    _known(p, _SMACK_KEYS, "smack")
    o = _smack_object(p)
    recipe = dict(SMACK_OBJECTS[o.name])
    table = _take(p, "table", 0.0, low=-0.02, high=0.03)
    x = _take(p, "x", 0.0, low=-0.03, high=0.03)
    angle = _take(p, "angle", 0.0, low=-math.pi, high=math.pi)
    half_h = o.size[0] if o.kind == "sphere" else o.size[1]
    half_w = o.half_width
    k = _take(p, "stiffness", recipe["stiffness"], low=0.0, high=1e4)
    b = _take(p, "damping", recipe["damping"], low=0.0, high=1e3)
    speed = _take(p, "speed", recipe["speed"], low=0.01, high=2.0)
    lim = p.get("force_limit", recipe["force_limit"])
    lim = None if lim is None else _take({"force_limit": lim}, "force_limit", 0.0, low=0.0)
    hand = make_hand([o.at(x, _HAND_HEIGHT - (table + half_h), angle)], table=Table(table),
                     height=_HAND_HEIGHT, seed=_seed(p))
    try:
        res = grasps.smack_and_snatch(hand, obj=o.name, stroke=0.038,
                                      rise=recipe["rise"] * (half_h - TIP_RADIUS), close=0.0,
                                      spread=half_w + TIP_RADIUS + recipe["gap"], stiffness=k,
                                      damping=b, speed=speed, force_limit=lim)
        world = hand.backend
        f_end = world.contact_force(o.name)
    finally:
        hand.close()
    d = res.data
    t = d["t"]
    forces = d[f"{o.name}.force"]
    # The stroke starts when the triggers are armed (zero stiffness, waiting for the table).
    i0 = int(np.argmax(d["left.trigger_armed"] > 0))
    both = np.nonzero((forces[i0:, 0] > 0) & (forces[i0:, 1] > 0))[0]
    pose = d[f"{o.name}.pose"]
    tail = pose[t >= t[-1] - 0.2]
    return {"success": bool(res.held), "broken": bool(res.broken), "triggered": bool(all(res.metrics["fired"])),
            "time_to_trigger_s": res.time_to_trigger,
            "time_to_grasp_s": float(t[i0 + both[0]] - t[i0]) if len(both) else None,
            "peak_force_n": float(res.peak_force or 0.0),
            "holding_force_n": 0.5 * float(f_end["left"] + f_end["right"]),
            "slip_m": float(np.linalg.norm(tail[-1, :2] - tail[0, :2]))}
