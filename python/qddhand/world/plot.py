"""Drawing the world in the hand frame (matplotlib): palm, fingers, table and objects.

Shapes are read from the MuJoCo model as it stands (geom poses and sizes), projected onto the
finger plane and drawn as outlines, so a picture shows exactly what was simulated.
"""

from __future__ import annotations

from typing import Any, Optional

import mujoco
import numpy as np

__all__ = ["draw_world"]


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of (n, 2) points, counter-clockwise."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) < 3:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(seq: np.ndarray) -> list:
        out: list = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-1] - out[-2], p - out[-2]) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _surface_points(gtype: int, size: np.ndarray, n: int = 24) -> np.ndarray:
    """Points on a geom's surface in its own frame (enough for a convex outline)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        r = size[0]
        u, v = np.meshgrid(a, np.linspace(-np.pi / 2, np.pi / 2, 9))
        return r * np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], -1).reshape(-1, 3)
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        r, h = size[0], size[1]
        s = _surface_points(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([r]), n)
        return np.vstack([s + [0, 0, h], s - [0, 0, h]])
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        r, h = size[0], size[1]
        ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], -1)
        return np.vstack([ring + [0, 0, h], ring - [0, 0, h]])
    if gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        s = _surface_points(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([1.0]), n)
        return s * size[:3]
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        c = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
        return c * size[:3]
    return np.zeros((0, 3))


def draw_world(ax: Any, backend: Any, *, alpha: float = 1.0, label: bool = True,
               color: Optional[str] = None) -> None:
    """Draws the world of a :class:`~qddhand.world.MujocoBackend` on ``ax`` in the hand frame
    (mm): X to the right (left finger's base to the right's), Y away from the palm."""
    from matplotlib.patches import Polygon

    m, d = backend.model, backend.data
    for g in range(m.ngeom):
        if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
            continue
        local = _surface_points(int(m.geom_type[g]), m.geom_size[g])
        if not len(local):
            continue
        world = d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T
        hand = np.array([backend.to_hand([p[0], p[2]]) for p in world]) * 1000.0
        outline = _hull(hand)
        rgba = m.geom_rgba[g].copy()
        body = m.body(m.geom_bodyid[g]).name
        if body == "table":
            outline = np.clip(outline, [-120, -1e3], [120, 1e3])
        fc = color if color is not None else rgba[:3]
        ax.add_patch(Polygon(outline, closed=True, facecolor=fc, edgecolor="k", lw=0.5,
                             alpha=alpha * (0.35 if body == "table" else 0.9)))
    if label:
        for name in backend.objects:
            p = backend.object_pose_hand(name)[:2] * 1000.0
            ax.annotate(name, p, ha="center", va="center", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("hand X (mm)")
    ax.set_ylabel("hand Y, away from palm (mm)")
