"""The MuJoCo world: the hand, a table and objects, with the hand's own motors and controllers.

``qh.Hand.simulated(world="mujoco", objects=[qh.world.ball()])`` builds a
:class:`MujocoBackend`: MuJoCo integrates links, palm, table and objects with friction; the C++
:class:`qddhand.core.FingerDrive` (motors, driver, sensors and the firmware's controller) supplies
the joint torques every physics step. The model is generated from the HandConfig
(:func:`build_mjcf`), never edited by hand.
"""

from .backend import MujocoBackend
from .model import HandPose, Table, build_mjcf, hand_to_world, world_to_hand
from .objects import WorldObject, ball, box, card, chip, coin, cylinder, egg, pencil, pliers

__all__ = ["MujocoBackend", "Table", "HandPose", "build_mjcf", "hand_to_world", "world_to_hand",
           "WorldObject", "ball", "box", "card", "chip", "egg", "cylinder", "pencil", "coin", "pliers"]
