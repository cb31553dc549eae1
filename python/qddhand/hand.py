"""The Hand API (README, "Using it"): one interface over every backend.

Backends:

* ``Hand.simulated()`` -- the internal C++ plant (motors, driver, sensors, finger dynamics) under
  the same C++ controllers the firmware runs (:mod:`qddhand.sim`);
* ``Hand.simulated(world="mujoco", objects=[...])`` -- the same motors and controllers coupled
  to a MuJoCo world with objects (:mod:`qddhand.world`);
* ``Hand.connect(port_left, port_right)`` -- real fingers or the virtual hand over serial
  (:mod:`qddhand.remote`).

A backend implements :class:`Backend`; everything a user touches (:class:`Finger`,
:class:`FingerState`, :class:`Recording`) is written once here against that interface.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Dict, Optional, Protocol, Sequence, Tuple

import numpy as np

from .config import HandConfig

__all__ = ["Hand", "Finger", "FingerState", "Recording", "Backend", "SIDES"]

SIDES: Tuple[str, str] = ("left", "right")


@dataclasses.dataclass(frozen=True)
class FingerState:
    """One finger's measured state, SI units, finger frame (see docs/hand.md section 3)."""

    theta: np.ndarray  #: joint angles (rad)
    theta_dot: np.ndarray  #: joint velocities (rad/s)
    x: np.ndarray  #: fingertip position (m)
    x_dot: np.ndarray  #: fingertip velocity (m/s)
    q: np.ndarray  #: motor angles (rad)
    q_dot: np.ndarray  #: motor velocities (rad/s)
    i_q: np.ndarray  #: measured quadrature currents (A)
    i_d: np.ndarray  #: measured direct currents (A)
    tau_joint: np.ndarray  #: applied joint torques after limits (N m)
    tau_motor: np.ndarray  #: motor torque references after limits (N m)
    t: float  #: time (s)
    extra: Dict[str, Any] = dataclasses.field(default_factory=dict)  #: backend extras

    @classmethod
    def from_dict(cls, d: Dict[str, Any]) -> "FingerState":
        names = [f.name for f in dataclasses.fields(cls) if f.name != "extra"]
        core = {k: (float(d[k]) if k == "t" else np.asarray(d[k], dtype=float)) for k in names}
        return cls(**core, extra={k: v for k, v in d.items() if k not in core})


class Backend(Protocol):
    """What a backend provides. Sides are 0 (left) and 1 (right); arrays are float64 numpy.

    Optional: ``set_trajectory(side, x_d)`` with x_d of shape (N, 2) (m) -- the backend then
    follows a :meth:`Finger.follow` path itself (the simulated hand does so in C++); without it
    the Hand sends one Cartesian command per period.
    """

    config: HandConfig
    period: float  #: one impedance period (s)

    def set_joint_impedance(self, side: int, theta_d: np.ndarray, stiffness: np.ndarray,
                            damping: np.ndarray) -> None: ...

    def set_cartesian_impedance(self, side: int, x_d: np.ndarray, stiffness: np.ndarray,
                                damping: np.ndarray, force_limit: np.ndarray) -> None: ...

    def set_idle(self, side: int) -> None: ...

    def arm_trigger(self, side: int, displacement: float, x_d: np.ndarray, stiffness: np.ndarray,
                    damping: np.ndarray, force_limit: np.ndarray) -> None: ...

    def step(self, periods: int) -> None:
        """Advance ``periods`` impedance periods (simulation: compute; hardware: wait)."""

    def state(self, side: int) -> Dict[str, Any]:
        """Latest state as a dict with at least the FingerState fields."""

    def start_recording(self) -> None: ...

    def stop_recording(self) -> Dict[str, np.ndarray]:
        """Rows recorded since start_recording, one per impedance period."""

    def time(self) -> float: ...

    def close(self) -> None: ...


def _pair(value: Any, name: str, *, non_negative: bool = False, allow_inf: bool = False) -> np.ndarray:
    """A (2,) float array from a scalar or a pair; ValueError/TypeError naming ``name``."""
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
    return arr


