"""The plant against closed forms and against the MuJoCo world on the same parameters.

The electrics (the RL step, the shorted winding's d-q currents and power balance, the sub-step's
mean torque) and stick-slip friction are checked in C++ (tests/cpp/plant/test_physics.cpp,
tests/cpp/plant/test_plant.cpp). Here: static deflection F/K under the firmware's Cartesian spring with
the losses off, at three stiffnesses; and the internal plant against the MuJoCo world -- the same
firmware, the same motors, two integrators of the same link model -- on one free swing and one
Cartesian circle, with the losses off so that what differs is the mechanics alone. The swing
shows most of their gap to be the world's 1 ms physics step; what remains at equal steps is
recorded as a strict xfail with its measured size.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import qddhand as qh
from qddhand import paths

START = np.array([np.pi / 2, np.pi / 4])  # rad
#: Where the free swing starts (rad): the fingertips apart. At START they lie 16 mm apart, two
#: 8 mm tip spheres: in the MuJoCo world a swinging tip strikes the other finger's.
SWING_START = np.array([1.2, 0.5])


def _lossless() -> qh.HandConfig:
    """No friction, cogging or sensor error: springs, inertia and the electrics are left."""
    cfg = qh.HandConfig.thesis()
    cfg.motor.coulomb_friction = 0.0
    cfg.motor.static_friction = 0.0
    cfg.motor.viscous_friction = 0.0
    cfg.motor.cogging_amplitude = 0.0
    cfg.finger.joint_friction = 0.0
    cfg.driver.current_noise = 0.0
    cfg.driver.current_offset = 0.0
    return cfg


def _open(world: str, cfg: qh.HandConfig, theta0: np.ndarray = START, **world_options) -> qh.Hand:
    """The internal plant without sensor error, or the MuJoCo world ("mujoco-stick": with the
    motors' dry friction in the world, MujocoBackend's motor_friction="stick"); gravity off."""
    if world == "mujoco-stick":
        world, world_options = "mujoco", dict(world_options, motor_friction="stick")
    if world == "mujoco":
        pytest.importorskip("mujoco")
        return qh.Hand.simulated(cfg, world="mujoco", gravity=0.0, theta0=theta0, **world_options)
    return qh.Hand.simulated(cfg, gravity=False, theta0=theta0, sensor_noise=False)


def _quantisation_force(cfg: qh.HandConfig, theta: np.ndarray) -> np.ndarray:
    """Per-axis bound (N) of the tip force from the current sensing's quantisation: without
    noise to dither it, the current loop settles with its measured i_q on an ADC level, so the
    true i_q may be off by up to half a step (adc_range / (2^bits - 1) / sense_gain / 2 =
    10 mA here) in each motor; through G^-T and J^-T to the tip."""
    lsb = cfg.driver.adc_range / (2 ** cfg.driver.adc_bits - 1) / cfg.driver.current_sense_gain
    kt = 60 / (2 * math.pi * cfg.motor.kv)
    tr = qh.core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    jac = np.asarray(qh.core.Finger2R(cfg.finger.l1, cfg.finger.l2).jacobian(theta))
    m = np.linalg.inv(jac.T) @ np.asarray(tr.G_inv).T  # tip force per motor torque
    return np.abs(m) @ np.full(2, 0.5 * lsb * kt)


@pytest.mark.parametrize("k", [100.0, 400.0, 1600.0])
def test_static_deflection_is_force_over_stiffness(k: float) -> None:
    # An external tip force F against the Cartesian spring K, losses off: x - x_d = F / K, to
    # within the current sensing's quantisation over K (above) and the encoder's resolution at
    # the tip (2 pi / 16384 at a motor through G and J: < 10 um).
    cfg = _lossless()
    hand = _open("internal", cfg)
    x_d = np.asarray(hand.left.state.x)
    hand.left.cartesian_impedance(x_d, stiffness=k, damping=2.0)
    f = np.array([0.6, -0.4])  # N
    hand.backend.set_external_force(0, f)
    hand.run(1.5)
    with hand.record() as rec:
        hand.run(0.2)
    disp = rec.data["left.x_true"].mean(axis=0) - x_d
    tol = _quantisation_force(cfg, np.asarray(hand.left.state.theta)) / k + 1e-5
    np.testing.assert_array_less(np.abs(disp - f / k), tol)
    assert np.all(tol < 0.5 * np.abs(f / k))  # the bound leaves the deflection meaningful
    hand.close()


def _run_both(cfg: qh.HandConfig, command, seconds: float, theta0: np.ndarray = START,
              **world_options) -> dict:
    """Time, joint angles and tip position (true, finger frame) over `seconds` after
    `command(hand)`, on the internal plant and in the MuJoCo world; the world's rows are
    interpolated to the plant's stamps (each backend stamps its rows its own way)."""
    out = {}
    for world in ("internal", "mujoco"):
        hand = _open(world, cfg, theta0, **(world_options if world == "mujoco" else {}))
        t0 = hand.t
        command(hand)
        with hand.record() as rec:
            hand.run(seconds)
        out[world] = {k: np.asarray(rec.data[k if k == "t" else f"left.{k}"], dtype=float)
                      for k in ("t", "theta_true", "x_true")}
        out[world]["t"] = out[world]["t"] - t0
        hand.close()
    a, b = out["internal"], out["mujoco"]
    keep = (a["t"] >= b["t"][0]) & (a["t"] <= b["t"][-1])
    a = {k: v[keep] for k, v in a.items()}
    b = {k: (np.column_stack([np.interp(a["t"], b["t"], v[:, j]) for j in range(v.shape[1])])
             if v.ndim == 2 else a["t"]) for k, v in b.items()}
    return {"internal": a, "mujoco": b}


