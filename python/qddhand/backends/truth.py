"""The hidden truth of a simulated hand (docs/calibration.md): :class:`HandTruth`, how a
simulated plant differs from the hand description the firmware and the host are told: per
motor electrical offset, encoder direction, kt, R, L, friction, cogging, rotor inertia,
current-sense gain and offsets, and faults (an open phase, a stuck encoder).
``Hand.simulated(truth=...)`` (the internal plant and ``world="mujoco"``) and ``qddhand
virtual --truth FILE.toml`` use it, through :func:`as_truth`. The field table lives in C++
(cpp/src/plant/hand_truth.hpp); this module only maps TOML.

It is the simulated backends' input, so it sits with them (its calibration counterpart, the
run and its result, is :mod:`qddhand.calibration`, a layer above).
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple

from .. import _core
from ..api.config import HandConfig, load_toml, side_index as _side

__all__ = ["HandTruth", "as_truth"]

_SIDES = ("left", "right")


class HandTruth:
    """The hidden truth of a simulated hand: ``plant`` (the plant's own hand description,
    by default the one the hand is told) and per motor deviations, ``truth.set("left", 0,
    "electrical_offset", 1.2)``. Fields, units and rules: :meth:`fields` (docs/calibration.md).

    TOML (``from_toml``)::

        [plant.motor]          # optional: where the plant differs from the hand's description
        kv = 330.0
        [left.motor0]          # per motor: left/right, motor0/motor1
        electrical_offset = 1.2  # rad
        encoder_direction = -1
        kt_scale = 1.1
    """

    def __init__(self, plant: Optional[HandConfig] = None):
        #: False: the plant is the description of the hand it is given to (as_truth), whatever
        #: that is; ``plant`` reads the thesis hand until then.
        self.plant_given = plant is not None
        #: From a TOML [plant] table: the fields where the plant differs from the description
        #: of the hand it is given to (applied on top of it by as_truth), not from the thesis's.
        self.plant_overrides: Optional[Dict[str, Dict[str, Any]]] = None
        plant = HandConfig.thesis() if plant is None else plant
        if not isinstance(plant, _core.HandConfigBase):
            raise TypeError(f"plant: expected a qddhand.HandConfig, got {type(plant).__name__}")
        plant.validate()
        self._core = _core.HandTruth(plant)

    @staticmethod
    def fields() -> Tuple[Tuple[str, str, str], ...]:
        """(name, unit, rule) of every per-motor field, from C++."""
        return tuple(tuple(f) for f in _core.HandTruth.fields())

    @property
    def plant(self) -> HandConfig:
        """The plant's hand description (a copy)."""
        return HandConfig.from_dict(_as_dict(self._core.plant))

    @plant.setter
    def plant(self, config: HandConfig) -> None:
        if not isinstance(config, _core.HandConfigBase):
            raise TypeError(f"plant: expected a qddhand.HandConfig, got {type(config).__name__}")
        self._core.plant = config
        self.plant_given = True
        self.plant_overrides = None  # a whole description: nothing is left to the hand's

    def set(self, side: Any, motor: int, name: str, value: float) -> None:
        """Sets one motor's field (ValueError naming it when its rule is broken)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"{name}: expected a number, got {value!r}")
        self._core.set(_side(side), _motor(motor), str(name), float(value))

    def get(self, side: Any, motor: int, name: str) -> float:
        """One motor's field."""
        return self._core.get(_side(side), _motor(motor), str(name))

    @classmethod
    def from_dict(cls, data: Dict[str, Any], *, source: str = "truth") -> "HandTruth":
        """From ``{"plant": {section: {...}}, "left": {"motor0": {...}}, ...}``."""
        if not isinstance(data, dict):
            raise TypeError(f"{source}: expected a table, got {type(data).__name__}")
        unknown = set(data) - {"plant", "left", "right"}
        if unknown:
            raise ValueError(f"{source}: unknown table(s) {sorted(unknown)}; expected plant, "
                             "left, right")
        plant = HandConfig.from_dict(data["plant"], source=f"{source} [plant]") \
            if "plant" in data else None
        truth = cls(plant)
        if plant is not None:
            truth.plant_overrides = data["plant"]
        for side in ("left", "right"):
            for key, table in data.get(side, {}).items():
                if key not in ("motor0", "motor1") or not isinstance(table, dict):
                    raise ValueError(f"{source}: [{side}.{key}]: expected [{side}.motor0] or "
                                     f"[{side}.motor1]")
                for name, value in table.items():
                    try:
                        truth.set(side, int(key[-1]), name, value)
                    except (KeyError, TypeError, ValueError) as exc:
                        msg = exc.args[0] if exc.args else exc
                        raise ValueError(f"{source}: [{side}.{key}] {msg}") from None
        return truth

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> "HandTruth":
        """Loads a truth file (see the class docstring and examples/hidden_truth.toml)."""
        data, source = load_toml(path)
        return cls.from_dict(data, source=source)

    def to_dict(self) -> Dict[str, Any]:
        """The non-nominal motor fields, ``{"left": {"motor0": {...}}}`` (plant omitted)."""
        defaults = _core.HandTruth(HandConfig.thesis())
        out: Dict[str, Any] = {}
        for s, side in enumerate(_SIDES):
            for m in (0, 1):
                for name, _unit, _rule in self.fields():
                    v = self._core.get(s, m, name)
                    if v != defaults.get(s, m, name):
                        out.setdefault(side, {}).setdefault(f"motor{m}", {})[name] = v
        return out

    def __repr__(self) -> str:
        return f"HandTruth({self.to_dict()!r})"


def as_truth(truth: Any, config: Optional[HandConfig] = None) -> Optional["_core.HandTruth"]:
    """None, a :class:`HandTruth`, or a TOML path -> the C++ truth (or None). A truth without a
    plant of its own gets ``config`` (the description the hand is told) as its plant, so
    ``Hand.simulated(cfg, truth=HandTruth())`` hides only the per-motor deviations; one from a
    TOML [plant] table gets ``config`` with that table's fields changed."""
    if truth is None:
        return None
    if isinstance(truth, (str, os.PathLike)) and not isinstance(truth, bytes):
        truth = HandTruth.from_toml(truth)
    if not isinstance(truth, HandTruth):
        raise TypeError(f"truth: expected a qddhand.HandTruth or a TOML file path, got {truth!r}")
    if config is None or (truth.plant_given and truth.plant_overrides is None):
        return truth._core
    plant = config
    if truth.plant_overrides is not None:
        merged = _as_dict(config)
        for section, table in truth.plant_overrides.items():
            merged.setdefault(section, {}).update(table)
        plant = HandConfig.from_dict(merged, source="truth [plant] on the hand's description")
    told = _core.HandTruth(plant)
    for s in range(2):
        for m in (0, 1):
            for name, _unit, _rule in HandTruth.fields():
                told.set(s, m, name, truth._core.get(s, m, name))
    return told

def _motor(motor: Any) -> int:
    if motor in (0, 1) and not isinstance(motor, bool):
        return int(motor)
    raise ValueError(f"motor: expected 0 or 1, got {motor!r}")


def _as_dict(cfg: Any) -> Dict[str, Dict[str, float]]:
    out: Dict[str, Dict[str, float]] = {}
    for name, _unit, _rule in HandConfig.fields():
        section, key = name.split(".", 1)
        out.setdefault(section, {})[key] = cfg.get(name)
    return out
