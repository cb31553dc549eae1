"""The MuJoCo world: the hand, a table and objects, with the hand's own motors and firmware.

``qh.Hand.simulated(world="mujoco", objects=[qh.world.ball()])`` builds a
:class:`MujocoBackend`: MuJoCo integrates links, palm, table and objects with friction; the C++
``_core.FingerDrive`` (the finger firmware application over the motors, driver and sensors)
supplies the joint torques every physics step (:mod:`qddhand.backends.mujoco`). The model is
generated from the HandConfig (:func:`build_mjcf`; link masses and inertias from the internal
plant's own computation), never edited by hand.

The world (the model builder, objects, table) sits at the backends layer: the MuJoCo backend
builds its model from it. ``MujocoBackend`` and ``CALIBRATION_POSE`` are the backend's, named
here on first use (the backend imports this package's modules, so this package cannot import
the backend while it loads).
"""

import math
from typing import Any, Optional, Sequence

from ..api.config import HandConfig
from ..api.hand import Hand
from .model import HandPose, Table, build_mjcf, hand_to_world, world_to_hand
from .objects import WorldObject, ball, box, card, chip, coin, cylinder, egg, pencil, pliers

__all__ = ["MujocoBackend", "CALIBRATION_POSE", "make_hand", "DOWN", "Table", "HandPose", "build_mjcf",
           "hand_to_world", "world_to_hand", "WorldObject", "ball", "box", "card", "chip", "egg", "cylinder", "pencil", "coin", "pliers"]

DOWN = math.pi  #: hand pose angle with the fingers pointing down (grasping from overhead)


def make_hand(objs: Sequence[WorldObject], *, config: Optional[HandConfig] = None,
              table: Any = None, height: float = 0.2, phi: float = DOWN, seed: int = 0,
              **options: Any) -> Hand:
    """A MuJoCo hand with ``objs`` (placed in the hand frame), the hand frame's origin at world
    height ``height`` (m) and turned by ``phi`` (rad) about world y."""
    return Hand.simulated(config, world="mujoco", objects=list(objs), table=table,
                          hand_pose=(0.0, height, phi), seed=seed, **options)


def __getattr__(name: str) -> Any:
    if name in ("MujocoBackend", "CALIBRATION_POSE"):
        from ..backends import mujoco

        return getattr(mujoco, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
