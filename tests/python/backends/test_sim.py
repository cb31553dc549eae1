"""The internal simulated hand (qddhand.sim over _core.HandSim): determinism,
recordings, input checking, divergence reporting and the physics the results rely on, with
tolerances from the model's own parameters (friction, cogging, contact stiffness); and that
its fingers are the firmware application (periods, watchdog, refusals, the trajectory ring)."""

from __future__ import annotations

import numpy as np
import pytest

import qddhand as qh
from qddhand import _core, paths
from qddhand.hand import SCHEMA, CommandRefusedError
from qddhand.sim import SimBackend, SimulationDiverged

INF2 = np.array([np.inf, np.inf])


def pair(v: float) -> np.ndarray:
    return np.array([float(v), float(v)])


def circle_run(seed: int, periods: int = 500) -> dict:
    hand = qh.Hand.simulated(seed=seed)
    hand.left.cartesian_impedance([0.0, 0.065], stiffness=300, damping=2)
    with hand.record() as rec:
        hand.run(periods * hand.period)
    return rec.data


def test_same_seed_same_run_and_seed_changes_only_the_noise() -> None:
    a, b, c = circle_run(3), circle_run(3), circle_run(4)
    for key in ("left.x", "left.i_q", "right.i_d"):
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["left.i_d"], c["left.i_d"])
    # The noise is current-sense noise: the motion agrees to well within a millimetre.
    assert np.max(np.abs(a["left.x"] - c["left.x"])) < 1e-3


def test_recording_has_one_row_per_period_and_keeps_signals_apart() -> None:
    d = circle_run(0, periods=250)
    assert d["t"].shape == (250,)
    np.testing.assert_allclose(np.diff(d["t"]), 1e-3, rtol=1e-9)
    for side in ("left", "right"):
        for name in ("x_desired", "force", "tau_joint", "iq_ref", "x", "i_q", "x_true",
                     "contact_force", "i_q_true"):
            assert d[f"{side}.{name}"].shape == (250, 2), name
        assert d[f"{side}.mode"].shape == (250,)
    # Desired, measured (encoders) and true positions are different signals.
    assert not np.array_equal(d["left.x"], d["left.x_true"])
    np.testing.assert_allclose(d["left.x_desired"][-1], [0.0, 0.065], atol=1e-8)  # float app


def test_recording_longer_than_one_buffer_is_seamless() -> None:
    be = SimBackend(qh.HandConfig.thesis(), 0)
    be.start_recording(100)  # small first chunk: the backend must chain buffers
    for _ in range(5):
        be.step(70)
    d = be.stop_recording()
    assert d["t"].shape == (350,)
    np.testing.assert_allclose(np.diff(d["t"]), be.period, rtol=1e-9)


def test_recording_has_the_internal_columns_of_the_schema() -> None:
    d = circle_run(0, periods=20)
    want = {f"{side}.{c['name']}" for c in SCHEMA if "internal" in c["backends"]
            for side in ("left", "right")}
    assert set(d) == want | {"t"}


def test_bad_input_raises_naming_the_argument() -> None:
    cfg = qh.HandConfig.thesis()
    with pytest.raises(ValueError, match="substeps"):
        SimBackend(cfg, 0, substeps=0)
    with pytest.raises(ValueError, match="mechanical_ratio"):
        SimBackend(cfg, 0, mechanical_ratio=0)
    with pytest.raises(ValueError, match="seed"):
        SimBackend(cfg, -1)
    with pytest.raises(TypeError, match="config"):
        SimBackend({"motor": {}}, 0)  # type: ignore[arg-type]
    be = SimBackend(cfg, 0)
    with pytest.raises(ValueError, match="side"):
        be.place("middle", [1.0, 0.5])
    with pytest.raises(ValueError, match="path"):
        be.port(0).follow(np.zeros((10, 3)), pair(100), pair(1), INF2, False)
    with pytest.raises(ValueError, match="ring"):
        be.port(0).follow(paths.polyline(np.full((9, 2), 0.05), 0.1), pair(100), pair(1), INF2, True)
    with pytest.raises(ValueError, match="normal"):
        be.set_surface(0, [0.0, 0.07], [0.0, 0.0])
    with pytest.raises(ValueError, match="theta"):
        be.place(0, [np.nan, 0.0])
    with pytest.raises(ValueError, match="hold"):
        SimBackend(cfg, 0, hold="clamped")


