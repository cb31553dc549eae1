"""Calibration against a hidden truth (docs/calibration.md): the simulated and the virtual hand
run the firmware's own calibration on a plant that differs from the description it is told."""

import math
import random

import numpy as np
import pytest

import qddhand as qh
from qddhand import _core
from qddhand.virtual import VirtualHand

# The bound on the recovered electrical offset: 2 electrical degrees.
OFFSET_TOL = math.radians(2.0)
# The joint zero comes from homing against the lower stops: the plant's stops are springs of
# 50 N m/rad (PlantOptions::limit_stiffness), pressed by homing_torque 0.05 N m plus the
# finger's weight (~0.012 N m at the joint), so each joint rests ~1.3 mrad inside its limit;
# plus an encoder count at the motor (2 pi / 16384 / n1 = 0.15 mrad at the joint).
JOINT_ZERO_TOL = 2.5e-3


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def random_truth(rng, direction, kt_scale):
    t = qh.HandTruth()
    for side in ("left", "right"):
        for m in (0, 1):
            t.set(side, m, "electrical_offset", rng.uniform(-math.pi, math.pi))
            t.set(side, m, "encoder_direction", direction if m == 0 else -direction)
            t.set(side, m, "kt_scale", kt_scale)
            t.set(side, m, "sense_offset_a", rng.uniform(-0.1, 0.1))
    return t


def check_found(result, truth):
    for f in result.fingers:
        assert f.state == "done" and f.stored, f
        for m, mc in enumerate(f.motors):
            true_off = truth.get(f.finger, m, "electrical_offset")
            assert mc.direction == truth.get(f.finger, m, "encoder_direction"), (f.finger, m)
            assert abs(wrap(mc.electrical_offset - true_off)) < OFFSET_TOL, (f.finger, m, mc)
            # The pole-pair check: within the analysis's 10 % tolerance of motor.pole_pairs.
            assert abs(mc.pole_pairs - 7) < 0.7


def test_the_default_truth_is_the_description_bit_for_bit():
    cfg = qh.HandConfig.thesis()
    plain = _core.HandSim(cfg, 3)
    nominal = _core.HandSim(cfg, 3, truth=_core.HandTruth(cfg))
    for h in (plain, nominal):
        h.finger_port(0).set_joint_impedance([1.2, 0.6], [0.5, 0.5], [0.01, 0.01])
        h.finger_port(1).set_cartesian_impedance([0.0, 0.07], [300.0, 300.0], [3.0, 3.0])
        h.run(300)
    for s in (0, 1):
        a, b = plain.state(s), nominal.state(s)
        assert np.array_equal(a.theta_true, b.theta_true) and np.array_equal(a.i_q, b.i_q)


@pytest.mark.parametrize("case", range(10))
def test_recovers_hidden_offsets_and_directions_on_the_simulated_hand(case):
    # Five random offsets for each direction, kt 15 % off either way (the spread).
    rng = random.Random(case)
    truth = random_truth(rng, direction=1 if case < 5 else -1,
                         kt_scale=1.15 if case % 2 else 0.85)
    with qh.Hand.simulated(truth=truth, seed=case) as hand:
        result = hand.calibrate()
        check_found(result, truth)
        for f in hand.fingers:  # the joint zero: against both lower stops
            st = f.state
            assert np.max(np.abs(st.theta - st.theta_true)) < JOINT_ZERO_TOL, st.theta
        # Calibrated, the finger holds a joint target (stiffness 0.5 N m/rad: friction and
        # cogging leave ~0.03 rad, docs/hand.md section 5).
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(1.5)
        assert np.max(np.abs(hand.left.state.theta_true - [1.2, 0.6])) < 0.05


