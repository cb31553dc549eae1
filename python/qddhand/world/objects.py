"""Objects for the MuJoCo world: what the thesis's hand grasps (R7-R15, docs/hand.md section 6).

An object is a :class:`WorldObject`: a name, a shape, a mass, a friction coefficient, a place
in the *hand frame* (docs/hand.md section 3: X from the left finger's base to the right's, Y away from
the palm; metres) and, for fragile objects, a ``break_force`` (N): the first time a contact force
on it passes that value the world records a break event with the peak force.

Sizes and masses are those of ordinary household objects; the break thresholds are not given
in the thesis and are chosen (documented beside each factory) so that a stiff grasp without a
force limit breaks the object and a limited one does not -- the behaviour R8 demonstrates.

By default objects move in the finger plane (two slides and a hinge normal to the plane), like
the planar hand; ``planar=False`` gives a free 3-D body instead.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Tuple

__all__ = ["WorldObject", "ball", "box", "card", "card_buckling_load", "chip", "egg", "cylinder", "pencil",
           "coin", "pliers"]

_KINDS = ("sphere", "box", "ellipsoid", "cylinder", "capsule", "rod", "disc", "pliers")


@dataclasses.dataclass
class WorldObject:
    """One object of the world. Lengths in m, mass in kg, forces in N, angles in rad."""

    name: str  #: unique name (MJCF body name)
    #: "sphere" (radius,), "box"/"ellipsoid" (half X, half Y, half out of plane), "cylinder" and
    #: "capsule" across the plane (radius, half length), "rod" a capsule along Y (radius, half
    #: length), "disc" with its axis along X (half
    #: thickness, radius), "pliers" (half handle spacing, half length, handle radius)
    kind: str
    size: Tuple[float, ...]  #: half-sizes (m), see ``kind``
    mass: float  #: kg
    pos: Tuple[float, float] = (0.0, 0.07)  #: centre in the hand frame at t = 0 (m)
    angle: float = 0.0  #: rotation in the finger plane at t = 0 (rad)
    friction: float = 0.8  #: Coulomb friction coefficient against the fingers
    break_force: Optional[float] = None  #: contact force that breaks it (N); None: unbreakable
    planar: bool = True  #: moves in the finger plane only
    fixed_axis: bool = False  #: only turns about an axis normal to the plane (screwdriver, cap)
    axis_friction: float = 0.0  #: dry friction torque of that axis (N m)
    axis_damping: float = 0.0  #: viscous torque of that axis (N m s/rad)
    rgba: Tuple[float, float, float, float] = (0.85, 0.35, 0.2, 1.0)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"name: expected an identifier, got {self.name!r}")
        if self.kind not in _KINDS:
            raise ValueError(f"kind: expected one of {_KINDS}, got {self.kind!r}")
        if not all(math.isfinite(s) and s > 0 for s in self.size):
            raise ValueError(f"size: half-sizes must be finite and > 0 (m), got {self.size!r}")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"mass: must be finite and > 0 (kg), got {self.mass!r}")
        if len(self.pos) != 2 or not all(math.isfinite(p) for p in self.pos):
            raise ValueError(f"pos: expected a finite hand-frame (X, Y) pair (m), got {self.pos!r}")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"friction: must be finite and >= 0, got {self.friction!r}")
        if self.break_force is not None and not (math.isfinite(self.break_force) and self.break_force > 0):
            raise ValueError(f"break_force: must be None or finite and > 0 (N), got {self.break_force!r}")
        self.pos = (float(self.pos[0]), float(self.pos[1]))

    @property
    def half_width(self) -> float:
        """Half the object's extent along the grip direction X at angle 0 (m)."""
        if self.kind == "pliers":
            return float(self.size[0] + self.size[2])
        return float(self.size[0])

    def at(self, x: float, y: float, angle: float = 0.0) -> "WorldObject":
        """A copy placed at hand-frame (x, y) (m), rotated by ``angle`` (rad)."""
        return dataclasses.replace(self, pos=(float(x), float(y)), angle=float(angle))


