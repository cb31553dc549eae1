"""The internal simulated hand: :class:`SimBackend` over the C++ hand (``_core.HandSim``).

Each finger is the finger firmware application -- the very code the ESP32 runs, in float:
modes, the trajectory ring, the trigger, limits, faults, the watchdog -- on a C++ plant: two
BLDC motors in the d-q frame with back-EMF, cogging and friction, a 12 V PWM driver, noisy
quantised current sensing, 16384-count encoders, the belt and bevel differential and the 2R
finger's rigid-body dynamics with hard stops (cpp/src/drive/hand_sim.hpp). Commands go to the
application's command API directly; ``step(n)`` runs ``n`` impedance periods in one C++ call,
feeding the watchdog and the trajectory ring as the host does over serial, and recordings are
written in C++ (one row per impedance period, the internal backend's columns of the schema,
``qddhand.SCHEMA``).

    import qddhand as qh
    with qh.Hand.simulated(gravity=False) as hand:
        hand.left.cartesian_impedance([0.0, 0.06], stiffness=100, damping=2)
        hand.run(1.0)
"""

from __future__ import annotations

from typing import Any, Dict, FrozenSet, Optional, Sequence

import numpy as np

from .. import _core
from .truth import as_truth
from ..api.config import HandConfig, side_index as _side

__all__ = ["SimBackend", "SimulationDiverged", "DEFAULT_POSE"]

#: Joint angles (rad) each finger starts at unless ``theta0`` says otherwise: the homing pose
#: of the default hand description (``hand.home_theta1/2``; a config's own pose is used).
DEFAULT_POSE = np.array([HandConfig.thesis().hand.home_theta1, HandConfig.thesis().hand.home_theta2])

_RESERVE_ROWS = 20000  # rows reserved when a recording starts (it grows beyond that)


