"""MujocoBackend: the finger firmware application on a MuJoCo world with objects.

MuJoCo integrates the mechanism (links with the reflected rotor inertia as armature, joint
friction, contacts with the palm, table and objects); each finger is a C++
``_core.FingerDrive`` -- the firmware application (``FingerApp``, float: the code the ESP32 runs)
over a world HAL with the finger's two motors, driver and sensors. Each physics step of ``dt``
(a whole number of FOC periods, by default one impedance period) ``FingerDrive.step_pair`` hands
both drives the joint state straight from ``MjData`` and writes the mean joint torques they
return into ``qfrc_applied`` in one call; then the contacts are read: the net contact force on
each finger's links (its truth ``contact_force``, finger frame, mapped by the C++
``HandFrame``), per-object forces and peaks. That whole step is the C++ ``_core.WorldStepper``'s
(its only implementation): the backend adds what happens between steps (moving the hand,
wrenches, break events of fragile objects, recording rows). The stepper is compiled against
one MuJoCo release; another one at run time is refused with :class:`MujocoVersionError`.

Everything the Backend protocol (:class:`qddhand.hand.Backend`) asks is the application's: modes,
the trajectory ring (with a host-side feeder in C++ topping it up), the trigger, limits, faults,
the watchdog (fed each impedance period while the heartbeat is on), parameters by register.

Recordings (one row per impedance period): ``t`` and ``<side>.<column>`` for the schema's
``mujoco`` columns (docs/state.md; recorded in C++ by each drive's FingerRecorder), plus the
world's own columns, sampled at the end of the same step: ``hand_pose`` (N, 3) (world x, z (m),
phi (rad)), ``<object>.pose`` (N, 3) (hand-frame X, Y (m) and angle (rad)) and
``<object>.force`` (N, 4) (normal contact force on the object from the left finger, the right
finger, the palm and the table, N).

With a hidden truth (``truth=``) the drives' motors, drivers and encoders are the truth's and
``Hand.calibrate()`` runs the firmware's calibration on the world's mechanism, its record kept
in each drive's memory across :meth:`MujocoBackend.reboot` (docs/calibration.md; start it from
:data:`CALIBRATION_POSE`).

Everything is deterministic for a given seed (the drives' sensor noise is seeded; MuJoCo is
deterministic).
"""

from __future__ import annotations

import ctypes
import math
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

import mujoco
import numpy as np

from .. import _core
from .truth import as_truth
from ..api.errors import MujocoVersionError
from ..api.config import HandConfig, side_index as _side
from ..world.model import HandPose, Table, build_mjcf, hand_to_world, world_to_hand
from ..world.objects import WorldObject

__all__ = ["MujocoBackend", "CALIBRATION_POSE"]

#: Joint angles (rad) to start a calibration run from in the world (``theta0=``): the firmware's
#: sweeps (docs/calibration.md) stay clear of the other finger, the palm and the stops from here.
#: Why it is needed: the field turns forward, so motor 0's alignment sweep (one unsampled and two
#: sampled electrical turns, 3/7 of a motor turn, plus up to half a turn as the rotor snaps to
#: the field) turns both joints forward by up to 0.61 rad (q0 = n1 (theta1 + theta2), n1 = 2.57)
#: and curls each finger toward the other: from the open pose (the default ``theta0``) or the
#: homing pose the two fingertips meet in that sweep, which biases motor 0's offset by about a
#: degree (measured: up to 1.4 electrical degrees). From (0.9, -0.6) motor 0's sweep ends with
#: the tip above its own base (|X| < 6 mm of it, the bases 80 mm apart) and motor 1's (theta1
#: back by up to 0.61 rad) keeps theta1 above 0.2 rad, clear of its lower stop.
CALIBRATION_POSE = (0.9, -0.6)

_SIDES = ("left", "right")


