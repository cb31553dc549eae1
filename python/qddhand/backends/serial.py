"""Real fingers or the virtual hand over serial: :class:`SerialBackend` behind ``Hand.connect``.

Each finger's ESP32 runs the firmware application (``firmware/app``): every real-time loop,
the watchdog, limits, the trajectory ring, the stiffness trigger. This backend is a thin
adapter over the C++ client ``_core.SerialFinger`` (binary frames, COBS + CRC-16,
docs/protocol.md): it sends commands, and reads the finger's report, which the client rebuilds
from telemetry in C++ (the same schema as every backend, docs/state.md). Re-sends, the
trajectory feeder and refusal messages live in C++ too (cpp/src/serial/finger_link.hpp).

Every call is bounded in time and every error names the finger ("right finger (/dev/ttyUSB1)"):
a finger whose telemetry stops for longer than the watchdog period (``control.watchdog_timeout``)
raises :class:`FingerLostError` from the next ``run()``, ``step()`` or ``state``, and a hang-up
its subclass :class:`DisconnectedError`; a request without an answer raises
:class:`LinkTimeoutError` (also a ``TimeoutError``; the command may still have been applied,
the message says so); a firmware of another protocol version :class:`VersionMismatchError`; a
refused command :class:`DeviceRefusedError` (a ``CommandRefusedError``, so a ``ValueError``)
naming the command and the remedy.

Timing model: ``step(n)`` / ``run(seconds)`` wait on *each* finger's device clock until it has
advanced ``n`` impedance periods past the end of the previous step, or past now when the caller
comes more than one period late (so a loop of command + step keeps the device's cadence without
drift, and a pause is never counted as time run). Each also first waits until both fingers'
telemetry shows every command applied before the call, so the state after a step reflects them.

    import qddhand as qh
    with qh.Hand.connect("/dev/ttyUSB0", "/dev/ttyUSB1") as hand:
        hand.left.joint_impedance([1.2, 0.6], stiffness=0.5, damping=0.01)
        hand.run(1.0)                         # waits in real time (device clock)
"""

from __future__ import annotations

import warnings
from typing import Any, Dict, FrozenSet, List, Optional, Sequence

import numpy as np

from .. import _core
from ..api.config import HandConfig
from ..api.errors import (DeviceRefusedError, DisconnectedError, FingerLostError, LinkError,
                          LinkTimeoutError, NotSupportedError, VersionMismatchError)

__all__ = [
    "SerialBackend", "LinkError", "FingerLostError", "DisconnectedError", "LinkTimeoutError",
    "VersionMismatchError", "DeviceRefusedError", "LatchedFaultWarning", "TelemetryRateWarning",
    "FAULT_WATCHDOG",
    "FAULT_JOINT_LIMIT",
]

#: The C++ serial client of one finger (SerialBackend drives two; the link bench times one).
SerialFinger = _core.SerialFinger
#: Bytes on the wire of each message, framing included (docs/protocol.md).
PROTOCOL_WIRE_SIZES: Dict[str, int] = _core.PROTOCOL_WIRE_SIZES


#: Fault bits, from the firmware's table (qdd/report.hpp kFaultNames, via _core.FAULTS).
FAULT_WATCHDOG: int = _core.FAULTS["watchdog"]["bit"]
FAULT_JOINT_LIMIT: int = _core.FAULTS["joint_limit"]["bit"]


class LatchedFaultWarning(UserWarning):
    """A finger had faults latched when the Hand connected (a host that vanished leaves
    ``watchdog``): commands are refused until ``hand.clear_faults()``, or connect with
    ``clear_faults=True``."""


class TelemetryRateWarning(UserWarning):
    """The telemetry columns asked for do not fit every impedance tick at this baud: the link
    streams every n-th tick, so recordings hold fewer rows than the hand has ticks. Raise the
    baud, ask fewer columns, or pass an explicit ``telemetry_rate`` to say you want that."""


