"""The MJCF model of the hand and its world, generated from a :class:`~qddhand.HandConfig`.

Nothing here is a hand-edited copy that could drift from the hand description: link lengths,
joint limits, joint friction, the base spacing and height come from the config; each link's
mass, centre of mass and inertia come from the internal plant's own computation
(``_core.link_inertials``: uniform rods, the tip lumped into link 2), so gravity and inertia
torques are the same in both simulators; and the rotor inertia reflected through the
transmission (``Transmission.reflected_inertia``, diagonal for this differential) becomes each
joint's armature -- ``_core.FingerDrive`` leaves it out so that MuJoCo integrates it with the
links.

Frames (docs/hand.md section 3). The hand body carries the hand frame in its local x-z plane: local x is
hand X (left base to right base), local z is hand Y (away from the palm), local y is normal to
the finger plane. Each finger's base body carries its finger frame the same way (turned half a
turn about z where finger X is -hand X, which mirrors finger X and keeps finger Y: the left
finger with ``hand.elbows_out``, the default, the right one without), and every joint turns
about local -y so that a positive joint angle moves finger X toward finger Y. The hand's world
pose is planar: ``(x, z, phi)``, phi a rotation about world y; phi = pi points the fingers down
(grasping from overhead). Gravity is world -z.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np

from ..api import core
from ..api.config import HandConfig
from .objects import WorldObject

__all__ = ["Table", "HandPose", "hand_to_world", "world_to_hand", "build_mjcf", "TIP_RADIUS",
           "LINK_RADII", "quat_y"]

TIP_RADIUS = 0.008  #: fingertip sphere radius (m): a rubber-covered 16 mm tip (assumption)
LINK_RADII = (0.006, 0.005)  #: link capsule radii (m) (assumption)
FINGER_FRICTION = 0.3  #: link/tip friction; MuJoCo takes the larger of two geoms', so objects decide
_SIDES = ("left", "right")
# The hand base rides on two slides servoed to the commanded pose (an arm holding the hand; a
# mocap body would teleport, and friction would not carry a grasped object along). Mass: the
# thesis's 1250 g hand; 30 Hz critically damped servo; gravity compensated like an arm would.
HAND_MASS = 1.25
HAND_KP = HAND_MASS * (2 * math.pi * 30.0) ** 2
HAND_KV = 2 * HAND_MASS * (2 * math.pi * 30.0)

HandPose = Tuple[float, float, float]  #: world (x, z) of the hand-frame origin (m), phi (rad)


@dataclasses.dataclass(frozen=True)
class Table:
    """A table: its top at world height ``top`` (m), spanning world x in [x_min, x_max] (m).
    The controllers are not told where it is (smack-and-snatch finds it by touch)."""

    top: float = 0.0
    x_min: float = -0.3
    x_max: float = 0.3
    #: Coulomb friction of the top; it decides every contact with the table (None:
    #: config.contact.friction)
    friction: Optional[float] = None

    def __post_init__(self) -> None:
        for name in ("top", "x_min", "x_max"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"table.{name}: must be finite (m)")
        if not self.x_min < self.x_max:
            raise ValueError("table.x_max: must be greater than x_min")


def quat_y(angle: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about world y."""
    return np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])


def _axes(phi: float) -> Tuple[np.ndarray, np.ndarray]:
    """World (x, z) directions of hand X and hand Y for a hand turned by phi about y."""
    return np.array([math.cos(phi), -math.sin(phi)]), np.array([math.sin(phi), math.cos(phi)])


def hand_to_world(pose: Sequence[float], p_hand: Sequence[float]) -> np.ndarray:
    """A hand-frame point (X, Y) (m) to world (x, z) (m) for hand pose (x, z, phi)."""
    ex, ey = _axes(pose[2])
    return np.array(pose[:2], dtype=float) + p_hand[0] * ex + p_hand[1] * ey


def world_to_hand(pose: Sequence[float], p_world: Sequence[float]) -> np.ndarray:
    """A world (x, z) point (m) to the hand frame (X, Y) (m)."""
    ex, ey = _axes(pose[2])
    d = np.asarray(p_world, dtype=float) - np.asarray(pose[:2], dtype=float)
    return np.array([d @ ex, d @ ey])


def _v(*xs: float) -> str:
    return " ".join(f"{x:.9g}" for x in xs)


