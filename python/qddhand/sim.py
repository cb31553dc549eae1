"""The internal simulated hand: :class:`SimBackend` over the C++ plant (``_core.HandSim``).

Each finger is a C++ plant -- two BLDC motors in the d-q frame with back-EMF, cogging and
friction, a 12 V PWM driver, noisy quantised current sensing, 16384-count encoders, the belt and
bevel differential and the 2R finger's rigid-body dynamics with hard stops -- driven by the very
``FingerController`` the firmware runs (FOC at 5 kHz, impedance at 1 kHz by default). Long runs
stay in C++: ``step(n)`` runs ``n`` impedance periods in one call, and recordings are written
in C++ into preallocated buffers.

    import qddhand as qh
    with qh.Hand.simulated(gravity=False) as hand:
        hand.left.cartesian_impedance([0.0, 0.06], stiffness=100, damping=2)
        hand.run(1.0)

Recorded signals (``rec.data``, one row per impedance period, ``<side>.<name>``, (N, 2) unless
noted; ``t`` (N,) is the time at the end of each period):

* desired: ``x_desired`` (m), ``theta_desired`` (rad);
* commanded by the controller: ``force`` (N), ``tau_joint_desired``, ``tau_joint``,
  ``tau_motor`` (N m), ``iq_ref`` (A), ``u_q``, ``u_d`` (V);
* measured by the controller's sensors: ``theta``, ``theta_dot``, ``x``, ``x_dot``, ``q``,
  ``q_dot``, ``i_q``, ``i_d``, ``temperature`` (its estimate, deg C);
* true plant state (what hardware cannot see): ``theta_true``, ``theta_dot_true``, ``x_true``,
  ``contact_force`` (N, surface on tip), ``i_q_true``, ``i_d_true``, ``shaft_torque`` (N m),
  ``temperature_true`` (deg C);
* flags (N,): ``mode``, ``special_case_active``, ``force_limited``, ``current_limited``,
  ``trigger_fired``, ``faults``.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from . import _core
from .config import HandConfig

__all__ = ["SimBackend", "SimulationDiverged", "DEFAULT_POSE"]

#: Joint angles (rad) each finger starts at unless ``theta0`` says otherwise.
DEFAULT_POSE = np.array([np.pi / 2, np.pi / 4])

_CHUNK_ROWS = 20000  # recorder buffer per chunk (rows = impedance periods)


class SimulationDiverged(RuntimeError):
    """The plant's state ran away or became NaN; the message names the likely cause."""


def _side(side: Any) -> int:
    if side in (0, "left"):
        return 0
    if side in (1, "right"):
        return 1
    raise ValueError(f"side: expected 0/'left' or 1/'right', got {side!r}")


