"""The MuJoCo world: model generated from the hand description, frames, contacts, events."""

import ctypes
import importlib.metadata
import math

import mujoco
import numpy as np
import pytest

import qddhand as qh
from qddhand.world import MujocoBackend, Table, ball, box, build_mjcf, egg, objects as ob

CFG = qh.HandConfig.thesis()


def _tip_hand(backend, side):
    p = backend.data.site(f"{side}_tip").xpos
    return backend.to_hand([p[0], p[2]])


def test_model_follows_the_hand_description():
    cfg = CFG.copy()
    cfg.finger.l1 = 0.06
    cfg.finger.link1_mass = 0.03
    cfg.motor.rotor_inertia = 4e-5
    m = mujoco.MjModel.from_xml_string(build_mjcf(cfg))
    tr = qh.core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    arm = np.diag(np.asarray(tr.reflected_inertia(cfg.motor.rotor_inertia)))
    for side in ("left", "right"):
        j1, j2 = m.joint(f"{side}_j1"), m.joint(f"{side}_j2")
        assert m.dof_armature[j1.dofadr[0]] == pytest.approx(arm[0])
        assert m.dof_armature[j2.dofadr[0]] == pytest.approx(arm[1])
        assert m.jnt_range[j1.id] == pytest.approx([cfg.finger.theta1_min, cfg.finger.theta1_max])
        assert m.jnt_range[j2.id] == pytest.approx([cfg.finger.theta2_min, cfg.finger.theta2_max])
        assert m.dof_damping[j1.dofadr[0]] == pytest.approx(cfg.finger.joint_friction)
        assert m.body(f"{side}_link2").pos[0] == pytest.approx(0.06)
        assert m.body(f"{side}_link1").mass[0] == pytest.approx(0.03)


@pytest.mark.parametrize("elbows_out", [1.0, 0.0])
@pytest.mark.parametrize("phi", [math.pi, 0.0, 1.0])
def test_fingertips_sit_where_the_kinematics_put_them(phi, elbows_out):
    th = {"left": [0.7, 0.9], "right": [1.3, 0.4]}
    cfg = CFG.copy()
    cfg.hand.elbows_out = elbows_out  # the MJCF mirrors the fingers the way the HandFrame does
    b = MujocoBackend(cfg, [], theta0=[th["left"], th["right"]], hand_pose=(0.1, 0.3, phi))
    frame = qh.core.HandFrame.from_config(cfg)
    finger = qh.core.Finger2R(CFG.finger.l1, CFG.finger.l2, [0, -1.5], [3, 2.3])
    for side in ("left", "right"):
        expect = frame.to_hand(side, finger.forward(th[side]))
        assert _tip_hand(b, side) == pytest.approx(expect, abs=1e-9)


def test_ball_at_rest_on_the_table_carries_its_weight():
    o = ball(0.02, 0.05).at(0.0, 0.15)
    b = MujocoBackend(CFG, [o], table=Table(0.0, -0.05, 0.05), hand_pose=(0.0, 0.2, math.pi))
    b.step(600)
    pos, _ = b.object_pose("ball")
    assert pos[2] == pytest.approx(0.02, abs=1e-3)  # resting on the top (soft contact: < 1 mm)
    assert b.contact_force("ball")["table"] == pytest.approx(0.05 * 9.81, rel=0.02)


def test_applied_wrench_accelerates_a_free_object_by_newton():
    b = MujocoBackend(CFG, [box(mass=0.04).at(0.0, 0.3)], gravity=0.0)
    v0 = b.object_pose_hand("box")[:2]
    b.apply_wrench("box", [1.0, 0.5], 0.0, 0.1)
    b.step(100)
    moved = b.object_pose_hand("box")[:2] - v0
    # x = F t^2 / (2 m): 1 N for 0.1 s on 40 g -> 125 mm along X, 62.5 mm along Y.
    assert moved == pytest.approx([0.125, 0.0625], rel=0.03)