def ball(radius: float = 0.02, mass: float = 0.03, *, pos: Tuple[float, float] = (0.0, 0.07),
         friction: float = 0.9, name: str = "ball", **kw) -> WorldObject:
    """A rubber ball (default 40 mm, 30 g)."""
    return WorldObject(name, "sphere", (radius,), mass, pos, friction=friction,
                       rgba=(0.9, 0.3, 0.2, 1.0), **kw)


def box(half_x: float = 0.02, half_y: float = 0.02, half_z: float = 0.02, mass: float = 0.04, *,
        pos: Tuple[float, float] = (0.0, 0.07), friction: float = 0.8, name: str = "box", **kw) -> WorldObject:
    """A box (default 40 mm cube, 40 g); half_x along the grip, half_y along hand Y."""
    return WorldObject(name, "box", (half_x, half_y, half_z), mass, pos, friction=friction,
                       rgba=(0.3, 0.5, 0.85, 1.0), **kw)


#: Young's modulus of playing-card stock (Pa); an assumption (paperboard is 2-6 GPa)
CARD_MODULUS = 3e9
CARD_SIZE = (0.063, 0.088, 0.0003)  #: a playing card's width, length and thickness (m)


def card_buckling_load(span: float, *, width: float = CARD_SIZE[0], thickness: float = CARD_SIZE[2],
                       modulus: float = CARD_MODULUS) -> float:
    """Euler load (N) of a card strip ``width`` (m) wide pushed end-on, pinned at both ends of
    an unsupported ``span`` (m): pi^2 E I / span^2 with I = width x thickness^3 / 12. An upright
    card (63 mm wide) over its whole 88 mm length: 0.54 N; over 62 mm: 1.09 N."""
    if not (math.isfinite(span) and span > 0):
        raise ValueError(f"span: must be finite and > 0 (m), got {span!r}")
    i = width * thickness ** 3 / 12.0
    return math.pi ** 2 * modulus * i / span ** 2


def card(*, upright: bool = False, pos: Tuple[float, float] = (0.0, 0.07), name: str = "card",
         break_force: Optional[float] = 0.6, span: Optional[float] = None, **kw) -> WorldObject:
    """A playing card (63 x 88 x 0.3 mm, 1.8 g).

    ``upright=False``: its 63 mm width spans the grip, pinched on its edges; it "bends" (buckles)
    when the pinch passes ``break_force``. The Euler load of a 63 mm strip of 0.3 mm card
    (E ~ 3 GPa, 88 mm wide, pinned ends) is pi^2 E I / L^2 ~ 1.5 N; 0.6 N allows for curl.
    ``upright=True``: pinched on its faces with its 88 mm length along hand Y (R14). A face pinch
    does not bend it; a push on its end (the palm) buckles the part between the push and the
    pinch, ``span`` (m; None: the whole length), at :func:`card_buckling_load` (no allowance
    for curl): that is its break force (``break_force`` is for the flat card). The world checks
    every contact force against it, the pinch's too, which is conservative.
    """
    # Upright, the fingertips pinch its faces; MuJoCo's soft contacts let a tip sink about
    # 0.15 mm into this light card at 0.2 N, so through a 0.3 mm box the two tips would meet
    # and share the squeeze. Its collision box is 1 mm thick (the mass stays 1.8 g, and the
    # buckling load is the 0.3 mm card's).
    size = (0.0005, 0.044, 0.0315) if upright else (0.0315, 0.00015, 0.044)
    if upright:
        break_force = card_buckling_load(CARD_SIZE[1] if span is None else span)
    return WorldObject(name, "box", size, 0.0018, pos, friction=kw.pop("friction", 0.7),
                       break_force=break_force, rgba=(0.95, 0.95, 0.9, 1.0), **kw)


