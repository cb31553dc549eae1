"""_core.FingerDrive: the finger firmware application (FingerApp, float) on a mechanism a world
simulator integrates -- the unit the MuJoCo backend couples to MuJoCo (docs/state.md)."""

from __future__ import annotations

import numpy as np
import pytest

import qddhand as qh
from qddhand import _core, paths

CFG = qh.HandConfig.thesis()


def _run(d, theta, periods, theta_dot=(0.0, 0.0)):
    tau = None
    for _ in range(periods):
        tau = d.advance(theta, theta_dot, d.period)
    return tau


def test_delivers_the_impedance_torque_within_the_motor_losses():
    d = _core.FingerDrive(CFG, "right", 5)
    assert d.foc_period == pytest.approx(2e-4) and d.period == pytest.approx(1e-3)
    d.finger_port.set_joint_impedance([1.5, 0.8], 0.5, 0.0)
    tau = _run(d, [1.4, 0.9], 30)
    want = 0.5 * np.array([0.1, -0.1])
    # Cogging and Coulomb friction of both motors through G^-T (2 n1 per joint at most).
    bound = 2 * CFG.transmission.n1 * (CFG.motor.cogging_amplitude + CFG.motor.coulomb_friction)
    np.testing.assert_allclose(tau, want, atol=bound)
    assert d.time == pytest.approx(0.03, abs=1e-6)
    st = d.state(0.03)
    assert st.backend == "mujoco" and st.theta == pytest.approx([1.4, 0.9], abs=1e-3)
    assert st.theta_true == pytest.approx([1.4, 0.9]) and st.i_q_true.shape == (2,)
    with pytest.raises(AttributeError, match="shaft_torque"):
        st.shaft_torque  # the internal plant's dynamometer, not the world's
    with pytest.raises(ValueError, match="side"):
        _core.FingerDrive(CFG, "middle", 0)
    with pytest.raises(ValueError, match="dt"):
        d.advance([1.4, 0.9], [0.0, 0.0], 0.0)


def test_rehomes_after_a_teleport_and_reports_the_pose_before_its_first_tick():
    d = _core.FingerDrive(CFG, "left", 0)
    d.place([1.0, 0.5])
    assert d.state(0.0).theta == pytest.approx([1.0, 0.5], abs=1e-3)  # the boot reading
    d.finger_port.set_joint_impedance([1.0, 0.5], 0.0, 0.0)
    _run(d, [1.0, 0.5], 1)
    d.place([2.5, -1.0])  # several motor turns away in one jump
    _run(d, [2.5, -1.0], 1)
    assert d.state(0.002).theta == pytest.approx([2.5, -1.0], abs=1e-3)


def test_refusals_raise_command_refused_error_naming_the_remedy():
    d = _core.FingerDrive(CFG, "left", 0)
    with pytest.raises(_core.CommandRefusedError, match="unreachable"):
        d.finger_port.set_cartesian_impedance([0.0, 0.2], 100.0, 1.0)  # beyond l1 + l2 = 0.1 m
    d.finger_port.set_joint_impedance([1.0, 0.5], 0.1, 0.01)
    with pytest.raises(_core.CommandRefusedError, match="wrong_mode.*idle"):
        d.finger_port.set_param(qh.HandConfig.field_names().index("control.safe_damping"), 0.01)


def test_impedance_rate_change_re_times_the_ticks():
    d = _core.FingerDrive(CFG, "left", 0)
    d.place([1.0, 0.5])
    reg = qh.HandConfig.field_names().index("control.impedance_rate")
    assert d.finger_port.set_param(reg, 500.0) == pytest.approx(500.0)
    assert d.period == pytest.approx(2e-3) and d.foc_period == pytest.approx(4e-4)
    d.start_recording()
    for _ in range(100):  # 0.1 s of 1 ms world steps: 50 impedance ticks at 500 Hz
        d.advance([1.0, 0.5], [0.0, 0.0], 1e-3)
    d.stop_recording()
    assert d.rows == 50
    assert d.time == pytest.approx(0.1, abs=1e-6)


def test_feeder_plays_a_path_longer_than_the_ring():
    d = _core.FingerDrive(CFG, "left", 0)
    finger = qh.core.Finger2R.from_config(CFG)
    x0 = np.array([0.0, 0.08])
    th = np.asarray(finger.inverse(x0))
    d.place(th)
    _run(d, th, 1)
    pts = [x0 + [0.001 * (k + 1), 0.0] for k in range(20)]
    path = np.array([[paths.LINE, 0.01, p[0], p[1], 0, 0, 0] for p in pts])  # 20 segments, 0.2 s
    d.finger_port.follow(path, 300.0, 3.0, None, False)
    assert d.feeder_pending == 20 - 8
    reg_free = []
    for k in range(150):
        _run(d, th, 1)
        reg_free.append(d.feeder_pending)
    st = d.state(0.15)
    assert st.trajectory_running == 1.0 and d.feeder_pending == 0
    # 0.15 s into the 0.2 s path: the set point is the 15th segment's end (m)...
    assert st.x_desired == pytest.approx(pts[14], abs=2e-4)
    _run(d, th, 60)
    assert d.state(0.21).trajectory_running == 0.0  # ... and it ends at the last one
    assert d.state(0.21).x_desired == pytest.approx(pts[-1], abs=1e-6)
    with pytest.raises(_core.CommandRefusedError, match="full"):
        d.finger_port.follow(np.repeat(path[:1], 9, axis=0), 300.0, 3.0, None, True)  # a loop must fit


def test_heartbeat_off_trips_the_watchdog():
    d = _core.FingerDrive(CFG, "left", 0)
    d.place([1.0, 0.5])
    d.finger_port.set_joint_impedance([1.0, 0.5], 0.2, 0.01)
    _run(d, [1.0, 0.5], int(2 * CFG.control.watchdog_timeout / 1e-3))
    assert d.faults == 0
    d.heartbeat = False
    _run(d, [1.0, 0.5], int(2 * CFG.control.watchdog_timeout / 1e-3) + 2)
    st = d.state(0.0)
    assert "watchdog" in st.fault_names and st.safe_state == 1.0
    with pytest.raises(_core.CommandRefusedError, match="watchdog.*clear_faults"):
        d.finger_port.set_joint_impedance([1.0, 0.5], 0.2, 0.01)
    d.finger_port.clear_faults()
    d.heartbeat = True
    d.finger_port.set_joint_impedance([1.0, 0.5], 0.2, 0.01)
