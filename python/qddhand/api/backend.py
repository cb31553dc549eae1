"""The protocol every backend serves (:class:`Backend`), what a backend may offer beyond it
(:data:`CAPABILITIES`) and the bus that shares a backend's rows among their readers
(:class:`RowBus`: a Hand owns one, its run loop pumps it; a Recording and a live plot read
from it). The backends (qddhand/backends/) implement the protocol; the Hand
(:mod:`.hand`) drives it.
"""

from __future__ import annotations

from typing import Any, Dict, FrozenSet, Optional, Protocol

import numpy as np

from .config import HandConfig
from .core import FingerState

__all__ = ["Backend", "CAPABILITIES", "RowBus"]

#: What a backend may offer beyond the common contract:
#: ``place`` -- put a finger at rest at a pose (simulators);
#: ``truth`` -- simulator-only columns (``*_true``, ``contact_force``);
#: ``world`` -- objects, a table, a moving hand (MuJoCo);
#: ``external_force`` -- push a fingertip with a known force (the internal plant);
#: ``calibrate`` -- the firmware's calibration run (docs/calibration.md).
CAPABILITIES = frozenset({"place", "truth", "world", "external_force", "calibrate"})


class Backend(Protocol):
    """What a backend provides. Sides are 0 (left) and 1 (right); arrays are float64 numpy.

    Commands go to the firmware application unchanged, through each finger's :meth:`port`:
    each raises :data:`CommandRefusedError` when the application refuses it and nothing
    reaches a motor. Arguments arrive already checked by :class:`Finger` (shapes,
    finiteness, signs). ``config`` follows every register the Finger writes.
    """

    kind: str  #: "internal", "mujoco" or "serial" (the schema's backend names)
    capabilities: FrozenSet[str]  #: a subset of CAPABILITIES
    #: What a serial link streams (columns, rate_hz, state_columns; docs/protocol.md); None on
    #: a simulator, whose every column is there every tick.
    telemetry: Optional[Dict[str, Any]]
    config: HandConfig  #: the hand description in use

    @property
    def period(self) -> float:
        """The impedance period now (s): follows ``control.impedance_rate``."""

    def port(self, side: int) -> Any:
        """The finger's command port (a ``_core.FingerPort``, the one C++ interface every
        backend implements): set_idle, set_joint_impedance, set_cartesian_impedance,
        set_motor_currents, arm_trigger, disarm_trigger, clear_faults, follow,
        stop_trajectory, get_param, set_param (by dotted name), start_calibration. Each goes
        to the firmware application unchanged and raises :data:`CommandRefusedError` when it
        refuses. The port is the backend's to hand out: the API never imports ``_core``."""

    # With the ``calibrate`` capability (docs/calibration.md): the report of the firmware's
    # run (a dict; the port's start_calibration starts one).
    def calibration(self, side: int) -> Dict[str, Any]: ...

    def set_heartbeat(self, on: bool) -> None:
        """Feeds (True, the default) or starves the firmware's watchdog."""

    def place(self, side: int, theta: np.ndarray) -> None:
        """Puts a finger at rest at joint angles theta (rad), encoders re-homed there
        ('place' capability; NotSupportedError otherwise)."""

    def step(self, periods: int) -> None:
        """Advance ``periods`` impedance periods (simulation: compute; hardware: wait)."""

    def state(self, side: int) -> "FingerState": ...

    def faults(self, side: int) -> int:
        """The latched fault bits now (``FingerState.faults``), cheaply: Hand.run() reads them
        after every chunk."""

    def start_recording(self) -> None: ...

    def stop_recording(self) -> Dict[str, np.ndarray]:
        """Rows since start_recording: ``t`` and ``<side>.<column>`` for every schema column
        this backend produces, one row per impedance period (per telemetry frame)."""

    def take_recording(self) -> Dict[str, np.ndarray]:
        """Rows since the last take (or start_recording), as stop_recording gives them; the
        recording goes on and no row falls between two takes (streaming to disk)."""

    def time(self) -> float: ...

    def close(self) -> None: ...


class RowBus:
    """The hand's rows, shared: the backend has one recorder per finger, and every consumer
    of rows (a :class:`Recording`, a live plot, :mod:`qddhand.live`) reads the same rows from
    it, so none misses a row another took. A consumer has ``_wants(t)`` (rows are due now, at
    hand time t), ``_feed(rows)`` and ``chunk`` (the longest run() chunk it tolerates, s, or
    None). The backend records while any consumer is attached; when one is due, after a
    chunk of :meth:`Hand.run`, the bus takes the rows since the last take and feeds them to
    every consumer in attach order."""

    def __init__(self, backend: "Backend"):
        self._backend = backend
        self.consumers: list = []

    def attach(self, consumer: Any) -> None:
        if consumer in self.consumers:
            raise RuntimeError(f"{consumer!r} already reads this hand's rows")
        if not self.consumers:
            self._backend.start_recording()
        else:  # the rows so far belong to those already reading, not to the newcomer
            self._share(self._backend.take_recording())
        self.consumers.append(consumer)

    def _share(self, rows: Dict[str, np.ndarray]) -> None:
        for c in list(self.consumers):
            c._feed(rows)

    def detach(self, consumer: Any) -> None:
        """Feeds every consumer the rows so far, then lets ``consumer`` go (the last one
        stops the backend's recording)."""
        if consumer not in self.consumers:
            return
        last = len(self.consumers) == 1
        self._share(self._backend.stop_recording() if last else self._backend.take_recording())
        self.consumers.remove(consumer)

    def pump(self, t: float) -> None:
        """After a chunk of run(): takes and shares the rows when a consumer wants them."""
        for c in self.consumers:
            if c._wants(t):
                self._share(self._backend.take_recording())
                return

    def chunk(self, default: float) -> float:
        """The run() chunk (s of hand time) every consumer tolerates."""
        wishes = [c.chunk for c in self.consumers if c.chunk is not None]
        return min([default] + wishes)
