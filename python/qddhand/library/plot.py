"""Pictures of the hand: one orientation, one unit (docs/plots.md).

Every drawing of the hand is in the **hand frame** (docs/hand.md section 1): origin at the palm
centre, X from the left finger's base to the right one's, Y away from the palm, so the palm is
at the bottom of every picture; every position is in **mm**. The geometry (bases, links, the
finger-to-hand mirror, workspaces) comes from the C++ core (``_core.HandFrame``,
``_core.Finger2R``); a MuJoCo world is drawn from its model as it stands.

Figures are ``matplotlib.figure.Figure`` objects outside pyplot: nothing here switches the
global backend, so a notebook's inline plots keep working after a figure is written.

- :func:`draw_hand` -- links, tips, targets, workspaces, and the world's objects if any;
- :func:`draw_path` -- desired vs measured fingertip paths (finger frame in, hand frame out);
- :func:`timeseries` -- desired vs measured signals of a recording, units from the schema;
- :func:`animate` -- a GIF (or MP4 with ffmpeg) of a recorded run;
- :func:`animate_world` -- a MuJoCo world run through MuJoCo's offscreen renderer.
"""

from __future__ import annotations

import math
import os
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..api import core, schema

__all__ = ["new_figure", "figure", "save", "hand_axes", "draw_hand", "draw_world", "draw_path",
           "line_plot", "world_figure", "timeseries", "DESIRED", "animate", "animate_world",
           "RenderingUnavailableError", "MM", "SIDES"]

MM = 1e3  #: m -> mm, the one unit positions are drawn in
SIDES = ("left", "right")
_COLOR = {"left": "tab:blue", "right": "tab:orange"}
#: The desired counterpart of a measured column (docs/state.md), drawn dashed beside it.
DESIRED = {"x": "x_desired", "theta": "theta_desired", "i_q": "iq_ref",
           "tau_joint": "tau_joint_desired", "force": "force_command"}
#: Units drawn scaled: positions and their rates in mm.
_SCALED = {"m": (MM, "mm"), "m/s": (MM, "mm/s")}
_FRAME = {c["name"]: c["frame"] for c in schema.SCHEMA}


class RenderingUnavailableError(RuntimeError):
    """MuJoCo's offscreen renderer has no OpenGL backend in this process (docs/plots.md)."""


# ------------------------------------------------------------------------------ figures
def new_figure(**kwargs: Any) -> Any:
    """A ``matplotlib.figure.Figure`` outside pyplot (kwargs as for Figure, e.g. figsize): no
    global backend is touched and nothing needs closing."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def figure(ncols: int = 1, nrows: int = 1, size: Tuple[float, float] = (6.0, 4.5)) -> Tuple[Any, Any]:
    """A new figure and its axes (a 2-D array), outside pyplot."""
    fig = new_figure(figsize=(size[0] * ncols, size[1] * nrows))
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def save(fig: Any, path: Optional[str], dpi: int = 110) -> Optional[str]:
    """Writes the figure to ``path`` (directories created); returns the path."""
    if path:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
    return path


def line_plot(ax: Any, x: np.ndarray, ys: Sequence[Tuple[str, np.ndarray]], xlabel: str,
              ylabel: str, title: str = "", style: str = "-") -> None:
    """Several labelled curves against one x; both labels carry their units."""
    for label, y in ys:
        ax.plot(x, y, style, lw=1.0, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if len(ys) > 1 or ys and ys[0][0]:
        ax.legend(fontsize=8)
    if title:
        ax.set_title(title)


# ------------------------------------------------------------------------------ the hand
def _config(source: Any) -> Any:
    """The HandConfig of a Hand, of a Recording (its metadata), a HandConfig, or None (the
    thesis hand)."""
    from ..api.config import HandConfig
    from ..api.hand import Hand
    from ..recording import Recording

    if source is None:
        return HandConfig.thesis()
    if isinstance(source, HandConfig):
        return source
    if isinstance(source, Hand):
        return source.config
    if isinstance(source, Recording):
        if "hand" not in source.metadata:
            raise ValueError("hand: this recording carries no hand description; pass hand=")
        return HandConfig.from_dict(source.metadata["hand"], source="recording metadata")
    raise TypeError(f"hand: expected a Hand, a Recording or a HandConfig, got {type(source).__name__}")


def hand_axes(ax: Any, *, palm: bool = True, title: str = "") -> None:
    """Labels ``ax`` as a hand-frame picture in mm, equal aspect, palm (Y = 0) at the bottom."""
    # Limits someone fixed stay; otherwise the data limits stretch to keep mm square.
    fixed = not (ax.get_autoscalex_on() and ax.get_autoscaley_on())
    ax.set_aspect("equal", adjustable="box" if fixed else "datalim")
    ax.set_xlabel("hand X, left base to right base (mm)")
    ax.set_ylabel("hand Y, away from the palm (mm)")
    lo, hi = ax.get_ylim()
    if lo > hi:  # the palm goes at the bottom, whatever drew here before
        ax.set_ylim(hi, lo)
    if palm:  # the palm: the plane Y = 0, shaded below it to the bottom of the view
        ax.axhline(0.0, color="0.25", lw=1.2)
        ax.axhspan(min(ax.get_ylim()[0], -12.0), 0.0, color="0.85", zorder=-5)
    ax.grid(True, alpha=0.25)
    if title:
        ax.set_title(title, fontsize=9)


def _chain(finger: Any, frame: Any, side: str, theta: Sequence[float]) -> np.ndarray:
    """Base, elbow and tip of one finger in the hand frame (m), from the core's kinematics."""
    th = np.asarray(theta, dtype=float)
    return np.asarray(frame.to_hand(side, np.array([[0.0, 0.0], finger.elbow(th), finger.forward(th)])))


