"""qddhand: impedance-controlled quasi-direct-drive robot hands from Python.

The compiled core (kinematics, transmission, impedance and FOC maths, the plant and the serial
protocol) lives in ``qddhand._core`` and is re-exported as ``qddhand.core``; this package adds
the Hand API, the configuration file format, the command line and the pytest plugin.
"""

from . import _core as core
from .config import HandConfig

__version__ = core.__version__

__all__ = ["core", "HandConfig", "__version__"]