def test_divergence_stops_the_run_and_names_the_cause() -> None:
    cfg = qh.HandConfig.thesis()
    cfg.contact.stiffness = 1e9  # far too stiff for the 100 us sub-step
    cfg.contact.damping = 0.0
    # Without motor friction: stuck rotors' implicit stick spring and damper would hold the
    # finger and turn the runaway into a bounded rattle of the contact force (wrong, but finite).
    cfg.motor.coulomb_friction = 0.0
    cfg.motor.static_friction = 0.0
    be = SimBackend(cfg, 0, surface={"left": ((0.0, 0.075), (0.0, -1.0))})
    be.place(0, _core.Finger2R().inverse([0.0, 0.074]))
    be.port(0).set_cartesian_impedance(np.array([0.0, 0.09]), pair(300), pair(2), INF2)
    with pytest.raises(SimulationDiverged, match="contact.stiffness"):
        be.step(3000)


def test_contact_force_balances_the_commanded_force_at_rest() -> None:
    # Pressing a surface at rest: the surface's force equals the impedance force, to within the
    # loss torques of the motors seen at the tip (cogging + Coulomb of both motors).
    cfg = qh.HandConfig.thesis()
    be = SimBackend(cfg, 1, gravity=False, surface={"left": ((0.0, 0.075), (0.0, -1.0))})
    be.place(0, _core.Finger2R().inverse([0.0, 0.073]))
    be.port(0).set_cartesian_impedance(np.array([0.0, 0.095]), pair(200), pair(2), INF2)
    be.step(800)
    be.start_recording(200)
    be.step(200)
    d = be.stop_recording()
    f_cmd = d["left.force"].mean(axis=0)
    f_surf = d["left.contact_force"].mean(axis=0)
    assert f_cmd[1] > 3.5  # 2 cm into the surface at 200 N/m: ~4 N
    # N m per motor pair: cogging plus stiction's breakaway, the most friction holds
    loss = 2 * (cfg.motor.cogging_amplitude + cfg.motor.static_friction)
    tau_joint = loss * cfg.transmission.n1 * 2  # G^-T scales motor torques by up to 2 n1
    lever = 0.03  # m: shortest lever of the joints about the tip in this pose (elbow-tip ~ l2)
    assert abs(-f_surf[1] - f_cmd[1]) < tau_joint / lever
    # The surface pushes along its normal; the tip penetrates by force / contact stiffness.
    y_true = d["left.x_true"][:, 1].mean()
    assert y_true - 0.075 == pytest.approx(-f_surf[1] / cfg.contact.stiffness, rel=0.05)


def test_motors_only_feel_no_gravity_and_an_attached_finger_does() -> None:
    cfg = qh.HandConfig.thesis()
    cfg.motor.cogging_amplitude = 0.0
    cfg.motor.coulomb_friction = 0.0
    cfg.motor.static_friction = 0.0
    # Ideal current sensing: a sense offset would make "zero current" a small real torque.
    on = SimBackend(cfg, 0, sensor_noise=False)
    off = SimBackend(cfg, 0, finger_attached=False, sensor_noise=False)
    for be in (on, off):
        be.port(0).set_idle()
        be.step(200)
    assert np.linalg.norm(off.state(0).theta_true - qh.sim.DEFAULT_POSE) < 1e-6
    assert np.linalg.norm(on.state(0).theta_true - qh.sim.DEFAULT_POSE) > 1e-3


def test_locked_rotors_hold_still_under_current() -> None:
    be = SimBackend(qh.HandConfig.thesis(), 0, hold="locked", finger_attached=False)
    be.step(1)
    th = be.state(0).theta_true.copy()
    be.port(0).set_joint_impedance(th + [0.0, 0.5], pair(1.0), pair(0.0))
    be.step(100)
    s = be.state(0)
    np.testing.assert_array_equal(s.theta_true, th)
    kt = be.sim.torque_constant
    # The dynamometer reads kt i_q minus cogging at the locked angle.
    np.testing.assert_allclose(s.shaft_torque, kt * s.i_q_true,
                               atol=be.config.motor.cogging_amplitude + 1e-9)