def draw_hand(ax: Any, hand: Any = None, theta: Optional[Mapping[str, Sequence[float]]] = None, *,
              targets: Optional[Mapping[str, Sequence[float]]] = None, workspace: bool = False,
              world: Any = None, sides: Sequence[str] = SIDES, alpha: float = 1.0,
              labels: bool = True, palm: bool = True) -> None:
    """Draws the hand on ``ax`` in the hand frame (mm), palm at the bottom.

    ``hand``: a Hand (its fingers' measured joint angles and setpoints are drawn unless
    ``theta``/``targets`` say otherwise; a MuJoCo hand's world too), a Recording (its hand
    description and its last row) or a HandConfig. ``theta``: {"left": (theta1, theta2), ...} (rad).
    ``targets``: {"left": x_d, ...} fingertip setpoints in each finger's own frame (m), drawn
    as crosses. ``workspace``: shades what each fingertip reaches inside its joint limits.
    ``world``: a MujocoBackend whose table and objects are drawn (default: the hand's own)."""
    from ..api.hand import Hand
    from ..recording import Recording

    config = _config(hand)
    finger, frame = core.Finger2R.from_config(config), core.HandFrame.from_config(config)
    for side in sides:
        if side not in SIDES:
            raise ValueError(f"sides: expected 'left' and/or 'right', got {side!r}")
    if isinstance(hand, Hand):  # its fingers as they are now
        theta = theta if theta is not None else {f.side: f.state.theta for f in hand.fingers}
        targets = targets if targets is not None else {f.side: f.state.x_desired for f in hand.fingers}
        if world is None and hand.kind == "mujoco":
            world = hand.backend
    elif isinstance(hand, Recording) and len(hand.data.get("t", ())):  # its last row
        rows = hand.data
        theta = theta if theta is not None else {s: rows[f"{s}.theta"][-1] for s in SIDES
                                                 if f"{s}.theta" in rows}
        targets = targets if targets is not None else {s: rows[f"{s}.x_desired"][-1] for s in SIDES
                                                       if f"{s}.x_desired" in rows}
    if world is not None:
        draw_world(ax, world, label=labels, alpha=0.9 * alpha)
    if workspace:
        pts = np.asarray(finger.sample_workspace(60, 60))
        for side in sides:
            w = np.asarray(frame.to_hand(side, pts)) * MM
            ax.plot(w[:, 0], w[:, 1], ".", ms=1.2, color=_COLOR[side], alpha=0.35 * alpha,
                    label=f"{side} workspace" if labels else None)
    for side in sides:
        b = np.asarray(frame.base(side)) * MM
        ax.plot([b[0], b[0]], [0.0, b[1]], color="0.3", lw=4, alpha=alpha, solid_capstyle="butt")
        if theta is not None and side in theta:
            c = _chain(finger, frame, side, theta[side]) * MM
            ax.plot(c[:, 0], c[:, 1], "-o", color="k", lw=2.5, ms=3, alpha=alpha)
            ax.plot(c[-1, 0], c[-1, 1], "o", color=_COLOR[side], ms=7, alpha=alpha,
                    label=f"{side} tip" if labels else None)
        if targets is not None and side in targets and np.all(np.isfinite(targets[side])):
            p = np.asarray(frame.to_hand(side, np.asarray(targets[side], dtype=float))) * MM
            ax.plot(p[0], p[1], "x", color=_COLOR[side], ms=9, mew=2, alpha=alpha,
                    label=f"{side} setpoint" if labels else None)
    hand_axes(ax, palm=palm)