def test_hand_base_follows_move_hand():
    b = MujocoBackend(CFG, [])
    p0 = b.hand_pose
    b.move_hand(0.01, 0.03, 0.3)
    b.step(500)
    assert b.hand_pose - p0 == pytest.approx([0.01, 0.03, 0.0], abs=5e-4)
    assert not b.moving()


def test_fragile_object_records_a_break_event_with_its_peak_force():
    e = egg(break_force=1.0).at(0.0, 0.12)
    hand = qh.Hand.simulated(world="mujoco", objects=[e], table=Table(0.0, -0.01, 0.01),
                             hand_pose=(0.0, 0.142, math.pi))
    frame = qh.core.HandFrame.from_config(CFG)
    for f, sx in zip(hand.fingers, (-1, 1)):
        f.cartesian_impedance(frame.to_finger(f.side, [sx * 0.01, 0.12]), 400, 6)
    hand.run(0.6)
    b = hand.backend
    assert b.broken("egg")
    ev = [x for x in b.events if x["object"] == "egg"]
    assert len(ev) == 1 and ev[0]["kind"] == "break" and ev[0]["force"] > 1.0
    assert ev[0]["by"] in ("left", "right")
    assert b.peak_force["egg"] >= ev[0]["force"] - 1e-9


def test_same_seed_same_run_and_the_hand_api_works():
    def run(seed):
        hand = qh.Hand.simulated(world="mujoco", objects=[ball().at(0.0, 0.3)], seed=seed)
        hand.left.cartesian_impedance([0.01, 0.08], 300, 4)
        hand.right.joint_impedance([1.0, 1.0], 1.0, 0.03)
        with hand.record() as rec:
            hand.run(0.2)
        return hand, rec.data

    h1, d1 = run(3)
    h2, d2 = run(3)
    assert np.array_equal(d1["left.theta"], d2["left.theta"])
    assert len(d1["t"]) == 200 and d1["t"][-1] == pytest.approx(0.2)
    s = h1.left.state
    assert isinstance(s, qh.FingerState) and s.x == pytest.approx([0.01, 0.08], abs=0.01)
    assert h1.right.state.theta == pytest.approx([1.0, 1.0], abs=0.05)
    assert s.backend == "mujoco" and s.contact_force.shape == (2,) and "ball.pose" in d1
    assert d1["ball.pose"].shape == (200, 3) and d1["ball.force"].shape == (200, 4)
    assert set(qh.Recording.columns("mujoco")) <= {k.split(".", 1)[1] for k in d1 if "." in k}


def test_bad_input_is_refused_naming_the_argument():
    with pytest.raises(ValueError, match="mass"):
        ob.WorldObject("x", "sphere", (0.01,), -1.0)
    with pytest.raises(ValueError, match="kind"):
        ob.WorldObject("x", "blob", (0.01,), 1.0)
    with pytest.raises(ValueError, match="names"):
        build_mjcf(CFG, [ball(), ball()])
    with pytest.raises(ValueError, match="foc_periods_per_step"):
        MujocoBackend(CFG, [], foc_periods_per_step=2)
    with pytest.raises(TypeError, match="objects"):
        qh.Hand.simulated(world="mujoco", objects=["ball"])
    b = MujocoBackend(CFG, [ball()])
    with pytest.raises(ValueError, match="name"):
        b.object_pose("nothing")


def test_one_ms_physics_step_is_converged_against_a_foc_period_step():
    # The same steady squeeze with the physics stepped every impedance period (1 ms) and every
    # FOC period (0.2 ms): the contact force must agree within 3 %.
    def squeeze(k):
        frame = qh.core.HandFrame.from_config(CFG)
        finger = qh.core.Finger2R(CFG.finger.l1, CFG.finger.l2)
        start = [finger.inverse(frame.to_finger(s, [sx * 0.03, 0.09]))  # tips 2 mm off the ball
                 for s, sx in (("left", -1), ("right", 1))]
        hand = qh.Hand.simulated(world="mujoco", objects=[ball(0.02).at(0.0, 0.09)], gravity=0.0,
                                 foc_periods_per_step=k, theta0=start)
        for f, sx in zip(hand.fingers, (-1, 1)):
            f.cartesian_impedance(frame.to_finger(f.side, [sx * 0.016, 0.09]), 300, 6)
        hand.run(0.6)
        return hand.backend.contact_force("ball")["left"]

    coarse, fine = squeeze(5), squeeze(1)
    assert coarse == pytest.approx(300 * 0.012, rel=0.15)  # kx x depth, less friction
    assert coarse == pytest.approx(fine, rel=0.03)