def test_next_boot_uses_the_stored_record_and_a_damaged_one_is_ignored():
    truth = random_truth(random.Random(42), 1, 1.0)
    with qh.Hand.simulated(truth=truth) as hand:
        hand.calibrate()
        hand.left.place([1.0, 0.5])  # somewhere else, then power-cycled
        hand.backend.reboot("left")
        assert hand.backend.calibration(0)["state"] == "loaded"
        hand.step()
        st = hand.left.state
        # From the stored joint zero, not from the homing-pose guess (1.571, 0.785).
        assert np.max(np.abs(st.theta - st.theta_true)) < JOINT_ZERO_TOL
        sim = hand.backend.sim
        data = bytearray(sim.calibration_store(1))
        assert len(data) == 93  # kCalibrationRecordBytes
        data[10] ^= 0x01  # one flipped bit: the CRC refuses it
        sim.set_calibration_store(1, bytes(data))
        hand.backend.reboot("right")
        assert hand.backend.calibration(1)["state"] == "none"
        assert hand.backend.calibration(1)["applied_steps"] == 0


@pytest.mark.parametrize("fault, motor, words", [
    ("open_phase", 1, "motor 1"),     # phase c open: the rotor cannot follow a turning field
    ("encoder_stuck", 0, "motor 0 did not move"),
])
def test_a_calibration_that_cannot_converge_names_the_motor_and_applies_nothing(fault, motor,
                                                                                  words):
    truth = qh.HandTruth()
    truth.set("left", motor, fault, 3 if fault == "open_phase" else 1)
    truth.set("left", 0, "encoder_direction", -1)  # what a wrongly applied record would flip
    with qh.Hand.simulated(truth=truth) as hand:
        with pytest.raises(qh.CalibrationFailed, match=words) as err:
            hand.calibrate()
        assert err.value.finger == "left" and err.value.report.motor == motor
        rep = hand.backend.calibration(0)
        assert rep["state"] == "failed" and rep["applied_steps"] == 0  # never applied
        assert hand.left.state.mode == 0  # idle


def test_ctrl_c_aborts_the_run_and_leaves_the_fingers_idle(monkeypatch):
    with qh.Hand.simulated(truth=random_truth(random.Random(1), 1, 1.0)) as hand:
        step = hand.backend.step
        calls = {"n": 0}

        def interrupted(n):
            calls["n"] += 1
            if calls["n"] == 20:  # 1 s in: the first alignment sweep
                raise KeyboardInterrupt
            step(n)

        monkeypatch.setattr(hand.backend, "step", interrupted)
        with pytest.raises(KeyboardInterrupt):
            hand.calibrate()
        monkeypatch.undo()
        for s in (0, 1):
            rep = hand.backend.calibration(s)
            assert rep["state"] == "failed" and rep["error"] == 10  # kAborted
            assert rep["applied_steps"] == 0
        hand.step()
        assert hand.left.state.mode == 0 and abs(hand.left.state.iq_ref).max() == 0


def test_bad_arguments_are_refused():
    truth = qh.HandTruth()
    with pytest.raises(ValueError, match="kt_scale"):
        truth.set("left", 0, "kt_scale", -1.0)
    with pytest.raises(ValueError, match="encoder_direction"):
        truth.set("left", 0, "encoder_direction", 0.5)
    with pytest.raises(KeyError, match="no_such"):
        truth.set("left", 0, "no_such", 1.0)
    with pytest.raises(ValueError, match="motor"):
        truth.set("left", 2, "kt_scale", 1.0)
    with pytest.raises(ValueError, match=r"\[left.motor3\]"):
        qh.HandTruth.from_dict({"left": {"motor3": {"kt_scale": 1.0}}})
    with pytest.raises(TypeError, match="truth"):
        qh.Hand.simulated(truth=42)
    with qh.Hand.simulated() as hand:
        with pytest.raises(ValueError, match="steps"):
            hand.calibrate(steps=("wiggle",))
        with pytest.raises(ValueError, match="timeout"):
            hand.calibrate(timeout=-1)
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        with pytest.raises(qh.CommandRefusedError, match="calibrate"):
            hand.calibrate()  # only from idle


def test_truth_file_round_trip(tmp_path):
    path = tmp_path / "truth.toml"
    path.write_text("[plant.motor]\nkv = 330.0\n[right.motor1]\nelectrical_offset = -1.25\n"
                    "encoder_direction = -1\n")
    t = qh.HandTruth.from_toml(path)
    assert t.plant.motor.kv == 330.0 and t.get("right", 1, "electrical_offset") == -1.25
    assert t.to_dict() == {"right": {"motor1": {"electrical_offset": -1.25,
                                                "encoder_direction": -1.0}}}


