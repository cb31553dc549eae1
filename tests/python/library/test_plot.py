"""qddhand.plot draws in the hand frame (mm, palm at the bottom) from the core's geometry, labels
every axis with the schema's units, and writes animations (docs/plots.md)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import qddhand as qh
from qddhand import plot

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def run():
    """A short run: the left finger steps in X, the right one holds; both recorded."""
    with qh.Hand.simulated() as hand:
        hand.left.cartesian_impedance([0.0, 0.07], stiffness=300.0, damping=3.0)
        hand.right.cartesian_impedance([0.01, 0.09], stiffness=300.0, damping=3.0)
        hand.run(0.2)
        with hand.record() as rec:
            hand.left.cartesian_impedance([0.01, 0.07], stiffness=300.0, damping=3.0)
            hand.run(0.3)
        theta = {f.side: f.state.theta.copy() for f in hand.fingers}
        fig, ax = plot.figure()
        plot.draw_hand(ax[0, 0], hand, workspace=True)
        yield hand, rec, theta, ax[0, 0]


def test_hand_is_drawn_in_the_hand_frame_in_mm_palm_at_the_bottom(run):
    hand, _rec, theta, ax = run
    frame = qh.core.HandFrame.from_config(hand.config)
    finger = qh.core.Finger2R.from_config(hand.config)
    chains = [ln.get_xydata() for ln in ax.lines if len(ln.get_xydata()) == 3]
    for side in ("left", "right"):
        tip = np.asarray(frame.to_hand(side, finger.forward(theta[side]))) * 1e3
        # The drawn tip is the core's FK in the hand frame, in mm (to float rounding).
        assert any(np.allclose(c[-1], tip, atol=1e-6) for c in chains), side
    lo, hi = ax.get_ylim()
    assert lo < 0.0 < hi  # palm (Y = 0) in view, Y growing upward: the palm at the bottom
    assert "(mm)" in ax.get_xlabel() and "(mm)" in ax.get_ylabel()
    # The left finger is drawn left of the right one (X from the left base to the right).
    assert frame.base("left")[0] < 0 < frame.base("right")[0]


def test_a_finger_frame_path_lands_in_the_hand_frame(run):
    hand = run[0]
    fig, ax = plot.figure()
    xy = np.array([[0.01, 0.07], [0.02, 0.08]])  # left finger frame (m)
    plot.draw_path(ax[0, 0], hand, xy, [("measured", xy)])
    drawn = ax[0, 0].lines[0].get_xydata()
    frame = qh.core.HandFrame.from_config(hand.config)
    assert np.allclose(drawn, np.asarray(frame.to_hand("left", xy)) * 1e3)
    # Left finger X points away from the other finger: +10 mm in its frame is -10 mm in hand X.
    assert drawn[1, 0] - drawn[0, 0] == pytest.approx(-10.0)


def test_timeseries_label_every_axis_with_the_schema_unit(run):
    rec = run[1]
    fig = plot.timeseries(rec, ["x", "force", "i_q", "theta"])
    units = {c["name"]: c["unit"] for c in qh.schema.SCHEMA}
    axes = fig.axes
    assert len(axes) == 8  # 4 signals x 2 fingers
    for ax, col in zip(axes, [c for c in ["x", "force", "i_q", "theta"] for _ in (0, 1)]):
        want = "mm" if units[col] == "m" else units[col]
        assert ax.get_ylabel().startswith(f"{col} ({want}"), ax.get_ylabel()
    for ax in axes[-2:]:
        assert ax.get_xlabel() == "time (s)"
    # Measured solid, desired dashed: x_desired beside x, in mm, in the hand frame (the core's
    # HandFrame: a point moves with the base, a force only turns).
    frame = qh.core.HandFrame.from_config(run[0].config)
    dashed = [ln for ln in axes[0].lines if ln.get_linestyle() == "--"]
    assert len(dashed) == 2 and "hand frame" in axes[0].get_ylabel()
    want = np.asarray(frame.to_hand("left", rec.data["left.x_desired"]))[:, 0] * 1e3
    assert np.allclose(dashed[0].get_ydata(), want)
    assert np.allclose(want, -40.0 - 10.0)  # left base at X = -40 mm, x_d 10 mm outward
    force_x = axes[2].lines[0].get_ydata()
    assert np.allclose(force_x, -rec.data["left.force"][:, 0], equal_nan=True)
    # As recorded, in the finger frame, when asked.
    raw = plot.timeseries(rec, ["x"], frame="finger")
    assert np.allclose(raw.axes[0].lines[1].get_ydata(), rec.data["left.x_desired"][:, 0] * 1e3)
    assert "finger frame" in raw.axes[0].get_ylabel()
    with pytest.raises(ValueError, match="signals"):
        plot.timeseries(rec, ["no_such_column"])
    with pytest.raises(ValueError, match="frame"):
        plot.timeseries(rec, ["x"], frame="world")


def test_animation_of_a_recording(run, tmp_path):
    from PIL import Image

    rec = run[1]
    path = plot.animate(rec, str(tmp_path / "run.gif"), fps=20)
    im = Image.open(path)
    duration = rec.data["t"][-1] - rec.data["t"][0]
    # One frame per 1/fps s of hand time, both ends included.
    assert im.n_frames == int(np.floor(duration * 20 + 1e-9)) + 1
    frames = []
    for k in (0, im.n_frames - 1):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), dtype=float))
    assert np.abs(frames[0] - frames[1]).mean() > 0.01  # the finger moved between them
    with pytest.raises(ValueError, match="path"):
        plot.animate(rec, str(tmp_path / "run.avi"))
    with pytest.raises(ValueError, match="fps"):
        plot.animate(rec, str(tmp_path / "run.gif"), fps=0)


def test_mp4_without_ffmpeg_says_so(run, tmp_path, monkeypatch):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(RuntimeError, match="ffmpeg"):
        plot.animate(run[1], str(tmp_path / "run.mp4"))


_WORLD = """
import math, sys, numpy as np
import qddhand as qh
from qddhand import plot
from qddhand.world import Table, ball
hand = qh.Hand.simulated(world="mujoco", objects=[ball(0.02).at(0.0, 0.09)],
                         table=Table(0.0, -0.012, 0.012), hand_pose=(0.0, 0.11, float(sys.argv[2])))