class Finger:
    """One finger of a hand: commands go to its controller, state comes from its sensors."""

    def __init__(self, hand: "Hand", side: int):
        self._hand = hand
        self._side = side

    @property
    def side(self) -> str:
        """'left' or 'right'."""
        return SIDES[self._side]

    def joint_impedance(self, theta_d: Any, stiffness: Any, damping: Any) -> None:
        """Joint-space impedance: tau = K (theta_d - theta) - B theta_dot.

        theta_d (rad, (2,)), stiffness (N m/rad), damping (N m s/rad): scalars or pairs, >= 0.
        Bad input raises before anything reaches a motor.
        """
        self._hand._backend.set_joint_impedance(
            self._side, _pair(theta_d, "theta_d"), _pair(stiffness, "stiffness", non_negative=True),
            _pair(damping, "damping", non_negative=True))
        self._hand._paths.pop(self._side, None)

    def cartesian_impedance(self, x_d: Any, stiffness: Any, damping: Any,
                            force_limit: Any = None) -> None:
        """Cartesian impedance in the finger frame: F = Kx (x_d - x) - Bx x_dot, tau = J^T F.

        x_d (m, (2,)), stiffness (N/m), damping (N s/m): scalars or pairs, >= 0. force_limit (N):
        None (no limit), a scalar or a pair; each component of the spring force Kx (x_d - x) is
        clamped to +-limit, then the spring-damper sum again, so the damping keeps braking a
        finger whose spring is at the limit and |F| never exceeds it.
        """
        fl = np.array([np.inf, np.inf]) if force_limit is None else _pair(
            force_limit, "force_limit", non_negative=True, allow_inf=True)
        self._hand._backend.set_cartesian_impedance(
            self._side, _pair(x_d, "x_d"), _pair(stiffness, "stiffness", non_negative=True),
            _pair(damping, "damping", non_negative=True), fl)
        self._hand._paths.pop(self._side, None)

    def idle(self) -> None:
        """Zero current: the finger goes limp."""
        self._hand._paths.pop(self._side, None)
        self._hand._backend.set_idle(self._side)

    def follow(self, x_d: Any, stiffness: Any, damping: Any, force_limit: Any = None) -> int:
        """Cartesian impedance along a path: one desired fingertip position (m, finger frame)
        per impedance period, shape (N, 2), consumed by the next N periods of
        :meth:`Hand.step` / :meth:`Hand.run`. Backends that can follow a path themselves (the
        simulated hand: in C++) get it whole; others get one command per period. Returns N.
        """
        path = np.asarray(x_d, dtype=float)
        if path.ndim != 2 or path.shape[1] != 2 or len(path) == 0:
            raise ValueError(f"x_d: expected shape (N, 2) with N >= 1 (m), got {path.shape}")
        if not np.isfinite(path).all():
            raise ValueError("x_d: must be finite")
        self.cartesian_impedance(path[0], stiffness, damping, force_limit)
        backend = self._hand._backend
        if hasattr(backend, "set_trajectory"):
            backend.set_trajectory(self._side, path)
            self._hand._paths.pop(self._side, None)
        else:
            fl = np.array([np.inf, np.inf]) if force_limit is None else _pair(
                force_limit, "force_limit", non_negative=True, allow_inf=True)
            self._hand._paths[self._side] = [path, 0, _pair(stiffness, "stiffness"),
                                             _pair(damping, "damping"), fl]
        return len(path)

    def arm_trigger(self, displacement: float, x_d: Any, stiffness: Any, damping: Any,
                    force_limit: Any = None) -> None:
        """Smack-and-snatch trigger, run by the controller: once the fingertip has moved more
        than ``displacement`` (m) from where it is now, switch to this Cartesian command."""
        d = float(displacement)
        if not np.isfinite(d) or d <= 0:
            raise ValueError(f"displacement: must be finite and > 0 (m), got {displacement!r}")
        fl = np.array([np.inf, np.inf]) if force_limit is None else _pair(
            force_limit, "force_limit", non_negative=True, allow_inf=True)
        self._hand._backend.arm_trigger(
            self._side, d, _pair(x_d, "x_d"), _pair(stiffness, "stiffness", non_negative=True),
            _pair(damping, "damping", non_negative=True), fl)

    @property
    def state(self) -> FingerState:
        """Latest measured state (see :class:`FingerState`)."""
        return FingerState.from_dict(self._hand._backend.state(self._side))

    def __repr__(self) -> str:
        return f"<Finger {self.side}>"