def test_virtual_hand_recovers_the_truth_and_boots_calibrated(tmp_path):
    truth = random_truth(random.Random(7), -1, 1.15)
    store = tmp_path / "cal"
    # Five times real time: the run is ~9 s of hand time.
    with VirtualHand(truth=truth, calibration_file=store, realtime_factor=5) as vh:
        with vh.connect() as hand:
            check_found(hand.calibrate(), truth)
    assert (tmp_path / "cal.left").stat().st_size == 93
    # The next boot holds a pose, which the watchdog guards (a calibration is exempt from it):
    # in real time, as every other virtual-hand hold. Five times faster its 0.2 s of device time
    # would be 40 ms of wall time against the host's 20 ms heartbeat: one heartbeat more than
    # 20 ms late on a loaded host trips it (it did once at load average 10-20); in real time
    # the hold has the virtual hand's usual margin (README, "Known limitations").
    with VirtualHand(truth=truth, calibration_file=store) as vh:
        with vh.connect() as hand:
            assert hand.backend.calibration(0)["state"] == "loaded"
            hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
            hand.run(1.5)
            theta = vh.stats("left")["theta"]  # the plant's truth
            assert np.max(np.abs(theta - np.array([1.2, 0.6]))) < 0.05


def test_cli_calibrate_virtual_reports_a_failure_naming_the_motor(tmp_path, capsys):
    from qddhand.cli import main

    truth = tmp_path / "open.toml"
    truth.write_text("[right.motor0]\nopen_phase = 2\n")
    code = main(["calibrate", "--virtual", "--truth", str(truth), "--realtime-factor", "5",
                 "--steps", "sense_offset,align"])
    err = capsys.readouterr().err
    assert code == 1 and "right finger" in err and "motor 0" in err and "nothing applied" in err
    assert main(["calibrate", "LEFT_ONLY"]) == 2  # one port is no hand


def test_cogging_is_measured_and_compensating_it_halves_the_motors_only_circle_error():
    from qddhand.experiments import r4_cogging_compensation

    truth = qh.HandTruth()
    truth.set("left", 0, "cogging_phase", 2.0)
    truth.set("left", 1, "cogging_scale", 1.5)
    with qh.Hand.simulated(truth=truth) as hand:
        res = hand.calibrate(("sense_offset", "align", "cogging"))
    m = qh.HandConfig.thesis().motor
    kt = 60 / (2 * math.pi * m.kv)
    # The ripple's i_q amplitude is cogging / kt; the sweep sees it at 6 Hz against the rotor's
    # 28 Hz on the field, amplified by 1 / (1 - (6/28)^2) = 1.05, plus noise: within 15 %.
    for motor, scale in ((0, 1.0), (1, 1.5)):
        amp = math.hypot(*res.left.motors[motor].cogging)
        assert abs(amp / (scale * m.cogging_amplitude / kt) - 1) < 0.15, (motor, amp)
    r = r4_cogging_compensation(quick=True)
    # What compensation cannot remove is friction (0.002 N m against the 0.004 N m ripple)
    # and the estimate's few per cent: measured 2.19 -> 1.50 mm with the finger, 1.56 -> 0.76
    # mm motors only.
    assert r["circle_compensated_mean_error_m"] < 0.85 * r["circle_uncompensated_mean_error_m"]
    assert r["motors_only_compensated_mean_error_m"] < 0.6 * r["motors_only_uncompensated_mean_error_m"]