def test_sub_step_is_converged() -> None:
    # The default steps (currents every 100 us against L/R = 0.4 ms with the exact exponential,
    # mechanics every 200 us) against four times finer ones for both (mechanics every 25 us):
    # the same motion to a small fraction of the tracking error, so results do not depend on
    # the integrator.
    runs = {}
    for sub, ratio in ((2, 2), (8, 1)):
        be = SimBackend(qh.HandConfig.thesis(), 0, substeps=sub, mechanical_ratio=ratio,
                        sensor_noise=False)
        start = np.array([0.02, 0.06])
        be.place(0, _core.Finger2R().inverse(start))
        be.port(0).set_cartesian_impedance(start, pair(500), pair(2), INF2)
        be.port(0).follow(paths.circle((0.0, 0.06), 0.02, 0.0, 3.0, 1.5), pair(500), pair(2), INF2, False)
        be.start_recording(1500)
        be.step(1500)
        runs[sub] = be.stop_recording()
    err = {k: np.linalg.norm(r["left.x"] - r["left.x_desired"], axis=1) for k, r in runs.items()}
    # Stick-slip makes single instants sensitive: the finger moves in stick-slip steps along the
    # path, and whether a rotor breaks away a step sooner or later parts the two runs (by
    # 0.3 mm on average, after 0.8 s). Compare the error statistics the results use, and the
    # motion against what separates two stuck fingers: the tip force the motors' breakaway
    # and cogging hold (both motors, G^-T up to 2 n1, a 30 mm lever) over the stiffness.
    cfg = qh.HandConfig.thesis()
    hold = 2 * (cfg.motor.static_friction + cfg.motor.cogging_amplitude) * 2 * cfg.transmission.n1 / 0.03
    diff = np.linalg.norm(runs[2]["left.x_true"] - runs[8]["left.x_true"], axis=1).mean()
    assert diff < hold / 500.0
    assert err[2].mean() == pytest.approx(err[8].mean(), rel=0.03)
    assert err[2].max() == pytest.approx(err[8].max(), rel=0.03)


def _locked_at(current: float) -> SimBackend:
    """Rotors on the dynamometer, both asked for ``current`` (A) of i_q."""
    be = SimBackend(qh.HandConfig.thesis(), 0, hold="locked", finger_attached=False)
    be.step(1)
    kt = be.sim.torque_constant
    tr = _core.Transmission(be.config.transmission.n1, be.config.transmission.n2)
    tau = tr.joint_torques(np.array([kt * current, kt * current]))
    be.port(0).set_joint_impedance(be.state(0).theta + tau, pair(1.0), pair(0.0))
    return be


def test_windings_heat_and_the_estimate_trails_the_copper() -> None:
    # 6 A held for 100 s: the true winding heats as C dT/dt = 3/2 R(T) i^2 - (T - T_amb)/R_th
    # with copper's R(T); the controller's estimate uses the nominal R, so it rises less, by at
    # most the resistance rise.
    be = _locked_at(6.0)
    be.step(100_000)
    s = be.state(0)
    m = be.config.motor
    rise_true = s.temperature_true - m.ambient_temperature
    rise_est = s.temperature - m.ambient_temperature
    tau_th = m.thermal_resistance * m.thermal_capacitance
    p0 = 1.5 * m.phase_resistance * 6.0 ** 2
    first_order = p0 * m.thermal_resistance * (1 - np.exp(-100.0 / tau_th))
    np.testing.assert_allclose(rise_est, first_order, rtol=0.03)  # the estimator's own model
    assert np.all(rise_true > rise_est)
    assert np.all(rise_true < rise_est * (1 + 0.00393 * rise_true) * 1.03)


def test_thermal_derating_keeps_a_stall_below_the_fault() -> None:
    # At motor.max_current the estimate would pass 80 C after ~2.6 min; the derating
    # (tests/python/backends/test_thermal.py) holds it below, so the fault never latches while
    # the copper, hotter than the estimate (tempco), still stays under the limit + 5 K.
    be = _locked_at(8.0)
    for _ in range(40):
        be.step(5000)
        assert not be.state(0).faults
    s = be.state(0)
    assert s.temperature.max() < be.config.motor.max_temperature
    assert s.temperature_true.max() > be.config.motor.max_temperature - 10.0  # really hot
    assert s.current_limited


# ---- the fingers are the firmware application ---------------------------------------------