def draw_path(ax: Any, hand: Any, desired: Optional[np.ndarray],
              runs: Iterable[Tuple[str, np.ndarray]], title: str = "", side: str = "left",
              styles: Optional[Sequence[str]] = None) -> None:
    """Desired vs measured fingertip paths of ``side``: (n, 2) arrays in its finger frame (m),
    drawn in the hand frame (mm). ``hand``: as for :func:`draw_hand`."""
    frame = core.HandFrame.from_config(_config(hand))
    if desired is not None:
        d = np.asarray(frame.to_hand(side, np.asarray(desired, dtype=float))) * MM
        ax.plot(d[:, 0], d[:, 1], "k--", lw=1.4, label="desired", zorder=5)
    for k, (label, xy) in enumerate(runs):
        m = np.asarray(frame.to_hand(side, np.asarray(xy, dtype=float))) * MM
        ax.plot(m[:, 0], m[:, 1], styles[k] if styles else "-", lw=1.0, label=label)
    hand_axes(ax, palm=False, title=title)
    ax.legend(fontsize=7)


# ------------------------------------------------------------------------------ the world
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


def _surface_points(mujoco: Any, gtype: int, size: np.ndarray, n: int = 24) -> np.ndarray:
    """Points on a geom's surface in its own frame (enough for a convex outline)."""
    g = mujoco.mjtGeom
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    if gtype == g.mjGEOM_SPHERE:
        u, v = np.meshgrid(a, np.linspace(-np.pi / 2, np.pi / 2, 9))
        return size[0] * np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], -1).reshape(-1, 3)
    if gtype == g.mjGEOM_CAPSULE:
        s = _surface_points(mujoco, g.mjGEOM_SPHERE, np.array([size[0]]), n)
        return np.vstack([s + [0, 0, size[1]], s - [0, 0, size[1]]])
    if gtype == g.mjGEOM_CYLINDER:
        ring = np.stack([size[0] * np.cos(a), size[0] * np.sin(a), np.zeros_like(a)], -1)
        return np.vstack([ring + [0, 0, size[1]], ring - [0, 0, size[1]]])
    if gtype == g.mjGEOM_ELLIPSOID:
        return _surface_points(mujoco, g.mjGEOM_SPHERE, np.array([1.0]), n) * size[:3]
    if gtype == g.mjGEOM_BOX:
        c = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
        return c * size[:3]
    return np.zeros((0, 3))


def _geoms(backend: Any) -> Iterable[Tuple[str, int, np.ndarray]]:
    """(body name, geom id, surface points (n, 2) in the world's x-z plane, m) of every
    colliding geom of a MuJoCo world as it stands."""
    import mujoco

    m, d = backend.model, backend.data
    for g in range(m.ngeom):
        if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
            continue
        local = _surface_points(mujoco, int(m.geom_type[g]), m.geom_size[g])
        if len(local):
            world = d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T
            yield m.body(m.geom_bodyid[g]).name, g, world[:, [0, 2]]


