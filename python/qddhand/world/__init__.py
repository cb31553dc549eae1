"""The MuJoCo world: the hand, a table and objects, with the hand's own motors and firmware.

``qh.Hand.simulated(world="mujoco", objects=[qh.world.ball()])`` builds a
:class:`MujocoBackend`: MuJoCo integrates links, palm, table and objects with friction; the C++
``_core.FingerDrive`` (the finger firmware application over the motors, driver and sensors)
supplies the joint torques every physics step. The model is generated from the HandConfig
(:func:`build_mjcf`; link masses and inertias from the internal plant's own computation), never
edited by hand.
"""

from .backend import CALIBRATION_POSE, MujocoBackend
from .model import HandPose, Table, build_mjcf, hand_to_world, world_to_hand
from .objects import WorldObject, ball, box, card, chip, coin, cylinder, egg, pencil, pliers

__all__ = ["MujocoBackend", "CALIBRATION_POSE", "Table", "HandPose", "build_mjcf", "hand_to_world", "world_to_hand",
           "WorldObject", "ball", "box", "card", "chip", "egg", "cylinder", "pencil", "coin", "pliers"]
