"""One contract, every backend: the same checks on the internal simulated hand, the MuJoCo world
(no object) and the virtual hand (the firmware behind pseudo-terminals, over the serial link).

All three run the finger firmware application; they differ only in what moves the finger (the
internal plant, MuJoCo) and in how commands and reports travel (directly, or as bytes). So the
same command must mean the same thing everywhere, and the tolerances below come from what may
differ: where Coulomb friction lets a spring settle, one period of link timing, sensor noise.
Gravity is off on every backend, so the fingers' statics are friction and springs alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import qddhand as qh
from qddhand import paths
from qddhand.hand import SCHEMA, CommandRefusedError, Recording

from _backends import BACKENDS, START, open_hand  # the three backends, opened alike


@pytest.fixture(params=BACKENDS)
def hand(request):
    h, close = open_hand(request.param)
    try:
        yield h
    finally:
        close()


def _columns(kind: str) -> set:
    """What the backend produces: a simulator's every column, a serial link's those its default
    telemetry columns carry."""
    return set(Recording.columns(kind))


def _kind(hand) -> str:
    return hand.kind  # "internal", "mujoco" or "serial"


def _motor_hold(cfg) -> float:
    """Torque (N m) a motor can hold against a spring without turning: its friction's
    breakaway (the internal plant's stiction; the world's regularised Coulomb friction holds at
    most motor.coulomb_friction, less) plus the cogging torque's amplitude (a spring can rest on
    a cogging slope)."""
    return max(cfg.motor.static_friction, cfg.motor.coulomb_friction) + cfg.motor.cogging_amplitude


def _friction_band(hand, theta: np.ndarray) -> np.ndarray:
    """Per-axis bound (N) of the fingertip force that the motors can hold against a spring:
    J^-T G^T f over every sign combination of the two motors' holding torque."""
    cfg = hand.config
    tr = qh.core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    fk = qh.core.Finger2R.from_config(cfg)
    j = np.asarray(fk.jacobian(theta))
    c = _motor_hold(cfg)
    band = np.zeros(2)
    for s in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        tau = np.asarray(tr.joint_torques(np.array(s, dtype=float) * c))
        band = np.maximum(band, np.abs(np.linalg.solve(j.T, tau)))
    return band


# ---- one schema ---------------------------------------------------------------------------

def test_state_and_recording_keys_follow_the_schema(hand):
    kind = _kind(hand)
    st = hand.left.state
    assert st.backend == kind
    assert set(st.to_dict()) == _columns(kind) | {"t"}
    with hand.record() as rec:
        hand.run(0.05)
    want = {"t"} | {f"{s}.{c}" for s in ("left", "right") for c in Recording.columns(kind)}
    if kind == "serial":
        want |= {"left.t", "right.t"}  # each finger reports on its own clock
    if kind == "mujoco":
        want |= {"hand_pose"}  # world data (with objects also <object>.pose and .force)
    assert set(rec.data) == want
    # One row per period (50 at 1 kHz); over serial the last frames may still be in flight when
    # run() returns on a loaded host, so there at least half.
    assert len(rec.data["t"]) >= (25 if kind == "serial" else 50)
    for c in SCHEMA:
        if kind not in c["backends"]:
            with pytest.raises(AttributeError, match=c["name"]):
                getattr(st, c["name"])


def test_report_columns_are_common_to_every_backend():
    report = [c for c in SCHEMA if c["source"] == "report"]
    everywhere = {c["name"] for c in report if set(c["backends"]) == {"internal", "mujoco", "serial"}}
    for name in ("theta", "x", "force", "force_command", "x_desired", "theta_desired", "faults",
                 "mode", "trajectory_running"):
        assert name in everywhere
    # Truth columns are a simulator's only; serial never claims one.
    assert all("serial" not in c["backends"] for c in SCHEMA if c["source"] == "truth")


# ---- force and force_command ----------------------------------------------------------------

def test_force_command_and_force_for_a_known_offset(hand):
    """A Cartesian spring 4 mm to +X at k = 250 N/m: force_command = k dx = +1 N along X, and
    force (J^-T tau_joint, what the motors push with) equals it while no limit acts."""
    k, dx = 250.0, 0.004
    x0 = np.asarray(hand.left.state.x)
    with hand.record() as rec:
        hand.left.cartesian_impedance(x0 + [dx, 0.0], stiffness=k, damping=0.0)
        hand.step()
        hand.step()
    st = hand.left.state
    assert st.mode == 2
    # Whenever it is read, the spring's force is k (x_d - x).
    np.testing.assert_allclose(st.force_command, k * (x0 + [dx, 0.0] - np.asarray(st.x)), atol=0.02)
    np.testing.assert_allclose(st.x_desired, x0 + [dx, 0.0], atol=1e-6)
    assert np.isnan(st.theta_desired).all()
    # In the first period the firmware ran the spring (its first row in Cartesian mode, on the
    # device's clock) the resting tip is still at x0: force_command = k dx. Read there, not from
    # the latest state: over serial on a loaded host that can be many device periods later, and
    # 1 N moves the tip the 0.2 mm that the 0.05 N tolerance stands for in 6 ms (internal plant).
    row = np.flatnonzero(rec.data["left.mode"] == 2)[0]
    fc = rec.data["left.force_command"][row]
    assert fc[0] == pytest.approx(k * dx, abs=0.05)
    assert rec.data["left.force_limited"][row] == 0 and rec.data["left.current_limited"][row] == 0
    # Telemetry carries torques to 0.1 mN m: over serial the rebuilt force is that close.
    np.testing.assert_allclose(rec.data["left.force"][row], fc, atol=0.01)


