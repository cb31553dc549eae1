"""The hand description: :class:`HandConfig`, loadable from and savable to TOML.

Every field lives in the C++ core's field table (name, unit, rule), so a TOML file, a Python
attribute and a protocol register all name the same value: ``[motor] kv = 360`` is
``cfg.motor.kv`` is register ``motor.kv``.
"""

from __future__ import annotations

import copy as _copy
import os
import sys
from typing import Any, Dict, Mapping, Tuple

from .. import _core

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["HandConfig", "config_hash"]


def side_index(side: Any) -> int:
    """0 for 0 or "left", 1 for 1 or "right" (ValueError naming ``side`` otherwise): the
    finger a backend's per-side call means."""
    if side in (0, "left") and not isinstance(side, bool):
        return 0
    if side in (1, "right") and not isinstance(side, bool):
        return 1
    raise ValueError(f"side: expected 0/'left' or 1/'right', got {side!r}")


def load_toml(path: Any) -> Tuple[Dict[str, Any], str]:
    """(the parsed tables, the file name) of a TOML file. ``path`` is a file path (str or
    os.PathLike; an int would be taken by ``open`` as a file descriptor, so it is refused);
    syntax errors name the file and the line."""
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise TypeError(f"path: expected a file path (str or os.PathLike), got {path!r}")
    source = os.fspath(path)
    with open(source, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{source}: not valid TOML: {exc}") from None
    return data, source


class HandConfig(_core.HandConfigBase):
    """All parameters of a hand, in SI units, validated field by field.

    ``HandConfig()`` and ``HandConfig.thesis()`` give the thesis values and the documented
    assumptions of docs/hand.md section 5. Sections: ``finger``, ``hand``, ``transmission``, ``motor``,
    ``driver``, ``encoder``, ``control``, ``contact``.
    """

    @classmethod
    def thesis(cls) -> "HandConfig":
        """The documented defaults (thesis values where it gives them)."""
        return cls()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "dict") -> "HandConfig":
        """A config from ``{"motor": {"kv": 360}, ...}``; fields not given keep their defaults.

        Unknown sections or keys and values that break a field's rule raise ``ValueError``
        naming the field (and ``source``); relations between fields are checked last.
        """
        cfg = cls()
        known = set(cls.sections())
        if not isinstance(data, Mapping):
            raise TypeError(f"{source}: expected a table of sections, got {type(data).__name__}")
        for section, table in data.items():
            if section not in known:
                raise ValueError(f"{source}: unknown section [{section}]; known: {sorted(known)}")
            if not isinstance(table, Mapping):
                raise ValueError(f"{source}: [{section}] must be a table of key = value")
            for key, value in table.items():
                name = f"{section}.{key}"
                try:
                    cfg.set(name, value)
                except KeyError:
                    fields = [n.split(".", 1)[1] for n, _, _ in cls.fields() if n.startswith(section + ".")]
                    raise ValueError(f"{source}: unknown key '{name}'; [{section}] has {fields}") from None
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"{source}: {exc}") from None
        try:
            cfg.validate()
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None
        return cfg

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> "HandConfig":
        """Loads a TOML file of ``[section]`` tables (see ``examples/my_hand.toml``).

        ``path`` is a file path (str or os.PathLike; an int would be taken by ``open`` as a
        file descriptor, so it is refused). Syntax errors name the file and the line."""
        data, source = load_toml(path)
        return cls.from_dict(data, source=source)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{"section": {"key": value}}`` for every field (round-trips through from_dict)."""
        out: dict[str, dict[str, float]] = {}
        for name, _unit, _rule in self.fields():
            section, key = name.split(".", 1)
            out.setdefault(section, {})[key] = self.get(name)
        return out

    def to_toml(self) -> str:
        """The config as TOML text, one commented line per field with its unit."""
        units = {name: unit for name, unit, _ in self.fields()}
        lines = ["# qddhand hand description (SI units)"]
        for section, table in self.to_dict().items():
            lines.append(f"\n[{section}]")
            for key, value in table.items():
                unit = units[f"{section}.{key}"]
                comment = f"  # {unit}" if unit else ""
                lines.append(f"{key} = {value!r}{comment}")
        return "\n".join(lines) + "\n"

    @classmethod
    def field_names(cls) -> tuple:
        """Every field's dotted name, in register order (register id = index; docs/protocol.md)."""
        return tuple(name for name, _unit, _rule in cls.fields())

    def copy(self) -> "HandConfig":
        """An independent copy, of the same class (the base's copy() would drop to
        ``_core.HandConfigBase`` and lose from_toml/to_toml)."""
        return _copy.deepcopy(self)

    def __repr__(self) -> str:
        return f"HandConfig(kv={self.motor.kv}, n1={self.transmission.n1}, l1={self.finger.l1}, l2={self.finger.l2})"


#: The hash of a hand description as a finger computes it (``qddhand status`` compares the
#: device's with the host's): ``config_hash(cfg) -> int``.
config_hash = _core.config_hash