class SerialBackend:
    """Two fingers, one serial port each (see ``Hand.connect``); implements hand.Backend.

    Options (keyword):

    * ``baud`` (921600): serial speed (bits/s), one of the rates termios sets (9600 ...
      2000000).
    * ``timeout`` (0.5 s): bound on every request, re-sends included (at most 60 s).
    * ``heartbeat`` (0.02 s): ping period that feeds the MCU watchdog, at most half the
      watchdog period; 0 disables it (the watchdog then trips after
      ``control.watchdog_timeout`` without commands).
    * ``telemetry`` (None): the telemetry columns each finger streams, by name
      (``qddhand.core.TELEMETRY_COLUMNS``; None: ``qddhand.core.DEFAULT_TELEMETRY``, which fits
      1 kHz at 921600 baud). The state and recording columns follow: e.g. ``iq_ref`` and
      ``u_q`` are there only when asked for (docs/protocol.md, telemetry columns).
    * ``telemetry_rate`` (None): telemetry per finger (Hz); None = every impedance tick when
      the line carries the columns, else every n-th tick for the smallest n that fits
      (``qddhand.core.telemetry_rate_for``: every second tick at 2 kHz or at 460800 baud), with
      a :class:`TelemetryRateWarning`; follows ``control.impedance_rate``. An explicit rate
      the line cannot carry is refused (:class:`DeviceRefusedError` naming the largest).
    * ``retries`` (10, at most 50): re-sends of a command within ``timeout`` while no answer
      came, after a re-send interval estimated from the round trips (at least 10 ms), with
      the same seq: the device applies a repeat only once, so any command
      (a trajectory segment, a trigger) is safe to re-send (docs/protocol.md). A command whose
      answer was lost but which telemetry shows applied succeeds.
    * ``upload_config`` (True): write every register of ``config`` that differs on the device
      (idle mode); False adopts the left device's description instead. Skipped when the
      device's description hashes the same (HelloReply's ``config_hash``).
    * ``clear_faults`` (False): clear faults latched before this session; otherwise they are
      reported with a :class:`LatchedFaultWarning` (and commands refused until
      ``hand.clear_faults()``).
    """

    kind = "serial"
    capabilities: FrozenSet[str] = frozenset({"calibrate"})

    def __init__(self, port_left: str, port_right: str, config: HandConfig, *,
                 baud: float = 921600.0, timeout: float = 0.5, heartbeat: float = 0.02,
                 telemetry_rate: Optional[float] = None, retries: int = 10,
                 upload_config: bool = True, clear_faults: bool = False,
                 telemetry: Optional[Sequence[str]] = None):
        if not isinstance(config, _core.HandConfigBase):
            raise TypeError(f"config: expected a qddhand.HandConfig, got {type(config).__name__}")
        for name, port in (("port_left", port_left), ("port_right", port_right)):
            if not isinstance(port, str) or not port:
                raise TypeError(f"{name}: expected a serial port path, got {port!r}")
        for name, value in (("baud", baud), ("timeout", timeout), ("heartbeat", heartbeat)):
            if type(value) not in (int, float):
                raise TypeError(f"{name}: expected a number, got {value!r}")
        if type(retries) is not int:
            raise TypeError(f"retries: expected an int 0..50, got {retries!r}")
        if telemetry_rate is not None and type(telemetry_rate) not in (int, float):
            raise TypeError(f"telemetry_rate: expected None or a number (Hz), got {telemetry_rate!r}")
        config.validate()
        self._timeout = float(timeout)
        self._targets: List[Optional[float]] = [None, None]
        self._fingers: List[_core.SerialFinger] = []
        rate = None if telemetry_rate is None else float(telemetry_rate)
        try:
            for port in (port_left, port_right):
                self._fingers.append(_core.SerialFinger(
                    port, baud=float(baud), timeout=float(timeout), heartbeat=float(heartbeat),
                    telemetry_rate=rate, retries=int(retries), config=config,
                    telemetry=None if telemetry is None else list(telemetry)))
            ids = [f.device["finger_id"] for f in self._fingers]
            if ids != [0, 1]:
                raise LinkError(f"finger ids {ids}: expected the left finger (id 0) on "
                                f"{port_left} and the right (id 1) on {port_right}")
            self.config: HandConfig = self._sync_config(config, bool(upload_config))
            for f in self._fingers:
                f.set_config(self.config)
                if rate != 0.0:
                    f.wait_device_time(0.0, self._timeout)  # the first telemetry (bounded)
            self._latched_at_connect(bool(clear_faults), rate != 0.0)
            if rate is None:
                self._warn_if_decimated()
        except BaseException:
            self.close()
            raise

    @property
    def telemetry(self) -> Dict[str, Any]:
        """What each finger streams: ``columns`` (telemetry column names), ``rate_hz`` (the
        rate asked of the device) and ``state_columns`` (what state and recordings hold)."""
        f = self._fingers[0]
        return {"columns": list(f.telemetry_columns), "rate_hz": float(f.telemetry_rate),
                "state_columns": list(_core.serial_columns(list(f.telemetry_columns)))}

    def set_telemetry(self, columns: Optional[Sequence[str]] = None,
                      rate_hz: Optional[float] = None) -> None:
        """Streams these telemetry columns (None: the ones in use) at ``rate_hz`` (None: every
        impedance tick the line carries, with a :class:`TelemetryRateWarning` if that is not
        every tick). A rate the line cannot carry is refused; recordings started after it hold
        the new columns."""
        if rate_hz is not None and type(rate_hz) not in (int, float):
            raise TypeError(f"rate_hz: expected None or a number (Hz), got {rate_hz!r}")
        cols = None if columns is None else list(columns)
        for f in self._fingers:
            f.set_telemetry(None if rate_hz is None else float(rate_hz), cols)
        if rate_hz is None:
            self._warn_if_decimated()

    def _warn_if_decimated(self) -> None:
        f = self._fingers[0]
        every = float(self.config.control.impedance_rate)
        if 0.0 < f.telemetry_rate < every * (1.0 - 1e-6):
            warnings.warn(TelemetryRateWarning(
                f"telemetry {', '.join(f.telemetry_columns)}: "
                f"{_core.wire_bytes(_core.telemetry_payload_size(list(f.telemetry_columns)))}-byte "
                f"frames do not fit every impedance tick ({every:g} Hz) in this line; streaming "
                f"{f.telemetry_rate:g} Hz (every {round(every / f.telemetry_rate)} ticks), so "
                "recordings hold that many rows per second: raise the baud, ask fewer columns, "
                "or pass telemetry_rate to choose the rate"), stacklevel=4)

    def _latched_at_connect(self, clear: bool, have_telemetry: bool) -> None:
        if not have_telemetry:
            return
        for f in self._fingers:
            names = f.state().fault_names
            if not names:
                continue
            if clear:
                f.finger_port.clear_faults()
                continue
            warnings.warn(LatchedFaultWarning(
                f"{f.who}: faults latched before this session: {', '.join(names)}; commands "
                "are refused until hand.clear_faults() (or connect with clear_faults=True)"),
                stacklevel=4)

    # -- configuration registers ------------------------------------------------------
    def _sync_config(self, config: HandConfig, upload: bool) -> HandConfig:
        names = HandConfig.field_names()
        for finger in self._fingers:
            count = finger.device["register_count"]
            if count != len(names):
                raise VersionMismatchError(
                    f"{finger.who}: the device serves {count} parameter registers, this "
                    f"package knows {len(names)}")
        mine = _core.config_hash(config)
        if upload and all(f.device["config_hash"] == mine for f in self._fingers):
            return config.copy()  # the same description on both devices: nothing to read
        out = config.copy()
        for name in names:
            for side, finger in enumerate(self._fingers):
                have = finger.finger_port.get_param(name)
                if upload and np.float32(have) != np.float32(config.get(name)):
                    finger.finger_port.set_idle()
                    finger.finger_port.set_param(name, float(config.get(name)))
                elif not upload and side == 0:
                    out.set(name, have)
        return out

    @property
    def period(self) -> float:
        """The impedance period now (s): follows ``control.impedance_rate`` (set_param)."""
        return 1.0 / float(self._fingers[0].config.control.impedance_rate)

    def _finger(self, side: int) -> "_core.SerialFinger":
        if type(side) is not int or side not in (0, 1):
            raise ValueError(f"side: expected 0 (left) or 1 (right), got {side!r}")
        return self._fingers[side]

    def port(self, side: int) -> "_core.FingerPort":
        """The finger's command port: each command its message, requested over the link."""
        return self._finger(side).finger_port

    def calibration(self, side: int) -> Dict[str, Any]:
        """GetCalibration: the finger's calibration report (a dict)."""
        return self._finger(side).calibration()

    def set_heartbeat(self, on: bool) -> None:
        for f in self._fingers:
            f.set_heartbeat(bool(on))

    def place(self, side: int, theta: np.ndarray) -> None:
        raise NotSupportedError("place: a finger on a serial link cannot be moved by decree")

    # -- time, state, recording ---------------------------------------------------------
    def step(self, periods: int) -> None:
        """Waits on each finger's device clock for ``periods`` periods (the timing model in
        the module docstring), after both fingers' telemetry shows every command sent before
        the call (so the state after a step reflects them, as on a simulator: about 1 ms after
        an Ack). A finger that stops sending raises FingerLostError within its watchdog
        period, naming it."""
        n = int(periods)
        if n < 0:
            raise ValueError(f"periods: must be >= 0, got {periods!r}")
        for f in self._fingers:
            f.wait_applied(self._timeout)
        period = self.period
        waits = []
        for i, f in enumerate(self._fingers):
            now = self.state(i).t
            last = self._targets[i]
            base = last if last is not None and now - last <= period else now
            self._targets[i] = base + n * period
            waits.append((f, self._targets[i], now))
        for f, target, now in waits:
            # Bounded, with slack for a device clock that runs late (a loaded host slows the
            # virtual hand; real hardware keeps time). A lost finger ends it sooner.
            bound = 2.0 * (target - now) + self._timeout + 0.5
            f.wait_device_time(target - 0.5 * period, max(bound, 0.0))

    def state(self, side: int) -> "_core.FingerState":
        f = self._finger(side)
        st = f.state()
        if st is None:
            raise LinkTimeoutError(f"{f.who}: no telemetry received yet (with telemetry_rate=0 "
                                   "there is no state, and step() has no clock to wait on)")
        return st

    def faults(self, side: int) -> int:
        """From the latest telemetry; raises FingerLostError when the finger is gone."""
        return int(self.state(side).faults)

    def start_recording(self) -> None:
        for f in self._fingers:
            f.start_recording()

    def stop_recording(self) -> Dict[str, np.ndarray]:
        """One row per telemetry frame, the fingers aligned by arrival order; ``t`` is the left
        finger's device time, ``<side>.t`` each finger's own."""
        return _core.serial_recording(self._fingers[0], self._fingers[1])

    def take_recording(self) -> Dict[str, np.ndarray]:
        """The rows both fingers hold since the last take, paired as stop_recording pairs
        them; a finger's extra rows wait for the next take. Recording goes on."""
        return _core.serial_take_recording(self._fingers[0], self._fingers[1])

    def time(self) -> float:
        tel = self._fingers[0].telemetry()  # the last frame's clock, lost finger or not
        return 0.0 if tel is None else float(tel["t"])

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
        return dict(self._finger(side).device)

    def device_stats(self, side: int) -> Dict[str, Any]:
        """The MCU's own figures: the FOC and impedance rates it achieved over the last second
        (Hz, its clock) and its link and safety counters (docs/protocol.md, GetStats)."""
        return dict(self._finger(side).device_stats())

    def link_stats(self, side: int) -> Dict[str, int]:
        """Host-side link counters (bytes, frames, bad frames, lost telemetry, feeder)."""
        return dict(self._finger(side).stats())
