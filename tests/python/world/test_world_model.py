"""The MuJoCo world's mechanism is the internal plant's: link masses, centres of mass and
inertias come from one C++ computation (_core.link_inertials), so gravity and inertia torques
agree at every pose."""

import math

import mujoco
import numpy as np
import pytest

import qddhand as qh
from qddhand import _core
from qddhand.world import build_mjcf

CFG = qh.HandConfig.thesis()
POSES = [(0.3, 0.2), (1.2, -0.8), (2.5, 1.4), (1.57, 0.0), (0.9, 2.1)]


def _world(phi, cfg=CFG):
    m = mujoco.MjModel.from_xml_string(build_mjcf(cfg, hand_pose=(0.0, 0.2, phi)))
    return m, mujoco.MjData(m)


def _dofs(m, side):
    return [m.jnt_dofadr[m.joint(f"{side}_j{i}").id] for i in (1, 2)]


def _qpos(m, side):
    return [m.jnt_qposadr[m.joint(f"{side}_j{i}").id] for i in (1, 2)]


@pytest.mark.parametrize("phi", [0.0, math.pi, 0.7])
@pytest.mark.parametrize("side", ["left", "right"])
def test_gravity_torques_equal_the_internal_plants(phi, side):
    m, d = _world(phi)
    # World gravity -z in the finger frame: hand Y is world (sin phi, cos phi) in (x, z), the
    # finger's Y is hand Y and its X is hand X times the HandFrame's mirror.
    mirror = _core.HandFrame.from_config(CFG).mirror(side)
    g_finger = -9.81 * np.array([mirror * -math.sin(phi), math.cos(phi)])
    for theta in POSES:
        d.qpos[_qpos(m, side)] = theta
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        want = _core.link_gravity_torque(CFG, theta, g_finger)
        got = d.qfrc_bias[_dofs(m, side)]
        # Up to MJCF's 9 significant digits and float64 rounding: 1e-9 of the largest torque.
        scale = 9.81 * (CFG.finger.link1_mass + CFG.finger.link2_mass) * (CFG.finger.l1 + CFG.finger.l2)
        np.testing.assert_allclose(got, want, atol=1e-8 * scale)
        assert np.abs(want).max() > 1e-3 * scale or theta == (1.57, 0.0)  # the test can fail


@pytest.mark.parametrize("side", ["left", "right"])
def test_link_inertia_matrix_equals_the_internal_plants(side):
    cfg = CFG.copy()
    cfg.finger.link1_mass = 0.025  # a non-default hand: the MJCF follows it
    cfg.finger.l2 = 0.05
    m, d = _world(0.0, cfg)
    tr = _core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    armature = np.asarray(tr.reflected_inertia(cfg.motor.rotor_inertia))
    dofs = _dofs(m, side)
    for theta in POSES:
        d.qpos[_qpos(m, side)] = theta
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        if hasattr(d, "qM"):  # MuJoCo before 3.3: (m, dst, qM)
            mujoco.mj_fullM(m, full, d.qM)
        else:
            mujoco.mj_fullM(m, d, full)
        block = full[np.ix_(dofs, dofs)] - np.diag(np.diag(armature))
        want = np.asarray(_core.link_mass_matrix(cfg, theta))
        np.testing.assert_allclose(block, want, rtol=1e-7, atol=1e-12)


def test_link_inertials_are_uniform_rods_with_the_tip_lumped_into_link_2():
    links = _core.link_inertials(CFG)
    f = CFG.finger
    assert links[1]["com"] == pytest.approx(f.l2 / 2)  # the issue measured 29.1 mm before
    assert links[1]["inertia"] == pytest.approx(f.link2_mass * f.l2 ** 2 / 12)
    assert links[0]["mass"] == pytest.approx(f.link1_mass)
    m, _ = _world(0.0)
    for side in ("left", "right"):
        for k, body in enumerate((f"{side}_link1", f"{side}_link2")):
            b = m.body(body)
            assert b.mass[0] == pytest.approx(links[k]["mass"], rel=1e-8)
            assert b.ipos[0] == pytest.approx(links[k]["com"], rel=1e-8)
            assert b.inertia[1] == pytest.approx(links[k]["inertia"], rel=1e-8)