def test_a_truth_without_a_plant_takes_the_hands_description():
    """HandTruth() hides per-motor deviations only: the plant is the description the hand is
    given (a scale 10x stiffer than the thesis's contact must stay 10x stiffer under a truth),
    while a truth with a plant of its own keeps it."""
    cfg = qh.HandConfig.thesis()
    cfg.contact.stiffness = 2.0e5
    depth = {}
    for name, truth in (("none", None), ("default", qh.HandTruth()),
                        ("own", qh.HandTruth(qh.HandConfig.thesis()))):
        hand = qh.Hand.simulated(cfg, truth=truth, gravity=False)
        hand.backend.set_surface("left", (0.0, 0.07), (0.0, 1.0))
        hand.backend.place(0, qh.core.Finger2R.from_config(cfg).inverse([0.0, 0.071]))
        hand.left.cartesian_impedance([0.0, 0.06], stiffness=200.0, damping=2.0)  # 2 N into it
        hand.run(0.5)
        st = hand.left.state
        depth[name] = 0.07 - st.x_true[1]
        hand.close()
    # 2 N on 2e5 N/m: 10 um; on the thesis's 2e4 N/m: 100 um, ten times as deep (friction and
    # cogging take some of the 2 N: more than 5x is asked).
    assert depth["default"] == pytest.approx(depth["none"], rel=1e-6)
    assert depth["own"] > 5 * depth["none"]


def test_a_truth_files_plant_table_changes_the_hands_description(tmp_path):
    """A TOML [plant] table says where the plant differs from the hand it is given to: the
    rest of the plant is that hand's description (here its 10x stiffer scale), not the
    thesis's."""
    from qddhand.calibration import as_truth

    path = tmp_path / "truth.toml"
    path.write_text("[plant.motor]\nkv = 330.0\n[left.motor0]\nkt_scale = 1.1\n")
    cfg = qh.HandConfig.thesis()
    cfg.contact.stiffness = 2.0e5
    plant = as_truth(path, cfg).plant
    assert plant.motor.kv == 330.0 and plant.contact.stiffness == 2.0e5
    assert as_truth(path, cfg).get(0, 0, "kt_scale") == pytest.approx(1.1)
    # A whole description set in Python stays whole.
    own = qh.HandTruth(qh.HandConfig.thesis())
    assert as_truth(own, cfg).plant.contact.stiffness == qh.HandConfig.thesis().contact.stiffness


# ---- The MuJoCo world (docs/calibration.md, "In the MuJoCo world") -------------------------
# The same firmware run, on MuJoCo's mechanism: each finger a FingerDrive (the app over the
# truth's motors), the links, joint armature and the joints' lower stops MuJoCo's.
from qddhand.world import CALIBRATION_POSE  # noqa: E402

# The joint zero: MuJoCo's joint limits are soft constraints (default solref 0.02 s, damping
# ratio 1; solimp 0.9-0.95 over 1 mrad). A joint resting against one under a load settles where
# d k r = (1 - d) a0, i.e. r = (1 - d) / d x (d_max x 0.02 s)^2 x a0 = 1.9e-5 s^2 x a0, a0 the
# unconstrained acceleration: the homing push (0.05 N m, up to 15 % more with kt 15 % above
# the description) plus the finger's weight (0.012 N m on joint 1) on the joints' inertia
# (4.0e-4 and 4.6e-4 kg m^2, nearly all reflected rotor inertia as armature), up to ~145
# rad/s^2: 2.8 mrad inside the limit, the plant's 50 N m/rad stops give 1.3 (a stop 2.5x
# softer). Plus an encoder count at the joint (0.15 mrad) and the cogging compensation's
# residual; a quarter more for the solver coupling the two limit rows: 4 mrad.
MJ_JOINT_ZERO_TOL = 4.0e-3
# The cogging coefficients: the sweep's method (the rotor's dynamic response to the 6 Hz ripple,
# friction and gravity over the sweep) leaves up to 0.21 of the truth's vector on the internal
# plant over these truths (measured); the bound is 0.3 of it, and MuJoCo against the internal
# plant on the same truth, pose and orientation is held to 0.05 of it (noise seeds aside, the
# two run the same motors through the same sweep).
COG_TOL, COG_AGREE = 0.3, 0.05
# Held after calibration at 0.5 N m/rad: the motors' friction (Coulomb 2 mN m, static 2.4 mN m)
# reflected to a joint through G^-T (n1 = 2.57: up to 2 x 2.57 x 2.4 mN m = 12 mN m) and the
# finger's weight (12 mN m, not compensated in joint mode) leave at most 0.048 rad. An offset
# within the 2 degree bound costs 0.06 % of the torque (1 - cos 2 deg); a wrong direction or an
# offset a quarter turn off would not hold the pose at all.
HOLD_TOL = 0.05