def _circle(hand: qh.Hand) -> None:
    """One 1 cm circle in 1 s through the tip's position, at k = 400 N/m, b = 3 N s/m."""
    x0 = np.asarray(hand.left.state.x)
    inward = -x0 / np.linalg.norm(x0)
    a0 = math.atan2(-inward[1], -inward[0])
    hand.left.cartesian_impedance(x0, stiffness=400.0, damping=3.0)
    hand.left.follow(paths.circle(x0 + 0.01 * inward, 0.01, a0, a0 + 2 * math.pi, 1.0),
                     stiffness=400.0, damping=3.0)


def test_plant_and_world_follow_the_same_circle() -> None:
    # Losses off, the same firmware and motors: the tips agree within 1 % of the motion (the
    # circle's 2 cm). Not in the first 0.1 s: the path starts with a velocity step, and the
    # world holds the motors' torque over its 1 ms step while the plant updates it every
    # 200 us, which parts them by 0.5 mm during that acceleration (measured), then rejoins.
    r = _run_both(_lossless(), _circle, 1.0)
    a, b = r["internal"], r["mujoco"]
    motion = np.ptp(a["x_true"], axis=0).max()
    assert motion > 0.019  # it ran the circle
    later = a["t"] > 0.1
    diff = np.linalg.norm(a["x_true"] - b["x_true"], axis=1)
    assert diff[later].max() < 0.01 * motion, diff[later].max()


def _swing(hand: qh.Hand) -> None:
    """A lossless joint spring (0.5 N m/rad: 0.1 N m at release, ~0.7 A per motor, far above
    the 20 mA current resolution) released 0.2 rad from its set point, from SWING_START."""
    hand.left.joint_impedance(SWING_START + np.array([0.2, -0.2]), stiffness=0.5, damping=0.0)


def _swing_gap(**world_options) -> np.ndarray:
    """Per joint: the largest plant-world difference over 1 s, as a fraction of the swing."""
    r = _run_both(_lossless(), _swing, 1.0, SWING_START, **world_options)
    a, b = r["internal"]["theta_true"], r["mujoco"]["theta_true"]
    swing_range = np.ptp(a, axis=0)
    assert np.all(swing_range > 0.3)
    return np.abs(a - b).max(axis=0) / swing_range


def test_plant_and_world_swing_gap_is_the_world_s_step() -> None:
    # The world's default physics step is 1 ms (5 FOC periods): MuJoCo integrates each held
    # torque over it by semi-implicit Euler, an error in a spring's swing that grows like
    # omega^2 h t (32 rad/s here). At the plant's 200 us the two must come much closer: at least
    # halve the gap (measured: 5 / 11 % at 1 ms, 1.8 / 1.6 % at 200 us).
    coarse = _swing_gap()
    fine = _swing_gap(foc_periods_per_step=1)
    assert np.all(fine < 0.5 * coarse), (coarse, fine)