class Recording:
    """Context manager returned by :meth:`Hand.record`; ``data`` is filled on exit.

    ``data`` is a dict of numpy arrays, one row per impedance period: ``t``, and for each finger
    ``<side>.<signal>`` with desired (``*_desired``), commanded and measured signals kept apart.
    """

    def __init__(self, hand: "Hand"):
        self._hand = hand
        self.data: Dict[str, np.ndarray] = {}

    def __enter__(self) -> "Recording":
        self._hand._backend.start_recording()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.data = self._hand._backend.stop_recording()


class Hand:
    """A two-finger hand on some backend. Use the constructors below, ideally in ``with``."""

    def __init__(self, backend: Backend):
        self._backend = backend
        self.fingers: Tuple[Finger, Finger] = (Finger(self, 0), Finger(self, 1))
        # Paths fed one period at a time (backends without set_trajectory): side -> [path,
        # next row, stiffness, damping, force limit].
        self._paths: Dict[int, list] = {}

    @classmethod
    def simulated(cls, config: Optional[HandConfig] = None, *, world: str = "internal",
                  objects: Sequence[Any] = (), seed: int = 0, **options: Any) -> "Hand":
        """A simulated hand. ``world="internal"``: the fast C++ plant (options of
        :class:`qddhand.sim.SimBackend`); ``world="mujoco"``: a MuJoCo world with ``objects``."""
        config = HandConfig.thesis() if config is None else config
        if not isinstance(config, HandConfig):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        config.validate()
        if world == "internal":
            if objects:
                raise ValueError("objects: the internal plant has no objects; use world='mujoco'")
            from .sim import SimBackend

            return cls(SimBackend(config, seed=seed, **options))
        if world == "mujoco":
            from .world import MujocoBackend

            return cls(MujocoBackend(config, objects=list(objects), seed=seed, **options))
        raise ValueError(f"world: expected 'internal' or 'mujoco', got {world!r}")

    @classmethod
    def connect(cls, port_left: str, port_right: str, *, config: Optional[HandConfig] = None,
                **options: Any) -> "Hand":
        """Real fingers or the virtual hand: one serial port per finger."""
        from .remote import SerialBackend

        config = HandConfig.thesis() if config is None else config
        return cls(SerialBackend(port_left, port_right, config, **options))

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
        """One impedance period (s)."""
        return self._backend.period

    @property
    def t(self) -> float:
        """Hand time (s)."""
        return self._backend.time()

    @property
    def backend(self) -> Backend:
        """The backend object (for backend-specific extras)."""
        return self._backend

    def step(self) -> None:
        """Advance one impedance period."""
        if self._paths:
            self._step_paths(1)
        else:
            self._backend.step(1)

    def _step_paths(self, periods: int) -> None:
        """Periods with per-period path commands from :meth:`Finger.follow`."""
        for _ in range(periods):
            if not self._paths:
                self._backend.step(1)
                continue
            for side, p in list(self._paths.items()):
                path, i, k, b, fl = p
                self._backend.set_cartesian_impedance(side, path[i], k, b, fl)
                p[1] = i + 1
                if p[1] >= len(path):
                    del self._paths[side]
            self._backend.step(1)

    def run(self, seconds: float) -> None:
        """Advance ``seconds`` (rounded to whole periods). Simulation: as fast as it computes;
        hardware: waits in real time."""
        s = float(seconds)
        if not np.isfinite(s) or s < 0:
            raise ValueError(f"seconds: must be finite and >= 0, got {seconds!r}")
        n = int(round(s / self.period))
        if n and self._paths:
            self._step_paths(n)
        elif n:
            self._backend.step(n)

    def record(self) -> Recording:
        """``with hand.record() as rec: hand.run(2.0)`` then ``rec.data``."""
        return Recording(self)

    def close(self) -> None:
        """Frees the plant / closes the ports. Safe to call twice."""
        self._backend.close()

    def __enter__(self) -> "Hand":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<Hand backend={type(self._backend).__name__} t={self.t:.3f}s>"