def chip(*, pos: Tuple[float, float] = (0.0, 0.07), name: str = "chip", break_force: float = 1.2,
         **kw) -> WorldObject:
    """A tortilla chip: a 50 mm x 1.5 mm plate of 2 g pinched on its edges; breaks at 1.2 N
    (assumption: a light finger pinch snaps a chip)."""
    return WorldObject(name, "box", (0.025, 0.00075, 0.02), 0.002, pos, friction=kw.pop("friction", 0.8),
                       break_force=break_force, rgba=(0.9, 0.75, 0.3, 1.0), **kw)


def egg(*, quail: bool = False, pos: Tuple[float, float] = (0.0, 0.07), name: str = "egg",
        break_force: float = 3.0, **kw) -> WorldObject:
    """A hen's egg (44 x 57 mm, 58 g, smooth shell, friction 0.7), or with ``quail=True`` a
    quail's egg (26 x 33 mm, 11 g); lying with its long axis out of the plane. ``break_force``
    3 N is far below a real shell's strength (~30 N for a hen's egg): a simulated egg that makes
    the force limit matter at this hand's forces (up to 8.2 N)."""
    size, mass = ((0.013, 0.013, 0.0165), 0.011) if quail else ((0.022, 0.022, 0.0285), 0.058)
    return WorldObject(name, "ellipsoid", size, mass, pos,
                       friction=kw.pop("friction", 0.7), break_force=break_force,
                       rgba=(0.96, 0.92, 0.8, 1.0), **kw)


def cylinder(radius: float = 0.015, *, pos: Tuple[float, float] = (0.0, 0.07), name: str = "cylinder",
             axis_friction: float = 0.002, axis_damping: float = 1e-4, friction: float = 0.9,
             **kw) -> WorldObject:
    """A cylinder on a fixed axis normal to the finger plane (a screwdriver handle, 30 mm, or a
    bottle cap with ``radius=0.015``): it can only turn, against dry and viscous axis friction."""
    return WorldObject(name, "cylinder", (radius, 0.03), 0.03, pos, friction=friction,
                       fixed_axis=True, axis_friction=axis_friction, axis_damping=axis_damping,
                       rgba=(0.95, 0.8, 0.1, 1.0), **kw)


def pencil(*, along: bool = True, pos: Tuple[float, float] = (0.0, 0.07), name: str = "pencil",
           **kw) -> WorldObject:
    """A pencil (7 mm across, 170 mm long, 6 g): ``along=True`` lying in the finger plane along
    hand Y (its end toward the palm, R14); otherwise across the plane."""
    return WorldObject(name, "rod" if along else "capsule", (0.0035, 0.085), 0.006, pos,
                       friction=kw.pop("friction", 0.6),
                       rgba=(0.95, 0.6, 0.1, 1.0), **kw)


def coin(*, pos: Tuple[float, float] = (0.0, 0.07), name: str = "coin", **kw) -> WorldObject:
    """A coin (24 mm across, 1.75 mm thick, 5.7 g: a US quarter) lying flat; its face normal is
    hand X at angle 0."""
    return WorldObject(name, "disc", (0.000875, 0.012), 0.0057, pos, friction=kw.pop("friction", 0.5),
                       rgba=(0.75, 0.75, 0.8, 1.0), **kw)


def pliers(*, pos: Tuple[float, float] = (0.0, 0.07), name: str = "pliers", **kw) -> WorldObject:
    """Pliers held by their handles (two 10 mm bars 36 mm apart, 150 mm long, 120 g in all; the
    jaws out of the plane). External wrenches go through ``MujocoBackend.apply_wrench``."""
    return WorldObject(name, "pliers", (0.023, 0.06, 0.005), 0.12, pos, friction=kw.pop("friction", 0.9),
                       rgba=(0.3, 0.3, 0.35, 1.0), **kw)