@pytest.mark.xfail(strict=True, reason=(
    "with the world at the plant's 200 us step, the free swing still departs from the plant's "
    "by 1.8 % (theta1) and 1.6 % (theta2) of the motion within 1 s (the plant itself moves by "
    "0.8 / 1.4 % at 4x finer steps; MuJoCo's mass matrix of the finger equals the plant's "
    "M + G^-T J_r G^-1 to 4 digits): the world's explicit coupling of the drive (its torque and "
    "the motors' speed held over each step) is not yet within 1 %; it belongs to the "
    "one-contract issue"))
def test_plant_and_world_swing_alike() -> None:
    # Two integrators of one link model at one step (200 us) agree within 1 % of the swing;
    # the step's phase error (omega^3 h^2 t / 24 at 32 rad/s, 5e-5 rad) is far below that.
    np.testing.assert_array_less(_swing_gap(foc_periods_per_step=1), 0.01)


def test_one_electrical_step_per_foc_period_is_exact() -> None:
    """The currents' integrator is the closed form for the FOC period's held PWM voltage at the
    mechanics' constant speed (cpp/src/plant/motor_model.hpp), so splitting a period into 4
    sub-steps at that speed changes nothing but rounding: a step, a circle segment and a press
    on a stiff surface (stick-slip at the tip) agree between substeps = 1 (the default) and 4 to
    1e-9 of their motion. (A bound on a gap of rounding: the runs agree to about 1e-15 m.)"""
    def run(substeps: int):
        hand = qh.Hand.simulated(substeps=substeps, mechanical_ratio=substeps,
                                 surface=((0.0, 0.062), (0.0, 1.0)))
        hand.left.cartesian_impedance([0.01, 0.06], stiffness=500.0, damping=3.0)
        hand.right.follow(paths.circle([0.0, 0.08], 0.01, 0.0, 2 * math.pi, 0.3),
                          stiffness=800.0, damping=3.0)
        with hand.record() as rec:
            hand.run(0.4)
        return rec.data

    one, four = run(1), run(4)
    for col in ("left.x_true", "right.x_true", "left.i_q_true", "right.i_q_true",
                "left.contact_force"):
        scale = np.ptp(one[col], axis=0).max()
        np.testing.assert_allclose(four[col], one[col], rtol=0, atol=1e-9 * scale, err_msg=col)


@pytest.mark.parametrize("world", ["internal", "mujoco-stick"])
def test_a_motor_below_its_breakaway_stays_at_rest(world: str) -> None:
    """Stick-slip at the rotors: motor torques of 0.8 x the friction level that holds (the
    plant: motor.static_friction; the world with motor_friction="stick": MuJoCo's dry friction
    at motor.coulomb_friction, its only level) leave the rotors where they are -- within 3
    encoder counts in a second (MuJoCo's soft constraint creeps, about 1e-4 of the load's
    acceleration, model.MOTOR_FRICTION_TIMECONST) -- and 1.5 x the sliding friction turns them
    (over 1 rad). The world's default regularised law creeps instead (0.02 rad/s at 90 %).""" 
    cfg = qh.HandConfig.thesis()
    cfg.motor.cogging_amplitude = 0.0  # the cogging ripple would add its own holding torque
    kt = cfg.torque_constant
    hold = cfg.motor.static_friction if world == "internal" else cfg.motor.coulomb_friction
    count = 2 * math.pi / cfg.encoder.counts_per_rev
    for frac, base in ((0.8, hold), (1.5, cfg.motor.coulomb_friction)):
        hand = _open(world, cfg)
        hand.left.motor_currents(np.full(2, frac * base / kt))
        hand.run(0.2)
        q0 = np.asarray(hand.left.state.q)
        hand.run(1.0)
        moved = np.abs(np.asarray(hand.left.state.q) - q0)
        hand.close()
        if frac < 1:
            assert np.all(moved <= 3 * count), (world, moved / count)
            if world == "mujoco-stick":  # the same load with the default law: it creeps away
                loose = _open("mujoco", cfg)
                loose.left.motor_currents(np.full(2, frac * base / kt))
                loose.run(0.2)
                q1 = np.asarray(loose.left.state.q)
                loose.run(1.0)
                assert np.all(np.abs(np.asarray(loose.left.state.q) - q1) > 10 * count)
                loose.close()
        else:
            assert np.all(moved > 1.0), (world, moved)