@pytest.mark.parametrize("side, push", [("left", -1.0), ("right", 1.0)])
def test_fingertip_pushed_with_a_known_force_reports_it_in_the_finger_frame(side, push):
    # A small box is pushed along hand X onto one fingertip with a known force (no gravity; its
    # turn and its Y slide are heavily damped, so it acts as a slider: a flat face pushed on a
    # sphere is otherwise unstable). The finger holds still under joint impedance. At rest the
    # box pushes the finger with exactly the applied force: contact_force is that force in the
    # finger frame (X mirrored by the HandFrame: with elbows_out, the default, a push on the
    # left tip toward -hand X is +finger X), and the finger's proprioceptive force J^-T tau is
    # the opposite (what it exerts on the box), within the motors' cogging and friction at the
    # tip (a bent finger, far from the straight pose where J^-T magnifies them).
    frame = qh.core.HandFrame.from_config(CFG)
    finger = qh.core.Finger2R.from_config(CFG)
    y, h = 0.08, 0.01  # tip height (m); box half size (m), its face touching the tip
    sx = -1.0 if side == "left" else 1.0
    tips = {side: [sx * 0.02, y], ("right" if side == "left" else "left"): [-sx * 0.06, 0.09]}
    theta0 = [finger.inverse(frame.to_finger(s, tips[s])) for s in ("left", "right")]
    centre = sx * (0.02 - 0.008 - h + 1e-4)
    hand = qh.Hand.simulated(world="mujoco", objects=[box(h, h, h, 0.01).at(centre, y)],
                             gravity=0.0, theta0=theta0, hand_pose=(0.0, 0.2, 0.0))
    m = hand.backend.model
    for j in ("box_z", "box_turn"):
        m.dof_damping[m.jnt_dofadr[m.joint(j).id]] = 50.0
    for f, th in zip(hand.fingers, theta0):
        f.joint_impedance(th, 20.0, 0.3)  # stiff: the tip gives < 1 mm
    F = 3.0  # N, onto the tip
    f_hand = np.array([push * F, 0.0])
    hand.backend.apply_wrench("box", f_hand, 0.0, 2.0)
    hand.run(0.5)
    with hand.record() as rec:
        hand.run(0.2)
    want = frame.vector_to_hand(side, f_hand)  # the same map both ways (a mirror)
    assert want[0] == pytest.approx(F * push * frame.mirror(side))
    contact = rec.data[f"{side}.contact_force"].mean(axis=0)
    np.testing.assert_allclose(contact, want, atol=0.02 * F)
    from qddhand.world.experiments import tip_friction_force

    cfg = CFG.copy()
    cfg.motor.coulomb_friction = CFG.motor.coulomb_friction + CFG.motor.cogging_amplitude
    bound = tip_friction_force(cfg, getattr(hand, side).state.x)
    force = rec.data[f"{side}.force"].mean(axis=0)  # J^-T tau, averaged over the sensor noise
    np.testing.assert_allclose(force, -want, atol=bound)
    assert bound < 0.3 * F  # the tolerance leaves the sign and size meaningful
    other = hand.left if side == "right" else hand.right
    np.testing.assert_allclose(other.state.contact_force, 0.0, atol=1e-12)