def draw_world(ax: Any, backend: Any, *, alpha: float = 1.0, label: bool = True,
               color: Optional[str] = None) -> None:
    """Draws a MuJoCo world (:class:`~qddhand.world.MujocoBackend`, or a snapshot with its
    ``model``, ``data``, ``to_hand`` and ``objects``) in the hand frame (mm): every colliding
    geom as it stands, projected onto the finger plane, so the picture is what was simulated."""
    from matplotlib.patches import Polygon

    m = backend.model
    for body, g, xz in _geoms(backend):
        outline = _hull(np.array([backend.to_hand(p) for p in xz]) * MM)
        if body == "table":  # a table is long: draw the part near the hand
            outline = np.clip(outline, [-150, -1e3], [150, 1e3])
        fc = color if color is not None else m.geom_rgba[g][:3]
        ax.add_patch(Polygon(outline, closed=True, facecolor=fc, edgecolor="k", lw=0.5,
                             alpha=alpha * (0.35 if body == "table" else 0.9)))
    if label:
        for name in backend.objects:
            p = backend.object_pose_hand(name)[:2] * MM
            ax.annotate(name, p, ha="center", va="center", fontsize=7)
    hand_axes(ax, palm=False)


def world_figure(backend: Any, title: str, panels: Sequence[Any], *,
                 xlim: Tuple[float, float] = (-85, 85), ylim: Tuple[float, float] = (-10, 180),
                 world_title: str = "end of run", size: Optional[Tuple[float, float]] = None) -> Any:
    """The world drawn in the hand frame on the left, one time-series panel per quantity on the
    right (shared time axis, each with its own unit). ``panels``: (ylabel, series[, hlines])
    with series (t, y, label[, style]) and hlines (y, label) reference lines."""
    fig = new_figure(figsize=size or (10.5, max(4.6, 1.8 * len(panels) + 1.2)))
    gs = fig.add_gridspec(max(1, len(panels)), 2, width_ratios=[1.0, 1.25])
    ax = fig.add_subplot(gs[:, 0])
    draw_world(ax, backend)
    ax.set_xlim(*xlim)
    ax.set_ylim(*sorted(ylim))
    hand_axes(ax, palm=False, title=f"{world_title} (hand frame, palm at Y = 0)")
    axes = []
    for k, panel in enumerate(panels):
        ylabel, series = panel[0], panel[1]
        a = fig.add_subplot(gs[k, 1], sharex=axes[0] if axes else None)
        for s in series:  # a 4th item: a format string, or a dict of Line2D properties
            style = s[3] if len(s) > 3 else "-"
            kw = dict(lw=1.1, label=s[2])
            if isinstance(style, dict):
                kw.update(style)
                a.plot(s[0], s[1], **kw)
            else:
                a.plot(s[0], s[1], style, **kw)
        for k_line, (y, lab) in enumerate(panel[2] if len(panel) > 2 else ()):
            a.axhline(y, color="r", ls=("--", ":", "-.")[k_line % 3], lw=1.0, label=lab)
        a.set_ylabel(ylabel)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best")
        axes.append(a)
    if axes:
        axes[-1].set_xlabel("time (s)")
        for a in axes[:-1]:
            a.tick_params(labelbottom=False)
    fig.suptitle(title)
    return fig


# ------------------------------------------------------------------------------ time series
def _rows(rec: Any) -> Dict[str, np.ndarray]:
    from ..recording import Recording

    if isinstance(rec, Recording):
        return rec.data
    if isinstance(rec, Mapping):
        return dict(rec)
    raise TypeError(f"rec: expected a Recording or a dict of arrays, got {type(rec).__name__}")


def _rec_config(rec: Any, hand: Any) -> Any:
    """The hand description for drawing ``rec``: ``hand`` if given, else a Recording's own,
    else (a dict of arrays) the thesis hand."""
    from ..recording import Recording

    return _config(hand if hand is not None else (rec if isinstance(rec, Recording) else None))


def _unit(key: str) -> Tuple[float, str]:
    """(scale, unit drawn) of a recording key, from the schema (docs/state.md)."""
    from ..recording.recfile import unit

    u = unit(key)
    return _SCALED.get(u, (1.0, u))