def _inertial(link: dict) -> str:
    """A link's <inertial>: the COM on the link's axis (local x); the inertia about the plane
    normal (local y, the joint axis) and about z equal (a rod), a token one about the rod's own
    axis (it never turns about it) so MuJoCo's inertia checks hold."""
    i = link["inertia"]
    return (f'<inertial pos="{_v(link["com"])} 0 0" mass="{link["mass"]:.9g}" '
            f'diaginertia="{_v(1e-3 * i, i, i)}"/>')


def _finger(cfg: HandConfig, side: str, armature: np.ndarray) -> str:
    f = cfg.finger
    frame = core.HandFrame.from_config(cfg)
    bx, bz = frame.base(side)
    base = (bx, 0.0, bz)
    quat = "1 0 0 0" if frame.mirror(side) > 0 else "0 0 0 1"  # finger X = -hand X: half turn
    r1, r2 = LINK_RADII
    # Masses, centres of mass and inertias: the internal plant's own (_core.link_inertials), as
    # explicit <inertial> elements; the geoms (mass 0) only give the links their contact shapes.
    inertials = [_inertial(li) for li in core.link_inertials(cfg)]
    joint = 'type="hinge" axis="0 -1 0" damping="{d:.9g}" armature="{a:.9g}" range="{lo:.9g} {hi:.9g}"'
    j1 = joint.format(d=f.joint_friction, a=armature[0], lo=f.theta1_min, hi=f.theta1_max)
    j2 = joint.format(d=f.joint_friction, a=armature[1], lo=f.theta2_min, hi=f.theta2_max)
    return f"""
    <body name="{side}_base" pos="{_v(*base)}" quat="{quat}">
      <geom name="{side}_mount" type="cylinder" size="0.009 0.012" quat="0.7071068 0.7071068 0 0"
            contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0.001"/>
      <body name="{side}_link1">
        <joint name="{side}_j1" {j1}/>
        {inertials[0]}
        <geom name="{side}_link1" class="finger" type="capsule" size="{r1}"
              fromto="0 0 0 {_v(f.l1)} 0 0" mass="0"/>
        <body name="{side}_link2" pos="{_v(f.l1)} 0 0">
          <joint name="{side}_j2" {j2}/>
          {inertials[1]}
          <geom name="{side}_link2" class="finger" type="capsule" size="{r2}"
                fromto="0 0 0 {_v(f.l2 - TIP_RADIUS)} 0 0" mass="0"/>
          <geom name="{side}_tip" class="finger" type="sphere" size="{TIP_RADIUS}"
                pos="{_v(f.l2)} 0 0" mass="0" rgba="0.15 0.15 0.15 1"/>
          <site name="{side}_tip" pos="{_v(f.l2)} 0 0" size="0.002"/>
        </body>
      </body>
    </body>"""


def _object_geoms(o: WorldObject) -> str:
    # Local frame: x = hand X, z = hand Y, y = out of the plane (see the module docstring).
    common = f'class="object" friction="{o.friction:.9g} 0.005 0.0001" rgba="{_v(*o.rgba)}"'
    s = o.size
    if o.kind == "sphere":
        return f'<geom name="{o.name}" type="sphere" size="{_v(s[0])}" mass="{o.mass:.9g}" {common}/>'
    if o.kind in ("box", "ellipsoid"):
        return (f'<geom name="{o.name}" type="{o.kind}" size="{_v(s[0], s[2], s[1])}" '
                f'mass="{o.mass:.9g}" {common}/>')
    if o.kind in ("cylinder", "capsule"):  # axis across the plane (local y)
        return (f'<geom name="{o.name}" type="{o.kind}" size="{_v(s[0], s[1])}" '
                f'quat="0.7071068 0.7071068 0 0" mass="{o.mass:.9g}" {common}/>')
    if o.kind == "rod":  # capsule along local z (hand Y)
        return (f'<geom name="{o.name}" type="capsule" size="{_v(s[0], s[1])}" '
                f'mass="{o.mass:.9g}" {common}/>')
    if o.kind == "disc":  # axis along local x
        return (f'<geom name="{o.name}" type="cylinder" size="{_v(s[1], s[0])}" '
                f'quat="0.7071068 0 0.7071068 0" mass="{o.mass:.9g}" {common}/>')
    if o.kind == "pliers":  # two handles along hand Y joined by the head above them
        half_x, half_len, r = s
        m = o.mass / 3
        return "\n".join([
            f'<geom name="{o.name}" type="capsule" size="{_v(r)}" fromto="{_v(-half_x, 0, -half_len, -half_x, 0, half_len)}" mass="{m:.9g}" {common}/>',
            f'<geom name="{o.name}_b" type="capsule" size="{_v(r)}" fromto="{_v(half_x, 0, -half_len, half_x, 0, half_len)}" mass="{m:.9g}" {common}/>',
            f'<geom name="{o.name}_head" type="box" size="{_v(half_x + r, r, 1.5 * r)}" pos="{_v(0, 0, half_len + 1.5 * r)}" mass="{m:.9g}" {common}/>',
        ])
    raise ValueError(f"object {o.name}: unknown kind {o.kind!r}")


