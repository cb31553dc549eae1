"""The Hand API: one interface over every backend (docs/state.md: the state and recording schema).

Backends:

* ``Hand.simulated()`` -- the finger firmware application (the code the ESP32 runs) on the
  internal C++ plant: motors, driver, sensors, finger dynamics (:mod:`qddhand.backends.sim`);
* ``Hand.simulated(world="mujoco", objects=[...])`` -- the same application and motors coupled
  to a MuJoCo world with objects (:mod:`qddhand.world`, :mod:`qddhand.backends.mujoco`);
* ``Hand.connect(port_left, port_right)`` -- real fingers or the virtual hand over serial
  (:mod:`qddhand.backends.serial`).

Every control feature is the firmware application's, on every backend: modes and gains,
the trajectory ring behind :meth:`Finger.follow`, the stiffness trigger, limits, the watchdog,
faults and :meth:`Finger.clear_faults`, parameters by name. A backend only carries commands to
it and reports back; each implements :class:`~qddhand.api.backend.Backend`, and everything a
user touches (:class:`Finger`, :class:`FingerState`, the Recording) is written once.

This module is the lowest layer (qddhand/__init__.py): it cannot import the backends, the
recording or the calibration its Hand offers (``Hand.simulated``, ``Hand.connect``,
``Hand.record``, ``Hand.calibrate``). Each of those packages registers what it serves with
:func:`serve` when it is imported, and ``qddhand/__init__.py`` imports them all, so they are in
place before any Hand exists.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Dict, FrozenSet, Optional, Sequence, Tuple

import numpy as np

from . import core, paths, schema
from .backend import CAPABILITIES, Backend, RowBus
from .config import HandConfig
from .core import LinkError
from .errors import CommandRefusedError, FingerFaultError, NotSupportedError

if TYPE_CHECKING:
    from ..recording import Recording

__all__ = ["Hand", "Finger", "FingerState", "Recording", "RowBus", "Backend", "SIDES",
           "CAPABILITIES", "CommandRefusedError", "NotSupportedError", "FingerFaultError", "SCHEMA",
           "fault_names", "load_recording", "serve"]

SIDES: Tuple[str, str] = ("left", "right")
_RUN_CHUNK = 0.05  # s of hand time per backend call in Hand.run (how soon Ctrl-C lands)
#: Longest Hand.run() (s of hand time) one call takes: a bound on a typo (1e30) that would
#: otherwise run for ever; a longer experiment loops over run().
RUN_MAX = 1e6
_FLOAT32_MAX = float(np.finfo(np.float32).max)  # the firmware computes in float32

#: One finger's state after the latest impedance tick, the same type on every backend: its
#: attributes are the schema's columns (``SCHEMA``, docs/state.md) plus ``t``, ``backend`` and
#: ``fault_names``; asking for a column the backend does not produce raises AttributeError.
FingerState = core.FingerState
#: The state and recording schema: one dict per column (name, width, unit, frame, source,
#: backends, meaning), defined once in C++ (:mod:`qddhand.schema`, docs/state.md).
SCHEMA = schema.SCHEMA
fault_names = schema.fault_names

#: What the layers above the API serve it, by name (see the module docstring): "internal",
#: "mujoco" -> ``(config, **options) -> Backend``; "serial" -> ``(port_left, port_right,
#: config, **options) -> Backend`` (backends/__init__.py); "Recording", "load_recording"
#: (recording/__init__.py); "calibrate" (calibration/__init__.py).
_SERVED: Dict[str, Callable[..., Any]] = {}


def serve(**entries: Callable[..., Any]) -> None:
    """Registers what a layer above the API serves the Hand (see :data:`_SERVED`)."""
    _SERVED.update(entries)


def _served(name: str) -> Callable[..., Any]:
    try:
        return _SERVED[name]
    except KeyError:
        raise RuntimeError(f"qddhand: nothing serves {name!r} yet; import qddhand (its __init__ "
                           "imports the layers that serve the Hand)") from None


def __getattr__(name: str) -> Any:
    # qddhand.hand.Recording / load_recording, as before the layers: served by recording/.
    if name in ("Recording", "load_recording"):
        return _served(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_NUMBER = (float, int)  # exact types: bool (an int subclass) is refused below


def _pair(value: Any, name: str, *, non_negative: bool = False, allow_inf: bool = False) -> np.ndarray:
    """A (2,) float array from a scalar or a pair; ValueError/TypeError naming ``name``."""
    # Fast path for the common arguments (a Python number, a float64 (2,) array): checked
    # with plain floats, since numpy's per-call overhead would dominate a command's cost.
    t = type(value)
    pair = (t is list or t is tuple) and len(value) == 2 and type(value[0]) in _NUMBER \
        and type(value[1]) in _NUMBER
    if t in _NUMBER or pair or (t is np.ndarray and value.shape == (2,) and value.dtype == np.float64):
        if t in _NUMBER:
            a = b = float(value)
        else:
            a, b = (float(value[0]), float(value[1])) if pair else value.tolist()
        if a != a or b != b or (not allow_inf and not (math.isfinite(a) and math.isfinite(b))):
            raise ValueError(f"{name}: must be finite, got {[a, b]}")
        if non_negative and (a < 0 or b < 0):
            raise ValueError(f"{name}: must be >= 0, got {[a, b]}")
        if _FLOAT32_MAX < abs(a) < math.inf or _FLOAT32_MAX < abs(b) < math.inf:
            raise ValueError(f"{name}: {[a, b]} is outside the float32 range the firmware "
                             "computes in (|value| <= 3.4e38)")
        return np.array((a, b))
    if (t is bool or t is str or t is bytes or (t is np.ndarray and value.dtype.kind not in "iuf")
            or ((t is list or t is tuple) and any(type(v) in (bool, str, bytes) for v in value))):
        raise TypeError(f"{name}: expected a number or a pair of numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a number or a pair of numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.array([arr, arr], dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name}: expected a scalar or shape (2,), got shape {arr.shape}")
    if np.isnan(arr).any() or (not allow_inf and not np.isfinite(arr).all()):
        raise ValueError(f"{name}: must be finite, got {arr.tolist()}")
    if non_negative and (arr < 0).any():
        raise ValueError(f"{name}: must be >= 0, got {arr.tolist()}")
    big = np.abs(arr)
    if ((big > _FLOAT32_MAX) & np.isfinite(big)).any():
        raise ValueError(f"{name}: {arr.tolist()} is outside the float32 range the firmware "
                         "computes in (|value| <= 3.4e38)")
    return arr


_NO_LIMIT = np.array([np.inf, np.inf])
_NO_LIMIT.flags.writeable = False  # shared by every call without a limit


def _limit(force_limit: Any) -> np.ndarray:
    if force_limit is None:
        return _NO_LIMIT
    return _pair(force_limit, "force_limit", non_negative=True, allow_inf=True)


class Finger:
    """One finger of a hand: commands go to its firmware application, state comes from its
    report. The same methods, with the same meaning, on every backend."""

    def __init__(self, hand: "Hand", side: int):
        # The backend, not the hand: no Hand <-> Finger reference cycle, so a dropped Hand
        # closes its ports at once instead of at the next garbage collection.
        self._backend = hand._backend
        self._side = side
        self._port = hand._backend.port(side)  # the finger's command port (_core.FingerPort)
        self._seen = hand._seen  # fault bits already reported, per side (shared with the Hand)
        self._recs = hand._recordings  # Recordings in progress: they log accepted commands

    def _log(self, command: str, **args: Any) -> None:
        """Appends an accepted command and its arguments to every recording in progress."""
        entry = {"t": self._backend.time(), "finger": self.side, "command": command}
        for k, v in args.items():
            entry[k] = v.tolist() if isinstance(v, np.ndarray) else v
        for rec in self._recs:
            rec.commands.append(entry)

    @property
    def side(self) -> str:
        """'left' or 'right'."""
        return SIDES[self._side]

    def joint_impedance(self, theta_d: Any, stiffness: Any, damping: Any) -> None:
        """Joint-space impedance: tau = K (theta_d - theta) - B theta_dot.

        theta_d (rad, (2,)), stiffness (N m/rad), damping (N m s/rad): scalars or pairs, >= 0.
        Bad input raises before anything reaches a motor; a refusal by the firmware (a
        latched fault) raises CommandRefusedError. Stops a running trajectory.
        """
        th, k, b = (_pair(theta_d, "theta_d"), _pair(stiffness, "stiffness", non_negative=True),
                    _pair(damping, "damping", non_negative=True))
        self._port.set_joint_impedance(th, k, b)
        if self._recs:
            self._log("joint_impedance", theta_d=th, stiffness=k, damping=b)

    def cartesian_impedance(self, x_d: Any, stiffness: Any, damping: Any,
                            force_limit: Any = None) -> None:
        """Cartesian impedance in the finger frame: F = Kx (x_d - x) - Bx x_dot, tau = J^T F.

        x_d (m, (2,)) within the finger's reach (|x_d| <= l1 + l2, else CommandRefusedError
        'unreachable'), stiffness (N/m), damping (N s/m): scalars or pairs, >= 0.
        force_limit (N): None (no limit), a scalar or a pair; each component of the spring
        force Kx (x_d - x) is clamped to +-limit, then the spring-damper sum again, so the
        damping keeps braking a finger whose spring is at the limit and |F| never exceeds it.
        Stops a running trajectory.
        """
        x, k, b, lim = (_pair(x_d, "x_d"), _pair(stiffness, "stiffness", non_negative=True),
                        _pair(damping, "damping", non_negative=True), _limit(force_limit))
        self._port.set_cartesian_impedance(x, k, b, lim)
        if self._recs:
            self._log("cartesian_impedance", x_d=x, stiffness=k, damping=b, force_limit=lim)

    def motor_currents(self, i_q: Any) -> None:
        """Motor current mode: both motors' quadrature current references, held as given.

        i_q (A, motor frame, (2,) or a scalar for both): each within +-motor.max_current, else
        CommandRefusedError 'out_of_range' (never clamped). The firmware's FOC loops track
        them; no impedance law runs, so nothing holds the finger but the watchdog, the
        joint-limit trip and the fault checks, which act as in every mode. For bring-up checks
        (torque sign), identification runs and control loops of your own (docs/state.md:
        ``tau_motor`` = kt i_q). Stops a running trajectory.
        """
        iq = _pair(i_q, "i_q")
        self._port.set_motor_currents(iq)
        if self._recs:
            self._log("motor_currents", i_q=iq)

    def idle(self) -> None:
        """Zero current: the finger goes limp (also ends the safe state after a trip)."""
        self._port.set_idle()
        if self._recs:
            self._log("idle")

    def follow(self, path: Any, stiffness: Any, damping: Any, force_limit: Any = None, *,
               loop: bool = False) -> float:
        """Cartesian impedance along a path, played by the firmware's trajectory ring from the
        fingertip's position; :meth:`Hand.step` / :meth:`Hand.run` advance it. ``path`` is an
        (N, 7) segment array (:mod:`qddhand.paths`: lines, circles, holds) or (N, 2) desired
        fingertip positions (m), one per impedance period, which become lines through every
        fifth sample (:func:`qddhand.paths.from_samples`). Gains as in
        :meth:`cartesian_impedance`. ``loop`` repeats the path (it must fit the ring, 8
        segments). Returns the path's duration (s). Any other command stops it.
        """
        arr = np.asarray(path, dtype=float)
        if arr.ndim == 2 and arr.shape[1] == 2:
            arr = paths.from_samples(arr, self._backend.period)
        elif not (arr.ndim == 2 and arr.shape[1] == 7):
            raise ValueError(f"path: expected (N, 7) segments (qddhand.paths) or (N, 2) "
                             f"positions (m), got shape {arr.shape}")
        seg = paths.check(arr)
        k, b, lim = (_pair(stiffness, "stiffness", non_negative=True),
                     _pair(damping, "damping", non_negative=True), _limit(force_limit))
        self._port.follow(seg, k, b, lim, bool(loop))
        duration = float(seg[:, 1].sum())
        if self._recs:
            self._log("follow", segments=seg, stiffness=k, damping=b, force_limit=lim,
                      loop=bool(loop), duration=duration)
        return duration

    def stop(self) -> None:
        """Stops a trajectory where it is (the finger holds its last target)."""
        self._port.stop_trajectory()
        if self._recs:
            self._log("stop")

    def arm_trigger(self, displacement: float, x_d: Any, stiffness: Any, damping: Any,
                    force_limit: Any = None) -> None:
        """Smack-and-snatch trigger, run by the firmware: once the fingertip has moved more
        than ``displacement`` (m) from where it is now, switch to this Cartesian command."""
        if type(displacement) not in _NUMBER:
            raise TypeError(f"displacement: expected a number (m), got {displacement!r}")
        d = float(displacement)
        if not np.isfinite(d) or d <= 0:
            raise ValueError(f"displacement: must be finite and > 0 (m), got {displacement!r}")
        x, k, b, lim = (_pair(x_d, "x_d"), _pair(stiffness, "stiffness", non_negative=True),
                        _pair(damping, "damping", non_negative=True), _limit(force_limit))
        self._port.arm_trigger(d, x, k, b, lim)
        if self._recs:
            self._log("arm_trigger", displacement=d, x_d=x, stiffness=k, damping=b,
                      force_limit=lim)

    def disarm_trigger(self) -> None:
        """Disarms a waiting trigger."""
        self._port.disarm_trigger()
        if self._recs:
            self._log("disarm_trigger")

    def clear_faults(self) -> None:
        """Clears latched faults (watchdog, joint limit, over-temperature, sensor); the mode
        stays, and a cause that persists latches its fault again on the next tick (and
        :meth:`Hand.run` then raises :class:`FingerFaultError` again)."""
        self._port.clear_faults()
        self._seen[self._side] = 0
        if self._recs:
            self._log("clear_faults")

    @property
    def faults(self) -> list:
        """Names of the latched faults, e.g. ['watchdog']; [] when none."""
        return self.state.fault_names

    def get_param(self, name: str) -> float:
        """Reads one parameter of the hand description by its dotted name, from the finger
        (e.g. ``"control.safe_damping"``; docs/protocol.md lists the registers)."""
        return self._port.get_param(_param_name(name))

    def set_param(self, name: str, value: float) -> float:
        """Writes one parameter (the finger must be idle, else CommandRefusedError
        'wrong_mode'); returns the value the finger holds. ``control.impedance_rate`` changes
        the loop rate, the velocity estimate and the telemetry at once."""
        if type(value) not in _NUMBER and not isinstance(value, (np.floating, np.integer)):
            raise TypeError(f"value: expected a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v) or abs(v) > _FLOAT32_MAX:
            raise ValueError(f"value: must be finite and within float32 range, got {value!r}")
        held = self._port.set_param(_param_name(name), v)
        self._backend.config.set(name, held)  # the hand's description follows the finger
        if self._recs:
            self._log("set_param", name=name, value=held)
        return held

    def place(self, theta: Any) -> None:
        """Simulators only: puts the finger at rest at joint angles ``theta`` (rad) and re-homes
        its encoders there, as a homing run would. NotSupportedError on real fingers."""
        if "place" not in self._backend.capabilities:
            raise NotSupportedError(f"place: the {self._backend.kind} backend cannot move a finger "
                                    "by decree; command it (joint_impedance) instead")
        self._backend.place(self._side, _pair(theta, "theta"))

    @property
    def state(self) -> FingerState:
        """The report after the latest impedance tick (see :data:`FingerState`)."""
        return self._backend.state(self._side)

    def __repr__(self) -> str:
        return f"<Finger {self.side}>"


def _param_name(name: Any) -> str:
    if not isinstance(name, str):
        raise TypeError(f"name: expected a dotted parameter name such as 'control.safe_damping', got {name!r}")
    if name not in HandConfig.field_names():
        raise ValueError(f"name: unknown parameter {name!r}; see HandConfig.field_names()")
    return name


class Hand:
    """A two-finger hand on some backend. Use the constructors below, ideally in ``with``."""

    def __init__(self, backend: Backend):
        self._backend = backend
        # Fault bits already latched (reported by FingerFaultError, or found at the start:
        # connect reports those itself). A serial hand without telemetry has no state yet.
        try:
            self._seen = [self._faults_now(0), self._faults_now(1)]
        except LinkError:
            self._seen = [0, 0]
        self._recordings: list = []  # Recordings in progress (they log accepted commands)
        self._rows = RowBus(backend)  # recordings and live plots share the backend's rows
        self.fingers: Tuple[Finger, Finger] = (Finger(self, 0), Finger(self, 1))

    def _faults_now(self, side: int) -> int:
        return self._backend.faults(side)

    @classmethod
    def simulated(cls, config: Optional[HandConfig] = None, *, world: str = "internal",
                  objects: Sequence[Any] = (), seed: int = 0, **options: Any) -> "Hand":
        """A simulated hand. ``world="internal"``: the fast C++ plant (options of
        :class:`qddhand.backends.sim.SimBackend`); ``world="mujoco"``: a MuJoCo world with ``objects``
        (options of :class:`qddhand.backends.mujoco.MujocoBackend`). Both take ``truth=`` (a hidden
        truth, docs/calibration.md; what the MuJoCo world honours of it: its docstring)."""
        config = HandConfig.thesis() if config is None else config
        if not isinstance(config, HandConfig):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        config.validate()
        if world == "internal":
            if objects:
                raise ValueError("objects: the internal plant has no objects; use world='mujoco'")
            return cls(_served("internal")(config, seed=seed, **options))
        if world == "mujoco":
            return cls(_served("mujoco")(config, objects=list(objects), seed=seed, **options))
        raise ValueError(f"world: expected 'internal' or 'mujoco', got {world!r}")

    @classmethod
    def connect(cls, port_left: str, port_right: str, *, config: Optional[HandConfig] = None,
                **options: Any) -> "Hand":
        """Real fingers or the virtual hand: one serial port per finger."""
        config = HandConfig.thesis() if config is None else config
        return cls(_served("serial")(port_left, port_right, config, **options))

    @property
    def left(self) -> Finger:
        return self.fingers[0]

    @property
    def right(self) -> Finger:
        return self.fingers[1]

    @property
    def config(self) -> HandConfig:
        """The hand description in use."""
        return self._backend.config

    @property
    def period(self) -> float:
        """One impedance period now (s)."""
        return self._backend.period

    @property
    def t(self) -> float:
        """Hand time (s)."""
        return self._backend.time()

    @property
    def kind(self) -> str:
        """The backend: "internal", "mujoco" or "serial"."""
        return self._backend.kind

    @property
    def capabilities(self) -> FrozenSet[str]:
        """What this backend offers beyond the common contract (see CAPABILITIES)."""
        return self._backend.capabilities

    @property
    def backend(self) -> Backend:
        """The backend object (for backend-specific extras such as the MuJoCo world)."""
        return self._backend

    def step(self) -> None:
        """Advance one impedance period. Raises :class:`FingerFaultError` when a finger latched
        a fault in it, and over serial FingerLostError when a finger went silent."""
        self._backend.step(1)
        self._pump()
        self._check_faults()

    def run(self, seconds: float) -> None:
        """Advance ``seconds`` (0 to RUN_MAX = 1e6 s, rounded to whole periods). Simulation: as
        fast as it computes; hardware: waits in real time, on every finger's clock (timing
        model: :mod:`qddhand.backends.serial`). Ctrl-C (KeyboardInterrupt) stops it within 50 ms of
        hand time and leaves both fingers idle (limp) before the exception propagates. A finger
        that latches a fault stops it within 50 ms of hand time with
        :class:`FingerFaultError`; one that vanishes or goes silent, over serial, with
        ``FingerLostError`` within its watchdog period."""
        if type(seconds) not in _NUMBER and not isinstance(seconds, (np.floating, np.integer)):
            raise TypeError(f"seconds: expected a number, got {seconds!r}")
        s = float(seconds)
        if not np.isfinite(s) or s < 0 or s > RUN_MAX:
            raise ValueError(f"seconds: expected 0 to {RUN_MAX:g} s (about 11.6 days; loop "
                             f"over run() for longer), got {seconds!r}")
        n = int(round(s / self.period))
        # Bounded backend calls: Python sees a pending Ctrl-C between them. A chunk costs a
        # simulator well under a millisecond, so the split is free; over serial it waits 50 ms.
        chunk = max(1, int(round(self._rows.chunk(_RUN_CHUNK) / self.period)))
        try:
            while n > 0:
                k = min(n, chunk)
                self._backend.step(k)
                n -= k
                self._pump()
                self._check_faults()
        except KeyboardInterrupt:
            self._go_limp()
            raise

    def _pump(self) -> None:
        if self._rows.consumers:
            self._rows.pump(self.t)

    def _check_faults(self) -> None:
        for side in (0, 1):
            bits = self._faults_now(side)
            new = bits & ~self._seen[side]
            self._seen[side] = bits
            if new:
                raise FingerFaultError(SIDES[side], fault_names(new), self.t)

    @property
    def faults(self) -> Dict[str, list]:
        """Latched faults by finger, e.g. ``{'left': ['watchdog'], 'right': []}``."""
        return {SIDES[s]: self.fingers[s].faults for s in (0, 1)}

    def clear_faults(self) -> None:
        """Clears both fingers' latched faults (:meth:`Finger.clear_faults`)."""
        for f in self.fingers:
            f.clear_faults()

    def _go_limp(self) -> None:
        """Best effort after an interrupt: both fingers idle (zero current)."""
        for f in self.fingers:
            try:
                f.idle()
            except Exception:  # noqa: BLE001 - a vanished link must not mask the interrupt
                pass

    def calibrate(self, steps: Any = ("sense_offset", "align", "cogging", "home"),
                  timeout: float = 30.0) -> Any:
        """Calibrates both fingers (docs/calibration.md): current-sense offsets, electrical
        alignment (encoder direction, electrical offset, pole-pair check), each motor's cogging
        profile (compensated from then on) and the joint zero by homing against the lower
        stops, with bounded currents and speeds. Returns a
        :class:`qddhand.CalibrationResult`; the device applies and stores what it found (the
        next boot uses it). A run that cannot converge raises
        :class:`qddhand.CalibrationFailed` naming the finger and the motor, and applies nothing;
        Ctrl-C leaves both fingers idle."""
        return _served("calibrate")(self, steps, timeout)

    def set_heartbeat(self, on: bool) -> None:
        """Feeds (True, the default) or starves both fingers' watchdogs: with it off, an active
        finger trips ``watchdog`` after ``control.watchdog_timeout``, on every backend."""
        self._backend.set_heartbeat(bool(on))

    def record(self, path: Any = None, *, flush_every: float = 10.0) -> "Recording":
        """``with hand.record() as rec: hand.run(2.0)`` then ``rec.data``. With ``path``
        (a ``.parquet`` file name), the rows stream to that file every ``flush_every`` s of
        hand time while the hand runs, so memory stays bounded (docs/recordings.md)."""
        return _served("Recording")(self, path, flush_every=flush_every)

    def close(self) -> None:
        """Frees the plant / closes the ports. Safe to call twice."""
        self._backend.close()

    def __enter__(self) -> "Hand":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<Hand {self._backend.kind} t={self.t:.3f}s>"