def mujoco_truth(case):
    """Six hidden truths: directions flipped (case parity, the two motors opposite), offsets
    and cogging phases across the circle, kt 15 % above or below, sense offsets up to 0.1 A."""
    rng = random.Random(100 + case)
    t = qh.HandTruth()
    for side in ("left", "right"):
        for m in (0, 1):
            d = (1 if case % 2 == 0 else -1) * (1 if m == 0 else -1)
            t.set(side, m, "electrical_offset", rng.uniform(-math.pi, math.pi))
            t.set(side, m, "encoder_direction", d)
            t.set(side, m, "kt_scale", 1.15 if case % 4 < 2 else 0.85)
            t.set(side, m, "cogging_phase", rng.uniform(-math.pi, math.pi))
            t.set(side, m, "sense_offset_a", rng.uniform(-0.1, 0.1))
    return t


def true_cogging(truth, side, m):
    """The i_q (A) that cancels the truth's ripple, as (sin, cos) coefficients of
    cogging_periods x the directed encoder angle a = q + offset / pole_pairs: the ripple
    cogging sin(P q + phase) is (cogging / kt) sin(P a + phase - (P / p) offset) in current."""
    c = qh.HandConfig.thesis().motor
    kt = 60 / (2 * math.pi * c.kv) * truth.get(side, m, "kt_scale")
    amp = c.cogging_amplitude * truth.get(side, m, "cogging_scale") / kt
    psi = (truth.get(side, m, "cogging_phase")
           - c.cogging_periods / c.pole_pairs * truth.get(side, m, "electrical_offset"))
    return amp * np.array([math.cos(psi), math.sin(psi)])


def test_mujoco_world_offers_calibration_with_a_truth():
    hand = qh.Hand.simulated(world="mujoco", truth=mujoco_truth(0))
    assert "calibrate" in hand.capabilities
    assert all(d.has_truth for d in hand.backend.drives)
    # The default truth is the description: both drives' motors bit for bit the nominal ones.
    cfg = qh.HandConfig.thesis()
    plain = _core.FingerDrive(cfg, "left", 3)
    nominal = _core.FingerDrive(cfg, "left", 3, truth=_core.HandTruth(cfg))
    assert not nominal.has_truth
    for d in (plain, nominal):
        d.finger_port.set_joint_impedance([1.2, 0.6], [0.5, 0.5], [0.01, 0.01])
        d.place([1.0, 0.5])
    for k in range(50):
        th, thd = [1.0 + 1e-3 * k, 0.5], [1.0, 0.0]
        assert np.array_equal(plain.advance(th, thd, 1e-3), nominal.advance(th, thd, 1e-3))


@pytest.mark.parametrize("case", range(6))
def test_mujoco_calibration_recovers_the_hidden_truth(case):
    truth = mujoco_truth(case)
    with qh.Hand.simulated(world="mujoco", truth=truth, seed=case,
                           theta0=CALIBRATION_POSE) as hand:
        result = hand.calibrate()
        check_found(result, truth)
        for f in result.fingers:
            for m, mc in enumerate(f.motors):
                want = true_cogging(truth, f.finger, m)
                err = np.linalg.norm(np.array(mc.cogging) - want) / np.linalg.norm(want)
                assert err < COG_TOL, (f.finger, m, mc.cogging, want)
        hand.step()
        for f in hand.fingers:  # the joint zero: both joints against MuJoCo's lower limits
            st = f.state
            assert np.max(np.abs(st.theta - st.theta_true)) < MJ_JOINT_ZERO_TOL, st.theta
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.right.joint_impedance([1.0, 0.3], stiffness=0.5, damping=0.01)
        hand.run(1.5)
        assert np.max(np.abs(hand.left.state.theta_true - [1.2, 0.6])) < HOLD_TOL
        assert np.max(np.abs(hand.right.state.theta_true - [1.0, 0.3])) < HOLD_TOL