def test_joint_mode_reports_zero_force_command_and_the_joint_torques_force(hand):
    hand.left.joint_impedance(START + [0.05, 0.0], stiffness=0.4, damping=0.0)
    hand.step()
    hand.step()
    st = hand.left.state
    np.testing.assert_array_equal(st.force_command, [0.0, 0.0])
    fk = qh.core.Finger2R.from_config(hand.config)
    want = np.linalg.solve(np.asarray(fk.jacobian(st.theta)).T, np.asarray(st.tau_joint))
    np.testing.assert_allclose(st.force, want, atol=0.01)
    assert abs(st.force[0]) + abs(st.force[1]) > 0.05  # the 0.02 N m spring pushes
    np.testing.assert_allclose(st.theta_desired, START + [0.05, 0.0], atol=1e-6)
    assert np.isnan(st.x_desired).all()


# ---- steps that agree between backends -------------------------------------------------------

def _settle(hand, seconds: float):
    hand.run(seconds)
    return hand.left.state


@pytest.mark.parametrize("k", [150.0, 600.0])
def test_cartesian_step_settles_within_the_friction_band(hand, k):
    """A 6 mm Cartesian step in -Y: every backend settles within the band where motor friction
    and cogging can hold the spring (|x - x_d| <= band / k per axis), plus 0.3 mm for sensor noise and the
    encoders' resolution at the tip."""
    x0 = np.asarray(hand.left.state.x)
    x_d = x0 + [0.0, -0.006]
    hand.left.cartesian_impedance(x_d, stiffness=k, damping=3.0)
    st = _settle(hand, 0.6)
    band = _friction_band(hand, np.asarray(st.theta)) / k + 3e-4
    assert np.all(np.abs(np.asarray(st.x) - x_d) <= band), (st.x, x_d, band)
    assert np.linalg.norm(np.asarray(st.x_dot)) < 0.01  # at rest


def test_joint_step_settles_within_the_friction_band(hand):
    """A joint step of (+0.2, -0.2) rad at K = 0.3 N m/rad: settles within the joint-side
    friction and cogging band G^T f / K (plus 5 mrad: encoder resolution and noise)."""
    K = 0.3
    target = START + [0.2, -0.2]
    hand.left.joint_impedance(target, stiffness=K, damping=0.01)
    st = _settle(hand, 0.8)
    cfg = hand.config
    tr = qh.core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    f = _motor_hold(cfg)
    band = np.max([np.abs(np.asarray(tr.joint_torques(np.array(s) * f)))
                   for s in ((1, 1), (1, -1), (-1, 1), (-1, -1))], axis=0) / K + 5e-3
    assert np.all(np.abs(np.asarray(st.theta) - target) <= band), (st.theta, target, band)


def test_motor_currents_are_tracked_and_turn_the_joint_they_stand_for(hand):
    """Current mode: the references are the requested currents (tau_motor = kt i_q exactly),
    the FOC loops track them (mean of 50 periods within 0.03 A: the sense noise, 0.05 A per
    sample, averages to 0.007 A, plus the 0.02 A sense offset), and motor torques standing for
    a pure joint-1 torque of 0.02 N m (G^T of it is 3.9 mN m per motor, above the 2.4 mN m
    breakaway) turn joint 1 forward (the torque-sign check of bring-up)."""
    cfg = hand.config
    kt = cfg.torque_constant
    tr = qh.core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    i_q = np.asarray(tr.motor_torques(np.array([0.02, 0.0]))) / kt
    theta0 = np.asarray(hand.left.state.theta)
    hand.left.motor_currents(i_q)
    with hand.record() as rec:
        hand.run(0.05)
    st = hand.left.state
    assert st.mode == 3
    # Telemetry carries torques in 0.1 mN m steps (docs/protocol.md): half a step over serial.
    tol = 0.5e-4 if hand.kind == "serial" else 1e-9
    np.testing.assert_allclose(st.tau_motor, kt * i_q, atol=tol)
    np.testing.assert_allclose(rec.data["left.i_q"].mean(axis=0), i_q, atol=0.03)
    # Forward by more than 10 joint-angle quanta (one motor count is 2 pi / 16384 rad, a
    # joint's G of that 1.5e-4 rad), and more than joint 2, which only the coupling moves.
    moved = np.asarray(st.theta) - theta0
    assert moved[0] > 2e-3 and abs(moved[1]) < moved[0], (theta0, st.theta)
    # Refused beyond motor.max_current, never clamped; the old references stay.
    with pytest.raises(CommandRefusedError, match=r"motor_currents: refused: out_of_range .*i_q.*max_current"):
        hand.left.motor_currents([cfg.motor.max_current + 0.5, 0.0])
    hand.step()
    np.testing.assert_allclose(hand.left.state.tau_motor, kt * i_q, atol=tol)
    hand.left.idle()


