"""qddhand: impedance-controlled quasi-direct-drive robot hands from Python.

The compiled core (kinematics, transmission, impedance and FOC maths, the plant and the serial
protocol) lives in ``qddhand._core`` and is re-exported as ``qddhand.core``; this package adds
the Hand API, the configuration file format, the command line and the pytest plugin.

    import qddhand as qh
    with qh.Hand.simulated() as hand:
        hand.left.cartesian_impedance([0.0, 0.07], stiffness=200, damping=2)
        hand.run(0.5)
        print(hand.left.state.x)

The package is laid out by its layers, lowest first; a module imports only from its own
layer or the ones below it, there is no import loop, and outside the backends only four
files import ``_core`` (tests/python/package/test_layers.py checks all three):

1. ``api/`` -- the Hand and its fingers, the hand description, the schema, path segments,
   the exception classes, the Backend protocol and the row bus, the core maths as the layers
   above use it (``api/core.py``). The contracts: everything else builds on them. The Hand's
   constructors, ``record()`` and ``calibrate()`` are served by the layers above, which
   register with ``api.hand.serve`` when this package imports them (below).
2. ``backends/`` and ``world/`` -- the internal plant (``sim``), the serial link
   (``serial``), the virtual hand (``virtual``), MuJoCo (``mujoco``), a plant's hidden truth
   (``truth``: the simulated backends' input) and the noisy serial line (``faultline``:
   serial tooling over the protocol's frames); ``world/`` is the MuJoCo world's model builder
   and objects, at this layer because the MuJoCo backend builds its model from it.
3. ``recording/`` and ``calibration/`` -- recordings in memory and on disk, the calibration
   run and its result: both drive a hand through the API and take no backend's internals.
4. ``library/`` -- what a user builds on any hand: grasps, pictures (``plot``: the thesis
   figures draw with it, so it sits below them) and the Jupyter live plot (``live``: the
   benchmarks measure it).
5. ``studies/`` -- many trials: sweeps (local or Dask), ready-made trials, Optuna tuning,
   system identification.
6. ``thesis/`` -- the reproductions and their registry (``qddhand reproduce``): R1-R16, the
   reports S1-S3 and I1 (each registers a result, so the reports over sweeps sit here, above
   the studies they run).
7. ``bench/`` -- ``qddhand bench``: simulation, serial link, MuJoCo and sweep figures.
8. ``tools/`` -- the command line, the monitor, the demo, the notebooks' helpers, the pytest
   plugin and the generated protocol tables.

This file sits above them all: it names the public API and imports the layers that serve
the Hand. The former flat module paths (``qddhand.sim``, ``qddhand.hand``, ``qddhand.remote``,
...) still import, as the same modules: one table, ``qddhand/_moved.py``.
"""

from typing import TYPE_CHECKING

from . import _moved

_moved.install()  # before anything can import a former path

from . import _core as core  # noqa: E402 - after the finder
from .api.config import HandConfig  # noqa: E402
from .api.core import __version__  # noqa: E402
from .api.errors import CommandRefusedError, FingerFaultError, NotSupportedError  # noqa: E402
from .api.hand import Finger, FingerState, Hand  # noqa: E402
from .api import paths, schema  # noqa: E402
from .api.schema import fault_names  # noqa: E402
from . import backends  # noqa: E402,F401 - serves Hand.simulated / Hand.connect
from .recording import Recording, load_recording  # noqa: E402 - serves Hand.record
from .calibration import CalibrationFailed, CalibrationResult, HandTruth  # noqa: E402 - Hand.calibrate
from .library import grasps  # noqa: E402
from .studies.ident import identify  # noqa: E402

if TYPE_CHECKING:  # imported on first use (__getattr__ below); named here for type checkers
    from . import world  # noqa: F401
    from .library import live, plot  # noqa: F401
    from .tools import notebook  # noqa: F401

__all__ = ["core", "HandConfig", "Hand", "Finger", "FingerState", "Recording", "grasps", "world",
           "paths", "schema", "fault_names", "CommandRefusedError", "NotSupportedError",
           "FingerFaultError", "load_recording", "identify", "live", "notebook", "HandTruth",
           "CalibrationResult", "CalibrationFailed", "__version__"]


def __getattr__(name: str):
    # qh.world (objects, Table, MujocoBackend: MuJoCo loads with the backend), qh.live (the
    # Jupyter live plot) and qh.notebook are imported on first use; the former module paths
    # (qh.sim, qh.hand, qh.virtual, ...) as well.
    import importlib

    if name == "world" or _moved.new_name(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