def finger_contacts_during_a_run(**options):
    """Calibrates a MuJoCo hand one period at a time; the most contacts seen at once."""
    hand = qh.Hand.simulated(world="mujoco", truth=mujoco_truth(2), **options)
    b = hand.backend
    for s in (0, 1):
        b.port(s).start_calibration(15)
    most = 0
    while "running" in (b.calibration(0)["state"], b.calibration(1)["state"]):
        b.step(1)
        most = max(most, b.data.ncon)
    assert b.calibration(0)["state"] == b.calibration(1)["state"] == "done"
    return most


def test_mujoco_sweeps_from_the_calibration_pose_touch_nothing():
    # Motor 0's sweep turns both joints forward by up to 0.61 rad (world/backend.py,
    # CALIBRATION_POSE): from the open pose the two fingertips meet in it; from
    # CALIBRATION_POSE nothing touches anything in the whole run (no table, no objects here).
    assert finger_contacts_during_a_run() > 0
    assert finger_contacts_during_a_run(theta0=CALIBRATION_POSE) == 0


@pytest.mark.parametrize("case", (1, 2))
def test_mujoco_and_the_internal_plant_agree_on_the_same_truth(case):
    # Same truth, same start pose, same orientation (fingers up: the internal plant's gravity).
    # Gravity is a load that does not flip between the sweep's ways, so both runs share its
    # bias (0.5-1 electrical degree here, of opposite sign with the fingers down); everything
    # else is the same motors through the same sweep: within 0.1 electrical degree.
    truth = mujoco_truth(case)
    runs = {}
    for world, extra in (("internal", {}), ("mujoco", {"hand_pose": (0.0, 0.2, 0.0)})):
        with qh.Hand.simulated(world=world, truth=truth, seed=case, theta0=CALIBRATION_POSE,
                               **extra) as hand:
            runs[world] = hand.calibrate()
    for fi, fm in zip(runs["internal"].fingers, runs["mujoco"].fingers):
        for m, (a, b) in enumerate(zip(fi.motors, fm.motors)):
            assert a.direction == b.direction
            assert abs(wrap(a.electrical_offset - b.electrical_offset)) < math.radians(0.1), m
            ref = np.linalg.norm(true_cogging(truth, fi.finger, m))
            assert np.linalg.norm(np.subtract(a.cogging, b.cogging)) / ref < COG_AGREE, m


def test_mujoco_calibration_is_the_same_at_a_fifth_of_the_physics_step():
    # The world's step is one impedance period (1 ms, five FOC ticks on a held joint state);
    # the field holds the rotor at 28 Hz (omega dt = 0.18 at 1 ms) and homing's 1 N m/rad with
    # 0.04 N m s/rad on ~4e-4 kg m^2 is critically damped at 50 rad/s (b dt / M = 0.1): both far
    # inside what explicit coupling integrates stably. At 0.2 ms (one FOC tick per step) the
    # findings must agree within the 0.1 degree the two plants agree to, and the joint zeros
    # within two encoder counts at the motor (one of rounding, one for the rest pose on the
    # soft limit: 2 pi / 16384 rad each, 0.15 mrad at the joint).
    truth = mujoco_truth(3)
    found = []
    for k in (None, 1):
        with qh.Hand.simulated(world="mujoco", truth=truth, theta0=CALIBRATION_POSE,
                               foc_periods_per_step=k) as hand:
            found.append(hand.calibrate())
    a, b = found
    for fa, fb in zip(a.fingers, b.fingers):
        for ma, mb in zip(fa.motors, fb.motors):
            assert abs(wrap(ma.electrical_offset - mb.electrical_offset)) < math.radians(0.1)
            assert abs(ma.zero_count - mb.zero_count) <= 2


