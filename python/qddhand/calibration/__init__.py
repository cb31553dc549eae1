"""Calibration and the hidden truth of a simulated hand (docs/calibration.md).

* :class:`HandTruth` -- how a simulated plant differs from the hand description the firmware
  and the host are told (:mod:`qddhand.backends.truth`, with the simulated backends that take
  it; named here too).
* :func:`calibrate` (``Hand.calibrate()``) -- runs the firmware's calibration on both fingers
  (current-sense offsets, electrical alignment with a pole-pair check, homing against the
  lower stops), on every backend that has it, and returns a :class:`CalibrationResult`; a run
  that cannot converge raises :class:`CalibrationFailed` naming the finger and the motor, and
  its findings are never applied.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Tuple

from ..api import hand as _hand
from ..api.errors import NotSupportedError
from ..backends.truth import HandTruth, as_truth

__all__ = ["HandTruth", "CalibrationResult", "FingerCalibration", "MotorCalibration",
           "CalibrationFailed", "calibrate", "STEPS", "as_truth"]

#: Calibration steps by name (bits of the protocol's Calibrate message).
STEPS: Dict[str, int] = {"sense_offset": 1, "align": 2, "home": 4, "cogging": 8}
_SIDES = ("left", "right")


@dataclass(frozen=True)
class MotorCalibration:
    """One motor's findings: encoder direction (+1/-1), electrical offset (rad, the angle
    convention of docs/calibration.md), pole pairs measured, the sweep's largest deviation
    (electrical rad), current-sense offsets of phases a and b (A), the sweep's mean current
    (A), the joint zero (directed encoder count at motor angle 0) and the cogging
    feedforward (sine and cosine coefficients, A of i_q, of motor.cogging_periods times the
    directed encoder angle)."""
    direction: int
    electrical_offset: float
    pole_pairs: float
    spread: float
    current_offset: Tuple[float, float]
    current: float
    zero_count: int
    cogging: Tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class FingerCalibration:
    """One finger's calibration report: ``state`` ("done", "failed", "loaded", ...),
    ``stored`` (persisted on the device), ``steps`` (bits of :data:`STEPS` the record holds),
    ``motors`` (two :class:`MotorCalibration`), and when failed ``message``, ``motor``,
    ``value``/``reference`` (what was seen against what was expected)."""
    finger: str
    state: str
    phase: str
    stored: bool
    steps: int
    motors: Tuple[MotorCalibration, MotorCalibration]
    error: int = 0
    motor: int = -1
    value: float = 0.0
    reference: float = 0.0
    message: str = ""

    @classmethod
    def from_report(cls, finger: str, d: Dict[str, Any]) -> "FingerCalibration":
        motors = tuple(MotorCalibration(int(m["direction"]), float(m["electrical_offset"]),
                                        float(m["pole_pairs"]), float(m["spread"]),
                                        tuple(m["current_offset"]), float(m["current"]),
                                        int(m["zero_count"]), tuple(m["cogging"]))
                       for m in d["motors"])
        return cls(finger, d["state"], d["phase"], bool(d["stored"]), int(d["steps"]),
                   motors, int(d["error"]), int(d["motor"]), float(d["value"]),
                   float(d["reference"]), d["message"])


@dataclass(frozen=True)
class CalibrationResult:
    """Both fingers' calibration (``result.left``, ``result.right``) and the hand time the
    run took (s)."""
    left: FingerCalibration
    right: FingerCalibration
    duration: float

    @property
    def fingers(self) -> Tuple[FingerCalibration, FingerCalibration]:
        return (self.left, self.right)


class CalibrationFailed(RuntimeError):
    """A calibration run could not converge; ``.finger`` and ``.report`` (a
    :class:`FingerCalibration`) say where and what was seen. Nothing was applied."""

    def __init__(self, finger: str, report: FingerCalibration):
        super().__init__(f"{finger} finger: calibration failed: {report.message}")
        self.finger = finger
        self.report = report


def calibrate(hand: Any, steps: Any = ("sense_offset", "align", "cogging", "home"),
              timeout: float = 30.0) -> CalibrationResult:
    """Runs the firmware's calibration on both fingers at once and waits for both
    (``Hand.calibrate``). ``steps``: names of :data:`STEPS`. Ctrl-C (KeyboardInterrupt) or
    an expired ``timeout`` (s of hand time) idles both fingers, which aborts the runs; a
    failed run raises :class:`CalibrationFailed` naming the finger and the motor."""
    if "calibrate" not in hand.capabilities:
        raise NotSupportedError(f"calibrate: the {hand.kind} backend has no calibration run")
    if isinstance(steps, str):
        steps = (steps,)
    bits = 0
    for s in steps:
        if s not in STEPS:
            raise ValueError(f"steps: expected names from {sorted(STEPS)}, got {s!r}")
        bits |= STEPS[s]
    if bits == 0:
        raise ValueError("steps: expected at least one step")
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
        raise ValueError(f"timeout: expected a positive number of seconds, got {timeout!r}")
    backend = hand.backend
    t0 = hand.t
    try:
        for side in (0, 1):
            backend.port(side).start_calibration(bits)
        reports = [backend.calibration(0), backend.calibration(1)]
        while any(r["state"] == "running" for r in reports):
            if hand.t - t0 > timeout:
                raise TimeoutError(f"calibrate: not done within {timeout:g} s of hand time; "
                                   "both fingers left idle")
            backend.step(max(1, int(round(0.05 / hand.period))))
            reports = [backend.calibration(0), backend.calibration(1)]
    except BaseException:
        hand._go_limp()  # idle aborts a run: nothing it found is applied
        raise
    found = [FingerCalibration.from_report(_SIDES[s], reports[s]) for s in (0, 1)]
    for f in found:
        if f.state != "done":
            raise CalibrationFailed(f.finger, f)
    return CalibrationResult(found[0], found[1], hand.t - t0)


_hand.serve(calibrate=calibrate)
