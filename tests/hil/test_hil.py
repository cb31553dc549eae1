"""Checks a lab runs on a real hand before use (issue 4), written against the Hand API only so
that they run unchanged on the simulated hand, the virtual hand and the hardware.

Motions are small and slow (stiffness <= 1 N m/rad, steps <= 0.2 rad) so that they are safe on
the real fingers. Tolerances come from the physics: the static gravity deflection tau_g / K of
the link weights (~0.015 N m at joint 1 for the default masses) and the current-sense noise."""

import numpy as np
import pytest

import qddhand as qh

pytestmark = pytest.mark.hil

K = 0.8  # N m/rad
B = 0.02  # N m s/rad
GRAVITY_TORQUE = 0.02  # N m: bound on link-weight torque at either joint (default masses)


def _hold_here(finger):
    theta0 = finger.state.theta.copy()
    finger.joint_impedance(theta0, K, B)
    return theta0


def _run_device_time(hand, fingers, seconds, timeout=1.0):
    """Advances until every finger's telemetry time is `seconds` past what it was at the call.

    Call it right after commands were acknowledged. Over a serial link telemetry reaches the host
    a few ms after the device produced it (more on a loaded host, and a starved virtual hand runs
    behind the wall clock), so a check that must see a command's effect waits in the device's own
    time, not in host time. Returns False if the host waited `timeout` (s) for nothing."""
    starts = [f.state.t for f in fingers]
    for _ in range(int(round(timeout / hand.period))):
        if all(f.state.t >= t + seconds for f, t in zip(fingers, starts)):
            return True
        hand.step()
    return all(f.state.t >= t + seconds for f, t in zip(fingers, starts))


def test_encoder_zero_reads_the_joint_stop(hand):
    """Pushed gently (0.03 N m) against joint 2's upper stop, the encoders read that stop's
    angle: the encoder reference and direction put the mechanism where the description says
    (a wrong zero or sign reads elsewhere). Stop compliance (50 N m/rad in the plant) and the
    link weight move it by under 2 mrad; encoder resolution adds 0.4 mrad."""
    cfg = hand.config
    limit = cfg.finger.theta2_max
    for finger in hand.fingers:
        target = finger.state.theta.copy()
        target[1] = limit + 0.1  # within the joint-limit trip margin: the stop holds it
        finger.joint_impedance(target, 0.3, 0.02)
    hand.run(1.0)
    for finger in hand.fingers:
        st = finger.state
        assert st.faults == 0, (finger.side, st.fault_names)
        assert abs(st.theta[1] - limit) < 0.01, (finger.side, st.theta)
        assert cfg.finger.theta1_min - 0.01 < st.theta[0] < cfg.finger.theta1_max + 0.01
        finger.idle()


@pytest.mark.parametrize("joint", [0, 1])
def test_encoder_direction_follows_commanded_joint(hand, joint):
    """A positive step in joint j's setpoint moves joint j positive and settles at it. It
    starts from the middle of the joint ranges: an earlier test may have left a finger
    resting against a stop, which a step would push into."""
    step = 0.15
    lim = hand.config.finger
    middle = [(lim.theta1_min + lim.theta1_max) / 2, (lim.theta2_min + lim.theta2_max) / 2]
    for finger in hand.fingers:
        finger.joint_impedance(middle, K, B)
    hand.run(0.6)
    targets = []
    for finger in hand.fingers:
        theta0 = finger.state.theta.copy()
        target = theta0.copy()
        target[joint] += step
        finger.joint_impedance(target, K, B)
        targets.append((theta0, target))
    hand.run(0.6)
    for finger, (theta0, target) in zip(hand.fingers, targets):
        st = finger.state
        moved = st.theta[joint] - theta0[joint]
        assert moved > 0.5 * step, f"{finger.side}: joint {joint} moved {moved:+.3f} rad"
        assert abs(st.theta[joint] - target[joint]) < GRAVITY_TORQUE / K + 0.02
        finger.idle()


@pytest.mark.parametrize("joint", [0, 1])
def test_torque_sign_per_motor(hand, joint):
    """A joint torque demand gives motor torques tau_q = G^T tau_theta, and each motor's
    measured i_q has the sign of its torque reference (wiring, phase order, encoder sense)."""
    cfg = hand.config
    n1, n2 = cfg.transmission.n1, cfg.transmission.n2
    for finger in hand.fingers:
        _hold_here(finger)
    hand.run(0.1)
    targets = {}
    with hand.record() as rec:
        for finger in hand.fingers:
            target = finger.state.theta.copy()
            target[joint] += 0.2
            finger.joint_impedance(target, 0.4, 0.0)  # 0.08 N m demand, 0.6 A per motor
            targets[finger.side] = target
        assert _run_device_time(hand, hand.fingers, 0.01), "telemetry stopped advancing"
    kt = cfg.torque_constant
    d = rec.data
    for finger in hand.fingers:
        side = finger.side
        # The row 10 ms of device time after the step was applied, while the undamped spring
        # has barely moved: not the latest state, which over serial on a loaded host can be read
        # long after, the joint swung near its target and the torque small (0.04 A seen).
        t = d.get(f"{side}.t", d["t"])
        applied = np.flatnonzero(np.abs(d[f"{side}.theta_desired"][:, joint]
                                        - targets[side][joint]) < 1e-3)
        assert applied.size, (side, "the step never showed in the recording")
        row = np.flatnonzero(t <= t[applied[0]] + 0.01)[-1]
        tau_motor, i_q = d[f"{side}.tau_motor"][row], d[f"{side}.i_q"][row]
        g = np.array([[1 / (2 * n1), -1 / (2 * n1)], [1 / (2 * n1 * n2), 1 / (2 * n1 * n2)]])
        expected_sign = np.sign(g.T @ np.eye(2)[joint])
        assert np.all(np.sign(tau_motor) == expected_sign), (side, tau_motor)
        # i_q follows its reference within the sense noise (0.05 A rms) and loop lag
        iq_ref = tau_motor / kt
        assert np.all(np.abs(iq_ref) > 0.3), (side, iq_ref)
        assert np.all(np.sign(i_q) == np.sign(iq_ref)), (side, i_q, iq_ref)
        finger.idle()