def timeseries(rec: Any, signals: Sequence[str] = ("x", "force"), *,
               sides: Sequence[str] = SIDES, desired: bool = True, frame: str = "hand",
               hand: Any = None, title: str = "", fig: Any = None) -> Any:
    """Desired vs measured time series of a recording: one row per signal (a schema column,
    docs/state.md), one column per side, each component coloured, the measured value solid and
    its desired counterpart (:data:`DESIRED`) dashed. Units from the schema on every axis;
    positions in mm. Columns in the finger frame are drawn in the hand frame (``frame="hand"``,
    the one orientation of every picture: points through ``HandFrame.to_hand``, forces and
    velocities through ``vector_to_hand``) or as recorded (``frame="finger"``). ``hand``: the
    hand description (default: the recording's metadata). Returns the Figure (``fig``: draw
    into that one)."""
    if frame not in ("hand", "finger"):
        raise ValueError(f"frame: expected 'hand' or 'finger', got {frame!r}")
    data = _rows(rec)
    hf = core.HandFrame.from_config(_rec_config(rec, hand)) if frame == "hand" else None
    if isinstance(signals, str):
        signals = (signals,)
    missing = [f"{s}.{c}" for c in signals for s in sides if f"{s}.{c}" not in data]
    if missing:
        raise ValueError(f"signals: not in this recording: {missing} (it has "
                         f"{sorted({k.split('.', 1)[1] for k in data if '.' in k})})")
    fig = fig if fig is not None else new_figure(figsize=(5.2 * len(sides), 2.3 * len(signals) + 0.6))
    axes = fig.subplots(len(signals), len(sides), squeeze=False, sharex=True)
    t = data["t"] - data["t"][0]
    for i, col in enumerate(signals):
        for j, side in enumerate(sides):
            ax = axes[i, j]
            key = f"{side}.{col}"
            scale, unit = _unit(key)
            turn = hf is not None and _FRAME.get(col) == "finger"

            def values(name: str) -> np.ndarray:
                v = np.asarray(data[f"{side}.{name}"], dtype=float).reshape(len(t), -1)
                if turn:  # a point (m) moves with the base; a force or velocity only turns
                    v = np.asarray(hf.to_hand(side, v) if _unit(f"{side}.{name}")[1] == "mm"
                                   else hf.vector_to_hand(side, v))
                return v * scale

            y = values(col)
            want = DESIRED.get(col) if desired else None
            yd = values(want) if want and f"{side}.{want}" in data else None
            for k in range(y.shape[1]):
                name = (f"{col} {'XY'[k]}" if turn else f"{col}[{k}]") if y.shape[1] > 1 else col
                line, = ax.plot(t, y[:, k], lw=1.1, label=name)
                if yd is not None:
                    ax.plot(t, yd[:, k], "--", lw=1.0, color=line.get_color(),
                            label=((f"{want} {'XY'[k]}" if turn else f"{want}[{k}]")
                                   if yd.shape[1] > 1 else want))
            where = f", {'hand' if turn else _FRAME[col]} frame" if _FRAME.get(col) else ""
            ax.set_ylabel(f"{col} ({unit or '-'}{where})")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=2, loc="best")
            if i == 0:
                ax.set_title(f"{side} finger", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------------ animations
def _writer(path: str, fps: float) -> Any:
    """matplotlib's Pillow writer for .gif; ffmpeg's for .mp4 where ffmpeg exists."""
    from matplotlib import animation

    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext == ".gif":
        return animation.PillowWriter(fps=fps)
    if ext == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise RuntimeError("path: an .mp4 needs ffmpeg on PATH (apt install ffmpeg); "
                               "write a .gif instead")
        return animation.FFMpegWriter(fps=fps)
    raise ValueError(f"path: expected a .gif or .mp4 file name, got {path!r}")


def _frames_per(fps: Any, name: str = "fps") -> float:
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (0 < fps <= 100):
        raise ValueError(f"{name}: expected 0 < frames per second <= 100, got {fps!r}")
    return float(fps)


def _fixed(m: Any, body: int) -> bool:
    """True when no joint lies between ``body`` and the world (it never moves)."""
    while body != 0:
        if m.body_dofnum[body]:
            return False
        body = int(m.body_parentid[body])
    return True


def _world_movers(ax: Any, world: Any, data: Dict[str, np.ndarray]) -> list:
    """Patches for a recorded MuJoCo run's objects and world-fixed bodies (table, stand), each
    with a function of the row index giving its hand-frame outline (mm): objects move with
    their recorded pose (``<name>.pose``), the world with the recorded ``hand_pose``. Shapes are
    the world's geoms as they stand now (rigid bodies: only their poses change)."""
    from matplotlib.patches import Polygon

    from ..world.model import world_to_hand

    if "hand_pose" not in data:
        raise ValueError("world: the recording has no hand_pose rows (record a MuJoCo hand)")
    m, movers = world.model, []
    for body, g, xz in _geoms(world):
        if body in world.objects and f"{body}.pose" in data:
            now = world.object_pose_hand(body)  # (X, Y, angle): m, m, rad
            local = _hull(np.array([world.to_hand(p) for p in xz]) - now[:2])
            poses = data[f"{body}.pose"]

            def place(i: int, local=local, a0=now[2], poses=poses) -> np.ndarray:
                c, s = math.cos(poses[i][2] - a0), math.sin(poses[i][2] - a0)
                return (local @ np.array([[c, s], [-s, c]]) + poses[i][:2]) * MM
        elif _fixed(m, int(m.geom_bodyid[g])):  # the table, a stand
            outline = _hull(xz)

            def place(i: int, outline=outline) -> np.ndarray:
                pts = np.array([world_to_hand(data["hand_pose"][i], q) for q in outline]) * MM
                return np.clip(pts, [-150, -1e3], [150, 1e3])  # a long table: near the hand
        else:
            continue  # the hand's own bodies: drawn from the recorded joint angles
        fixed = body not in world.objects
        patch = ax.add_patch(Polygon(place(0), closed=True, facecolor=m.geom_rgba[g][:3],
                                     edgecolor="k", lw=0.5, alpha=0.35 if fixed else 0.9))
        movers.append((patch, place))
    return movers


def animate(rec: Any, path: str, *, fps: float = 20.0, speed: float = 1.0, hand: Any = None,
            world: Any = None, trail: float = 0.5, xlim: Tuple[float, float] = (-110, 110),
            ylim: Tuple[float, float] = (-10, 150), dpi: int = 80) -> str:
    """Writes an animation of a recorded run to ``path`` (.gif, or .mp4 with ffmpeg): both
    fingers from their measured joint angles (``<side>.theta``), their setpoints and the last
    ``trail`` s of each tip, in the hand frame (mm), palm at the bottom. ``speed``: hand seconds
    per second of video. ``hand``: the hand description (default: the recording's metadata, else
    the thesis hand). ``world``: the MujocoBackend the run was recorded on (``hand.backend``):
    its objects move with their recorded poses and the table with the recorded hand pose. No
    OpenGL needed. Returns the path."""
    fps = _frames_per(fps)
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not speed > 0:
        raise ValueError(f"speed: expected hand seconds per video second > 0, got {speed!r}")
    writer = _writer(path, fps)
    data = _rows(rec)
    config = _rec_config(rec, hand)
    sides = [s for s in SIDES if f"{s}.theta" in data]
    if not sides or "t" not in data or len(data["t"]) < 2:
        raise ValueError("rec: expected a recording with t and <side>.theta rows")
    t = data["t"] - data["t"][0]
    idx = np.searchsorted(t, np.arange(0.0, t[-1] + 1e-12, speed / fps))
    finger, frame = core.Finger2R.from_config(config), core.HandFrame.from_config(config)
    tips = {s: np.asarray(frame.to_hand(s, np.asarray(data[f"{s}.x"], dtype=float))) * MM for s in sides}
    fig = new_figure(figsize=(5.0, 4.0))
    ax = fig.add_subplot()
    links = {s: ax.plot([], [], "-o", color="k", lw=2.5, ms=3)[0] for s in sides}
    trails = {s: ax.plot([], [], "-", color=_COLOR[s], lw=1.0, label=f"{s} tip")[0] for s in sides}
    goals = {s: ax.plot([], [], "x", color=_COLOR[s], ms=9, mew=2)[0] for s in sides}
    for s in sides:
        b = np.asarray(frame.base(s)) * MM
        ax.plot([b[0], b[0]], [0.0, b[1]], color="0.3", lw=4, solid_capstyle="butt")
    movers = _world_movers(ax, world, data) if world is not None else []
    ax.set_xlim(*xlim)
    ax.set_ylim(*sorted(ylim))
    hand_axes(ax)
    stamp = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8)
    ax.legend(fontsize=7, loc="upper right")
    n_trail = max(1, int(round(trail / max(float(np.median(np.diff(t))), 1e-9))))
    fig.tight_layout()
    with writer.saving(fig, os.fspath(path), dpi):
        for i in idx:
            i = int(min(i, len(t) - 1))
            for s in sides:
                c = _chain(finger, frame, s, data[f"{s}.theta"][i]) * MM
                links[s].set_data(c[:, 0], c[:, 1])
                tr = tips[s][max(0, i - n_trail):i + 1]
                trails[s].set_data(tr[:, 0], tr[:, 1])
                xd = data.get(f"{s}.x_desired")
                if xd is not None and np.all(np.isfinite(xd[i])):
                    g = np.asarray(frame.to_hand(s, np.asarray(xd[i], dtype=float))) * MM
                    goals[s].set_data([g[0]], [g[1]])
                else:
                    goals[s].set_data([], [])
            for patch, place in movers:
                patch.set_xy(place(i))
            stamp.set_text(f"t = {t[i]:.2f} s")
            writer.grab_frame()
    return os.fspath(path)


