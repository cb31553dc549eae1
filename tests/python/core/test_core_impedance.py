"""qddhand.core impedance laws through Python, and the FingerController's command checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import qddhand as qh

core = qh.core
RNG = np.random.default_rng(3)


def test_joint_torque_for_a_known_state() -> None:
    tau = core.joint_impedance_torque([1.0, 0.5], [2.0, 3.0], [0.1, 0.2], [0.8, 0.7], [0.5, -1.0])
    np.testing.assert_allclose(tau, [2 * 0.2 - 0.1 * 0.5, 3 * -0.2 + 0.2], atol=1e-15)


def test_cartesian_torque_is_jacobian_transpose_of_the_spring_damper() -> None:
    f = core.Finger2R()
    theta, theta_dot = np.array([0.9, 0.8]), np.array([0.3, -0.2])
    x_d = f.forward(theta) + [0.01, -0.02]
    out = core.cartesian_impedance_torque(f, x_d, [100.0, 200.0], [2.0, 3.0], theta, theta_dot)
    j = f.jacobian(theta)
    force = np.array([100.0, 200.0]) * (x_d - f.forward(theta)) - np.array([2.0, 3.0]) * (j @ theta_dot)
    np.testing.assert_allclose(out["force"], force, atol=1e-13)
    np.testing.assert_allclose(out["tau_joint"], j.T @ force, atol=1e-14)
    assert out["special_case_active"] is False and out["force_limited"] is False


def test_special_case_engages_exactly_below_threshold() -> None:
    f = core.Finger2R()
    thr, tau_star = 0.05, 0.03
    args = dict(x_d=[0.02, 0.08], stiffness=[200.0, 200.0], damping=[0.0, 0.0], theta_dot=[0.0, 0.0],
                theta2_threshold=thr, tau_star=tau_star)
    at = core.cartesian_impedance_torque(f, theta=[1.0, thr], **args)
    below = core.cartesian_impedance_torque(f, theta=[1.0, np.nextafter(thr, -1.0)], **args)
    assert not at["special_case_active"] and at["tau_joint"][1] != tau_star
    assert below["special_case_active"] and below["tau_joint"][1] == tau_star
    off = core.cartesian_impedance_torque(f, theta=[1.0, -0.8], special_case=False, **args)
    assert not off["special_case_active"]


def test_force_limit_is_never_exceeded() -> None:
    f = core.Finger2R()
    for _ in range(300):
        limit = RNG.uniform(0, 5, size=2)
        out = core.cartesian_impedance_torque(
            f, RNG.uniform(-0.1, 0.1, 2), RNG.uniform(0, 2000, 2), RNG.uniform(0, 20, 2),
            RNG.uniform(-3, 3, 2), RNG.uniform(-10, 10, 2), force_limit=limit)
        assert np.all(np.abs(out["force"]) <= limit)
    scalar = core.cartesian_impedance_torque(f, [0.5, 0.5], [1e4, 1e4], [0, 0], [1.0, 1.0], [0, 0],
                                             force_limit=2.0)
    np.testing.assert_allclose(np.abs(scalar["force"]), [2.0, 2.0])
    assert scalar["force_limited"]


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"stiffness": [-1.0, 0.0]}, "stiffness"),
        ({"stiffness": [math.inf, 0.0]}, "stiffness"),
        ({"damping": [0.0, math.nan]}, "damping"),
        ({"x_d": [math.nan, 0.0]}, "x_d"),
        ({"force_limit": -1.0}, "force_limit"),
        ({"force_limit": [1.0, math.nan]}, "force_limit"),
        ({"tau_star": -0.01}, "tau_star"),
        ({"theta2_threshold": math.nan}, "theta2_threshold"),
        ({"theta": [1.0, 2.0, 3.0]}, "theta"),
    ],
)
def test_cartesian_errors_name_the_argument(kwargs: dict, name: str) -> None:
    args = dict(x_d=[0.0, 0.06], stiffness=[1.0, 1.0], damping=[0.0, 0.0], theta=[1.0, 1.0],
                theta_dot=[0.0, 0.0])
    args.update(kwargs)
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        core.cartesian_impedance_torque(core.Finger2R(), **args)


def test_joint_errors_name_the_argument() -> None:
    with pytest.raises(ValueError, match=r"^stiffness must be >= 0"):
        core.joint_impedance_torque([0, 0], [-1, 0], [0, 0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match=r"^damping must be finite"):
        core.joint_impedance_torque([0, 0], [1, 0], [0, math.nan], [0, 0], [0, 0])
    with pytest.raises(ValueError, match=r"^theta_d must be finite"):
        core.joint_impedance_torque([math.inf, 0], [1, 0], [0, 0], [0, 0], [0, 0])


def _controller_at(theta: np.ndarray) -> tuple:
    cfg = qh.HandConfig.thesis()
    c = core.FingerController(cfg)
    q = core.Transmission(cfg.transmission.n1, cfg.transmission.n2).motor_angles(theta)
    raw = [int(round(v / (2 * math.pi) * 16384)) % 16384 for v in q]
    c.set_encoder_reference(raw, q)
    return c, raw


def test_controller_current_limit_and_duties() -> None:
    c, raw = _controller_at(np.array([1.0, 0.6]))
    c.joint_impedance([2.0, -0.4], 50.0, 0.0)  # far more torque than the motors have
    duties = c.tick(raw, np.zeros((2, 3)))
    assert duties.shape == (2, 3) and np.all((duties >= 0) & (duties <= 1))
    s = c.state
    assert s["current_limited"]
    assert np.max(np.abs(s["iq_ref"])) == pytest.approx(qh.HandConfig.thesis().motor.max_current)
    np.testing.assert_allclose(s["theta"], [1.0, 0.6], atol=1e-3)
    assert s["mode"] == int(core.ControlMode.JOINT)


def test_controller_rejects_bad_commands_without_applying_them() -> None:
    c, raw = _controller_at(np.array([1.0, 0.6]))
    c.joint_impedance([1.0, 0.6], [0.2, 0.2], 0.01)
    for call, name in [
        (lambda: c.joint_impedance([1.0, 0.6], -1.0, 0.0), "stiffness"),
        (lambda: c.joint_impedance([math.nan, 0.6], 1.0, 0.0), "theta_d"),
        (lambda: c.cartesian_impedance([0.0, 0.06], 100.0, [1.0, -1.0]), "damping"),
        (lambda: c.cartesian_impedance([0.0, 0.06], 100.0, 1.0, force_limit=-2.0), "force_limit"),
        (lambda: c.tick(raw, np.zeros(5)), "currents"),
    ]:
        with pytest.raises(ValueError, match=rf"^{name}\b"):
            call()
    c.tick(raw, np.zeros((2, 3)))
    assert c.state["mode"] == int(core.ControlMode.JOINT)
    cfg = qh.HandConfig.thesis()
    cfg.motor.max_temperature = 10.0  # below ambient: refused by the config, naming the field
    with pytest.raises(ValueError, match=r"config\.motor\.max_temperature"):
        core.FingerController(cfg)


def test_bench_core_steps_reports_every_figure() -> None:
    figures = core.bench_core_steps(200)
    assert figures["n"] == 200
    for kind in ("foc_step", "joint_impedance", "cartesian_impedance", "controller_tick"):
        for scalar in ("float", "double"):
            value = figures[f"{kind}_{scalar}_ns"]
            assert math.isfinite(value) and value > 0
    with pytest.raises(ValueError, match=r"^n: expected a step count"):
        core.bench_core_steps(0)
