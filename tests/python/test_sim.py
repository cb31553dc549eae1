"""The internal simulated hand (qddhand.sim over _core.HandSim / _core.FingerDrive): determinism,
recordings, input checking, divergence reporting and the physics the results rely on, with
tolerances from the model's own parameters (friction, cogging, contact stiffness)."""

from __future__ import annotations

import numpy as np
import pytest

import qddhand as qh
from qddhand import _core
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
    np.testing.assert_allclose(d["left.x_desired"][-1], [0.0, 0.065])


def test_recording_longer_than_one_buffer_is_seamless() -> None:
    be = SimBackend(qh.HandConfig.thesis(), 0)
    be.start_recording(100)  # small first chunk: the backend must chain buffers
    for _ in range(5):
        be.step(70)
    d = be.stop_recording()
    assert d["t"].shape == (350,)
    np.testing.assert_allclose(np.diff(d["t"]), be.period, rtol=1e-9)


def test_trajectory_is_followed_period_by_period_in_cpp() -> None:
    be = SimBackend(qh.HandConfig.thesis(), 0)
    path = np.c_[np.linspace(-0.01, 0.01, 300), np.full(300, 0.07)]
    be.set_cartesian_impedance(0, path[0], pair(400), pair(2), INF2)
    be.set_trajectory(0, path)
    be.start_recording(300)
    be.step(300)
    d = be.stop_recording()
    np.testing.assert_allclose(d["left.x_desired"], path)
    assert be.sim.trajectory_remaining(0) == 0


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
        be.set_joint_angles("middle", [1.0, 0.5])
    with pytest.raises(ValueError, match="x_d"):
        be.set_trajectory(0, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="normal"):
        be.set_surface(0, [0.0, 0.07], [0.0, 0.0])
    with pytest.raises(ValueError, match="theta"):
        be.set_joint_angles(0, [np.nan, 0.0])
    with pytest.raises(ValueError, match="hold"):
        SimBackend(cfg, 0, hold="clamped")


def test_divergence_stops_the_run_and_names_the_cause() -> None:
    cfg = qh.HandConfig.thesis()
    cfg.contact.stiffness = 1e9  # far too stiff for the 100 us sub-step
    cfg.contact.damping = 0.0
    be = SimBackend(cfg, 0, surface={"left": ((0.0, 0.075), (0.0, -1.0))})
    be.set_joint_angles(0, _core.Finger2R().inverse([0.0, 0.074]))
    be.set_cartesian_impedance(0, np.array([0.0, 0.09]), pair(300), pair(2), INF2)
    with pytest.raises(SimulationDiverged, match="contact.stiffness"):
        be.step(3000)


def test_contact_force_balances_the_commanded_force_at_rest() -> None:
    # Pressing a surface at rest: the surface's force equals the impedance force, to within the
    # loss torques of the motors seen at the tip (cogging + Coulomb of both motors).
    cfg = qh.HandConfig.thesis()
    be = SimBackend(cfg, 1, gravity=False, surface={"left": ((0.0, 0.075), (0.0, -1.0))})
    be.set_joint_angles(0, _core.Finger2R().inverse([0.0, 0.073]))
    be.set_cartesian_impedance(0, np.array([0.0, 0.095]), pair(200), pair(2), INF2)
    be.step(800)
    be.start_recording(200)
    be.step(200)
    d = be.stop_recording()
    f_cmd = d["left.force"].mean(axis=0)
    f_surf = d["left.contact_force"].mean(axis=0)
    assert f_cmd[1] > 3.5  # 2 cm into the surface at 200 N/m: ~4 N
    loss = 2 * (cfg.motor.cogging_amplitude + cfg.motor.coulomb_friction)  # N m per motor pair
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
    # Ideal current sensing: a sense offset would make "zero current" a small real torque.
    on = SimBackend(cfg, 0, sensor_noise=False)
    off = SimBackend(cfg, 0, finger_attached=False, sensor_noise=False)
    for be in (on, off):
        be.set_idle(0)
        be.step(200)
    assert np.linalg.norm(off.state(0)["theta_true"] - qh.sim.DEFAULT_POSE) < 1e-6
    assert np.linalg.norm(on.state(0)["theta_true"] - qh.sim.DEFAULT_POSE) > 1e-3