def _object(o: WorldObject, pose: HandPose) -> str:
    x, z = hand_to_world(pose, o.pos)
    # The body turns with the hand, then by the object's own angle in the hand plane (about -y).
    q = _quat_mul(quat_y(pose[2]), quat_y(-o.angle))
    if o.fixed_axis:
        joints = (f'<joint name="{o.name}_turn" type="hinge" axis="0 -1 0" '
                  f'frictionloss="{o.axis_friction:.9g}" damping="{o.axis_damping:.9g}"/>')
    elif o.planar:
        joints = "\n".join([
            f'<joint name="{o.name}_x" type="slide" axis="1 0 0"/>',
            f'<joint name="{o.name}_z" type="slide" axis="0 0 1"/>',
            f'<joint name="{o.name}_turn" type="hinge" axis="0 -1 0"/>'])
    else:
        joints = f'<freejoint name="{o.name}_free"/>'
    return f"""
    <body name="{o.name}" pos="{_v(x, 0, z)}" quat="{_v(*q)}">
      {joints}
      {_object_geoms(o)}
    </body>"""


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


#: Time constant (s) of the motors' dry-friction constraints: MuJoCo's soft constraint lets a
#: rotor held below its friction creep at about (1 - d) / d x (load acceleration) x this time
#: constant (solimp's d = 0.99 here); two 1 ms world steps, the shortest MuJoCo integrates stably.
MOTOR_FRICTION_TIMECONST = 0.002


def _motor_tendons(cfg: HandConfig, motors: Sequence[Sequence[dict]], friction: bool,
                   tendon_inertia: Sequence[bool]) -> str:
    """One fixed tendon per motor, its length the motor angle q_m = (G^-1 theta)_m, carrying
    (``friction``) the motor's Coulomb friction (``coulomb_friction`` of ``motors``, N m) as
    MuJoCo's dry friction: a constraint that holds the rotor still against any load below it
    and slides at it, so the world's motors stick as the internal plant's do
    (``_core.FingerDrive(world_friction=True)`` then applies only their viscous part). MuJoCo
    has one friction level, so the world's breakaway is the kinetic value (the plant's
    motor.static_friction is 1.2x it). Where a finger's two rotors differ in inertia
    (``tendon_inertia[side]``, a hidden truth), each tendon also carries its rotor's inertia as
    armature: G^-T diag(J0, J1) G^-1 then has off-diagonal terms no joint armature can hold."""
    tr = core.Transmission(cfg.transmission.n1, cfg.transmission.n2)
    g_inv = np.asarray(tr.G_inv)
    out = []
    for s, sd in enumerate(_SIDES):
        if not (friction or tendon_inertia[s]):
            continue
        for m in range(2):
            coefs = "".join(f'<joint joint="{sd}_j{j + 1}" coef="{g_inv[m, j]:.12g}"/>' for j in range(2))
            attrs = ""
            if friction:
                attrs += (f' frictionloss="{motors[s][m]["coulomb_friction"]:.9g}" '
                          f'solreffriction="{MOTOR_FRICTION_TIMECONST:.9g} 1" '
                          f'solimpfriction="0.99 0.99 0.001"')
            if tendon_inertia[s]:
                attrs += f' armature="{motors[s][m]["rotor_inertia"]:.9g}"'
            out.append(f'\n    <fixed name="{sd}_motor{m}"{attrs}>{coefs}</fixed>')
    return "\n  <tendon>" + "".join(out) + "\n  </tendon>" if out else ""



