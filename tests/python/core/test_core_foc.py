"""qddhand.core FOC maths through Python: Clarke/Park inverses, balanced currents, SVPWM
duties and line-to-line voltages, and the PI's saturation without windup."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import qddhand as qh

core = qh.core
RNG = np.random.default_rng(11)


def balanced(amplitude: float, angle: np.ndarray) -> np.ndarray:
    k = 2 * math.pi / 3
    return amplitude * np.column_stack([np.cos(angle), np.cos(angle - k), np.cos(angle + k)])


def test_transforms_invert_each_other() -> None:
    ab = RNG.uniform(-10, 10, size=(200, 2))
    np.testing.assert_allclose(core.clarke(core.inverse_clarke(ab)), ab, atol=1e-13)
    abc = core.inverse_clarke(ab)
    np.testing.assert_allclose(abc.sum(axis=1), 0.0, atol=1e-13)  # zero-sequence free
    th = RNG.uniform(-20, 20, size=200)
    np.testing.assert_allclose(core.inverse_park(core.park(ab, th), th), ab, atol=1e-13)
    np.testing.assert_allclose(core.park(core.inverse_park(ab, 0.3), 0.3), ab, atol=1e-13)


def test_balanced_currents_give_constant_dq() -> None:
    """Amplitude-invariant Clarke: amplitude I, leading the rotor by phi -> (I cos phi, I sin phi)."""
    amplitude, phi = 3.5, 0.7
    th = np.linspace(-1, 4 * math.pi, 361)
    ab = core.clarke(balanced(amplitude, th + phi))
    np.testing.assert_allclose(np.hypot(ab[:, 0], ab[:, 1]), amplitude, rtol=1e-13)
    dq = core.park(ab, th)
    np.testing.assert_allclose(dq[:, 0], amplitude * math.cos(phi), atol=1e-12)
    np.testing.assert_allclose(dq[:, 1], amplitude * math.sin(phi), atol=1e-12)


def test_svpwm_duties_reproduce_line_to_line_voltages() -> None:
    v_bus = 12.0
    limit = core.svpwm_linear_limit(v_bus)
    assert limit == pytest.approx(v_bus / math.sqrt(3), rel=1e-15)
    ang = RNG.uniform(-math.pi, math.pi, size=400)
    mag = np.concatenate([RNG.uniform(0, limit, 200), RNG.uniform(limit, 3 * limit, 200)])
    v = np.column_stack([mag * np.cos(ang), mag * np.sin(ang)])
    d = core.svpwm(v, v_bus)
    assert d.shape == (400, 3)
    assert np.all(d >= 0.0) and np.all(d <= 1.0)
    scale = np.minimum(1.0, limit / mag)[:, None]  # beyond the circle: scaled onto it
    want = core.inverse_clarke(v * scale)
    np.testing.assert_allclose((d[:, 0] - d[:, 1]) * v_bus, want[:, 0] - want[:, 1], atol=1e-12)
    np.testing.assert_allclose((d[:, 1] - d[:, 2]) * v_bus, want[:, 1] - want[:, 2], atol=1e-12)
    np.testing.assert_allclose(core.clarke(core.phase_voltages(d, v_bus)), v * scale, atol=1e-12)
    np.testing.assert_allclose(core.svpwm([0.0, 0.0], v_bus), [0.5, 0.5, 0.5], atol=1e-15)


def test_pi_saturates_and_recovers_without_windup() -> None:
    pi = core.PiController(kp=0.2, ki=400.0, limit=6.0)
    assert (pi.kp, pi.ki, pi.limit) == (0.2, 400.0, 6.0)
    out = [pi.step(10.0, 2e-4) for _ in range(5000)]  # 1 s of a large error
    assert out[-1] == 6.0
    assert pi.integral <= 6.0  # unguarded it would hold 400 * 10 * 1 = 4000
    assert pi.step(-0.5, 2e-4) < 6.0  # leaves saturation on the first opposite error
    resumed = pickle.loads(pickle.dumps(pi))  # gains and integrator travel together
    assert (resumed.kp, resumed.ki, resumed.limit, resumed.integral) == (pi.kp, pi.ki, pi.limit, pi.integral)
    pi.reset()
    assert pi.integral == 0.0
    # In its linear range it is exactly kp e + ki sum(e dt).
    acc = 0.0
    for e in np.sin(np.arange(20) * 0.3) * 0.1:
        acc += 400.0 * e * 1e-4
        assert pi.step(float(e), 1e-4) == pytest.approx(0.2 * e + acc, abs=1e-12)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: core.clarke([1.0, 2.0]), r"^abc: expected a last axis of length 3"),
        (lambda: core.inverse_clarke([1.0, 2.0, 3.0]), r"^alpha_beta: expected a last axis of length 2"),
        (lambda: core.park([[1.0, 2.0], [3.0, 4.0]], [1.0, 2.0, 3.0]), r"^theta_e: expected one angle"),
        (lambda: core.svpwm([1.0, 2.0], 0.0), r"^v_bus must be > 0"),
        (lambda: core.svpwm([1.0, math.nan], 12.0), r"^v_alpha_beta must be finite"),
        (lambda: core.phase_voltages([0.5, 0.5], 12.0), r"^duties: expected a last axis of length 3"),
        (lambda: core.PiController(-1.0, 0.0, 1.0), r"^kp must be >= 0"),
        (lambda: core.PiController(1.0, math.nan, 1.0), r"^ki must be finite"),
        (lambda: core.PiController(1.0, 0.0, 0.0), r"^limit must be > 0"),
        (lambda: core.PiController(1.0, 0.0, 1.0).step(math.nan, 1e-3), r"^error must be finite"),
        (lambda: core.PiController(1.0, 0.0, 1.0).step(1.0, 0.0), r"^dt must be > 0"),
    ],
)
def test_foc_errors_name_the_argument(call, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        call()