def _check_mujoco_version() -> None:
    """MujocoVersionError unless the loaded MuJoCo library is the one the world step was built
    against (the stepper reads MuJoCo's structs by the layout of its headers)."""
    built, release = _core.WORLD_STEPPER_MUJOCO_VERSION, _core.WORLD_STEPPER_MUJOCO_RELEASE
    loaded = int(mujoco.mj_version())
    if loaded != built:
        raise MujocoVersionError(
            f"the MuJoCo world needs the MuJoCo library qddhand was built against, mujoco "
            f"{release} (library version {built}), but mujoco {mujoco.__version__} (library "
            f"version {loaded}) is installed: install that release (pip install "
            f"mujoco=={release}), or rebuild qddhand against the installed one (pip install "
            f"--no-build-isolation --no-deps --force-reinstall <qddhand's source tree or sdist>)")


def _checked(config: Any, objects: List[Any], table: Any, hand_pose: Any, seed: Any,
             motor_friction: Any) -> Tuple[Optional[Table], Tuple[float, ...]]:
    """MujocoBackend's arguments checked: (the table or None, the hand pose (x, z, phi))."""
    if not isinstance(config, HandConfig):
        raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
    for o in objects:
        if not isinstance(o, WorldObject):
            raise TypeError(f"objects: expected qddhand.world objects, got {type(o).__name__}")
    if isinstance(table, (int, float)):
        table = Table(top=float(table))
    if table is not None and not isinstance(table, Table):
        raise TypeError(f"table: expected None, a height (m) or a Table, got {type(table).__name__}")
    pose = tuple(float(v) for v in hand_pose)
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise ValueError(f"hand_pose: expected finite (x, z, phi), got {hand_pose!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    if motor_friction not in ("regularised", "stick"):
        raise ValueError(f"motor_friction: expected 'regularised' or 'stick', got {motor_friction!r}")
    return table, pose


class MujocoBackend:
    """The :class:`qddhand.hand.Backend` of ``Hand.simulated(world="mujoco", objects=[...])``.

    Options: ``hand_pose=(x, z, phi)`` world pose of the hand frame (m, m, rad; default fingers
    down, 0.2 m up), ``table`` (a :class:`~qddhand.world.model.Table`, a top height in m, or
    None), ``theta0`` initial joint angles (rad; (2,) for both fingers or (2, 2) per finger),
    ``foc_periods_per_step`` physics step in FOC periods (default: one impedance period),
    ``gravity`` (m/s^2, world -z), ``motor_friction``: ``"regularised"`` (default: the drive
    applies the motors' Coulomb friction as a smooth law, so a rotor loaded below it creeps,
    0.02 rad/s at 90 %) or ``"stick"`` (MuJoCo's dry friction on one tendon per motor: a rotor
    loaded below motor.coulomb_friction stays put; docs/hand.md section 5), ``truth``: None,
    a :class:`qddhand.HandTruth` or a TOML file of one (the hidden truth, docs/calibration.md;
    ``Hand.calibrate()`` finds what it can of it).

    What the world honours of a truth: every per-motor field (electrical offset, encoder
    direction, kt, R, L, friction, cogging, rotor inertia, current sensing, an open phase, a
    stuck encoder: the drive's motors are built from them, and the world's joint armature and,
    with ``motor_friction="stick"``, its tendon friction from the true rotors), and the plant's
    ``motor``, ``driver`` and ``encoder`` sections. What it cannot: a plant whose ``finger``,
    ``hand``, ``transmission``, ``contact`` or ``control`` fields differ from ``config`` (the
    mechanism, geometry and contacts are MuJoCo's, built from the description; the control
    registers are the firmware's): refused with a ValueError naming the field, never ignored.

    Extras beyond the Backend protocol ('world' capability): :meth:`object_pose`,
    :meth:`object_pose_hand`, :meth:`object_turn`, :meth:`contact_force`, :attr:`peak_force`,
    :attr:`peak_finger_force`, :attr:`events`, :meth:`broken`, :meth:`reset_peaks`,
    :meth:`move_hand`, :meth:`moving`, :meth:`apply_wrench`, :attr:`hand_pose`,
    :meth:`to_world`, :meth:`to_hand`, :attr:`model`, :attr:`data`, :attr:`dt`; and
    ('calibrate') :meth:`start_calibration`, :meth:`calibration`, :meth:`reboot` (a power cycle:
    the record in the finger's store, memory here, is loaded and used),
    :meth:`calibration_store`, :meth:`set_calibration_store`; :attr:`drives`.
    """

    kind = "mujoco"
    capabilities = frozenset({"place", "truth", "world", "calibrate"})
    telemetry = None  #: no link: every column every tick

    def __init__(self, config: HandConfig, objects: Sequence[WorldObject] = (), seed: int = 0, *,
                 hand_pose: HandPose = (0.0, 0.2, math.pi), table: Any = None,
                 theta0: Any = None, foc_periods_per_step: Optional[int] = None,
                 gravity: float = 9.81, motor_friction: str = "regularised", truth: Any = None):
        objects = list(objects)
        table, pose = _checked(config, objects, table, hand_pose, seed, motor_friction)
        self.config = config = config.copy()  # it follows set_param; the caller's stays as given
        self.objects = {o.name: o for o in objects}
        self.table = table
        period = 1.0 / config.control.impedance_rate
        foc_period = period / config.control.foc_ratio
        ratio = int(config.control.foc_ratio)
        k = ratio if foc_periods_per_step is None else int(foc_periods_per_step)
        if k < 1 or ratio % k:
            raise ValueError(f"foc_periods_per_step: must divide control.foc_ratio={ratio}, got {foc_periods_per_step!r}")
        self.dt = k * foc_period  #: physics step (s), fixed when the model is built
        stick = motor_friction == "stick"  # then the world's dry friction (model._motor_tendons)
        hidden = as_truth(truth, config)  # the C++ truth (or None); the drives check its plant
        self._drives = [_core.FingerDrive(config, side, int(seed), world_friction=stick,
                                          truth=hidden) for side in _SIDES]
        self._frame = _core.HandFrame.from_config(config)
        # The C++ HandFrame's sign of finger X in hand X: the finger <-> hand map of directions.
        self._mirror = [float(self._frame.mirror(sd)) for sd in _SIDES]

        self.model = mujoco.MjModel.from_xml_string(build_mjcf(
            config, objects, hand_pose=pose, table=table, timestep=self.dt, gravity=gravity,
            motor_friction=stick, motors=[d.true_motors for d in self._drives]))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = [np.array([m.jnt_qposadr[m.joint(f"{sd}_j{i}").id] for i in (1, 2)]) for sd in _SIDES]
        self._dadr = [np.array([m.jnt_dofadr[m.joint(f"{sd}_j{i}").id] for i in (1, 2)]) for sd in _SIDES]
        for s in range(2):  # each finger's two joints are consecutive (the drives read a pair)
            assert self._qadr[s][1] == self._qadr[s][0] + 1 and self._dadr[s][1] == self._dadr[s][0] + 1
            self._drives[s].couple(self.data.qpos, self.data.qvel, self.data.qfrc_applied,
                                   int(self._qadr[s][0]), int(self._dadr[s][0]))
        self._hand_q = [m.jnt_qposadr[m.joint(n).id] for n in ("hand_x", "hand_z")]
        self._pose0 = np.array(pose)
        self._pose = np.array(pose)  # measured
        self._target = np.array(pose)  # commanded
        self._motion: Optional[Tuple[float, float, np.ndarray, np.ndarray, bool]] = None

        owner = self._watch_objects(list(self.objects))

        self._finger = _core.Finger2R.from_config(config)
        th0 = np.asarray(theta0 if theta0 is not None else self._default_theta0(), dtype=float)
        th0 = np.broadcast_to(th0, (2, 2)) if th0.shape == (2,) else th0
        if th0.shape != (2, 2) or not np.isfinite(th0).all():
            raise ValueError(f"theta0: expected (2,) or (2, 2) finite joint angles (rad), got {theta0!r}")
        for s in range(2):
            self.place(s, th0[s])
        self._t = 0.0
        self._t_goal = 0.0  # hand time the periods asked for so far (s)
        self._stepper = self._make_stepper(owner)
        # The C++ step owns these: live views of its buffers.
        self._pose = self._stepper.pose
        self._force = self._stepper.force  # normal force on object k from owner j (N)
        self._peak = self._stepper.peak_force  # peak normal force on each object (N)
        self._peak_finger = self._stepper.peak_finger_force  # ... from a finger (N)

    # ---------------------------------------------------------------- construction helpers
    def _watch_objects(self, names: List[str]) -> np.ndarray:
        """The objects' bookkeeping: geom owners, bodies, breaks, wrenches (their contact forces
        and peaks are the stepper's); returns the geom owners (:meth:`_geom_owners`)."""
        m = self.model
        owner = self._geom_owners(names)
        self._names = names
        self._obj_body = [m.body(n).id for n in names]
        self._turn_qadr = {n: m.jnt_qposadr[m.joint(f"{n}_turn").id] for n in names
                           if self._has_joint(f"{n}_turn")}
        self.events: List[Dict[str, Any]] = []  #: break events {t, object, kind, force, by}
        self._broken = {n: False for n in names}
        self._break = [self.objects[n].break_force for n in names]
        self._broke_at = [math.inf for _ in names]
        self._wrenches: List[Tuple[int, float, float, np.ndarray]] = []
        self._rows: Optional[List[Tuple[Any, ...]]] = None
        return owner

    def _geom_owners(self, names: List[str]) -> np.ndarray:
        """Who owns each geom: 0/1 a finger, 2 the palm, 3 the table, 4 + k object k, else -1."""
        m = self.model
        owner = np.full(m.ngeom, -1, dtype=int)
        for g in range(m.ngeom):
            body = m.body(m.geom_bodyid[g]).name
            if body.startswith("left_"):
                owner[g] = 0
            elif body.startswith("right_"):
                owner[g] = 1
            elif body == "hand":
                owner[g] = 2
            elif body == "table":
                owner[g] = 3
            elif body in self.objects:
                owner[g] = 4 + names.index(body)
        return owner

    def _make_stepper(self, owner: np.ndarray) -> "_core.WorldStepper":
        """The world's step (``_core.WorldStepper``: drives, mj_step, pose, contacts), on the
        MuJoCo library the mujoco package has loaded; :class:`MujocoVersionError` when that is
        not the release the stepper was compiled against."""
        _check_mujoco_version()
        path = os.path.join(os.path.dirname(mujoco.__file__), f"libmujoco.so.{mujoco.__version__}")
        try:
            lib = ctypes.CDLL(path)
        except OSError as e:
            raise RuntimeError(f"mujoco {mujoco.__version__}: cannot load its library {path} for "
                               f"the world step ({e}); reinstall mujoco") from e
        addr = [ctypes.cast(f, ctypes.c_void_p).value for f in (lib.mj_step, lib.mj_version)]
        return _core.WorldStepper(
            self._drives[0], self._drives[1], self.model._address, self.data._address, addr[0],
            addr[1], owner.tolist(), len(self._names), [int(q) for q in self._hand_q],
            self._pose0.tolist(), list(self._mirror), self.dt)

    def _has_joint(self, name: str) -> bool:
        try:
            self.model.joint(name)
            return True
        except KeyError:
            return False

    def _default_theta0(self) -> np.ndarray:
        """Open fingers: tips straight out from the bases, 90 mm from the palm's line."""
        y = 0.85 * (self.config.finger.l1 + self.config.finger.l2)
        return np.asarray(self._finger.inverse([0.0, y]), dtype=float)

    # ---------------------------------------------------------------- Backend protocol
    @property
    def period(self) -> float:
        """The impedance period now (s): follows ``control.impedance_rate``."""
        return self._drives[0].period

    def port(self, side: int) -> "_core.FingerPort":
        """The finger's command port (the drive's app; its feeder tops a path's ring up)."""
        return self._drives[side].finger_port

    def set_heartbeat(self, on: bool) -> None:
        for d in self._drives:
            d.heartbeat = bool(on)

    def calibration(self, side: int) -> Dict[str, Any]:
        """The finger's calibration report (a dict, docs/calibration.md)."""
        return self._drives[side].calibration()

    def reboot(self, side: Any) -> None:
        """Power-cycles a finger's firmware where the world holds it: it loads what its store
        (memory here) holds and, as the ESP32's boot does, takes the pose for the homing pose
        where its encoders cannot say more (a record without a joint zero); with a stored
        joint zero, or with no record (the nominal encoders read zero at q = 0), the encoders
        give the true pose (docs/calibration.md)."""
        s = _side(side)
        self._drives[s].reboot(self.data.qpos[self._qadr[s]].copy())

    def calibration_store(self, side: Any) -> bytes:
        """The bytes a finger's store holds (empty: none)."""
        return self._drives[_side(side)].calibration_store()

    def set_calibration_store(self, side: Any, data: bytes) -> None:
        """Replaces the bytes a finger's store holds (what its next :meth:`reboot` finds)."""
        self._drives[_side(side)].set_calibration_store(bytes(data))

    @property
    def drives(self) -> Tuple["_core.FingerDrive", "_core.FingerDrive"]:
        """The two C++ drives (left, right): the firmware app over each finger's motors."""
        return (self._drives[0], self._drives[1])

    def place(self, side: int, theta: np.ndarray) -> None:
        """Puts finger ``side`` at rest at joint angles theta (rad) in the world and re-homes
        its encoders there."""
        th = np.asarray(theta, dtype=float)
        self.data.qpos[self._qadr[side]] = th
        self.data.qvel[self._dadr[side]] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._drives[side].place(th)

    def step(self, periods: int) -> None:
        n = int(periods)
        if n < 0:
            raise ValueError(f"periods: must be >= 0, got {periods!r}")
        dt = self.dt
        contacts = bool(self._names) or self.table is not None
        # Whole physics steps up to the time asked for: the period follows impedance_rate and
        # may be shorter than the physics step (then a step() may run none, the next one two).
        self._t_goal += n * self.period
        steps = max(0, int(math.floor((self._t_goal - self._t) / dt + 0.5)))
        st = self._stepper
        if (self._motion is None and not self._wrenches and self._rows is None
                and not self._watching_breaks()):
            st.run(steps, contacts)  # nothing to do in Python between steps
            for _ in range(steps):
                self._t += dt
            return
        for _ in range(steps):
            if self._motion is not None:
                self._move_base()
            if self._wrenches:
                self._apply_wrenches()
            ticks = st.run(1, contacts)
            self._t += dt
            if contacts and self._watching_breaks():
                self._check_breaks()
            if ticks and self._rows is not None:
                row = self._row()
                self._rows.extend([row] * int(ticks))  # one per impedance tick in the step

    def state(self, side: int) -> "_core.FingerState":
        return self._drives[side].state(self._t)

    def faults(self, side: int) -> int:
        return self._drives[side].faults

    def start_recording(self) -> None:
        for d in self._drives:
            d.start_recording(4096)
        self._rows = []

    def stop_recording(self) -> Dict[str, np.ndarray]:
        for d in self._drives:
            d.stop_recording()
        rows, self._rows = self._rows or [], None
        return self._with_world(dict(_core.FingerDrive.recording(*self._drives)), rows)

    def take_recording(self) -> Dict[str, np.ndarray]:
        """The rows since the last take; recording goes on (Recording streaming to disk)."""
        rows, self._rows = self._rows or [], []
        return self._with_world(dict(_core.FingerDrive.take_recording(*self._drives)), rows)

    def _with_world(self, out: Dict[str, np.ndarray], rows: List[Any]) -> Dict[str, np.ndarray]:
        """The drives' rows plus the world's own columns of the same steps."""
        n = len(out["t"])
        rows = rows[:n]
        out["hand_pose"] = np.array([r[0] for r in rows], dtype=float).reshape(n, 3)
        for k, name in enumerate(self._names):
            out[f"{name}.pose"] = np.array([r[1 + 2 * k] for r in rows], dtype=float).reshape(n, 3)
            out[f"{name}.force"] = np.array([r[2 + 2 * k] for r in rows], dtype=float).reshape(n, 4)
        return out

    def time(self) -> float:
        return self._t

    def close(self) -> None:
        self._rows = None

    # ---------------------------------------------------------------- world extras
    @property
    def hand_pose(self) -> np.ndarray:
        """Current world pose (x, z, phi) of the hand frame (m, m, rad)."""
        return self._pose.copy()

    def to_world(self, p_hand: Sequence[float]) -> np.ndarray:
        """A hand-frame point (m) to world (x, z) (m) at the current hand pose."""
        return hand_to_world(self._pose, p_hand)

    def to_hand(self, p_world: Sequence[float]) -> np.ndarray:
        """A world (x, z) point (m) to the hand frame (m) at the current hand pose."""
        return world_to_hand(self._pose, p_world)

    def move_hand(self, dx: float = 0.0, dz: float = 0.0, duration: float = 0.5, *,
                  smooth: bool = True) -> None:
        """Moves the hand base by (dx, dz) in world (m) over ``duration`` (s), starting now; the
        move runs as the simulation steps (a lift, a smack). ``smooth``: a minimum-jerk profile
        (zero speed and acceleration at both ends); otherwise constant speed."""
        if not (math.isfinite(dx) and math.isfinite(dz)):
            raise ValueError("dx, dz: must be finite (m)")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration: must be finite and > 0 (s), got {duration!r}")
        start = self._target.copy()
        self._motion = (self._t, float(duration), start, start + np.array([dx, dz, 0.0]), bool(smooth))

    def moving(self) -> bool:
        """True while a :meth:`move_hand` is under way."""
        return self._motion is not None

    def apply_wrench(self, name: str, force: Sequence[float], torque: float = 0.0,
                     duration: float = 0.5) -> None:
        """Pushes object ``name`` with ``force`` (hand frame, N) and ``torque`` (N m, about the
        plane normal, positive from X toward Y) at its centre, from now for ``duration`` (s)."""
        k = self._index(name)
        f = np.asarray(force, dtype=float)
        if f.shape != (2,) or not np.isfinite(f).all() or not math.isfinite(torque):
            raise ValueError(f"force: expected a finite hand-frame (Fx, Fy) (N), got {force!r}")
        fw = self._world_vector(f)
        # A positive hand-plane angle turns about the hand body's -y, which is world -y (the hand
        # only turns about y), so the torque goes on world -y.
        w = np.array([fw[0], 0.0, fw[1], 0.0, -float(torque), 0.0])
        self._wrenches.append((k, self._t, self._t + float(duration), w))

    def object_pose(self, name: str) -> Tuple[np.ndarray, np.ndarray]:
        """World position (3,) (m) and quaternion (w, x, y, z) of object ``name``."""
        b = self._obj_body[self._index(name)]
        return self.data.xpos[b].copy(), self.data.xquat[b].copy()

    def object_pose_hand(self, name: str) -> np.ndarray:
        """(X, Y, angle) of object ``name`` in the hand frame (m, m, rad): angle is its turn in
        the finger plane since t = 0 plus its initial angle."""
        b = self._obj_body[self._index(name)]
        p = self.data.xpos[b]
        xy = self.to_hand([p[0], p[2]])
        ax = self.data.xmat[b].reshape(3, 3)[:, 0]
        ex, ey = self._world_vector([1.0, 0.0]), self._world_vector([0.0, 1.0])
        ang = math.atan2(ax[0] * ey[0] + ax[2] * ey[1], ax[0] * ex[0] + ax[2] * ex[1])
        return np.array([xy[0], xy[1], ang])

    def object_turn(self, name: str) -> float:
        """Angle turned by object ``name`` since t = 0 (rad, unwrapped; hinge joint)."""
        self._index(name)
        return float(self.data.qpos[self._turn_qadr[name]]) if name in self._turn_qadr else float("nan")

    def contact_force(self, name: str) -> Dict[str, float]:
        """Current normal contact force on object ``name`` (N) from 'left', 'right', 'palm',
        'table' and 'objects' (other objects)."""
        f = self._force[self._index(name)]
        return {"left": f[0], "right": f[1], "palm": f[2], "table": f[3], "objects": f[4]}

    @property
    def peak_force(self) -> Dict[str, float]:
        """Peak normal contact force on each object (N) since the start or reset_peaks()."""
        return {n: float(self._peak[k]) for k, n in enumerate(self._names)}

    @property
    def peak_finger_force(self) -> Dict[str, float]:
        """Peak normal contact force of a finger on each object (N)."""
        return {n: float(self._peak_finger[k]) for k, n in enumerate(self._names)}

    def reset_peaks(self) -> None:
        """Restarts the peak-force bookkeeping (break events are kept)."""
        self._peak[:] = 0.0
        self._peak_finger[:] = 0.0

    def broken(self, name: str) -> bool:
        """True once a contact force on object ``name`` has passed its break force."""
        return self._broken[self._names[self._index(name)]]

    # ---------------------------------------------------------------- internals
    def _index(self, name: str) -> int:
        try:
            return self._names.index(name)
        except ValueError:
            raise ValueError(f"name: no object {name!r} in this world; objects: {self._names}") from None

    def _world_vector(self, v: Sequence[float]) -> np.ndarray:
        phi = self._pose[2]
        return np.array([v[0] * math.cos(phi) + v[1] * math.sin(phi),
                         -v[0] * math.sin(phi) + v[1] * math.cos(phi)])

    def _move_base(self) -> None:
        t0, dur, a, b, smooth = self._motion  # type: ignore[misc]
        u = min(1.0, (self._t + self.dt - t0) / dur)
        s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u) if smooth else u
        target = a + s * (b - a)
        self._target = target
        self.data.ctrl[0:2] = target[:2] - self._pose0[:2]
        if u >= 1.0:
            self._motion = None

    def _apply_wrenches(self) -> None:
        xf = self.data.xfrc_applied
        for k, _t0, _t1, _w in self._wrenches:
            xf[self._obj_body[k]] = 0.0
        keep = []
        for k, t0, t1, w in self._wrenches:
            if self._t < t1:
                xf[self._obj_body[k]] += w
                keep.append((k, t0, t1, w))
        self._wrenches = keep

    def _watching_breaks(self) -> bool:
        """An object can still break, or broke within the last 50 ms (its event's peak)."""
        for k, name in enumerate(self._names):
            if self._break[k] is not None and (not self._broken[name] or self._t - self._broke_at[k] < 0.05):
                return True
        return False

    def _check_breaks(self) -> None:
        for k, name in enumerate(self._names):
            bf = self._break[k]
            if bf is None:
                continue
            row = self._force[k]
            fmax = float(row.max())
            if fmax > bf and not self._broken[name]:
                self._broken[name] = True
                self._broke_at[k] = self._t
                by = ("left", "right", "palm", "table", "objects")[int(row.argmax())]
                self.events.append({"t": self._t, "object": name, "kind": "break", "force": fmax, "by": by})
            if self._broken[name]:
                for e in self.events:  # a break's peak force: its peak while the contact lasts
                    if e["object"] == name and e["kind"] == "break" and self._t - e["t"] < 0.05:
                        e["force"] = max(e["force"], fmax)

    def _row(self) -> Tuple[Any, ...]:
        # Kept raw here (one per period, on the hot path); stacked in stop_recording.
        row: List[Any] = [self._pose.copy()]
        for k, name in enumerate(self._names):
            row.append(self.object_pose_hand(name))
            row.append(self._force[k, :4].copy())
        return tuple(row)