# ---- faults -------------------------------------------------------------------------------

def test_watchdog_trips_without_a_heartbeat_and_clears(hand):
    timeout = hand.config.control.watchdog_timeout
    hand.left.joint_impedance(START, stiffness=0.2, damping=0.01)
    hand.set_heartbeat(False)
    # The trip stops run() with an error naming the finger and the fault, once.
    with pytest.raises(qh.FingerFaultError, match=r"^left finger latched a fault at t = .*watchdog") as err:
        hand.run(timeout + 0.1)
    assert err.value.finger == "left" and err.value.faults == ["watchdog"]
    assert timeout <= err.value.t <= timeout + 0.1
    hand.run(0.05)  # reported already: the run goes on, the fault stays latched
    st = hand.left.state
    assert "watchdog" in st.fault_names and st.safe_state == 1
    assert hand.faults == {"left": ["watchdog"], "right": []}
    assert hand.left.faults == st.fault_names
    with pytest.raises(CommandRefusedError, match="clear_faults"):
        hand.left.joint_impedance(START, stiffness=0.2, damping=0.01)
    hand.set_heartbeat(True)
    hand.left.clear_faults()
    hand.step()
    hand.step()
    assert hand.left.faults == []
    hand.left.joint_impedance(START, stiffness=0.2, damping=0.01)  # accepted again
    hand.step()
    assert hand.left.state.mode == 1


def test_unreachable_target_is_refused_on_every_backend(hand):
    with pytest.raises(CommandRefusedError, match="unreachable"):
        hand.left.cartesian_impedance([5.0, 0.0], stiffness=100, damping=1)
    hand.step()
    assert hand.left.state.mode == 0  # nothing applied


def test_parameters_by_name_and_refusal_while_active(hand):
    assert hand.left.get_param("control.safe_damping") == pytest.approx(
        hand.config.control.safe_damping, rel=1e-6)
    hand.left.joint_impedance(START, stiffness=0.2, damping=0.01)
    with pytest.raises(CommandRefusedError, match="idle"):
        hand.left.set_param("control.safe_damping", 0.002)
    hand.left.idle()
    assert hand.left.set_param("control.safe_damping", 0.002) == pytest.approx(0.002, rel=1e-6)
    assert hand.left.get_param("control.safe_damping") == pytest.approx(0.002, rel=1e-6)
    with pytest.raises(ValueError, match="unknown parameter"):
        hand.left.get_param("control.no_such_thing")


# ---- the loop rate ------------------------------------------------------------------------

@pytest.mark.parametrize("rate", [500.0, 2000.0])
def test_impedance_rate_change_changes_the_loop_and_the_velocity_estimate(hand, rate):
    """Rows come every impedance period (over serial: every telemetry frame, which the client
    asks for at the fastest whole divisor of the rate that the line carries: every second
    tick at 2 kHz and 921600 baud), and the velocity estimate integrates to the motion."""
    for f in hand.fingers:
        f.idle()
        f.set_param("control.impedance_rate", rate)
    assert hand.period == pytest.approx(1.0 / rate)
    row = 1.0 / (qh.core.telemetry_rate_for(rate) if hand.kind == "serial" else rate)
    # A joint velocity the recording can check against its own angles.
    hand.left.joint_impedance(START + [0.3, 0.0], stiffness=0.15, damping=0.0)
    with hand.record() as rec:
        hand.run(0.12)
    d = rec.data
    t = d["left.t"] if "left.t" in d else d["t"]
    assert np.median(np.diff(t)) == pytest.approx(row, rel=0.02)
    q, q_dot = d["left.q"], d["left.q_dot"]
    moved = q[-1] - q[0]
    assert np.max(np.abs(moved)) > 0.05  # rad: the motors really turned
    # The velocity estimate integrates to the angle moved (a 0.497x estimate fails this).
    np.testing.assert_allclose(np.mean(q_dot[1:], axis=0) * (t[-1] - t[0]), moved,
                               atol=0.15 * np.max(np.abs(moved)))