def test_mujoco_record_survives_the_worlds_power_cycle():
    truth = mujoco_truth(1)
    with qh.Hand.simulated(world="mujoco", truth=truth, theta0=CALIBRATION_POSE) as hand:
        hand.calibrate()
        assert len(hand.backend.calibration_store("left")) == 93  # kCalibrationRecordBytes
        hand.left.joint_impedance([1.0, 0.4], stiffness=0.5, damping=0.01)
        hand.run(1.0)  # somewhere else than the homing pose (1.571, 0.785), then power-cycled
        hand.left.idle()
        hand.run(0.1)
        hand.backend.reboot("left")
        rep = hand.backend.calibration(0)
        assert rep["state"] == "loaded" and rep["applied_steps"] == 15
        hand.step()
        st = hand.left.state
        # From the stored joint zero, not from the homing-pose guess.
        assert np.max(np.abs(st.theta - st.theta_true)) < MJ_JOINT_ZERO_TOL
        # And with the stored field offsets and directions: it holds a pose.
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(1.5)
        assert np.max(np.abs(hand.left.state.theta_true - [1.2, 0.6])) < HOLD_TOL
        # The store is what the next boot finds: a damaged record (one flipped bit, the CRC
        # refuses it) leaves the other finger uncalibrated after its power cycle.
        data = bytearray(hand.backend.calibration_store("right"))
        data[10] ^= 0x01
        hand.backend.set_calibration_store("right", bytes(data))
        hand.backend.reboot("right")
        assert hand.backend.calibration(1)["state"] == "none"
        assert hand.backend.calibration(1)["applied_steps"] == 0


@pytest.mark.parametrize("fault, motor, words", [
    ("open_phase", 1, "motor 1"),  # phase c open: a rotor pulled by one phase pair only
    ("encoder_stuck", 0, "motor 0 did not move"),
])
def test_mujoco_calibration_that_cannot_converge_names_the_motor_and_applies_nothing(
        fault, motor, words):
    truth = qh.HandTruth()
    truth.set("left", motor, fault, 3 if fault == "open_phase" else 1)
    truth.set("left", 0, "encoder_direction", -1)  # what a wrongly applied record would flip
    with qh.Hand.simulated(world="mujoco", truth=truth, theta0=CALIBRATION_POSE) as hand:
        with pytest.raises(qh.CalibrationFailed, match=words) as err:
            hand.calibrate()
        assert err.value.finger == "left" and err.value.report.motor == motor
        rep = hand.backend.calibration(0)
        assert rep["state"] == "failed" and rep["applied_steps"] == 0  # never applied
        assert hand.backend.calibration_store("left") == b""  # nor stored
        assert hand.left.state.mode == 0  # idle


def test_mujoco_world_honours_the_motors_and_refuses_another_mechanism():
    cfg = qh.HandConfig.thesis()
    # The plant's motor section and per-motor truths are the drive's (and the world's armature
    # and dry friction come from the true rotors).
    truth = qh.HandTruth()
    truth.set("left", 0, "inertia_scale", 1.5)  # the left rotors differ: armature on tendons
    truth.set("right", 1, "coulomb_scale", 2.0)
    hand = qh.Hand.simulated(world="mujoco", truth=truth, motor_friction="stick")
    m = hand.backend.model
    j = cfg.motor.rotor_inertia
    assert m.tendon_armature[m.tendon("left_motor0").id] == pytest.approx(1.5 * j)
    assert m.tendon_armature[m.tendon("left_motor1").id] == pytest.approx(j)
    assert m.dof_armature[hand.backend._dadr[0]].tolist() == [0.0, 0.0]
    assert m.tendon_frictionloss[m.tendon("right_motor1").id] == pytest.approx(
        2.0 * cfg.motor.coulomb_friction)
    plant = qh.HandConfig.thesis()
    plant.motor.kv = 330.0
    hand = qh.Hand.simulated(world="mujoco", truth=qh.HandTruth(plant))
    assert hand.backend.drives[0].has_truth
    # The mechanism is MuJoCo's, built from the description: a plant with other links is
    # refused, naming the field, never ignored.
    plant = qh.HandConfig.thesis()
    plant.finger.l1 = 0.06
    with pytest.raises(ValueError, match="finger.l1"):
        qh.Hand.simulated(world="mujoco", truth=qh.HandTruth(plant))
    with pytest.raises(TypeError, match="truth"):
        qh.Hand.simulated(world="mujoco", truth=42)
