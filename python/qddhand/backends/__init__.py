"""The backends layer (the layers: :mod:`qddhand`): each serves the protocol of
:class:`qddhand.api.backend.Backend` to a :class:`qddhand.Hand`.

* :mod:`.sim` -- the internal plant (``Hand.simulated()``): the firmware application on the
  C++ motors, driver, sensors and finger dynamics;
* :mod:`.mujoco` -- the MuJoCo world (``Hand.simulated(world="mujoco")``; its model and
  objects: :mod:`qddhand.world`);
* :mod:`.serial` -- real fingers or the virtual hand over serial (``Hand.connect``);
* :mod:`.virtual` -- the virtual hand (the firmware behind pseudo-terminals);
* :mod:`.truth` -- a simulated plant's hidden truth (``truth=``);
* :mod:`.faultline` -- a noisy serial line between a client and a finger (tests, benches).

Importing this package registers the backends' factories with the API
(:func:`qddhand.api.hand.serve`); a backend's module (and MuJoCo) loads on first use.
"""

from __future__ import annotations

from typing import Any

from ..api import hand as _hand
from ..api.backend import Backend
from ..api.config import HandConfig

__all__: list = []


def _internal(config: HandConfig, **options: Any) -> Backend:
    from .sim import SimBackend

    return SimBackend(config, **options)


def _mujoco(config: HandConfig, **options: Any) -> Backend:
    from .mujoco import MujocoBackend

    return MujocoBackend(config, **options)


def _serial(port_left: str, port_right: str, config: HandConfig, **options: Any) -> Backend:
    from .serial import SerialBackend

    return SerialBackend(port_left, port_right, config, **options)


_hand.serve(internal=_internal, mujoco=_mujoco, serial=_serial)
