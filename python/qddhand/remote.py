"""Real fingers or the virtual hand over serial: :class:`SerialBackend` behind ``Hand.connect``.

Each finger's ESP32 runs the firmware application (``firmware/app``): every real-time loop,
the watchdog, limits, the trajectory ring, the stiffness trigger. This backend is a thin
adapter over the C++ client ``_core.SerialFinger`` (binary frames, COBS + CRC-16,
docs/protocol.md): it sends commands, and reads the finger's report, which the client rebuilds
from telemetry in C++ (the same schema as every backend, docs/state.md). Re-sends, the
trajectory feeder and refusal messages live in C++ too (cpp/src/serial/finger_link.hpp).

Every call is bounded in time: a vanished device raises :class:`DisconnectedError`, a silent one
:class:`LinkTimeoutError` (also a ``TimeoutError``), a firmware of another protocol version
:class:`VersionMismatchError`, and a refused command :class:`DeviceRefusedError` (a
``CommandRefusedError``, so a ``ValueError``) naming the command and the remedy.

    import qddhand as qh
    with qh.Hand.connect("/dev/ttyUSB0", "/dev/ttyUSB1") as hand:
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(1.0)                         # waits in real time (device clock)
"""

from __future__ import annotations

import math
from typing import Any, Dict, FrozenSet, List, Optional

import numpy as np

from . import _core
from .config import HandConfig
from .hand import NotSupportedError

__all__ = [
    "SerialBackend", "LinkError", "DisconnectedError", "LinkTimeoutError",
    "VersionMismatchError", "DeviceRefusedError", "FAULT_WATCHDOG", "FAULT_JOINT_LIMIT",
]

LinkError = _core.LinkError
DisconnectedError = _core.DisconnectedError
LinkTimeoutError = _core.LinkTimeoutError
VersionMismatchError = _core.VersionMismatchError
DeviceRefusedError = _core.DeviceRefusedError

#: Fault bits, from the firmware's table (qdd/report.hpp kFaultNames, via _core.FAULTS).
FAULT_WATCHDOG: int = _core.FAULTS["watchdog"]["bit"]
FAULT_JOINT_LIMIT: int = _core.FAULTS["joint_limit"]["bit"]


