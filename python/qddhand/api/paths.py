"""Fingertip paths for :meth:`qddhand.Finger.follow`: segments the finger firmware plays.

Every backend follows a path the same way: the firmware application's trajectory ring
(``qdd/trajectory.hpp``) samples the target once per impedance period; the host only keeps
the ring topped up (a path may be longer than the ring). A path is an ``(N, 7)`` float array,
one segment per row: ``kind, duration (s), px, py (m), radius (m), angle0, angle1 (rad)``,
finger frame (docs/state.md). Build it with the functions below and join with :func:`concat`.

    from qddhand import paths
    p = paths.concat(paths.line((0.0, 0.08), 0.5),
                     paths.circle((0.0, 0.06), 0.02, 0.0, 2 * math.pi, 2.0))
    hand.left.follow(p, stiffness=500, damping=2)
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

__all__ = ["HOLD", "LINE", "CIRCLE", "MIN_SEGMENT_DURATION", "hold", "line", "circle",
           "polyline", "from_samples", "concat", "check", "duration"]

HOLD, LINE, CIRCLE = 0, 1, 2  #: segment kinds (qdd::TrajectorySegmentKind)
MIN_SEGMENT_DURATION = 1e-4  #: s; shorter segments are refused (qdd::kMinSegmentDuration)


def _point(p: Any, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.shape != (2,) or not np.isfinite(a).all():
        raise ValueError(f"{name}: expected a finite (x, y) point (m), got {p!r}")
    return a


def _duration(d: Any) -> float:
    v = float(d)
    if not math.isfinite(v) or v < MIN_SEGMENT_DURATION:
        raise ValueError(f"duration: expected a finite time >= {MIN_SEGMENT_DURATION} s, got {d!r}")
    return v


def hold(point: Any, duration: float) -> np.ndarray:
    """Stay at ``point`` (m) for ``duration`` (s)."""
    p = _point(point, "point")
    return np.array([[HOLD, _duration(duration), p[0], p[1], 0.0, 0.0, 0.0]])


def line(to: Any, duration: float) -> np.ndarray:
    """A straight line at constant speed from wherever the previous segment ended to ``to``."""
    p = _point(to, "to")
    return np.array([[LINE, _duration(duration), p[0], p[1], 0.0, 0.0, 0.0]])


def circle(center: Any, radius: float, angle0: float, angle1: float, duration: float) -> np.ndarray:
    """An arc about ``center`` (m) of ``radius`` (m) from ``angle0`` to ``angle1`` (rad, from the
    finger frame's X; angle1 > angle0 runs counter-clockwise) at a constant rate. The target
    jumps to the arc's start if the previous segment ended elsewhere: start there."""
    c = _point(center, "center")
    r = float(radius)
    if not math.isfinite(r) or r <= 0:
        raise ValueError(f"radius: expected a finite radius > 0 (m), got {radius!r}")
    a0, a1 = float(angle0), float(angle1)
    if not (math.isfinite(a0) and math.isfinite(a1)):
        raise ValueError(f"angle0/angle1: must be finite (rad), got {angle0!r}, {angle1!r}")
    return np.array([[CIRCLE, _duration(duration), c[0], c[1], r, a0, a1]])


def polyline(points: Any, segment_duration: float) -> np.ndarray:
    """Lines through ``points`` ((N, 2), m), each taking ``segment_duration`` (s)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0 or not np.isfinite(pts).all():
        raise ValueError(f"points: expected a finite (N, 2) array (m) with N >= 1, got shape {pts.shape}")
    d = _duration(segment_duration)
    out = np.zeros((len(pts), 7))
    out[:, 0] = LINE
    out[:, 1] = d
    out[:, 2:4] = pts
    return out


def from_samples(x_d: Any, period: float, every: int = 5) -> np.ndarray:
    """A path from one target per impedance period ((N, 2), m): lines through every
    ``every``-th sample (and the last), so the finger passes each kept sample at its time.
    Five periods per segment keeps a streamed path within the serial link's budget beside
    1 kHz telemetry; a smooth path loses nothing visible (a 2 cm circle at 1 s per turn
    deviates 0.5 um between knots)."""
    pts = np.asarray(x_d, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0 or not np.isfinite(pts).all():
        raise ValueError(f"x_d: expected a finite (N, 2) array (m) with N >= 1, got shape {pts.shape}")
    if not isinstance(every, (int, np.integer)) or every < 1:
        raise ValueError(f"every: expected an integer >= 1, got {every!r}")
    idx = np.arange(every - 1, len(pts), every)
    if len(idx) == 0 or idx[-1] != len(pts) - 1:
        idx = np.append(idx, len(pts) - 1)
    durations = np.diff(np.concatenate([[-1], idx])) * float(period)
    out = np.zeros((len(idx), 7))
    out[:, 0] = LINE
    out[:, 1] = durations
    out[:, 2:4] = pts[idx]
    return out


def concat(*parts: Any) -> np.ndarray:
    """Joins paths (each (N, 7)) into one."""
    if not parts:
        raise ValueError("concat: expected at least one path")
    return check(np.concatenate([np.atleast_2d(np.asarray(p, dtype=float)) for p in parts]))


def check(path: Any) -> np.ndarray:
    """A validated (N, 7) path; ValueError naming the first bad row otherwise."""
    p = np.atleast_2d(np.asarray(path, dtype=float))
    if p.ndim != 2 or p.shape[1] != 7 or len(p) == 0:
        raise ValueError(f"path: expected an (N, 7) segment array (qddhand.paths), got shape {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError(f"path: row {int(np.argwhere(~np.isfinite(p))[0, 0])} is not finite")
    bad = ~np.isin(p[:, 0], (HOLD, LINE, CIRCLE))
    if bad.any():
        raise ValueError(f"path: row {int(np.argmax(bad))} has kind {p[bad][0, 0]!r}; expected 0 hold, 1 line, 2 circle")
    short = p[:, 1] < MIN_SEGMENT_DURATION
    if short.any():
        raise ValueError(f"path: row {int(np.argmax(short))} lasts {p[short][0, 1]!r} s; at least {MIN_SEGMENT_DURATION} s")
    flat = (p[:, 0] == CIRCLE) & (p[:, 4] <= 0)
    if flat.any():
        raise ValueError(f"path: row {int(np.argmax(flat))} is a circle of radius <= 0")
    return np.ascontiguousarray(p)


def duration(path: Sequence[Any]) -> float:
    """Total duration (s)."""
    return float(np.sum(check(path)[:, 1]))