def test_impedance_rate_is_a_live_register_of_the_app() -> None:
    # SetParam control.impedance_rate = 500 Hz on both fingers: the period doubles, the rows
    # come every 2 ms, the hand's description follows, and the velocity estimate divides by
    # the new period (its mean matches the true joint velocity, not twice it).
    with qh.Hand.simulated(gravity=False) as hand:
        for f in hand.fingers:
            assert f.set_param("control.impedance_rate", 500.0) == 500.0
            assert f.get_param("control.impedance_rate") == 500.0
        assert hand.period == pytest.approx(2e-3, rel=1e-12)
        assert hand.config.control.impedance_rate == 500.0
        theta = hand.left.state.theta.copy()
        hand.left.joint_impedance(theta + [0.4, 0.0], 0.3, 0.02)
        with hand.record() as rec:
            hand.run(0.4)
    d = rec.data
    assert d["t"].shape == (200,)
    np.testing.assert_allclose(np.diff(d["t"]), 2e-3, rtol=1e-9)
    est, true = d["left.theta_dot"][:, 0], d["left.theta_dot_true"][:, 0]
    assert np.abs(true).max() > 0.3  # rad/s: a real swing
    # The estimate trails the truth by its low-pass (control.velocity_filter, 2 ms) and one
    # period: over the run their means agree to that lag times the mean acceleration.
    lag = hand.config.control.velocity_filter + 2e-3
    assert abs(est.mean() - true.mean()) < lag * np.abs(np.diff(true)).sum() / 0.4 + 0.01


def test_watchdog_trips_with_the_heartbeat_off_and_faults_clear() -> None:
    with qh.Hand.simulated() as hand:
        timeout = hand.config.control.watchdog_timeout
        hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        hand.run(2 * timeout)  # heartbeat on: fed every period
        assert hand.left.faults == []
        hand.set_heartbeat(False)
        hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        t_cmd = hand.t
        with hand.record() as rec:
            with pytest.raises(qh.FingerFaultError, match="left finger .*watchdog"):
                hand.run(timeout + 0.05)
        trip = np.flatnonzero(rec.data["left.faults"].astype(int) & _core.FAULTS["watchdog"]["bit"])
        assert trip.size
        assert timeout <= rec.data["t"][trip[0]] - t_cmd <= timeout + hand.period + 1e-9
        assert rec.data["left.safe_state"][-1] == 1.0
        assert hand.left.faults == ["watchdog"]
        assert hand.right.faults == []  # idle: nothing to guard
        with pytest.raises(CommandRefusedError, match="watchdog.*clear_faults"):
            hand.left.cartesian_impedance([0.0, 0.07], 100, 1)
        hand.set_heartbeat(True)
        hand.left.clear_faults()
        hand.left.cartesian_impedance([0.0, 0.07], 100, 1)
        hand.run(0.01)
        assert hand.left.faults == [] and hand.left.state.mode == 2


def test_refusals_raise_command_refused_with_the_reason() -> None:
    with qh.Hand.simulated() as hand:
        with pytest.raises(CommandRefusedError, match="cartesian_impedance.*unreachable"):
            hand.left.cartesian_impedance([0.0, 0.2], 100, 1)  # beyond l1 + l2 = 0.1 m
        hand.left.joint_impedance(hand.left.state.theta, 0.5, 0.01)
        with pytest.raises(CommandRefusedError, match="set_param.*wrong_mode.*idle"):
            hand.left.set_param("control.safe_damping", 0.05)
        hand.left.idle()
        with pytest.raises(CommandRefusedError, match="set_param"):
            hand.left.set_param("control.safe_damping", -1.0)  # the field's rule: >= 0
        assert hand.left.get_param("control.safe_damping") == pytest.approx(0.02)
        assert issubclass(CommandRefusedError, ValueError)