def test_a_mujoco_library_of_another_version_is_refused_naming_both_versions(monkeypatch):
    # The world's step exists once, in C++, compiled against one MuJoCo release: the stepper
    # refuses another library (here a ctypes mj_version answering another number) ...
    built = qh.core.WORLD_STEPPER_MUJOCO_VERSION
    other = ctypes.CFUNCTYPE(ctypes.c_int)(lambda: built + 1)
    addr = ctypes.cast(other, ctypes.c_void_p).value
    with pytest.raises(ValueError, match=rf"mj_version: .* version {built + 1}, qddhand was "
                                         rf"built against {built} \(mujoco "):
        qh.core.WorldStepper(None, None, 1, 1, 1, addr, [], 0, [0, 1], [0.0, 0.0, 0.0],
                             [1.0, 1.0], 1e-3)
    # ... and the backend says so first, with both versions and the fix.
    from qddhand.api.errors import MujocoVersionError

    release = qh.core.WORLD_STEPPER_MUJOCO_RELEASE
    monkeypatch.setattr(mujoco, "mj_version", lambda: built + 1)
    monkeypatch.setattr(mujoco, "__version__", "9.9.9")
    with pytest.raises(MujocoVersionError) as e:
        qh.Hand.simulated(world="mujoco")
    msg = str(e.value)
    assert isinstance(e.value, RuntimeError)
    for part in (f"mujoco {release} (library version {built})",
                 f"mujoco 9.9.9 (library version {built + 1})",
                 f"pip install mujoco=={release}", "rebuild qddhand against the installed one"):
        assert part in msg, (part, msg)


def test_the_installed_qddhand_requires_the_mujoco_it_was_built_against():
    # The wheel's dependency is the exact release its world step was compiled against
    # (cmake/mujoco_pin.py), and that is the mujoco importable here.
    requires = importlib.metadata.requires("qddhand") or []
    pins = [r for r in requires if r.split(";")[0].strip().startswith("mujoco")]
    assert pins == [f"mujoco=={mujoco.__version__}"], requires
    assert qh.core.WORLD_STEPPER_MUJOCO_RELEASE == mujoco.__version__
    assert qh.core.WORLD_STEPPER_MUJOCO_VERSION == mujoco.mj_version()


def test_the_finger_api_runs_on_the_world_backend():
    # follow (a path longer than the 8-slot ring), parameters by name with the live period,
    # the watchdog with the heartbeat off, place: the firmware application's, in the world.
    hand = qh.Hand.simulated(world="mujoco", gravity=0.0)
    assert hand.kind == "mujoco" and hand.capabilities == {"place", "truth", "world", "calibrate"}
    f = hand.left
    x0 = np.asarray(f.state.x)
    target = x0 + [0.01, -0.01]
    pts = x0 + np.linspace(0.0, 1.0, 300)[:, None] * (target - x0)  # 0.3 s: 60 line segments
    duration = f.follow(pts, 400.0, 6.0)
    assert duration == pytest.approx(0.3, rel=1e-6)  # the firmware's float period
    hand.run(0.15)
    assert f.state.trajectory_running == 1.0
    hand.run(0.4)
    st = f.state
    assert st.trajectory_running == 0.0 and st.x_desired == pytest.approx(target, abs=1e-6)
    assert st.x_true == pytest.approx(target, abs=1.5e-3)  # k = 400 N/m against the losses
    f.idle()
    hand.right.idle()
    assert f.set_param("control.impedance_rate", 500.0) == pytest.approx(500.0)
    hand.right.set_param("control.impedance_rate", 500.0)
    assert hand.period == pytest.approx(2e-3)
    with hand.record() as rec:
        hand.run(0.1)
    assert len(rec.data["t"]) == 50 and np.diff(rec.data["t"]) == pytest.approx(2e-3)
    f.joint_impedance(f.state.theta, 0.5, 0.01)
    hand.set_heartbeat(False)
    with pytest.raises(qh.FingerFaultError, match="left finger .*watchdog"):
        hand.run(2 * hand.config.control.watchdog_timeout + 0.01)
    assert f.faults == ["watchdog"]
    with pytest.raises(qh.hand.CommandRefusedError, match="clear_faults"):
        f.joint_impedance(f.state.theta, 0.5, 0.01)
    f.clear_faults()
    hand.set_heartbeat(True)
    f.idle()
    f.place([1.2, 0.7])
    assert f.state.theta == pytest.approx([1.2, 0.7], abs=1e-3)
    assert f.state.theta_true == pytest.approx([1.2, 0.7])
