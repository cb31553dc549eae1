"""Real fingers or the virtual hand over serial: :class:`SerialBackend` behind ``Hand.connect``.

Each finger's ESP32 runs every real-time loop (FOC at 5 kHz, impedance at 1 kHz, the watchdog,
limits, trajectories, the stiffness trigger); this backend only sends setpoints and gains and
reads the telemetry stream, through the C++ client ``_core.SerialFinger`` (binary frames, COBS +
CRC-16, docs/protocol.md). Every call is bounded in time: a vanished device raises
:class:`DisconnectedError`, a silent one :class:`LinkTimeoutError` (also a ``TimeoutError``), a
firmware of another protocol version :class:`VersionMismatchError`, and a refused command
:class:`DeviceRefusedError` (also a ``ValueError``).

    import qddhand as qh
    with qh.Hand.connect("/dev/ttyUSB0", "/dev/ttyUSB1") as hand:
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(1.0)                         # waits in real time (device clock)
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional

import numpy as np

from . import _core
from .config import HandConfig
from .hand import SIDES

__all__ = [
    "SerialBackend", "LinkError", "DisconnectedError", "LinkTimeoutError",
    "VersionMismatchError", "DeviceRefusedError", "MODE_NAMES", "FAULT_WATCHDOG",
    "FAULT_JOINT_LIMIT",
]

LinkError = _core.LinkError
DisconnectedError = _core.DisconnectedError
LinkTimeoutError = _core.LinkTimeoutError
VersionMismatchError = _core.VersionMismatchError
DeviceRefusedError = _core.DeviceRefusedError

MODE_NAMES = ("idle", "joint", "cartesian")  #: telemetry ``mode`` values
FAULT_WATCHDOG = 1 << 4  #: firmware fault bit: no valid frame within control.watchdog_timeout
FAULT_JOINT_LIMIT = 1 << 5  #: firmware fault bit: a joint beyond its limit by > 0.15 rad

_MEASURED = ("theta", "theta_dot", "x", "x_dot", "q", "q_dot", "i_q", "i_d", "tau_joint",
             "tau_motor", "temperature")


class SerialBackend:
    """Two fingers, one serial port each (see ``Hand.connect``).

    Options (keyword):

    * ``baud`` (921600): serial speed (bits/s).
    * ``timeout`` (0.5 s): bound on every reply.
    * ``heartbeat`` (0.05 s): ping period that feeds the MCU watchdog; 0 disables it (the
      watchdog then trips after ``control.watchdog_timeout`` without commands).
    * ``telemetry_rate`` (1000 Hz): requested telemetry rate per finger.
    * ``retries`` (1): re-sends of an idempotent command (setpoints, gains, idle, parameters)
      whose answer timed out; trajectory segments and triggers are never re-sent.
    * ``upload_config`` (True): write every register of ``config`` that differs on the device
      (idle mode); False adopts the device's description instead.
    """

    def __init__(self, port_left: str, port_right: str, config: HandConfig, *,
                 baud: float = 921600.0, timeout: float = 0.5, heartbeat: float = 0.05,
                 telemetry_rate: float = 1000.0, retries: int = 1, upload_config: bool = True):
        if not isinstance(config, _core.HandConfigBase):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        for name, port in (("port_left", port_left), ("port_right", port_right)):
            if not isinstance(port, str) or not port:
                raise TypeError(f"{name}: expected a serial port path, got {port!r}")
        if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
            raise ValueError(f"timeout: must be finite and > 0 (s), got {timeout!r}")
        config.validate()
        self._timeout = float(timeout)
        self._fingers: List[_core.SerialFinger] = []
        try:
            for port in (port_left, port_right):
                self._fingers.append(_core.SerialFinger(
                    port, baud=float(baud), timeout=float(timeout), heartbeat=float(heartbeat),
                    telemetry_rate=float(telemetry_rate), retries=int(retries)))
            ids = [f.device["finger_id"] for f in self._fingers]
            if ids != [0, 1]:
                raise LinkError(f"finger ids {ids}: expected the left finger (id 0) on "
                                f"{port_left} and the right (id 1) on {port_right}")
            self.config = self._sync_config(config, bool(upload_config))
            for f in self._fingers:
                f.set_kinematics(self.config.transmission.n1, self.config.transmission.n2,
                                 self.config.finger.l1, self.config.finger.l2)
            self._finger2r = _core.Finger2R.from_config(self.config)
            self.period: float = 1.0 / self.config.control.impedance_rate
            # Wait for the first telemetry of both fingers (bounded).
            for f in self._fingers:
                t0 = 0.0
                st = f.state()
                if st is None and telemetry_rate > 0:
                    f.wait_device_time(t0, self._timeout)
        except BaseException:
            self.close()
            raise
        self._target: Optional[float] = None
        self._closed = False

    # -- configuration registers ------------------------------------------------------
    def _sync_config(self, config: HandConfig, upload: bool) -> HandConfig:
        names = [f["name"] if isinstance(f, dict) else f[0] for f in HandConfig.fields()]
        for finger in self._fingers:
            count = finger.device["register_count"]
            if count != len(names):
                raise VersionMismatchError(
                    f"{finger.port}: the device serves {count} parameter registers, this "
                    f"package knows {len(names)}")
        device = HandConfig.from_dict(config.to_dict())
        for reg, name in enumerate(names):
            want = float(config.get(name))
            for finger in self._fingers:
                have = finger.get_param(reg)
                if upload and not _same_float32(have, want):
                    finger.idle()
                    have = finger.set_param(reg, want)
                if not upload:
                    device.set(name, have)
        return config if upload else device

    def get_param(self, side: int, name: str) -> float:
        """Reads one register by its dotted name (e.g. ``"control.safe_damping"``)."""
        return self._fingers[side].get_param(self._register(name))

    def set_param(self, side: int, name: str, value: float) -> float:
        """Writes one register (the finger must be idle); returns the value the device holds."""
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"value: must be finite, got {value!r}")
        out = self._fingers[side].set_param(self._register(name), v)
        self.config.set(name, out)
        return out

    @staticmethod
    def _register(name: str) -> int:
        names = [f["name"] if isinstance(f, dict) else f[0] for f in HandConfig.fields()]
        try:
            return names.index(name)
        except ValueError:
            raise ValueError(f"name: unknown parameter {name!r}") from None

    # -- the Backend protocol ------------------------------------------------------
    def set_joint_impedance(self, side: int, theta_d: np.ndarray, stiffness: np.ndarray,
                            damping: np.ndarray) -> None:
        self._fingers[side].joint_impedance(theta_d, stiffness, damping)

    def set_cartesian_impedance(self, side: int, x_d: np.ndarray, stiffness: np.ndarray,
                                damping: np.ndarray, force_limit: np.ndarray) -> None:
        self._fingers[side].cartesian_impedance(x_d, stiffness, damping, force_limit)

    def set_idle(self, side: int) -> None:
        self._fingers[side].idle()

    def arm_trigger(self, side: int, displacement: float, x_d: np.ndarray, stiffness: np.ndarray,
                    damping: np.ndarray, force_limit: np.ndarray) -> None:
        self._fingers[side].arm_trigger(float(displacement), x_d, stiffness, damping, force_limit)

    def step(self, periods: int) -> None:
        """Waits (real time, device clock of the left finger) for ``periods`` periods."""
        n = int(periods)
        if n < 0:
            raise ValueError(f"periods: must be >= 0, got {periods!r}")
        now = self.time()
        base = now if self._target is None or self._target < now - 0.1 else self._target
        self._target = base + n * self.period
        # Bounded, with slack for a device clock that runs late (a loaded host slows the
        # virtual hand; real hardware keeps time).
        wait = 2.0 * (self._target - now) + self._timeout + 0.5
        self._fingers[0].wait_device_time(self._target - 0.5 * self.period, max(wait, 0.0))

    def state(self, side: int) -> Dict[str, Any]:
        """The latest telemetry, plus ``force``: the fingertip force (N, finger frame) the
        applied joint torques stand for, F = J^-T tau_joint (absent while tau* replaces the
        joint-2 torque or near a singular pose), as the simulated backends report it."""
        st = self._fingers[side].state()
        if st is None:
            raise LinkTimeoutError(f"{self._fingers[side].port}: no telemetry received yet")
        if not st.get("special_case_active"):
            j = np.asarray(self._finger2r.jacobian(st["theta"]), dtype=float)
            if abs(np.linalg.det(j)) > 1e-6:  # m^2; l1 l2 sin(theta2) = 2.5e-3 at theta2 = pi/2
                st["force"] = np.linalg.solve(j.T, np.asarray(st["tau_joint"], dtype=float))
        return st

    def start_recording(self) -> None:
        for f in self._fingers:
            f.start_recording()

    def stop_recording(self) -> Dict[str, np.ndarray]:
        """One row per telemetry frame (one per impedance period at the default rate), the two
        fingers aligned by arrival order."""
        recs = [f.stop_recording() for f in self._fingers]
        n = min(len(r["t"]) for r in recs)
        out: Dict[str, np.ndarray] = {"t": recs[0]["t"][:n]}
        for side, rec in zip(SIDES, recs):
            for key in _MEASURED:
                out[f"{side}.{key}"] = rec[key][:n]
            kind = rec["desired_kind"][:n]
            des = rec["desired"][:n]
            out[f"{side}.theta_desired"] = np.where((kind == 1)[:, None], des, np.nan)
            out[f"{side}.x_desired"] = np.where((kind == 2)[:, None], des, np.nan)
            flags = rec["flags"][:n].astype(int)
            out[f"{side}.mode"] = (flags & 3).astype(float)
            for bit, name in ((2, "special_case_active"), (3, "force_limited"),
                              (4, "current_limited"), (6, "trigger_fired"),
                              (7, "trajectory_running")):
                out[f"{side}.{name}"] = ((flags >> bit) & 1).astype(float)
            out[f"{side}.faults"] = rec["faults"][:n]
            out[f"{side}.t_device"] = rec["t"][:n]
        return out

    def time(self) -> float:
        st = self._fingers[0].state()
        return 0.0 if st is None else float(st["t"])

    def close(self) -> None:
        """Leaves both fingers idle (best effort) and closes the ports. Safe to call twice."""
        for f in getattr(self, "_fingers", []):
            f.close()
        self._closed = True

    # -- serial extras ---------------------------------------------------------------
    @property
    def fingers(self) -> List["_core.SerialFinger"]:
        """The two C++ clients (trajectories, raw frames, statistics, heartbeat control)."""
        return list(self._fingers)

    def device_info(self, side: int) -> Dict[str, Any]:
        """Handshake answer: protocol and firmware versions, finger id, session id."""
        return dict(self._fingers[side].device)

    def link_stats(self, side: int) -> Dict[str, int]:
        """Host-side link counters (bytes, frames, bad frames, lost telemetry)."""
        return dict(self._fingers[side].stats())

    def clear_faults(self, side: int) -> None:
        """Clears latched faults (watchdog, joint limit, over-temperature, sensor)."""
        self._fingers[side].clear_faults()

    def set_heartbeat(self, on: bool) -> None:
        """Stops (False) or resumes the pings that feed the MCU watchdog."""
        for f in self._fingers:
            f.set_heartbeat(bool(on))

    def run_trajectory(self, side: int, segments: List[Dict[str, Any]], stiffness: Any,
                       damping: Any, force_limit: Any = math.inf, loop: bool = False) -> None:
        """Uploads fingertip segments to the MCU's ring and starts it with Cartesian gains.
        Each segment: ``{"kind": "hold"|"line"|"circle", "duration": s, "point": (x, y) m,
        "radius": m, "angle0": rad, "angle1": rad}``."""
        f = self._fingers[side]
        f.trajectory_clear()
        for seg in segments:
            f.trajectory_append(str(seg["kind"]), float(seg["duration"]),
                                np.asarray(seg["point"], dtype=float),
                                float(seg.get("radius", 0.0)), float(seg.get("angle0", 0.0)),
                                float(seg.get("angle1", 0.0)))
        pair = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (2,)).copy()  # noqa: E731
        f.trajectory_start(pair(stiffness), pair(damping), pair(force_limit), bool(loop))


def _same_float32(a: float, b: float) -> bool:
    return bool(np.float32(a) == np.float32(b))
