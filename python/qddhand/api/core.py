"""The C++ core (``qddhand._core``) as the layers above the backends use it: the maths
(kinematics, transmission, the impedance law, link inertials; docs/hand.md), the types the
API names (FingerState, ControlMode, the exceptions the firmware application and the link
raise), the protocol version and the core-step benchmark.

Only this module, :mod:`.config` (the description type is the C++ HandConfig), :mod:`.schema`
(the schema is the C++ table) and ``qddhand/__init__.py`` (``qh.core``) import ``_core``
outside the backends (tests/python/package/test_layers.py); the plant, the serial client, the MuJoCo
finger drive and the virtual hand stay behind the backends.
"""

from __future__ import annotations

from importlib import metadata as _metadata

from .._core import (CommandRefusedError, ControlMode, DeviceRefusedError, DisconnectedError,
                     Finger2R, FingerLostError, FingerState, HandFrame, LinkError,
                     LinkTimeoutError, PROTOCOL_VERSION, Transmission, VersionMismatchError,
                     cartesian_impedance_torque, link_inertials)
from .. import _core

__all__ = ["Finger2R", "HandFrame", "Transmission", "cartesian_impedance_torque", "link_inertials",
           "FingerState", "ControlMode", "CommandRefusedError", "LinkError", "LinkTimeoutError",
           "DisconnectedError", "DeviceRefusedError", "FingerLostError", "VersionMismatchError",
           "PROTOCOL_VERSION", "bench_core_steps", "__version__"]

#: The compiled module itself, for the one tool that describes all of it: the typed stub's
#: generator (tools/stubgen.py) introspects every binding. Nothing else should need it.
compiled = _core

#: The core's step benchmark (``qddhand bench``), None when it is not built in.
bench_core_steps = getattr(_core, "bench_core_steps", None)

try:  # the one version is pyproject.toml's, as installed
    __version__ = _metadata.version("qddhand")
except _metadata.PackageNotFoundError:  # pragma: no cover - _core built outside pip
    __version__ = _core.__version__