t0 = hand.t
try:
    plot.animate_world(hand, sys.argv[1], 0.2, fps=10, center=(0.0, 0.03), width=240, height=180)
except plot.RenderingUnavailableError as err:
    print("UNAVAILABLE", hand.t - t0, err)
    raise SystemExit(0)
print("RAN", hand.t - t0)
"""


def _world(tmp_path, name, phi, **env):
    return subprocess.run([sys.executable, "-c", _WORLD, str(tmp_path / name), str(phi)],
                          capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, **env))


def test_world_animation_through_mujocos_renderer(tmp_path):
    """On this machine EGL (Mesa) renders offscreen. Fingers down (phi = pi) or up (phi = 0),
    the ball (red) sits above the image centre in the hand frame's orientation: the palm at the
    bottom, as in every drawing."""
    from PIL import Image

    rows = []
    for phi in (np.pi, 0.0):
        proc = _world(tmp_path, f"w{phi:.0f}.gif", phi, MUJOCO_GL="egl")
        assert proc.returncode == 0, proc.stderr[-3000:]
        if proc.stdout.startswith("UNAVAILABLE"):  # a machine without EGL: the error names it
            assert "MUJOCO_GL='egl'" in proc.stdout and "libEGL" in proc.stdout
            pytest.skip("no EGL here: " + proc.stdout[:200])
        assert proc.stdout.split()[:1] == ["RAN"]
        # 0.2 s at 10 frames per second: 2 steps of 0.1 s between 3 frames (hand time, s).
        assert float(proc.stdout.split()[1]) == pytest.approx(0.2, abs=0.003)
        im = Image.open(tmp_path / f"w{phi:.0f}.gif")
        assert im.n_frames == 3
        rgb = np.asarray(im.convert("RGB"), dtype=float)
        red = (rgb[..., 0] > 120) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)
        assert red.sum() > 50, "the ball is in view"
        rows.append(np.nonzero(red)[0].mean() / rgb.shape[0])
    # The ball is 60 mm above the centre (hand Y 90 vs 30 mm): in the upper half of the image.
    assert all(r < 0.45 for r in rows), rows


def test_world_animation_without_a_gl_backend_says_what_is_missing(tmp_path):
    # Forces a failing backend on any machine: OSMesa refuses a PyOpenGL set up for EGL.
    proc = _world(tmp_path, "none.gif", np.pi, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="egl")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.startswith("UNAVAILABLE 0.0 "), proc.stdout  # the hand did not run
    for needle in ("MUJOCO_GL='osmesa'", "MUJOCO_GL=egl", "libEGL", "libosmesa6"):
        assert needle in proc.stdout, needle
    assert not (tmp_path / "none.gif").exists()


def test_animate_world_refuses_a_hand_without_a_world(run, tmp_path):
    with pytest.raises(ValueError, match="hand"):
        plot.animate_world(run[0], str(tmp_path / "x.gif"), 0.1)


def test_a_recorded_world_run_moves_its_objects_and_table(tmp_path):
    """A grasp and 30 mm lift in MuJoCo, animated from its recording: the ball is drawn at its
    recorded pose, the stand (fixed in the world) moves away from the palm by the recorded lift
    (the hand rose; the fingers point down)."""
    import math

    from qddhand import grasps
    from qddhand.world import Table, ball

    hand = qh.Hand.simulated(world="mujoco", objects=[ball(0.02, 0.03).at(0.0, 0.09)],
                             table=Table(0.0, -0.012, 0.012), hand_pose=(0.0, 0.11, math.pi))
    res = grasps.force_closure_grasp(hand, (0.0, 0.09), 0.02, obj="ball", depth=0.012, lift=0.03)
    d = res.data
    fig, ax = plot.figure()
    movers = dict(zip(["table", "ball"], plot._world_movers(ax[0, 0], hand.backend, d)))
    for i in (0, len(d["t"]) - 1):
        centre = movers["ball"][1](i).mean(axis=0)  # a hull of a sphere: its centre, to 1 mm
        assert np.allclose(centre, d["ball.pose"][i][:2] * 1e3, atol=1.0), (i, centre)
    lift = (d["hand_pose"][-1, 1] - d["hand_pose"][0, 1]) * 1e3
    assert lift == pytest.approx(30.0, abs=1.0)  # the grasp's lift
    moved = movers["table"][1](len(d["t"]) - 1)[:, 1].min() - movers["table"][1](0)[:, 1].min()
    assert moved == pytest.approx(lift, abs=1e-6)  # the stand's top, away from the palm
    path = plot.animate(d, str(tmp_path / "grasp.gif"), hand=hand, world=hand.backend, fps=5)
    assert os.path.getsize(path) > 10_000
    with pytest.raises(ValueError, match="hand_pose"):
        plot.animate({k: v for k, v in d.items() if k != "hand_pose"}, str(tmp_path / "x.gif"),
                     hand=hand, world=hand.backend)