class SerialBackend:
    """Two fingers, one serial port each (see ``Hand.connect``); implements hand.Backend.

    Options (keyword):

    * ``baud`` (921600): serial speed (bits/s).
    * ``timeout`` (0.5 s): bound on every reply.
    * ``heartbeat`` (0.05 s): ping period that feeds the MCU watchdog; 0 disables it (the
      watchdog then trips after ``control.watchdog_timeout`` without commands).
    * ``telemetry_rate`` (None): telemetry per finger (Hz); None = every impedance tick when
      the line carries it, else every n-th tick for the smallest n that fits
      (``_core.telemetry_rate_for``: every second tick at 2 kHz or at 460800 baud), following
      ``control.impedance_rate``.
    * ``retries`` (1): re-sends of an idempotent command whose answer timed out (the policy:
      cpp/src/serial/finger_link.hpp); trajectory segments and triggers are never re-sent.
    * ``upload_config`` (True): write every register of ``config`` that differs on the device
      (idle mode); False adopts the left device's description instead.
    """

    kind = "serial"
    capabilities: FrozenSet[str] = frozenset()

    def __init__(self, port_left: str, port_right: str, config: HandConfig, *,
                 baud: float = 921600.0, timeout: float = 0.5, heartbeat: float = 0.05,
                 telemetry_rate: Optional[float] = None, retries: int = 1,
                 upload_config: bool = True):
        if not isinstance(config, _core.HandConfigBase):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        for name, port in (("port_left", port_left), ("port_right", port_right)):
            if not isinstance(port, str) or not port:
                raise TypeError(f"{name}: expected a serial port path, got {port!r}")
        if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
            raise ValueError(f"timeout: must be finite and > 0 (s), got {timeout!r}")
        config.validate()
        self._timeout = float(timeout)
        self._target: Optional[float] = None
        self._fingers: List[_core.SerialFinger] = []
        rate = None if telemetry_rate is None else float(telemetry_rate)
        try:
            for port in (port_left, port_right):
                self._fingers.append(_core.SerialFinger(
                    port, baud=float(baud), timeout=float(timeout), heartbeat=float(heartbeat),
                    telemetry_rate=rate, retries=int(retries), config=config))
            ids = [f.device["finger_id"] for f in self._fingers]
            if ids != [0, 1]:
                raise LinkError(f"finger ids {ids}: expected the left finger (id 0) on "
                                f"{port_left} and the right (id 1) on {port_right}")
            self.config: HandConfig = self._sync_config(config, bool(upload_config))
            for f in self._fingers:
                f.set_config(self.config)
                if rate != 0.0:
                    f.wait_device_time(0.0, self._timeout)  # the first telemetry (bounded)
        except BaseException:
            self.close()
            raise

    # -- configuration registers ------------------------------------------------------
    def _sync_config(self, config: HandConfig, upload: bool) -> HandConfig:
        names = HandConfig.field_names()
        for finger in self._fingers:
            count = finger.device["register_count"]
            if count != len(names):
                raise VersionMismatchError(
                    f"{finger.port}: the device serves {count} parameter registers, this "
                    f"package knows {len(names)}")
        out = config.copy()
        for name in names:
            for side, finger in enumerate(self._fingers):
                have = finger.get_param(name)
                if upload and np.float32(have) != np.float32(config.get(name)):
                    finger.idle()
                    finger.set_param(name, float(config.get(name)))
                elif not upload and side == 0:
                    out.set(name, have)
        return out

    @property
    def period(self) -> float:
        """The impedance period now (s): follows ``control.impedance_rate`` (set_param)."""
        return 1.0 / float(self.config.control.impedance_rate)

    def get_param(self, side: int, name: str) -> float:
        return self._fingers[side].get_param(name)

    def set_param(self, side: int, name: str, value: float) -> float:
        out = self._fingers[side].set_param(name, float(value))
        self.config.set(name, out)
        return out

    # -- commands -------------------------------------------------------------------
    def set_idle(self, side: int) -> None:
        self._fingers[side].idle()

    def set_joint_impedance(self, side: int, theta_d: np.ndarray, stiffness: np.ndarray,
                            damping: np.ndarray) -> None:
        self._fingers[side].joint_impedance(theta_d, stiffness, damping)

    def set_cartesian_impedance(self, side: int, x_d: np.ndarray, stiffness: np.ndarray,
                                damping: np.ndarray, force_limit: np.ndarray) -> None:
        self._fingers[side].cartesian_impedance(x_d, stiffness, damping, force_limit)

    def arm_trigger(self, side: int, displacement: float, x_d: np.ndarray, stiffness: np.ndarray,
                    damping: np.ndarray, force_limit: np.ndarray) -> None:
        self._fingers[side].arm_trigger(float(displacement), x_d, stiffness, damping, force_limit)

    def disarm_trigger(self, side: int) -> None:
        self._fingers[side].disarm_trigger()

    def clear_faults(self, side: int) -> None:
        self._fingers[side].clear_faults()

    def follow(self, side: int, path: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
               force_limit: np.ndarray, loop: bool) -> None:
        self._fingers[side].follow(path, stiffness, damping, force_limit, bool(loop))

    def stop_trajectory(self, side: int) -> None:
        self._fingers[side].stop_trajectory()

    def set_heartbeat(self, on: bool) -> None:
        for f in self._fingers:
            f.set_heartbeat(bool(on))

    def place(self, side: int, theta: np.ndarray) -> None:
        raise NotSupportedError("place: a finger on a serial link cannot be moved by decree")

    # -- time, state, recording ---------------------------------------------------------
    def step(self, periods: int) -> None:
        """Waits (real time, device clock of the left finger) for ``periods`` periods, and at
        least until both fingers' telemetry shows every command sent before the call (so the
        state after a step reflects them, as on a simulator: about 1 ms after an Ack)."""
        n = int(periods)
        if n < 0:
            raise ValueError(f"periods: must be >= 0, got {periods!r}")
        for f in self._fingers:
            f.wait_applied(self._timeout)
        now = self.time()
        base = now if self._target is None or self._target < now - 0.1 else self._target
        self._target = base + n * self.period
        # Bounded, with slack for a device clock that runs late (a loaded host slows the
        # virtual hand; real hardware keeps time).
        wait = 2.0 * (self._target - now) + self._timeout + 0.5
        self._fingers[0].wait_device_time(self._target - 0.5 * self.period, max(wait, 0.0))

    def state(self, side: int) -> "_core.FingerState":
        st = self._fingers[side].state()
        if st is None:
            raise LinkTimeoutError(f"{self._fingers[side].port}: no telemetry received yet")
        return st

    def start_recording(self) -> None:
        for f in self._fingers:
            f.start_recording()

    def stop_recording(self) -> Dict[str, np.ndarray]:
        """One row per telemetry frame, the fingers aligned by arrival order; ``t`` is the left
        finger's device time, ``<side>.t`` each finger's own."""
        return _core.serial_recording(self._fingers[0], self._fingers[1])

    def time(self) -> float:
        st = self._fingers[0].state()
        return 0.0 if st is None else float(st.t)

    def close(self) -> None:
        """Leaves both fingers idle (best effort) and closes the ports. Safe to call twice."""
        for f in getattr(self, "_fingers", []):
            f.close()

    # -- serial extras ---------------------------------------------------------------
    @property
    def fingers(self) -> List["_core.SerialFinger"]:
        """The two C++ clients (raw frames, statistics, link fields of telemetry)."""
        return list(self._fingers)

    def device_info(self, side: int) -> Dict[str, Any]:
        """Handshake answer: protocol and firmware versions, finger id, session id."""
        return dict(self._fingers[side].device)

    def link_stats(self, side: int) -> Dict[str, int]:
        """Host-side link counters (bytes, frames, bad frames, lost telemetry, feeder)."""
        return dict(self._fingers[side].stats())