def test_impedance_hold(hand):
    """Joint impedance holds the pose against the link weights within tau_g / K."""
    starts = [_hold_here(f) for f in hand.fingers]
    hand.run(0.5)
    for finger, theta0 in zip(hand.fingers, starts):
        err = np.abs(finger.state.theta - theta0)
        assert np.all(err < GRAVITY_TORQUE / K + 0.01), (finger.side, err)
    # Cartesian hold: 300 N/m against ~0.3 N of link weight -> ~1 mm
    xs = []
    for finger in hand.fingers:
        x0 = finger.state.x.copy()
        finger.cartesian_impedance(x0, 300.0, 3.0)
        xs.append(x0)
    hand.run(0.5)
    for finger, x0 in zip(hand.fingers, xs):
        assert np.linalg.norm(finger.state.x - x0) < 0.004, finger.side
        finger.idle()


def test_current_limit_caps_motor_torque(hand):
    """A demand far beyond motor.max_current is clamped at kt * max_current per motor."""
    cfg = hand.config
    tau_max = cfg.torque_constant * cfg.motor.max_current
    finger = hand.left
    _hold_here(finger)
    hand.run(0.05)
    target = finger.state.theta.copy()
    target[1] -= 0.1 if target[1] > 0.3 else -0.1
    with hand.record() as rec:
        finger.joint_impedance(target, 40.0, 0.0)  # 4 N m demanded at joint 2
        assert _run_device_time(hand, [finger], 0.01), "telemetry stopped advancing"
        finger.idle()
    tau = np.abs(rec.data["left.tau_motor"])
    assert np.all(tau <= tau_max * (1 + 1e-3))
    assert tau.max() > 0.99 * tau_max
    assert np.any(rec.data["left.current_limited"] > 0)
    hand.run(0.1)


def test_watchdog_trips_within_its_timeout(hand):
    """With the heartbeat stopped the firmware falls into the damped safe state within
    control.watchdog_timeout (+ two impedance periods) of the last frame, and stays latched
    until the faults are cleared (every backend runs the same watchdog)."""
    timeout = hand.config.control.watchdog_timeout
    watchdog = qh.schema.FAULTS["watchdog"]["bit"]
    finger = hand.left
    finger.idle()
    hand.step()
    with hand.record() as rec:
        hand.step()
        _hold_here(finger)
        hand.set_heartbeat(False)
        with pytest.raises(qh.FingerFaultError, match="left finger .*watchdog"):
            hand.run(timeout + 0.1)
        # One period more in the recording: over serial its rows pair the two fingers' frames
        # in arrival order, so the left finger's last rows (the trip among them) wait for the
        # right finger's, which a loaded host may deliver a few ms later (at load 11 the trip
        # row was missing once). The step waits on both fingers' clocks past the trip.
        hand.step()
    t = rec.data.get("left.t", rec.data["t"])
    # The device applied the command at the first row in joint mode; the watchdog counts from
    # the last frame it got, which is that command or, over serial, a heartbeat sent before
    # set_heartbeat(False) took effect (one heartbeat period later at most).
    t_cmd = t[np.flatnonzero(rec.data["left.mode"] == 1)[0]]
    faults = rec.data["left.faults"].astype(int)
    tripped = np.flatnonzero(faults & watchdog)
    assert tripped.size, "watchdog never tripped"
    t_trip = t[tripped[0]]
    heartbeat = 0.02 if hand.kind == "serial" else 0.0
    assert timeout - hand.period <= t_trip - t_cmd <= timeout + 2 * hand.period + heartbeat
    assert finger.faults == ["watchdog"] and finger.state.safe_state == 1
    with pytest.raises(qh.hand.CommandRefusedError, match="watchdog"):
        finger.joint_impedance(finger.state.theta, K, B)
    hand.set_heartbeat(True)
    finger.clear_faults()
    finger.joint_impedance(finger.state.theta, K, B)
    hand.run(0.02)
    assert finger.faults == []
    finger.idle()