def test_locked_rotors_hold_still_under_current() -> None:
    be = SimBackend(qh.HandConfig.thesis(), 0, hold="locked", finger_attached=False)
    be.step(1)
    th = be.state(0)["theta_true"].copy()
    be.set_joint_impedance(0, th + [0.0, 0.5], pair(1.0), pair(0.0))
    be.step(100)
    s = be.state(0)
    np.testing.assert_array_equal(s["theta_true"], th)
    kt = be.sim.torque_constant
    # The dynamometer reads kt i_q minus cogging at the locked angle.
    np.testing.assert_allclose(s["shaft_torque"], kt * s["i_q_true"],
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
        t = np.arange(1500) * 1e-3
        path = np.c_[0.02 * np.cos(2 * t), 0.02 * np.sin(2 * t) + 0.06]
        be.set_joint_angles(0, _core.Finger2R().inverse(path[0]))
        be.set_cartesian_impedance(0, path[0], pair(500), pair(2), INF2)
        be.set_trajectory(0, path)
        be.start_recording(1500)
        be.step(1500)
        runs[sub] = be.stop_recording()
    err = {k: np.linalg.norm(r["left.x"] - r["left.x_desired"], axis=1) for k, r in runs.items()}
    # Stick-slip makes single instants sensitive, so compare the motion on average and the
    # error statistics the results use.
    diff = np.linalg.norm(runs[2]["left.x_true"] - runs[8]["left.x_true"], axis=1).mean()
    assert diff < 0.1 * err[8].mean()
    assert err[2].mean() == pytest.approx(err[8].mean(), rel=0.03)
    assert err[2].max() == pytest.approx(err[8].max(), rel=0.03)


def _locked_at(current: float) -> SimBackend:
    """Rotors on the dynamometer, both asked for ``current`` (A) of i_q."""
    be = SimBackend(qh.HandConfig.thesis(), 0, hold="locked", finger_attached=False)
    be.step(1)
    kt = be.sim.torque_constant
    tr = _core.Transmission(be.config.transmission.n1, be.config.transmission.n2)
    tau = tr.joint_torques(np.array([kt * current, kt * current]))
    be.set_joint_impedance(0, be.state(0)["theta"] + tau, pair(1.0), pair(0.0))
    return be


def test_windings_heat_and_the_estimate_trails_the_copper() -> None:
    # 6 A held for 100 s: the true winding heats as C dT/dt = 3/2 R(T) i^2 - (T - T_amb)/R_th
    # with copper's R(T); the controller's estimate uses the nominal R, so it rises less, by at
    # most the resistance rise.
    be = _locked_at(6.0)
    be.step(100_000)
    s = be.state(0)
    m = be.config.motor
    rise_true = s["temperature_true"] - m.ambient_temperature
    rise_est = s["temperature"] - m.ambient_temperature
    tau_th = m.thermal_resistance * m.thermal_capacitance
    p0 = 1.5 * m.phase_resistance * 6.0 ** 2
    first_order = p0 * m.thermal_resistance * (1 - np.exp(-100.0 / tau_th))
    np.testing.assert_allclose(rise_est, first_order, rtol=0.03)  # the estimator's own model
    assert np.all(rise_true > rise_est)
    assert np.all(rise_true < rise_est * (1 + 0.00393 * rise_true) * 1.03)


def test_thermal_protection_latches_and_cuts_the_current() -> None:
    be = _locked_at(8.0)  # at motor.max_current: the estimate passes 80 C after ~2.6 min
    for _ in range(40):
        be.step(5000)
        if be.state(0)["faults"]:
            break
    s = be.state(0)
    assert s["faults"] & _core.FAULT_OVER_TEMPERATURE
    assert s["temperature_true"].max() > be.config.motor.max_temperature - 5.0  # really hot
    be.step(50)
    np.testing.assert_allclose(be.state(0)["i_q_true"], 0.0, atol=0.1)  # offsets only


def test_hand_sim_is_the_firmware_loop_over_the_plant() -> None:
    # The same loop by hand -- the firmware's FingerController ticking on a FingerPlant's raw
    # readings -- reproduces HandSim bit for bit: HandSim adds no control of its own.
    cfg = qh.HandConfig.thesis()
    seed, theta0 = 4, np.array([1.3, 0.9])
    hand = _core.HandSim(cfg, seed)
    hand.set_joint_angles(0, theta0)
    hand.cartesian_impedance(0, [0.01, 0.075], 300.0, 2.0)
    hand.run(200)

    plant = _core.FingerPlant(cfg, "left", 2 * seed)  # HandSim seeds the left plant 2 * seed
    plant.set_joint_angles(theta0)
    ctrl = _core.FingerController(cfg)
    ctrl.set_encoder_reference(plant.encoder_raw, plant.q)  # homing, as HandSim does
    ctrl.cartesian_impedance([0.01, 0.075], 300.0, 2.0)
    for _ in range(200 * int(cfg.control.foc_ratio)):
        raw, currents = plant.sense()
        plant.apply(ctrl.tick(raw, currents))
        plant.advance(plant.foc_period)
    np.testing.assert_array_equal(plant.theta, hand.state(0)["theta_true"])
    np.testing.assert_array_equal(ctrl.state["i_q"], hand.state(0)["i_q"])
    with pytest.raises(ValueError, match="duties"):
        plant.apply(np.full((2, 3), 1.5))