def _vec2(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair of numbers, got {value!r}") from None
    if arr.shape != (2,):
        raise ValueError(f"{name}: expected shape (2,), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: must be finite, got {arr.tolist()}")
    return arr


class SimBackend:
    """The C++ plant behind :class:`qddhand.Hand` (see ``Hand.simulated()``).

    Options (all keyword):

    * ``finger_attached`` (True): False runs the motors without the finger mechanism (the
      thesis's motors-only run): no link mass, joint friction, stops or contacts.
    * ``gravity`` (True) and ``gravity_vector`` ((0, -9.81) m/s^2 in the finger frame: the hand
      upright, fingers pointing up).
    * ``surface``: None, or ``(point, normal)`` (m, finger frame) for a fixed surface both
      fingers can press -- or a dict ``{"left": (point, normal), ...}``.
    * ``theta0``: the starting joint angles (rad), a pair or a dict per side.
    * ``id_control``: override ``config.control.id_control`` (False: U_d = 0, thesis's R2).
    * ``special_case``: override ``config.control.special_case`` (the tau* rule).
    * ``substeps`` (2): electrical sub-steps per FOC period (2 -> 100 us at the default 5 kHz,
      a quarter of L/R; exact exponential integration of the currents).
    * ``mechanical_ratio`` (2): electrical sub-steps per step of the finger's mechanics (at
      most ``substeps``; 2 -> the mechanism moves once per FOC period, 200 us).
    * ``sensor_noise`` (True): False makes current sensing ideal.
    * ``hold`` ("free"): "locked" holds the rotors on a dynamometer (torque tests).
    """

    def __init__(self, config: HandConfig, seed: int = 0, *, finger_attached: bool = True,
                 gravity: bool = True, gravity_vector: Sequence[float] = (0.0, -9.81),
                 surface: Any = None, theta0: Any = None, id_control: Optional[bool] = None,
                 special_case: Optional[bool] = None, substeps: int = 2,
                 mechanical_ratio: int = 2, sensor_noise: bool = True, hold: str = "free"):
        if not isinstance(config, _core.HandConfigBase):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
        cfg = HandConfig.from_dict(config.to_dict()) if isinstance(config, HandConfig) else config
        if id_control is not None:
            cfg.control.id_control = 1.0 if id_control else 0.0
        if special_case is not None:
            cfg.control.special_case = 1.0 if special_case else 0.0
        cfg.validate()
        if not isinstance(substeps, (int, np.integer)) or isinstance(substeps, bool) or substeps < 1:
            raise ValueError(f"substeps: expected an integer >= 1, got {substeps!r}")
        if (not isinstance(mechanical_ratio, (int, np.integer)) or isinstance(mechanical_ratio, bool)
                or mechanical_ratio < 1):
            raise ValueError(f"mechanical_ratio: expected an integer >= 1, got {mechanical_ratio!r}")
        self.config = cfg
        self.options: Dict[str, Any] = dict(
            finger_attached=bool(finger_attached), gravity=bool(gravity),
            gravity_vector=tuple(_vec2(gravity_vector, "gravity_vector")), substeps=int(substeps),
            mechanical_ratio=min(int(mechanical_ratio), int(substeps)),
            sensor_noise=bool(sensor_noise), hold=str(hold))
        self._sim = _core.HandSim(cfg, int(seed), substeps=int(substeps),
                                  mechanical_ratio=int(mechanical_ratio),
                                  finger_attached=bool(finger_attached), gravity=bool(gravity),
                                  gravity_vector=_vec2(gravity_vector, "gravity_vector"),
                                  hold=str(hold), sensor_noise=bool(sensor_noise))
        self.period: float = self._sim.period
        self._chunks: List[Dict[str, np.ndarray]] = []
        self._recording = False
        self._closed = False
        for s, name in enumerate(("left", "right")):
            pose = theta0.get(name) if isinstance(theta0, dict) else theta0
            if pose is not None:
                self._sim.set_joint_angles(s, _vec2(pose, "theta0"))
            else:
                self._sim.set_joint_angles(s, DEFAULT_POSE)
            surf = surface.get(name) if isinstance(surface, dict) else surface
            if surf is not None:
                if len(surf) != 2:
                    raise ValueError("surface: expected (point, normal) in the finger frame (m)")
                self._sim.set_surface(s, _vec2(surf[0], "surface point"),
                                      _vec2(surf[1], "surface normal"))

    # -- the Backend protocol -------------------------------------------------------------
    def set_joint_impedance(self, side: int, theta_d: np.ndarray, stiffness: np.ndarray,
                            damping: np.ndarray) -> None:
        self._sim.joint_impedance(_side(side), theta_d, stiffness, damping)

    def set_cartesian_impedance(self, side: int, x_d: np.ndarray, stiffness: np.ndarray,
                                damping: np.ndarray, force_limit: np.ndarray) -> None:
        self._sim.cartesian_impedance(_side(side), x_d, stiffness, damping, force_limit)

    def set_idle(self, side: int) -> None:
        self._sim.idle(_side(side))

    def arm_trigger(self, side: int, displacement: float, x_d: np.ndarray, stiffness: np.ndarray,
                    damping: np.ndarray, force_limit: np.ndarray) -> None:
        self._sim.arm_trigger(_side(side), float(displacement), x_d, stiffness, damping,
                              force_limit)

    def step(self, periods: int) -> None:
        """Runs ``periods`` impedance periods in C++; :class:`SimulationDiverged` on runaway."""
        if self._recording and self._sim.rows + periods > self._capacity:
            self._flush(max(int(periods), _CHUNK_ROWS))
        try:
            self._sim.run(periods)
        except RuntimeError as exc:
            raise SimulationDiverged(str(exc)) from None

    def state(self, side: int) -> Dict[str, Any]:
        return self._sim.state(_side(side))

    def start_recording(self, capacity: int = _CHUNK_ROWS) -> None:
        self._chunks = []
        self._capacity = int(capacity)
        self._sim.start_recording(self._capacity)
        self._recording = True

    def _flush(self, next_capacity: int) -> None:
        self._chunks.append(self._sim.stop_recording())
        self._capacity = next_capacity
        self._sim.start_recording(next_capacity)

    def stop_recording(self) -> Dict[str, np.ndarray]:
        if not self._recording:
            return {}
        self._chunks.append(self._sim.stop_recording())
        self._recording = False
        chunks, self._chunks = self._chunks, []
        if len(chunks) == 1:
            return chunks[0]
        return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}

    def time(self) -> float:
        return self._sim.time

    def close(self) -> None:
        """Stops any recording and drops its buffers (the plant itself is a few kB)."""
        if self._recording:
            self._sim.stop_recording()
            self._recording = False
        self._chunks = []
        self._closed = True

    # -- simulation extras ----------------------------------------------------------------
    @property
    def sim(self) -> "_core.HandSim":
        """The C++ hand (for what the protocol does not cover)."""
        return self._sim

    def set_trajectory(self, side: Any, x_d: Any) -> None:
        """One desired fingertip position (m, finger frame) per impedance period, (N, 2): the
        finger (in Cartesian mode) follows it over the next N periods without Python."""
        arr = np.asarray(x_d, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(f"x_d: expected shape (N, 2) (m), got {arr.shape}")
        self._sim.set_trajectory(_side(side), np.ascontiguousarray(arr))

    def set_joint_angles(self, side: Any, theta: Any) -> None:
        """Puts a finger at rest at ``theta`` (rad) and re-homes its encoders there."""
        self._sim.set_joint_angles(_side(side), _vec2(theta, "theta"))

    def set_external_force(self, side: Any, force: Any) -> None:
        """A fingertip force (N, finger frame), held until changed."""
        self._sim.set_external_force(_side(side), _vec2(force, "force"))

    def set_external_motor_torque(self, side: Any, torque: Any) -> None:
        """Torques on the two rotors (N m), held until changed (motor-bench disturbances)."""
        self._sim.set_external_motor_torque(_side(side), _vec2(torque, "torque"))

    def set_surface(self, side: Any, point: Any, normal: Any) -> None:
        """A fixed surface (scale, table) through ``point`` with outward ``normal`` (finger
        frame, m); stiffness, damping and friction from ``config.contact``."""
        self._sim.set_surface(_side(side), _vec2(point, "point"), _vec2(normal, "normal"))

    def clear_surface(self, side: Any) -> None:
        """Removes a finger's surface."""
        self._sim.clear_surface(_side(side))

    def set_special_case(self, side: Any, enabled: bool, theta2_threshold: float = 0.05,
                         tau_star: float = 0.03) -> None:
        """The tau* rule: threshold (rad), tau* (N m)."""
        self._sim.set_special_case(_side(side), bool(enabled), float(theta2_threshold),
                                   float(tau_star))
