"""``qddhand demo --plot grasp.png [--movie grasp.gif]``: the main job in one run.

A ball of 40 mm lies on a stand under the hand. Both fingers -- the thesis's motors, drivers,
encoders and the firmware's controllers, coupled to MuJoCo -- close on it in a force-closure
grasp (Cartesian impedance with the desired points inside the ball) and the hand lifts it 30 mm.
The figure shows the world before, during and after, the contact forces and the commanded
forces over time, and the fingertip paths; the terminal gets what happened.
"""

from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np

__all__ = ["main", "run_demo"]


def run_demo(plot: Optional[str] = "grasp.png", *, quiet: bool = False,
             movie: Optional[str] = None) -> dict:
    """Runs the demo grasp; writes the figure to ``plot`` (PNG) unless None and an animation of
    the recorded run to ``movie`` (.gif, or .mp4 with ffmpeg) unless None; returns the facts."""
    from ..api import core
    from ..library import grasps
    from ..api.hand import Hand
    from ..world import Table, ball
    from ..thesis.world_experiments import GRASP_Y

    r = 0.02
    t_wall = time.perf_counter()
    hand = Hand.simulated(world="mujoco", objects=[ball(r, 0.03).at(0.0, GRASP_Y)],
                          table=Table(0.0, -0.012, 0.012), hand_pose=(0.0, r + GRASP_Y, math.pi))
    backend = hand.backend
    snaps = []
    try:
        from ..library.plot import new_figure
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        new_figure = None
    if plot and new_figure is not None:
        snaps.append(_snapshot(backend))
    res = grasps.force_closure_grasp(hand, (0.0, GRASP_Y), r, obj="ball", depth=0.012,
                                     stiffness=(400.0, 400.0), damping=(6.0, 6.0), lift=0.03)
    if plot and new_figure is not None:
        snaps.append(_snapshot(backend))
    wall = time.perf_counter() - t_wall
    d = res.data
    facts = {
        "held": bool(res.held),
        "peak_contact_force_n": float(res.peak_force),
        "commanded_peak_force_n": float(res.command_peak_force),
        "lift_mm": float((d["hand_pose"][-1, 1] - d["hand_pose"][0, 1]) * 1e3),
        "ball_slip_mm": float(res.object_shift[1] * 1e3),
        "simulated_s": float(d["t"][-1] - d["t"][0]),
        "wall_s": wall,
    }
    if plot and new_figure is not None:
        _figure(new_figure, backend, snaps, d, facts, plot, core)
    if movie:
        from ..library.plot import animate

        animate(d, movie, hand=hand, world=backend, fps=15, ylim=(-10, 180))
    if not quiet:
        print(f"qddhand demo: force-closure grasp of a 40 mm, 30 g ball in MuJoCo, lifted "
              f"{facts['lift_mm']:.0f} mm")
        print(f"  held: {'yes' if facts['held'] else 'NO'}  (ball slipped {facts['ball_slip_mm']:+.2f} mm "
              f"relative to the hand)")
        print(f"  peak contact force: {facts['peak_contact_force_n']:.2f} N per fingertip "
              f"(commanded peak {facts['commanded_peak_force_n']:.2f} N)")
        print(f"  {facts['simulated_s']:.2f} s simulated in {facts['wall_s']:.2f} s")
        if plot:
            print(f"  figure: {plot}")
        if movie:
            print(f"  animation: {movie}")
    return facts


def _snapshot(backend) -> dict:
    """Everything needed to redraw the world later: geom poses and the hand pose."""
    return {"xpos": backend.data.geom_xpos.copy(), "xmat": backend.data.geom_xmat.copy(),
            "pose": backend.hand_pose, "t": backend.time()}


class _Frozen:
    """A backend stand-in holding a snapshot, for draw_world."""

    def __init__(self, backend, snap):
        import types

        from ..world.model import world_to_hand

        self.model = backend.model
        self.data = types.SimpleNamespace(geom_xpos=snap["xpos"], geom_xmat=snap["xmat"])
        self._pose = snap["pose"]
        self.objects = {}
        self.to_hand = lambda p: world_to_hand(self._pose, p)


def _figure(new_figure, backend, snaps, d, facts, path, core) -> None:
    from ..library.plot import MM, draw_world, hand_axes

    fig = new_figure(figsize=(12, 6.0))
    gs = fig.add_gridspec(3, 3, width_ratios=[1.1, 1.1, 1.6])
    titles = ["before: ball on its stand", "after: grasped and lifted 30 mm"]
    for k, snap in enumerate(snaps[:2]):
        ax = fig.add_subplot(gs[:, k])
        draw_world(ax, _Frozen(backend, snap), label=False)
        ax.set_xlim(-85, 85)
        ax.set_ylim(-12, 175)  # hand frame: the palm (Y = 0) at the bottom, as in every figure
        hand_axes(ax, palm=False, title=f"{titles[k]} (hand frame)")
        ax.text(0, 3, "palm", ha="center", va="bottom", fontsize=8)
    t = d["t"] - d["t"][0]
    ax = fig.add_subplot(gs[0, 2])
    ax.plot(t, d["ball.force"][:, 0], lw=3, alpha=0.45, label="left fingertip: contact normal force")
    ax.plot(t, d["ball.force"][:, 1], color="k", lw=0.9, label="right fingertip")
    ax.plot(t, np.abs(d["left.force_command"][:, 0]), ":", color="C3", label="left controller: commanded |F_x|")
    ax.set_ylabel("force (N)")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    ax.tick_params(labelbottom=False)
    ax = fig.add_subplot(gs[1, 2], sharex=ax)
    ax.plot(t, (d["hand_pose"][:, 1] - d["hand_pose"][0, 1]) * MM, color="0.3", label="hand base, world up")
    ax.set_ylabel("hand lift (mm)")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    ax.tick_params(labelbottom=False)
    ax = fig.add_subplot(gs[2, 2], sharex=ax)
    frame = core.HandFrame.from_config(backend.config)
    for side, style in (("left", "-"), ("right", "--")):
        x = np.array([frame.to_hand(side, p) for p in d[f"{side}.x"]]) * MM
        ax.plot(t, x[:, 0], style, label=f"{side} tip X")
    ax.plot(t, d["ball.pose"][:, 0] * MM, color="C3", label="ball X")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("hand X (mm)")
    ax.legend(fontsize=7, ncol=3, loc="center right")
    ax.grid(alpha=0.3)
    held = "held" if facts["held"] else "DROPPED"
    fig.suptitle(f"qddhand: force-closure grasp in MuJoCo -- {held}, peak fingertip force "
                 f"{facts['peak_contact_force_n']:.2f} N, ball slip {facts['ball_slip_mm']:+.2f} mm")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(plot: Optional[str] = "grasp.png", movie: Optional[str] = None) -> int:
    """CLI entry: 0 when the ball was held, 1 otherwise."""
    facts = run_demo(plot, movie=movie)
    return 0 if facts["held"] else 1