# long: the MJCF document's parts in document order
def build_mjcf(config: HandConfig, objects: Iterable[WorldObject] = (), *,
               hand_pose: HandPose = (0.0, 0.2, math.pi), table: Optional[Table] = None,
               timestep: float = 1e-3, gravity: float = 9.81, motor_friction: bool = False,
               motors: Optional[Sequence[Sequence[dict]]] = None) -> str:
    """The MJCF text of the world: the hand (a servoed base with palm and two 2R fingers), an
    optional table (a mocap body, so it can move) and the objects, placed in the hand frame.
    motor_friction: the motors' Coulomb friction as MuJoCo dry friction (_motor_tendons).
    motors: per side, both motors' true ``rotor_inertia`` and ``coulomb_friction``
    (``_core.FingerDrive.true_motors``, a hidden truth included); None: the description's."""
    objects = list(objects)
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise ValueError(f"objects: names must be unique, got {names}")
    if not (math.isfinite(timestep) and timestep > 0):
        raise ValueError(f"timestep: must be finite and > 0 (s), got {timestep!r}")
    tr = core.Transmission(config.transmission.n1, config.transmission.n2)
    if motors is None:
        nominal = {"rotor_inertia": config.motor.rotor_inertia,
                   "coulomb_friction": config.motor.coulomb_friction}
        motors = ((nominal, nominal), (nominal, nominal))
    # Each finger's reflected rotor inertia as joint armature (diagonal for this differential
    # when its two rotors are alike); on the motor tendons when they differ (_motor_tendons).
    tendon_inertia = [motors[s][0]["rotor_inertia"] != motors[s][1]["rotor_inertia"] for s in (0, 1)]
    armatures = [np.zeros(2) if tendon_inertia[s] else
                 np.diag(np.asarray(tr.reflected_inertia(motors[s][0]["rotor_inertia"])))
                 for s in (0, 1)]
    s = config.hand.base_spacing
    px, pz, phi = (float(v) for v in hand_pose)
    palm_half_x = s / 2 + 0.02
    table_xml = ""
    if table is not None:
        mu = config.contact.friction if table.friction is None else table.friction
        cx, hx = (table.x_min + table.x_max) / 2, (table.x_max - table.x_min) / 2
        table_xml = f"""
    <body name="table" mocap="true" pos="{_v(cx, 0, table.top)}">
      <geom name="table" type="box" size="{_v(hx, 0.15, 0.02)}" pos="0 0 -0.02" priority="1"
            friction="{mu:.9g} 0.005 0.0001" rgba="0.55 0.45 0.35 1"/>
    </body>"""
    exclude = "\n".join(f'<exclude body1="hand" body2="{sd}_link1"/>' for sd in _SIDES)
    return f"""<mujoco model="qddhand_world">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep:.9g}" gravity="0 0 {-gravity:.9g}" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <default>
    <geom solref="0.004 1" solimp="0.9 0.99 0.001"/>
    <default class="finger"><geom friction="{FINGER_FRICTION} 0.005 0.0001" rgba="0.3 0.3 0.3 1"/></default>
    <default class="object"><geom condim="3"/></default>
  </default>
  <visual><global offwidth="640" offheight="480"/></visual>
  <worldbody>
    <light pos="0 -1 1" dir="0 1 -1"/>{table_xml}
    <body name="carriage" pos="{_v(px, 0, pz)}" gravcomp="1">
      <joint name="hand_x" type="slide" axis="1 0 0"/>
      <joint name="hand_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{HAND_MASS}" diaginertia="0.002 0.002 0.002"/>
      <body name="hand" quat="{_v(*quat_y(phi))}">
        <geom name="palm" type="box" size="{_v(palm_half_x, 0.02, 0.005)}" pos="0 0 -0.005"
              friction="{config.contact.friction:.9g} 0.005 0.0001" rgba="0.4 0.4 0.45 1" mass="0.01"/>
        {''.join(_finger(config, sd, armatures[s]) for s, sd in enumerate(_SIDES))}
      </body>
    </body>{''.join(_object(o, (px, pz, phi)) for o in objects)}
  </worldbody>
  <contact>
    {exclude}
  </contact>
{_motor_tendons(config, motors, motor_friction, tendon_inertia)}
  <actuator>
    <position name="hand_x" joint="hand_x" kp="{HAND_KP:.9g}" kv="{HAND_KV:.9g}"/>
    <position name="hand_z" joint="hand_z" kp="{HAND_KP:.9g}" kv="{HAND_KV:.9g}"/>
  </actuator>
</mujoco>
"""
