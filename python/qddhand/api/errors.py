"""The exception classes of the Hand API, in one place: the Python ones
(:class:`NotSupportedError`, :class:`FingerFaultError`) and the C++ ones the firmware
application and the serial link raise (``qddhand.remote`` re-exports the link's; its module
docstring says when each is raised).
"""

from __future__ import annotations

from typing import Sequence

from . import core
from .schema import FAULTS

__all__ = ["CommandRefusedError", "NotSupportedError", "FingerFaultError", "LinkError",
           "LinkTimeoutError", "FingerLostError", "DisconnectedError", "DeviceRefusedError",
           "VersionMismatchError", "MujocoVersionError"]

#: The firmware application refused a command (a latched fault, wrong mode, unreachable
#: target...); the message names the command and the remedy. A ValueError.
CommandRefusedError = core.CommandRefusedError


class NotSupportedError(NotImplementedError):
    """The backend cannot do this (see ``Backend.capabilities``), e.g. placing real fingers."""


class MujocoVersionError(RuntimeError):
    """The MuJoCo library loaded here is not the release qddhand's world step was compiled
    against (its struct layouts differ): raised when a MuJoCo backend is created, naming both
    versions and the fix (reinstall qddhand against the installed mujoco, or install the
    mujoco release it was built with). A fresh install cannot hit it: the wheel requires that
    exact release (cmake/mujoco_pin.py)."""


class FingerFaultError(RuntimeError):
    """A finger latched a fault during :meth:`Hand.run` / :meth:`Hand.step`, which stop there
    (at most 50 ms of hand time after it). The finger is already safe (the firmware acted on
    the fault); ``finger`` ('left'/'right'), ``faults`` (the new fault names) and ``t`` (hand
    time, s) say what happened. Raised once per fault: after it, ``run()`` goes on; the fault
    stays latched (``Finger.faults``) until ``clear_faults()``."""

    def __init__(self, finger: str, faults: Sequence[str], t: float):
        self.finger = finger
        self.faults = list(faults)
        self.t = float(t)
        what = "; ".join(f"{n}: {FAULTS[n]['what']}" for n in self.faults)
        super().__init__(f"{finger} finger latched a fault at t = {self.t:.4f} s ({what}); "
                         f"call clear_faults() to command it again")


#: The serial link failed (a base class): a request without an answer
#: (:data:`LinkTimeoutError`), a finger gone silent (:data:`FingerLostError`) or hung up
#: (:data:`DisconnectedError`), a refused command (:data:`DeviceRefusedError`), another
#: protocol version (:data:`VersionMismatchError`).
LinkError = core.LinkError
LinkTimeoutError = core.LinkTimeoutError
FingerLostError = core.FingerLostError
DisconnectedError = core.DisconnectedError
DeviceRefusedError = core.DeviceRefusedError
VersionMismatchError = core.VersionMismatchError