class SimulationDiverged(RuntimeError):
    """The plant's state ran away or became NaN; the message names the likely cause."""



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
    """The internal simulated hand behind :class:`qddhand.Hand` (``Hand.simulated()``); it
    implements :class:`qddhand.hand.Backend`.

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
    * ``substeps`` (1): electrical sub-steps per FOC period (200 us at the default 5 kHz). The
      currents' integrator is exact for the period's held voltage at the mechanics' constant
      speed, so more sub-steps give the same result to rounding and cost more.
    * ``mechanical_ratio`` (1): electrical sub-steps per step of the finger's mechanics (at
      most ``substeps``; with 1 sub-step the mechanism moves once per FOC period, 200 us).
    * ``sensor_noise`` (True): False makes current sensing ideal.
    * ``hold`` ("free"): "locked" holds the rotors on a dynamometer (torque tests).
    * ``truth``: None (the plant is what ``config`` describes), a :class:`qddhand.HandTruth`
      or a TOML file of one: the plant's hidden truth, which the firmware is not told
      (docs/calibration.md); ``Hand.calibrate()`` finds what it can of it.
    """

    kind = "internal"
    capabilities: FrozenSet[str] = frozenset({"place", "truth", "external_force", "calibrate"})
    telemetry = None  #: no link: every column every tick

    def __init__(self, config: HandConfig, seed: int = 0, *, finger_attached: bool = True,
                 gravity: bool = True, gravity_vector: Sequence[float] = (0.0, -9.81),
                 surface: Any = None, theta0: Any = None, id_control: Optional[bool] = None,
                 special_case: Optional[bool] = None, substeps: int = 1,
                 mechanical_ratio: int = 1, sensor_noise: bool = True, hold: str = "free",
                 truth: Any = None):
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
                                  hold=str(hold), sensor_noise=bool(sensor_noise),
                                  truth=as_truth(truth, cfg))
        for s, name in enumerate(("left", "right")):
            pose = theta0.get(name) if isinstance(theta0, dict) else theta0
            home = (cfg.hand.home_theta1, cfg.hand.home_theta2)
            self._sim.place(s, _vec2(home if pose is None else pose, "theta0"))
            surf = surface.get(name) if isinstance(surface, dict) else surface
            if surf is not None:
                if len(surf) != 2:
                    raise ValueError("surface: expected (point, normal) in the finger frame (m)")
                self._sim.set_surface(s, _vec2(surf[0], "surface point"),
                                      _vec2(surf[1], "surface normal"))
        # The hot path of a Python control loop: bound C++ methods, no Python in between.
        self.state = self._sim.state
        self.faults = self._sim.faults
        self._ports = (self._sim.finger_port(0), self._sim.finger_port(1))

    # -- the Backend protocol (hand.py); every command is the firmware app's --------------
    def port(self, side: int) -> "_core.FingerPort":
        """The finger's command port (the app's command API; C++ feeds a path's ring)."""
        return self._ports[side]

    @property
    def period(self) -> float:
        """The impedance period now (s): follows ``control.impedance_rate``."""
        return self._sim.period

    def calibration(self, side: int) -> Dict[str, Any]:
        """The finger's calibration report (a dict, docs/calibration.md)."""
        return self._sim.calibration(side)

    def reboot(self, side: int) -> None:
        """Power-cycles a finger's firmware: it loads what its store (memory here) holds and,
        as the ESP32's boot does, takes the pose for the homing pose where its encoders cannot
        say more (a record without a joint zero); with a stored joint zero, or with no record
        (the simulated encoders' nominal mounting reads zero at q = 0), the encoders give the
        true pose and the homing pose only picks the motor turn."""
        self._sim.reboot(_side(side))

    def set_heartbeat(self, on: bool) -> None:
        """Off: only commands feed the watchdog, as from a silent host over serial (the
        segments the feeder appends to a playing path are commands too)."""
        self._sim.set_heartbeat(bool(on))

    def place(self, side: int, theta: np.ndarray) -> None:
        """Puts a finger at rest at ``theta`` (rad) and re-homes its encoders there. The
        firmware measures the new pose at its next impedance tick: step once before reading
        the state or starting a path (a path's first line starts at the measured tip)."""
        self._sim.place(_side(side), _vec2(theta, "theta"))

    def step(self, periods: int) -> None:
        """Runs ``periods`` impedance periods in C++; :class:`SimulationDiverged` on runaway."""
        try:
            self._sim.run(periods)
        except RuntimeError as exc:
            raise SimulationDiverged(str(exc)) from None

    def start_recording(self, capacity: int = _RESERVE_ROWS) -> None:
        """Starts recording; ``capacity`` rows are reserved up front (more still fit)."""
        self._sim.start_recording(int(capacity))

    def stop_recording(self) -> Dict[str, np.ndarray]:
        if not self._sim.recording:
            return {}
        return self._sim.stop_recording()

    def take_recording(self) -> Dict[str, np.ndarray]:
        """The rows since the last take; recording goes on (Recording streaming to disk)."""
        return self._sim.take_recording()

    def time(self) -> float:
        return self._sim.time

    def close(self) -> None:
        """Stops any recording (the plant itself is a few kB)."""
        if self._sim.recording:
            self._sim.stop_recording()

    # -- simulation extras ----------------------------------------------------------------
    @property
    def sim(self) -> "_core.HandSim":
        """The C++ hand (plant extras, faults, torque constant)."""
        return self._sim

    def set_joint_angles(self, side: Any, theta: Any) -> None:
        """Same as :meth:`place`."""
        self.place(side, theta)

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
        """The tau* rule (idle only: these are the app's registers control.special_case,
        control.theta2_threshold (rad), control.tau_star (N m))."""
        s = _side(side)
        for name, value in (("control.special_case", 1.0 if enabled else 0.0),
                            ("control.theta2_threshold", theta2_threshold),
                            ("control.tau_star", tau_star)):
            self.config.set(name, self._ports[s].set_param(name, float(value)))
