"""qddhand: impedance-controlled quasi-direct-drive robot hands from Python.

The compiled core (kinematics, transmission, impedance and FOC maths, the plant and the serial
protocol) lives in ``qddhand._core`` and is re-exported as ``qddhand.core``; this package adds
the Hand API, the configuration file format, the command line and the pytest plugin.

    import qddhand as qh
    with qh.Hand.simulated() as hand:
        hand.left.cartesian_impedance([0.0, 0.07], stiffness=200, damping=2)
        hand.run(0.5)
        print(hand.left.state.x)
"""

from importlib import metadata as _metadata

from . import _core as core
from .config import HandConfig
from .hand import (CommandRefusedError, Finger, FingerFaultError, FingerState, Hand,
                   NotSupportedError, Recording, load_recording)
from . import grasps, paths, schema
from .ident import identify
from .calibration import CalibrationFailed, CalibrationResult, HandTruth
from .schema import fault_names

try:  # the one version is pyproject.toml's, as installed
    __version__ = _metadata.version("qddhand")
except _metadata.PackageNotFoundError:  # pragma: no cover - _core built outside pip
    __version__ = core.__version__

__all__ = ["core", "HandConfig", "Hand", "Finger", "FingerState", "Recording", "grasps", "world",
           "paths", "schema", "fault_names", "CommandRefusedError", "NotSupportedError",
           "FingerFaultError", "load_recording", "identify", "live", "notebook", "HandTruth",
           "CalibrationResult", "CalibrationFailed", "__version__"]


def __getattr__(name: str):
    # qh.world (objects, Table, MujocoBackend) is imported on first use: it loads MuJoCo;
    # qh.live (the Jupyter live plot) and qh.notebook on first use too.
    if name in ("world", "live", "notebook"):
        import importlib

        return importlib.import_module("." + name, __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
