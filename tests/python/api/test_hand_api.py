"""The Hand API (README, "Using it") on the internal simulated hand: the names, the units and
the rule that bad input raises (naming the argument) before anything reaches a motor."""

from __future__ import annotations

import numpy as np
import pytest

import qddhand as qh
from qddhand.hand import FingerState


def test_names_of_spec_section_6() -> None:
    with qh.Hand.simulated() as hand:
        left, right = hand.fingers
        assert hand.left is left and hand.right is right
        assert (left.side, right.side) == ("left", "right")
        assert hand.period == pytest.approx(1e-3)
        assert isinstance(hand.config, qh.HandConfig)
        st = left.state
        assert isinstance(st, FingerState)
        for name in ("theta", "theta_dot", "x", "x_dot", "q", "q_dot", "i_q", "i_d",
                     "tau_joint", "tau_motor"):
            assert getattr(st, name).shape == (2,), name
        assert isinstance(st.t, float)


def test_cartesian_impedance_moves_the_tip_to_x_d() -> None:
    with qh.Hand.simulated(gravity=False) as hand:
        hand.left.cartesian_impedance([0.01, 0.07], stiffness=400, damping=3)
        hand.right.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(1.0)
        assert hand.t == pytest.approx(1.0, abs=1e-9)
        # Within what cogging and friction hold against a 400 N/m spring (~1 mm).
        np.testing.assert_allclose(hand.left.state.x, [0.01, 0.07], atol=1.5e-3)
        # Joint spring 0.5 N m/rad against ~0.02 N m of loss torque: within 0.05 rad.
        np.testing.assert_allclose(hand.right.state.theta, [1.2, 0.6], atol=0.05)
        # Measured and commanded are consistent: x = FK(theta).
        fk = qh.core.Finger2R(hand.config.finger.l1, hand.config.finger.l2)
        # (the firmware computes in float: 1e-6 m of rounding)
        np.testing.assert_allclose(fk.forward(hand.left.state.theta), hand.left.state.x, atol=1e-6)


def test_step_and_record() -> None:
    with qh.Hand.simulated() as hand:
        hand.left.cartesian_impedance([0.0, 0.06], stiffness=200, damping=2)
        t0 = hand.t
        hand.step()
        assert hand.t - t0 == pytest.approx(hand.period)
        with hand.record() as rec:
            hand.run(0.3)
        assert rec.data["t"].shape == (300,)
        assert rec.data["left.x"].shape == (300, 2)
        assert {"left.x_desired", "left.force", "left.x"} <= set(rec.data)


@pytest.mark.parametrize("call, arg", [
    (lambda f: f.cartesian_impedance([0.0, np.nan], 100, 1), "x_d"),
    (lambda f: f.cartesian_impedance([0.0, 0.06], -1, 1), "stiffness"),
    (lambda f: f.cartesian_impedance([0.0, 0.06], 100, [1, 2, 3]), "damping"),
    (lambda f: f.cartesian_impedance([0.0, 0.06], 100, 1, force_limit=-2), "force_limit"),
    (lambda f: f.joint_impedance([1.0], 1, 0), "theta_d"),
    (lambda f: f.arm_trigger(0.0, [0.0, 0.06], 100, 1), "displacement"),
])
def test_bad_commands_raise_and_never_reach_a_motor(call, arg) -> None:
    with qh.Hand.simulated() as hand:
        with pytest.raises((ValueError, TypeError), match=arg):
            call(hand.left)
        hand.run(0.05)
        st = hand.left.state
        assert st.mode == int(qh.core.ControlMode.IDLE)
        assert np.all(st.iq_ref == 0.0)


def test_constructor_arguments_are_checked() -> None:
    with pytest.raises(TypeError, match="config"):
        qh.Hand.simulated(config={"motor": {"kv": 360}})
    with pytest.raises(ValueError, match="world"):
        qh.Hand.simulated(world="unity")
    with pytest.raises(ValueError, match="objects"):
        qh.Hand.simulated(objects=["ball"])
    with qh.Hand.simulated() as hand:
        with pytest.raises(ValueError, match="seconds"):
            hand.run(-1.0)


def test_config_from_toml_reaches_the_plant(tmp_path) -> None:
    path = tmp_path / "hand.toml"
    path.write_text("[control]\nimpedance_rate = 500\n")
    cfg = qh.HandConfig.from_toml(path)
    with qh.Hand.simulated(config=cfg) as hand:
        assert hand.period == pytest.approx(2e-3)
        hand.run(0.1)
        assert hand.t == pytest.approx(0.1, abs=1e-9)


def test_follow_of_per_period_samples_passes_every_kept_sample() -> None:
    # (N, 2) targets, one per period, become lines through every fifth sample
    # (paths.from_samples) played by the firmware's ring: the target passes each kept sample
    # at its period and holds the last one after the path.
    t = np.arange(400) * 1e-3
    path = np.c_[0.02 * np.cos(t), 0.02 * np.sin(t) + 0.06]
    with qh.Hand.simulated(seed=2) as hand:
        hand.left.place(qh.core.Finger2R().inverse(path[0]))
        hand.left.cartesian_impedance(path[0], 300, 2)
        hand.step()
        assert hand.left.follow(path, stiffness=300, damping=2) == pytest.approx(0.4)
        with hand.record() as rec:
            hand.run(0.5)  # 400 path periods, then 100 holding the last point
        with pytest.raises(ValueError, match="path"):
            hand.left.follow(np.zeros((3, 3)), 100, 1)
    xd = rec.data["left.x_desired"]
    np.testing.assert_allclose(xd[4:400:5], path[4::5], atol=2e-6)  # float ring
    np.testing.assert_allclose(xd[-1], path[-1], atol=2e-6)
    # Between knots the lines cut the 2 cm circle's chord: 5 mrad of arc, 0.06 um of sagitta.
    np.testing.assert_allclose(np.linalg.norm(xd[:400] - [0.0, 0.06], axis=1), 0.02, atol=1e-6)


@pytest.mark.parametrize("bad", [True, "200", [True, 1.0], ["1", 2.0], b"\x01\x02"])
def test_gains_and_setpoints_refuse_bools_and_strings(bad):
    """A bool or a string is no gain or position (numpy would read '1' as 1.0): TypeError
    naming the argument, and nothing reaches the finger."""
    with qh.Hand.simulated() as hand:
        with pytest.raises(TypeError, match="stiffness"):
            hand.left.cartesian_impedance([0.0, 0.07], bad, 1.0)
        with pytest.raises(TypeError, match="theta_d"):
            hand.left.joint_impedance(bad, 0.1, 0.01)
        hand.step()
        assert hand.left.state.mode == 0