# ---- path following -------------------------------------------------------------------------

@pytest.mark.parametrize("k", [400.0, 800.0, 1500.0])
def test_circle_path_is_followed_by_the_firmware_ring(hand, k):
    """One circle segment of 1 cm radius in 1 s: x_desired is the ring's exact circle on every
    backend, and the tip tracks it within what the spring cannot pull through -- the holding
    band of friction and cogging over k, plus the damper's lag b v / k of a 63 mm/s target --
    and 0.3 mm for noise and resolution."""
    b, r, period = 3.0, 0.01, 1.0
    x0 = np.asarray(hand.left.state.x)
    inward = -x0 / np.linalg.norm(x0)  # the circle runs through x0 and inside the reach
    center = x0 + r * inward
    a0 = math.atan2(-inward[1], -inward[0])
    hand.left.cartesian_impedance(x0, stiffness=k, damping=b)
    hand.run(0.1)
    circle = paths.circle(center, r, a0, a0 + 2 * math.pi, period)
    assert hand.left.follow(circle, stiffness=k, damping=b) == pytest.approx(period)
    with hand.record() as rec:
        hand.run(period)
    hand.run(0.05)
    d = rec.data
    running = d["left.trajectory_running"] > 0.5
    # On the device's clock, the ring plays the path in its 1 s, and the recording (started once
    # follow() returned) holds all of it but its first few ms. Not as a share of the rows: over
    # serial run(1.0) spans more than 1 s of device time on a loaded host (a 50 ms chunk whose
    # wait ends late starts the next from the latest telemetry), so the rows after the path's
    # end grow with the load (15 % of them at load average 7).
    t_run = d.get("left.t", d["t"])[running]
    assert 0.9 * period <= t_run[-1] - t_run[0] <= period + 2e-3, (t_run[0], t_run[-1])
    xd = d["left.x_desired"][running]
    np.testing.assert_allclose(np.linalg.norm(xd - center, axis=1), r, atol=2e-5)
    err = np.linalg.norm(d["left.x"][running] - xd, axis=1)
    speed = 2 * math.pi * r / period
    band = np.linalg.norm(_friction_band(hand, np.asarray(hand.left.state.theta))) / k
    assert np.mean(err) < band + b * speed / k + 3e-4, (np.mean(err), band)
    assert hand.left.state.trajectory_running == 0


def test_a_path_longer_than_the_ring_plays_through(hand):
    """60 line segments (a 30 mm staircase in X, 10 ms each) stream through the 8-slot ring."""
    x0 = np.asarray(hand.left.state.x)
    pts = x0 + np.column_stack([np.linspace(0.0005, 0.03, 60), np.zeros(60)])
    hand.left.cartesian_impedance(x0, stiffness=600, damping=3)
    hand.run(0.05)
    hand.left.follow(paths.polyline(pts, 0.01), stiffness=600, damping=3)
    with hand.record() as rec:
        hand.run(0.7)
    d = rec.data
    assert np.nanmax(d["left.x_desired"][:, 0]) == pytest.approx(x0[0] + 0.03, abs=1e-5)
    assert d["left.x"][-1, 0] == pytest.approx(x0[0] + 0.03, abs=1.5e-3)
    assert d["left.trajectory_running"][-1] == 0


def test_the_description_follows_set_param_and_a_recording_says_so(hand):
    # hand.config is the description in use: a parameter set by name shows in it at once, and a
    # recording made afterwards describes the hand that ran (its metadata's "hand").
    held = hand.left.set_param("control.safe_damping", 0.002)
    assert held == pytest.approx(0.002, rel=1e-6)
    assert hand.config.get("control.safe_damping") == held
    with hand.record() as rec:
        hand.run(0.01)
    assert rec.metadata["backend"] == hand.kind
    assert rec.metadata["hand"]["control"]["safe_damping"] == held


# ---- the calibration report -------------------------------------------------------------------

CALIBRATION_KEYS = {"state", "phase", "error", "motor", "value", "reference", "message", "stored",
                    "steps", "motors", "applied_steps"}


def test_the_calibration_report_says_the_same_on_every_backend(hand):
    """One report, every backend (docs/calibration.md): the serial link once left out
    ``applied_steps``, the record in use, which CalibrationResult did not carry. A hand that
    has never calibrated and has nothing stored uses no record."""
    for side in (0, 1):
        rep = hand.backend.calibration(side)
        assert set(rep) == CALIBRATION_KEYS, set(rep) ^ CALIBRATION_KEYS
        assert rep["state"] == "none" and rep["applied_steps"] == 0 and rep["stored"] is False
        assert len(rep["motors"]) == 2
