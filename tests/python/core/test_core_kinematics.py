"""qddhand.core Transmission, Finger2R and HandFrame through Python: numpy in and out, batches,
the physics they implement, and errors naming the argument."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import qddhand as qh

core = qh.core
RNG = np.random.default_rng(7)


# ---- Transmission -------------------------------------------------------------------------


def test_gear_matrix_is_the_spec_formula() -> None:
    n1, n2 = 2.57, 1.4
    t = core.Transmission(n1=n1, n2=n2)
    expected = np.array([[1 / (2 * n1), -1 / (2 * n1)], [1 / (2 * n1 * n2), 1 / (2 * n1 * n2)]])
    np.testing.assert_allclose(t.G, expected, rtol=1e-15)
    np.testing.assert_allclose(t.G @ t.G_inv, np.eye(2), atol=1e-15)
    assert (t.n1, t.n2) == (n1, n2)
    assert "2.57" in repr(t)


def test_batches_round_trip_and_keep_shape() -> None:
    t = core.Transmission()
    theta = RNG.uniform(-3, 3, size=(100, 2))
    q = t.motor_angles(theta)
    assert q.shape == (100, 2) and q.dtype == np.float64
    np.testing.assert_allclose(t.joint_angles(q), theta, atol=1e-13)
    np.testing.assert_allclose(q, theta @ t.G_inv.T, atol=1e-13)
    np.testing.assert_allclose(t.motor_velocities(t.joint_velocities(q)), q, atol=1e-12)
    tau = RNG.uniform(-1, 1, size=(100, 2))
    np.testing.assert_allclose(t.joint_torques(t.motor_torques(tau)), tau, atol=1e-14)
    assert t.joint_angles([0.1, 0.2]).shape == (2,)


def test_power_balance_on_random_draws() -> None:
    """tau_q . q_dot = tau_theta . theta_dot: the map is the virtual-work transpose."""
    t = core.Transmission(n1=3.1, n2=1.7)
    tau_joint = RNG.uniform(-2, 2, size=(500, 2))
    q_dot = RNG.uniform(-100, 100, size=(500, 2))
    p_motor = np.sum(t.motor_torques(tau_joint) * q_dot, axis=1)
    p_joint = np.sum(tau_joint * t.joint_velocities(q_dot), axis=1)
    np.testing.assert_allclose(p_motor, p_joint, rtol=0, atol=1e-11)


def test_reflected_inertia_diagonal() -> None:
    n1, n2, j = 2.57, 1.0, 3e-5
    m = core.Transmission(n1, n2).reflected_inertia(j)
    np.testing.assert_allclose(m, np.diag([2 * n1**2 * j, 2 * n1**2 * n2**2 * j]), rtol=1e-14)
    with pytest.raises(ValueError, match="rotor_inertia"):
        core.Transmission().reflected_inertia(0.0)


@pytest.mark.parametrize("kwargs, name", [({"n1": 0.0}, "n1"), ({"n1": -1.0}, "n1"),
                                          ({"n2": math.nan}, "n2"), ({"n2": math.inf}, "n2")])
def test_transmission_errors_name_the_ratio(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        core.Transmission(**kwargs)


# ---- Finger2R -----------------------------------------------------------------------------


def test_forward_known_poses_and_batches() -> None:
    f = core.Finger2R()
    h = math.pi / 2
    np.testing.assert_allclose(f.forward([0, 0]), [0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(f.forward([h, 0]), [0.0, 0.1], atol=1e-15)
    np.testing.assert_allclose(f.forward([0, h]), [0.055, 0.045], atol=1e-15)
    np.testing.assert_allclose(f.elbow([h, 1.0]), [0.0, 0.055], atol=1e-15)
    thetas = RNG.uniform(-3, 3, size=(50, 2))
    x = f.forward(thetas)
    assert x.shape == (50, 2)
    np.testing.assert_allclose(x[7], f.forward(thetas[7]))


def test_jacobian_matches_finite_differences() -> None:
    f = core.Finger2R(0.06, 0.04)
    h = 1e-6
    for theta in RNG.uniform(-3, 3, size=(50, 2)):
        j = f.jacobian(theta)
        fd = np.column_stack([(f.forward(theta + h * e) - f.forward(theta - h * e)) / (2 * h)
                              for e in np.eye(2)])
        np.testing.assert_allclose(j, fd, atol=1e-9)  # central difference error ~ h^2 * 0.1 m


def test_inverse_round_trip_over_the_workspace() -> None:
    f = core.Finger2R()
    lo, hi = f.theta_min, f.theta_max
    for t1 in np.linspace(lo[0], hi[0], 25):
        for t2 in np.linspace(lo[1], hi[1], 25):
            x = f.forward([t1, t2])
            sol = f.inverse(x)
            assert f.within_limits(sol)
            np.testing.assert_allclose(f.forward(sol), x, atol=1e-12)
            if t2 > 0.05:  # the theta2 > 0 branch is preferred and comes back unchanged
                np.testing.assert_allclose(sol, [t1, t2], atol=1e-9)


def test_inverse_reports_unreachable_and_joint_limit() -> None:
    f = core.Finger2R()
    with pytest.raises(ValueError, match=r"^x is outside the finger's reach"):
        f.inverse([0.2, 0.0])
    with pytest.raises(ValueError, match=r"^x is outside the finger's reach"):
        f.inverse([0.0, 0.005])  # inside |l1 - l2|
    with pytest.raises(ValueError, match=r"^x is reachable only outside the joint limits"):
        f.inverse([0.0, -0.09])  # straight down: theta1 ~ -pi/2 on both branches
    with pytest.raises(ValueError, match=r"^x must be finite"):
        f.inverse([math.nan, 0.05])


def test_custom_limits_and_workspace_sampling() -> None:
    f = core.Finger2R(0.05, 0.04, theta_min=[0.2, -0.5], theta_max=[2.0, 2.0])
    np.testing.assert_array_equal(f.theta_min, [0.2, -0.5])
    assert not f.within_limits([0.1, 0.0])
    pts = f.sample_workspace(7, 5)
    assert pts.shape == (35, 2)
    np.testing.assert_allclose(pts[0], f.forward(f.theta_min))
    np.testing.assert_allclose(pts[-1], f.forward(f.theta_max))
    r = np.linalg.norm(pts, axis=1)
    assert np.all(r <= 0.09 + 1e-12) and np.all(r >= 0.01 - 1e-12)
    for p in pts:  # every sample is a valid target
        assert f.within_limits(f.inverse(p))


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda f: f.forward([1.0, 2.0, 3.0]), r"^theta: expected shape \(2,\) or \(N, 2\)"),
        (lambda f: f.forward("ab"), r"^theta: expected an array of floats"),
        (lambda f: f.jacobian([[1.0, 2.0], [3.0, 4.0]]), r"^theta: expected shape \(2,\)"),
        (lambda f: f.inverse([1.0]), r"^x: expected shape \(2,\)"),
        (lambda f: f.sample_workspace(1, 5), r"n1, n2"),
    ],
)
def test_finger_errors_name_the_argument(call, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        call(core.Finger2R())


def test_finger_constructor_errors() -> None:
    with pytest.raises(ValueError, match=r"^l1 must be > 0"):
        core.Finger2R(l1=-0.05)
    with pytest.raises(ValueError, match=r"^l2 must be finite"):
        core.Finger2R(l2=math.nan)
    with pytest.raises(ValueError, match=r"theta_min/theta_max"):
        core.Finger2R(theta_min=[0.0, 1.0], theta_max=[1.0, 0.5])
    with pytest.raises(ValueError, match=r"^theta_min: expected shape \(2,\)"):
        core.Finger2R(theta_min=[0.0, 1.0, 2.0])


# ---- HandFrame ----------------------------------------------------------------------------


@pytest.mark.parametrize("elbows_out", [True, False])
def test_hand_frame_mirrors_the_fingers(elbows_out: bool) -> None:
    h = core.HandFrame(spacing=0.08, base_height=0.03, elbows_out=elbows_out)
    assert h.elbows_out is elbows_out
    np.testing.assert_allclose(h.base("left"), [-0.04, 0.03])
    np.testing.assert_allclose(h.base("right"), [0.04, 0.03])
    # elbows_out: finger +X points away from the other finger (else toward it); Y is hand Y.
    away = 1.0 if elbows_out else -1.0
    np.testing.assert_allclose(h.to_hand("left", [0.01, 0.02]) - h.base("left"), [-away * 0.01, 0.02])
    np.testing.assert_allclose(h.to_hand("right", [0.01, 0.02]) - h.base("right"), [away * 0.01, 0.02])
    np.testing.assert_allclose(h.vector_to_hand("right", [1.0, 2.0]), [away, 2.0])
    assert h.mirror("left") == -away and h.mirror("right") == away
    f = core.Finger2R()
    thetas = RNG.uniform(0, 2, size=(40, 2))
    left = h.to_hand("left", f.forward(thetas))
    right = h.to_hand("right", f.forward(thetas))
    np.testing.assert_allclose(left[:, 0], -right[:, 0], atol=1e-15)  # mirror images
    np.testing.assert_allclose(left[:, 1], right[:, 1], atol=1e-15)
    p = RNG.uniform(-0.2, 0.2, size=(40, 2))
    for side in ("left", "right"):
        np.testing.assert_allclose(h.to_finger(side, h.to_hand(side, p)), p, atol=1e-15)
        np.testing.assert_allclose(h.vector_to_hand(side, h.vector_to_hand(side, p)), p)


def test_hand_frame_from_config_and_the_pinch() -> None:
    """The default hand (elbows out): both tips reach a pinch 15 mm above the palm on the
    theta2 > 0 branch, each elbow outside its tip; the thesis-wording frame cannot get there."""
    cfg = qh.HandConfig()
    assert cfg.hand.elbows_out == 1.0
    h = core.HandFrame.from_config(cfg)
    assert (h.spacing, h.base_height, h.elbows_out) == (0.08, 0.03, True)
    cfg.hand.elbows_out = 0.0
    assert core.HandFrame.from_config(cfg).elbows_out is False
    f = core.Finger2R()
    pinch = {"left": [-0.002, 0.045], "right": [0.002, 0.045]}
    for side, p in pinch.items():
        theta = f.inverse(h.to_finger(side, p))
        assert theta[1] > 0
        elbow = h.to_hand(side, f.elbow(theta))
        assert abs(elbow[0]) > abs(p[0]) + 0.01
    inward = core.HandFrame(elbows_out=False)
    for side, p in pinch.items():  # thesis-wording frame: only theta2 past its limits gets there
        with pytest.raises(ValueError, match="outside the joint limits"):
            f.inverse(inward.to_finger(side, p))


def test_hand_frame_errors() -> None:
    with pytest.raises(ValueError, match=r"^spacing must be > 0"):
        core.HandFrame(spacing=0.0)
    with pytest.raises(ValueError, match=r"^base_height must be finite"):
        core.HandFrame(base_height=math.inf)
    with pytest.raises(ValueError, match=r"^side: expected 'left' or 'right'"):
        core.HandFrame().base("middle")
    with pytest.raises(ValueError, match=r"^p_finger: expected shape"):
        core.HandFrame().to_hand("left", [1.0, 2.0, 3.0])


def test_geometry_objects_pickle() -> None:
    t = pickle.loads(pickle.dumps(core.Transmission(3.0, 1.5)))
    assert (t.n1, t.n2) == (3.0, 1.5)
    f = pickle.loads(pickle.dumps(core.Finger2R(0.05, 0.04, theta_min=[0.1, -1.0], theta_max=[2.5, 2.0])))
    assert (f.l1, f.l2) == (0.05, 0.04)
    np.testing.assert_array_equal(f.theta_min, [0.1, -1.0])
    np.testing.assert_array_equal(f.theta_max, [2.5, 2.0])
    h = pickle.loads(pickle.dumps(core.HandFrame(0.1, 0.02, elbows_out=False)))
    assert (h.spacing, h.base_height, h.elbows_out) == (0.1, 0.02, False)


def test_finger_from_config_takes_lengths_and_limits() -> None:
    cfg = qh.HandConfig()
    cfg.finger.l1, cfg.finger.theta2_max = 0.06, 2.0
    f = core.Finger2R.from_config(cfg)
    assert (f.l1, f.l2) == (0.06, 0.045)
    np.testing.assert_array_equal(f.theta_max, [3.0, 2.0])
    cfg.finger.theta1_min = 3.5  # above theta1_max
    with pytest.raises(ValueError, match="config.finger"):
        core.Finger2R.from_config(cfg)