def test_a_path_longer_than_the_ring_plays_through_the_feeder() -> None:
    # 50 lines (the ring holds 8) along y = 7 cm at 10 mm/s: every knot is reached at its time,
    # and the tip tracks within what the spring must spend on the motor losses and the damper.
    cfg = qh.HandConfig.thesis()
    k, b, v = 500.0, 3.0, 0.01
    with qh.Hand.simulated(gravity=False) as hand:
        start = np.array([-0.01, 0.07])
        hand.left.place(_core.Finger2R.from_config(cfg).inverse(start))
        hand.left.cartesian_impedance(start, k, b)
        hand.step()
        knots = np.c_[np.linspace(-0.01, 0.01, 51)[1:], np.full(50, 0.07)]
        seconds = hand.left.follow(paths.polyline(knots, 0.0004 / v), k, b)
        assert seconds == pytest.approx(2.0)
        assert hand.backend.sim.path_pending(0) == 42
        with hand.record() as rec:
            hand.run(seconds + 0.05)
        assert hand.backend.sim.path_pending(0) == 0
    d = rec.data
    per = int(round(0.04 / hand.period))
    np.testing.assert_allclose(d["left.x_desired"][per - 1::per][:50], knots, atol=2e-6)
    assert d["left.trajectory_running"][-1] == 0.0
    loss = 2 * (cfg.motor.cogging_amplitude + cfg.motor.static_friction) * 2 * cfg.transmission.n1
    lever = 0.03  # m: shortest lever of the joints about the tip here (as above)
    err = np.linalg.norm(d["left.x"] - d["left.x_desired"], axis=1)
    assert err.max() < (loss / lever + b * v) / k + 1e-4


def test_place_is_homing_and_truth_is_offered() -> None:
    with qh.Hand.simulated() as hand:
        assert hand.kind == "internal"
        assert hand.capabilities == {"place", "truth", "external_force", "calibrate"}
        hand.right.place([1.2, 0.4])
        hand.step()
        np.testing.assert_allclose(hand.right.state.theta, [1.2, 0.4], atol=1e-3)
        np.testing.assert_allclose(hand.right.state.theta_true, [1.2, 0.4], atol=1e-3)
        assert hand.right.state.backend == "internal"


def test_a_joint_past_its_limit_trips_the_active_finger_into_the_safe_state() -> None:
    cfg = qh.HandConfig.thesis()
    beyond = [cfg.finger.theta1_max + _core.JOINT_LIMIT_MARGIN + 0.05, 0.5]
    with qh.Hand.simulated(finger_attached=False) as hand:  # motors only: no stop pushes back
        hand.left.place(beyond)
        hand.run(0.01)
        assert hand.left.faults == []  # idle: nothing moves, nothing trips
        with pytest.raises(CommandRefusedError, match="joint_limit .*theta_d lies more than"):
            hand.left.joint_impedance(beyond, 0.2, 0.01)  # a target past the trip margin
        inside = [cfg.finger.theta1_max - 0.1, 0.5]
        hand.left.joint_impedance(inside, 0.2, 0.01)  # accepted; the finger is still beyond
        with pytest.raises(qh.FingerFaultError, match="^left finger latched .*joint_limit"):
            hand.step()
        st = hand.left.state
        assert st.fault_names == ["joint_limit"] and st.safe_state == 1.0
        with pytest.raises(CommandRefusedError, match="joint_limit"):
            hand.left.joint_impedance(beyond, 0.2, 0.01)
        hand.left.clear_faults()
        hand.left.idle()
        hand.step()  # the report shows it from the next tick on (idle: no trip again)
        assert hand.left.faults == []


@pytest.mark.parametrize("rate", [700.0, 1500.0, 3000.0])
def test_the_plant_runs_whole_sub_steps_at_any_impedance_rate(rate):
    """Rates whose FOC period is no multiple of the start's sub-step (1500 Hz: 133 us against
    200 us) re-time the plant's sub-steps: simulated time, the rows and the motion all follow
    the firmware's period (until this held, time ran at the sub-step the plant started with)."""
    hand = qh.Hand.simulated()
    hand.left.set_param("control.impedance_rate", rate)
    hand.left.joint_impedance([1.7, 0.7], stiffness=0.2, damping=0.01)
    t0 = hand.t
    with hand.record() as rec:
        hand.run(0.2)
    d = rec.data
    assert hand.t - t0 == pytest.approx(0.2, abs=1.0 / rate)
    assert np.median(np.diff(d["t"])) == pytest.approx(1.0 / rate, rel=1e-6)
    # The truth agrees with the encoders over the run (one motor count, through G: 2e-4 rad).
    np.testing.assert_allclose(d["left.theta"][-1], d["left.theta_true"][-1], atol=5e-4)