def _renderer(model: Any, height: int, width: int) -> Any:
    """``mujoco.Renderer``, or RenderingUnavailableError naming what is missing."""
    import mujoco

    try:
        return mujoco.Renderer(model, height=height, width=width)
    except ValueError:
        raise  # a size beyond the model's offscreen buffer: the caller's argument
    except Exception as err:  # noqa: BLE001 - the GL backends fail in many ways
        gl = os.environ.get("MUJOCO_GL", "")
        raise RenderingUnavailableError(
            f"MuJoCo's offscreen renderer found no OpenGL backend (MUJOCO_GL={gl!r}: "
            f"{type(err).__name__}: {err}). Set MUJOCO_GL=egl (needs libEGL: a GPU driver or "
            "Mesa, Debian's libegl1) or MUJOCO_GL=osmesa (needs libOSMesa, Debian's "
            "libosmesa6) before Python imports mujoco; glfw (the default) needs a display. "
            "qddhand.plot.animate(recording, ...) draws a recorded run without OpenGL."
        ) from err


def animate_world(hand: Any, path: str, seconds: float, *, fps: float = 20.0,
                  action: Optional[Callable[[float], None]] = None, width: int = 480,
                  height: int = 360, distance: float = 0.35,
                  center: Tuple[float, float] = (0.0, 0.08)) -> str:
    """Runs a MuJoCo hand for ``seconds`` (s) and writes what MuJoCo's offscreen renderer sees
    (``mujoco.Renderer``) to ``path`` (.gif, or .mp4 with ffmpeg), one frame every 1/``fps``
    s of hand time. ``action(t)``, if given, is called before each frame with the hand time
    (s) since the start, to command the hand. The camera looks at the hand-frame point
    ``center`` (m) along the world's y axis; the image is turned by the nearest quarter turn
    of the hand pose, so the palm is at the bottom as in every other picture.

    Needs an OpenGL backend: MUJOCO_GL=egl or osmesa on a machine without a display
    (docs/plots.md); without one it raises RenderingUnavailableError before running."""
    import mujoco

    from ..api.hand import Hand

    fps = _frames_per(fps)
    if not isinstance(hand, Hand) or hand.kind != "mujoco":
        raise ValueError("hand: expected a MuJoCo hand (Hand.simulated(world='mujoco'))")
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not 0 < seconds <= 600:
        raise ValueError(f"seconds: expected 0 < s <= 600, got {seconds!r}")
    writer = _writer(path, fps)
    be = hand.backend
    renderer = _renderer(be.model, height, width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth, cam.elevation, cam.distance = 90.0, 0.0, float(distance)  # look along +y
    fig = new_figure(figsize=(width / 80.0, height / 80.0))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    image = None
    t0 = hand.t
    try:
        with writer.saving(fig, os.fspath(path), 80):
            for k in range(int(math.floor(seconds * fps)) + 1):
                if action is not None:
                    action(hand.t - t0)
                c = be.to_world(center)
                cam.lookat[:] = (c[0], 0.0, c[1])
                renderer.update_scene(be.data, camera=cam)
                turn = int(round(float(be.hand_pose[2]) / (math.pi / 2))) % 4
                img = np.rot90(renderer.render(), turn)
                if image is None:
                    image = ax.imshow(img)
                    stamp = ax.text(8, 16, "", color="w", fontsize=9)
                else:
                    image.set_data(img)
                stamp.set_text(f"t = {hand.t - t0:.2f} s")
                writer.grab_frame()
                if k < int(math.floor(seconds * fps)):
                    hand.run(1.0 / fps)
    finally:
        renderer.close()
    return os.fspath(path)
