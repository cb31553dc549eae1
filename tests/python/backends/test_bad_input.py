"""Bad input is refused with an error naming the argument and what was expected, and never
reaches a motor: durations, timeouts and safety settings against their bounds, values beyond
float32, joint targets beyond the trip margin, hand descriptions with unit mistakes, files."""

from __future__ import annotations

import math

import numpy as np
import pytest

import qddhand as qh
from qddhand import _core
from qddhand.remote import SerialBackend
from qddhand.virtual import VirtualHand


@pytest.fixture(scope="module")
def vh():
    with VirtualHand() as hand:
        yield hand


@pytest.fixture(params=["internal", "mujoco", "virtual"])
def hand(request, vh):
    if request.param == "virtual":
        h = vh.connect()
    else:
        h = qh.Hand.simulated(world=request.param)
    try:
        yield h
    finally:
        h.close()


@pytest.mark.parametrize("seconds", [1e30, 2 ** 70, 1e6 + 1, -1.0, math.inf, math.nan])
def test_run_durations_are_bounded(seconds):
    with qh.Hand.simulated() as hand:
        with pytest.raises(ValueError, match=r"^seconds: expected 0 to 1e\+06 s"):
            hand.run(seconds)


@pytest.mark.parametrize("seconds", ["1", True, None, [1.0]])
def test_run_takes_numbers_only(seconds):
    with qh.Hand.simulated() as hand:
        with pytest.raises(TypeError, match="^seconds: expected a number"):
            hand.run(seconds)


def test_values_beyond_float32_are_refused_by_name_on_every_backend(hand):
    f = hand.left
    with pytest.raises(ValueError, match="^x_d: .*float32"):
        f.cartesian_impedance([1e39, 0.0], 100.0, 1.0)
    with pytest.raises(ValueError, match="^stiffness: .*float32"):
        f.cartesian_impedance([0.0, 0.07], 1e39, 1.0)
    with pytest.raises(ValueError, match="^theta_d: .*float32"):
        f.joint_impedance(np.array([1e39, 0.5]), 0.5, 0.01)
    with pytest.raises(ValueError, match="^value: .*float32"):
        f.set_param("control.safe_damping", 1e39)
    with pytest.raises(TypeError, match="^displacement: expected a number"):
        f.arm_trigger("0.01", [0.0, 0.07], 100.0, 1.0)
    with pytest.raises(ValueError, match="^i_q: .*float32"):
        f.motor_currents([1e39, 0.0])
    with pytest.raises(ValueError, match="^i_q: .*finite"):
        f.motor_currents([math.nan, 0.0])
    with pytest.raises(TypeError, match="^i_q: "):
        f.motor_currents("1 A")
    hand.step()
    assert f.state.mode == 0  # nothing was applied


def test_a_joint_target_past_the_trip_margin_is_refused_on_every_backend(hand):
    cfg = hand.config
    f = hand.left
    far = [cfg.finger.theta1_max + _core.JOINT_LIMIT_MARGIN + 0.01, 0.5]
    with pytest.raises(qh.CommandRefusedError, match=r"joint_limit .*theta_d lies more than"):
        f.joint_impedance(far, 0.5, 0.01)
    hand.step()
    assert f.state.mode == 0
    # Up to the margin past a stop is a push into it (homing): accepted.
    f.joint_impedance([1.2, cfg.finger.theta2_max + 0.05], 0.3, 0.02)
    hand.step()
    assert f.state.mode == 1
    f.idle()


def test_backend_sides_are_checked(vh):
    with vh.connect() as hand:
        for side in (-1, 2, "left", True):
            with pytest.raises(ValueError, match="^side: expected 0 \\(left\\) or 1 \\(right\\)"):
                hand.backend.port(side).get_param("control.safe_damping")


@pytest.mark.parametrize("option, value, match", [
    ("baud", 12345.0, r"baud: 12345\.0 is not a rate the port can be set to; use 9600"),
    ("timeout", 1e30, r"timeout: expected more than 0 and at most 60 s"),
    ("timeout", 0.0, r"timeout: expected more than 0"),
    ("heartbeat", math.nan, r"heartbeat: expected 0 \(off\) or 0\.001 s to half the watchdog period"),
    ("heartbeat", -1.0, r"heartbeat: expected 0 \(off\)"),
    ("heartbeat", 1.0, r"heartbeat: .*control\.watchdog_timeout / 2 = 0\.1 s\), got 1\.0"),
    ("retries", 51, r"retries: expected 0\.\.50"),
])
def test_link_options_are_bounded(vh, option, value, match):
    left, right = vh.ports
    with pytest.raises(ValueError, match=match):
        SerialBackend(left, right, vh.config, **{option: value})
    with vh.connect() as hand:  # the ports were not left locked or half-open
        hand.step()


@pytest.mark.parametrize("option, value", [("baud", "921600"), ("heartbeat", True),
                                           ("retries", 2.0), ("telemetry_rate", "fast")])
def test_link_options_take_numbers_only(vh, option, value):
    left, right = vh.ports
    with pytest.raises(TypeError, match=f"^{option}: expected"):
        SerialBackend(left, right, vh.config, **{option: value})


@pytest.mark.parametrize("name, value, match", [
    ("finger.l1", 55.0, r"finger\.l1 must be within \[0\.0, 0\.5\] m .*unit mistake"),
    ("hand.base_spacing", 30.0, r"hand\.base_spacing must be within"),
    ("control.watchdog_timeout", 1e30, r"control\.watchdog_timeout must be within \[0\.005, 2\.0\] s"),
    ("driver.bus_voltage", 120.0, r"driver\.bus_voltage must be within \[0\.0, 60\.0\] V"),
    ("control.impedance_rate", 1e6, r"control\.impedance_rate must be within"),
])
def test_hand_descriptions_with_unit_mistakes_are_refused(name, value, match):
    cfg = qh.HandConfig()
    with pytest.raises(ValueError, match=match):
        cfg.set(name, value)
    section, key = name.split(".")
    with pytest.raises(ValueError, match="my.toml: " + match):
        qh.HandConfig.from_dict({section: {key: value}}, source="my.toml")


def test_the_watchdog_outlasts_three_impedance_periods():
    cfg = qh.HandConfig()
    cfg.set("control.impedance_rate", 500.0)
    cfg.set("control.watchdog_timeout", 0.005)  # 2.5 periods at 500 Hz
    with pytest.raises(ValueError, match=r"control\.watchdog_timeout must last at least 3 impedance periods"):
        cfg.validate()


@pytest.mark.parametrize("path", [7, 0, b"/tmp/x.toml", None])
def test_from_toml_takes_a_path_not_a_file_descriptor(path):
    with pytest.raises(TypeError, match="^path: expected a file path"):
        qh.HandConfig.from_toml(path)


def test_toml_syntax_errors_name_the_file_and_line(tmp_path):
    bad = tmp_path / "hand.toml"
    bad.write_text("[motor]\nkv = = 360\n")
    with pytest.raises(ValueError, match=r"hand\.toml: not valid TOML: .*line 2"):
        qh.HandConfig.from_toml(bad)


def test_a_refused_parameter_names_the_register_and_the_remedy(vh):
    with vh.connect() as hand:
        hand.left.joint_impedance([1.2, 0.6], 0.5, 0.01)
        with pytest.raises(qh.CommandRefusedError,
                           match=r"^set_param control\.safe_damping: refused: wrong_mode .*call idle\(\) first"):
            hand.left.set_param("control.safe_damping", 0.03)
        hand.left.idle()
        assert hand.left.set_param("control.safe_damping", 0.03) == pytest.approx(0.03)
