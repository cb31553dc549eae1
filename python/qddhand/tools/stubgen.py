"""The typed stub python/qddhand/_core.pyi, written whole from the compiled module (``_core``).

What a table defines comes from the table as the module exposes it: ``FingerState``'s
columns from the state schema (``SCHEMA``), one section class per ``HandConfigBase`` section
with its fields and units from the config field table (``HandConfigBase.fields()``), the
telemetry column names and the size constants from the interface table. Everything else is
read off the module: its classes (pybind11 and exception classes), methods, properties,
static methods, enums, functions with their pybind11 signatures and docstrings, and its
attributes. pybind11's type names become Python annotations by :func:`annotation`; where
the binding takes a plain ``object`` (a gain, a side, an optional array) the small tables
:data:`PARAM_TYPES`, :data:`PARAM_OVERRIDES` and :data:`RETURN_OVERRIDES` say what it accepts
or returns, and :data:`ATTRIBUTE_DOCS` documents the module attributes (which carry no
docstring of their own); :data:`DOC_FALLBACKS` holds the two docstrings bindings still lack.

    python -m qddhand.tools.stubgen            # prints the stub
    python -m qddhand.tools.stubgen --write    # rewrites python/qddhand/_core.pyi

tests/python/core/test_stub.py fails when the committed stub differs from what this writes.
"""

from __future__ import annotations

import argparse
import inspect
import re
import sys
import textwrap
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

__all__ = ["COMMAND", "STUB_PATH", "annotation", "default_stub", "generate", "main"]

#: The command that rewrites the stub (named in its first line and by the test).
COMMAND = "python -m qddhand.tools.stubgen --write"
#: The stub beside this package (in a source tree, or as installed).
STUB_PATH = Path(__file__).resolve().parents[1] / "_core.pyi"


def default_stub() -> Path:
    """The stub --write rewrites: the repository's python/qddhand/_core.pyi when run inside a
    checkout (the working directory or one above it), else the one beside this package (an
    installed package's stub lives in site-packages)."""
    for up in [Path.cwd(), *Path.cwd().parents]:
        if (up / "pyproject.toml").is_file() and (up / "python" / "qddhand").is_dir():
            return up / "python" / "qddhand" / "_core.pyi"
    return STUB_PATH

_INDENT = "    "

_PREAMBLE = '''"""Typed stub of ``{module}``, the compiled half of qddhand (pybind11 over the C++ core).

Every quantity is SI: m, rad, N, N m, A, V, s (rates in Hz). Array arguments accept anything
numpy can convert (``ArrayLike``) and are checked for shape; bad input raises ``ValueError`` or
``TypeError`` naming the argument. Functions documented "(2,) or (N, 2)" accept one vector or
a batch and return the same shape.

Written by ``{command}`` from the module as built (its signatures and
docstrings, the state schema, the config field table, the interface table); a binding's
documentation lives in its ``.def`` (cpp/bindings), not here.
"""

from typing import Any, ClassVar, Dict, List, Optional, Sequence, Tuple, Union, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

_FloatArray = NDArray[np.float64]
#: A scalar gain applied to both axes, or one value per axis (2,).
_Gains = Union[float, ArrayLike]
#: A finger: "left"/"right" or 0/1.
_SideLike = Union[str, int]
'''

# ------------------------------------------------------------------------------------------
# The explicit mapping: pybind11 type names -> annotations, and what `object` stands for
# ------------------------------------------------------------------------------------------

#: pybind11's names of plain types, as a parameter and as a return value.
_SIMPLE = {
    "float": "float", "int": "int", "bool": "bool", "str": "str", "bytes": "bytes",
    "None": "None", "typing.SupportsFloat": "float", "typing.SupportsInt": "int",
    "typing.SupportsIndex": "int", "SupportsFloat": "float", "SupportsInt": "int",
    "object": "Any", "handle": "Any", "typing.Any": "Any", "Any": "Any",
    "dict": "Dict[str, Any]", "list": "List[Any]", "tuple": "Tuple[Any, ...]",
    "capsule": "Any", "bytearray": "bytearray", "memoryview": "memoryview",
}

#: Generic containers: pybind11 name -> (parameter form, return form).
_GENERIC = {
    "list": ("Sequence", "List"), "List": ("Sequence", "List"), "typing.List": ("Sequence", "List"),
    "collections.abc.Sequence": ("Sequence", "List"), "typing.Sequence": ("Sequence", "List"),
    "dict": ("Dict", "Dict"), "Dict": ("Dict", "Dict"), "typing.Dict": ("Dict", "Dict"),
    "tuple": ("Tuple", "Tuple"), "Tuple": ("Tuple", "Tuple"), "typing.Tuple": ("Tuple", "Tuple"),
    "Optional": ("Optional", "Optional"), "typing.Optional": ("Optional", "Optional"),
    "Union": ("Union", "Union"), "typing.Union": ("Union", "Union"),
}

#: A parameter the binding takes as ``object``, by its name: what it accepts. Any other
#: ``object`` parameter is an array (``ArrayLike``; ``Optional`` when its default is None).
PARAM_TYPES = {
    "stiffness": "_Gains", "damping": "_Gains", "force_limit": "Optional[_Gains]",
    "side": "_SideLike", "columns": "Optional[Sequence[str]]",
    "telemetry": "Optional[Sequence[str]]", "rate_hz": "Optional[float]",
    "telemetry_rate": "Optional[float]", "config": "HandConfigBase",
    "truth": "Optional[HandTruth]",
}

#: Parameters whose type neither pybind11 nor PARAM_TYPES gets right: "Class.method" or
#: "function" -> {parameter: annotation}.
PARAM_OVERRIDES: Dict[str, Dict[str, str]] = {
    "FingerPort.get_param": {"name": "Union[str, int]"},
    "FingerPort.set_param": {"name": "Union[str, int]"},
    "SerialFinger.__init__": {"config": "Optional[HandConfigBase]"},
    "HandConfigSection.__setattr__": {"arg1": "float"},
    "HandConfigBase.set": {"value": "float"},
    # the impedance laws take the gains' diagonals, (2,) each (no scalar)
    "joint_impedance_torque": {"stiffness": "ArrayLike", "damping": "ArrayLike"},
    "cartesian_impedance_torque": {"stiffness": "ArrayLike", "damping": "ArrayLike"},
    "WorldStepper.__init__": {"left": "FingerDrive", "right": "FingerDrive"},
    "FingerDrive.couple": {"qpos": "_FloatArray", "qvel": "_FloatArray",
                           "qfrc_applied": "_FloatArray"},
}

#: Return values pybind11 shows as ``object`` (or too loosely): "Class.member" -> annotation.
RETURN_OVERRIDES: Dict[str, str] = {
    "FingerDrive.state": "FingerState",
    "HandSim.state": "FingerState",
    "SerialFinger.state": "Optional[FingerState]",
    "SerialFinger.last_state": "Optional[FingerState]",
    "SerialFinger.telemetry": "Optional[Dict[str, Any]]",
    "SerialFinger.lost": "Optional[str]",
    "SerialFinger.telemetry_columns": "List[str]",
    "VirtualHand.ports": "Tuple[str, str]",
    "fault_names": "List[str]",
    "FingerState.fault_names": "List[str]",
    "serial_columns": "List[str]",
    "HandConfigBase.fields": "List[Tuple[str, str, str]]",
    "HandTruth.fields": "List[Tuple[str, str, str]]",
    "link_inertials": "Tuple[Dict[str, float], Dict[str, float]]",
    "FingerDrive.true_motors": "Tuple[Dict[str, float], Dict[str, float]]",
    "bench_core_steps": "Dict[str, float]",
    "HandConfigBase.__getstate__": "Dict[str, float]",
    # recordings: {'t' or '<side>.<column>': the column's values}
    "serial_recording": "Dict[str, _FloatArray]",
    "serial_take_recording": "Dict[str, _FloatArray]",
    "SerialFinger.stop_recording": "Dict[str, _FloatArray]",
    "HandSim.stop_recording": "Dict[str, _FloatArray]",
    "HandSim.take_recording": "Dict[str, _FloatArray]",
    "FingerDrive.recording": "Dict[str, _FloatArray]",
    "FingerDrive.take_recording": "Dict[str, _FloatArray]",
}

#: Module attributes carry no docstring: what each one is (a ``#:`` comment in the stub).
ATTRIBUTE_DOCS = {
    "__version__": "The package version this module was built as.",
    "PROTOCOL_VERSION": "Protocol version spoken by this build (checked in the handshake).",
    "MESSAGES": "The interface table's messages (cpp/include/qdd/interface.hpp): name, id, "
                "payload, size, answer, rules, meaning, fields (name, type, count, bytes, unit, "
                "bound, meaning, fields).",
    "TELEMETRY_COLUMNS": "The telemetry columns: name, bit, wire, scale, bytes, unit, frame, "
                         "default, meaning.",
    "TELEMETRY_HEADER_SIZE": "Bytes of a telemetry frame's fixed header.",
    "DEFAULT_TELEMETRY": "The telemetry columns a connect asks for unless told otherwise.",
    "PROTOCOL_WIRE_SIZES": "Bytes on the wire per message type.",
    "REPORT_FLAGS": "Telemetry flag bits by state column name: {\"bit\": mask, \"what\": sentence}.",
    "SCHEMA": "The state column table (cpp/src/record/schema.hpp): one dict per column (name, "
              "width, unit, frame, source, backends, meaning).",
    "FAULTS": "Fault bits by name: {\"bit\": mask, \"what\": sentence} (qdd/report.hpp "
              "kFaultNames).",
    "JOINT_LIMIT_MARGIN": "Rad beyond a joint limit that trips the joint_limit fault.",
    "FAULT_OVER_TEMPERATURE": "Fault bit: a winding temperature estimate passed "
                              "motor.max_temperature (latched).",
    "FAULT_SENSOR": "Fault bit: a NaN/inf current reading (latched).",
    "WORLD_STEPPER_MUJOCO_VERSION": "The MuJoCo version (mjVERSION_HEADER) WorldStepper was "
                                    "compiled against; 0 when built without MuJoCo's headers.",
}

#: Docstrings a binding lacks, "Class" or "Class.member" -> text, for the bindings this
#: generator's author could not edit at the time (bind_record.cpp, bind_config.cpp); a
#: docstring the binding gains takes precedence, and this entry can then go.
DOC_FALLBACKS = {
    "CommandRefusedError": "The firmware application refused a command; the message names it "
                           "and the remedy.",
    "HandConfigBase.copy": "An independent copy.",
}

#: Dunder methods a binding may define that belong in the stub.
_DUNDERS = {"__init__", "__eq__", "__ne__", "__hash__", "__repr__", "__str__", "__getstate__",
            "__setstate__", "__getattr__", "__setattr__", "__dir__", "__int__", "__index__",
            "__len__", "__iter__", "__contains__", "__getitem__", "__call__", "__enter__",
            "__exit__", "__bool__", "__float__"}


# ------------------------------------------------------------------------------------------
# pybind11 signatures
# ------------------------------------------------------------------------------------------

def _split_top(text: str, sep: str = ",") -> List[str]:
    """``text`` split at ``sep`` outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{<":
            depth += 1
        elif ch in ")]}>":
            depth -= 1
        elif ch == sep and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    if "".join(cur).strip():
        parts.append("".join(cur).strip())
    return parts


# "<package>._core.", the prefix pybind11 puts on the compiled module's own types.
_CORE_PREFIX = (__package__ or "qddhand.tools").split(".")[0] + "._core."


def _strip_module(t: str) -> str:
    return t.replace(_CORE_PREFIX, "").strip()


def annotation(t: str, param: bool) -> str:
    """The Python annotation for pybind11's type name ``t``, as a parameter (``param``: what
    may be passed) or as a return value (what comes back)."""
    t = _strip_module(t)
    for prefix in ("typing.Annotated[", "Annotated["):  # Annotated[list[int], "FixedSize(2)"]
        if t.startswith(prefix):
            return annotation(_split_top(t[len(prefix):-1])[0], param)
    if len(_split_top(t, "|")) > 1:
        return _union([annotation(p, param) for p in _split_top(t, "|")])
    if t.startswith(("numpy.ndarray", "numpy.typing.NDArray", "NDArray", "numpy.typing.ArrayLike")):
        return "ArrayLike" if param else "_FloatArray"
    if t in _SIMPLE:
        return _SIMPLE[t]
    m = re.fullmatch(r"([\w.]+)\[(.*)\]", t)
    if m and m.group(1) in _GENERIC:
        as_param, as_return = _GENERIC[m.group(1)]
        name = as_param if param else as_return
        args = [annotation(a, param if name in ("Optional", "Union", "Sequence") else False)
                for a in _split_top(m.group(2))]
        if name == "Dict" and args and args[0] == "Any":
            args[0] = "str"
        if name in ("Union", "Optional"):
            return _union(args + (["None"] if name == "Optional" else []))
        return f"{name}[{', '.join(args)}]"
    if re.fullmatch(r"[A-Za-z_]\w*", t):
        return t  # a class of this module
    return "Any"


def _union(parts: List[str]) -> str:
    """One annotation for the alternatives ``parts``: duplicates dropped, int folded into
    float (pybind11 3 writes a float as ``SupportsFloat | SupportsIndex``), None as
    Optional."""
    rest = [p for i, p in enumerate(parts) if p != "None" and p not in parts[:i]]
    if "float" in rest and "int" in rest:
        rest.remove("int")
    inner = rest[0] if len(rest) == 1 else f"Union[{', '.join(rest)}]"
    return f"Optional[{inner}]" if "None" in parts else inner


def _parse_signature(line: str) -> Optional[Tuple[str, List[Tuple[str, str, Optional[str]]], str]]:
    """(name, [(parameter, pybind11 type, default)], return type) of a pybind11 signature
    line ``name(a: float, b: int = 1) -> None``; None when the line is not one."""
    m = re.match(r"^(\w*)\((.*)\)\s*->\s*(.+)$", line.strip())
    if not m:
        return None
    params = []
    for p in _split_top(m.group(2)):
        if p in ("/", "*"):
            params.append((p, "", None))
            continue
        name, _, rest = p.partition(":")
        typ, eq, default = rest.partition("=")
        params.append((name.strip(), typ.strip() or "Any", default.strip() if eq else None))
    return m.group(1), params, m.group(3).strip()


def _signatures(doc: str) -> List[Tuple[Tuple[str, list, str], str]]:
    """Every (signature, docstring) a pybind11 function's ``__doc__`` holds (one per
    overload)."""
    lines = (doc or "").splitlines()
    if len(lines) > 1 and lines[1].strip() == "Overloaded function.":
        chunks = re.split(r"^\d+\. ", "\n".join(lines[2:]), flags=re.M)
        out = []
        for chunk in filter(str.strip, chunks):
            head, _, body = chunk.partition("\n")
            sig = _parse_signature(head)
            if sig:
                out.append((sig, body.strip()))
        return out
    sig = _parse_signature(lines[0]) if lines else None
    return [(sig, "\n".join(lines[1:]).strip())] if sig else []


_SAFE_DEFAULT = re.compile(r"-?[\d.]+(e-?\d+)?|True|False|None|'[^']*'|\"[^\"]*\"|inf")


def _default(text: Optional[str]) -> str:
    if text is None:
        return ""
    return f" = {text}" if _SAFE_DEFAULT.fullmatch(text) and text != "inf" else " = ..."


def _param_text(key: str, name: str, typ: str, default: Optional[str]) -> str:
    """One parameter of a stub signature, its annotation by the tables above."""
    if name.startswith("*") or name == "/":
        return name
    if key.endswith((".__eq__", ".__ne__")):
        return f"{name}: object"
    ann = PARAM_OVERRIDES.get(key, {}).get(name)
    if ann is None:
        ann = annotation(typ, param=True)
        if ann == "Any":
            ann = PARAM_TYPES.get(name, "ArrayLike")
        if default == "None" and not ann.startswith("Optional"):
            ann = f"Optional[{ann}]"
    return f"{name}: {ann}{_default(default)}"


# ------------------------------------------------------------------------------------------
# Writing members
# ------------------------------------------------------------------------------------------

def _docstring(text: str, indent: str) -> List[str]:
    """A docstring's lines at ``indent``, long lines wrapped within 100 columns (none when
    there is no text)."""
    text = (text or "").strip().replace("\\", "\\\\").replace('"""', '\\"\\"\\"')
    if not text:
        return []
    width = 100 - len(indent)
    body: List[str] = []
    for i, line in enumerate(text.splitlines()):
        lead = re.match(r"\s*", line).group(0)
        body += textwrap.wrap(line, width, break_on_hyphens=False,
                              initial_indent='"""' if i == 0 else "",
                              subsequent_indent=lead) or [""]
    if len(body) == 1 and len(body[0]) + 3 <= width:
        return [f'{indent}{body[0]}"""']
    return [f"{indent}{b}" if b else "" for b in body] + [f'{indent}"""']


def _def(name: str, params: List[str], ret: str, doc: str, indent: str,
         decorators: Sequence[str] = ()) -> List[str]:
    """A ``def`` with its decorators and docstring (or ``...``), wrapped at 100 columns."""
    head = f"{indent}def {name}({', '.join(params)}) -> {ret}:"
    if len(head) > 100:
        inner = indent + _INDENT
        head = (f"{indent}def {name}(\n" + "".join(f"{inner}{p},\n" for p in params) +
                f"{indent}) -> {ret}:")
    body = _docstring(doc, indent + _INDENT)
    lines = [f"{indent}@{d}" for d in decorators] + head.splitlines()
    if body:
        return lines + body
    lines[-1] += " ..."
    return lines


def _function(key: str, name: str, fn: Any, indent: str, method: bool, static: bool) -> List[str]:
    """A bound function or method (every overload) from its pybind11 signatures."""
    sigs = [(sig, doc or DOC_FALLBACKS.get(key, ""))
            for sig, doc in _signatures(getattr(fn, "__doc__", "") or "")]
    if not sigs and name == "__init__":  # a class Python cannot construct
        return []
    if not sigs:  # not a pybind11 function (e.g. an inherited slot): a loose signature
        params = (["self"] if method and not static else []) + ["*args: Any", "**kwargs: Any"]
        return _def(name, params, "Any", "", indent, ["staticmethod"] if static else [])
    out: List[str] = []
    for (_, params, ret), doc in sigs:
        texts = [_param_text(key, p, t, d) for p, t, d in params]
        if method and not static:
            texts[0] = "self"
        ret_ann = RETURN_OVERRIDES.get(key, annotation(ret, param=False))
        if name == "__init__":
            ret_ann = "None"
        decorators = (["staticmethod"] if static else []) + (["overload"] if len(sigs) > 1 else [])
        out += _def(name, texts, ret_ann, doc, indent, decorators)
    return out


def _property(key: str, name: str, prop: property, indent: str,
              returns: Optional[str] = None, doc: Optional[str] = None) -> List[str]:
    """A property (with a setter when writable): its type from the getter's signature."""
    sigs = _signatures(getattr(prop.fget, "__doc__", "") or "")
    ret = returns or RETURN_OVERRIDES.get(key) or (
        annotation(sigs[0][0][2], param=False) if sigs else "Any")
    own = prop.__doc__ or ""
    if sigs and own.strip().startswith("("):  # the getter's signature, not a docstring
        own = sigs[0][1]
    doc = own or doc or DOC_FALLBACKS.get(key, "")
    out = _def(name, ["self"], ret, doc, indent, ["property"])
    if prop.fset is not None:
        value = annotation(sigs[0][0][2], param=True) if sigs else "Any"
        value = PARAM_OVERRIDES.get(key, {}).get(name, value)
        out += _def(name, ["self", f"value: {value}"], "None", "", indent, [f"{name}.setter"])
    return out


def _attribute_type(value: Any) -> str:
    """An annotation for a module attribute's value."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float, str, bytes)):
        return type(value).__name__
    if isinstance(value, tuple):
        inner = {_attribute_type(v) for v in value}
        return f"Tuple[{inner.pop()}, ...]" if len(inner) == 1 else "Tuple[Any, ...]"
    if isinstance(value, list):
        inner = {_attribute_type(v) for v in value}
        return f"List[{inner.pop()}]" if len(inner) == 1 else "List[Any]"
    if isinstance(value, dict):
        vals = {_attribute_type(v) for v in value.values()}
        val = vals.pop() if len(vals) == 1 else "Any"
        return f"Dict[str, {val if val.count('[') < 2 else 'Any'}]".replace(
            "Dict[str, Dict[str, Any]]", "Dict[str, Dict[str, Any]]")
    return "Any"


# ------------------------------------------------------------------------------------------
# Classes
# ------------------------------------------------------------------------------------------

def _is_enum(cls: type) -> bool:
    return "__members__" in vars(cls) and hasattr(cls, "__int__")


def _enum(name: str, cls: type) -> List[str]:
    """A pybind11 enum: its members, in value order, and the enum protocol."""
    members = sorted(cls.__members__.items(), key=lambda kv: int(kv[1]))
    doc = re.split(r"(?:^|\n\n)Members:", cls.__doc__ or "")[0]
    lines = [f"class {name}:"] + _docstring(doc, _INDENT) + [""]
    lines += [f'{_INDENT}{m}: ClassVar["{name}"]' for m, _ in members]
    lines += [f'{_INDENT}__members__: ClassVar[Dict[str, "{name}"]]',
              f"{_INDENT}def __init__(self, value: int) -> None: ...",
              f"{_INDENT}def __int__(self) -> int: ...",
              f"{_INDENT}def __index__(self) -> int: ...",
              f"{_INDENT}def __eq__(self, other: object) -> bool: ...",
              f"{_INDENT}def __hash__(self) -> int: ...",
              f"{_INDENT}def __getstate__(self) -> int: ...",
              f"{_INDENT}def __setstate__(self, state: int) -> None: ...",
              f"{_INDENT}@property", f"{_INDENT}def name(self) -> str: ...",
              f"{_INDENT}@property", f"{_INDENT}def value(self) -> int: ..."]
    return lines


def _exception(name: str, cls: type) -> List[str]:
    """An exception class the module registers, with its bases."""
    bases = ", ".join(b.__name__ for b in cls.__bases__)
    body = _docstring(cls.__doc__ or DOC_FALLBACKS.get(name, ""), _INDENT) or [f"{_INDENT}..."]
    return [f"class {name}({bases}):"] + body


def _member_names(cls: type) -> List[str]:
    """The members of a pybind11 class the stub declares, in definition order."""
    names = []
    for member, value in vars(cls).items():
        if member.startswith("__") and member.endswith("__"):
            if member in _DUNDERS and value is not None:
                names.append(member)
        elif not member.startswith("_pybind11"):
            names.append(member)
    return names


def _member(cls_name: str, member: str, value: Any, extra: Dict[str, Any]) -> List[str]:
    """One class member: a property, a static method, a method or a class attribute."""
    key = f"{cls_name}.{member}"
    if isinstance(value, property):
        return _property(key, member, value, _INDENT, extra.get("returns", {}).get(member),
                         extra.get("docs", {}).get(member))
    if isinstance(value, staticmethod):
        return _function(key, member, value.__func__, _INDENT, method=True, static=True)
    if callable(value):
        return _function(key, member, value, _INDENT, method=True, static=False)
    return [f"{_INDENT}{member}: ClassVar[{_attribute_type(value)}]"]


def _class(name: str, cls: type, extra: Dict[str, Any]) -> List[str]:
    """A pybind11 class: docstring, then every member in definition order; ``extra`` may
    replace members (``skip``), add lines after them (``append``) and type properties
    (``returns``)."""
    lines = [f"class {name}:"] + _docstring(cls.__doc__ or "", _INDENT)
    body: List[str] = []
    for member in _member_names(cls):
        if member in extra.get("skip", ()):
            continue
        body += _member(name, member, vars(cls)[member], extra)
    body += extra.get("append", [])
    if lines[1:]:
        lines.append("")
    return lines + (body or [f"{_INDENT}..."])


# ------------------------------------------------------------------------------------------
# What the tables define
# ------------------------------------------------------------------------------------------

def _state_columns(core: Any) -> List[str]:
    """FingerState's attributes, one property per state schema column: typed by its width,
    documented by its meaning, unit and backends."""
    lines = [f"{_INDENT}# The state schema's columns (cpp/src/record/schema.hpp, _core.SCHEMA)"]
    for c in core.SCHEMA:
        kind = "float" if c["width"] == 1 else "_FloatArray"
        unit = f" ({c['unit']})" if c["unit"] else ""
        serial = f" (serial with {', '.join(c['telemetry'])})" if c["telemetry"] else ""
        doc = f"{c['meaning']}{unit}; backends: {', '.join(c['backends'])}{serial}."
        lines += _def(c["name"], ["self"], kind, doc, _INDENT, ["property"])
    return lines


def _section_class(section: str) -> str:
    return "_" + "".join(p.capitalize() for p in section.split("_")) + "Section"


def _config_sections(core: Any) -> List[str]:
    """One class per config section, its fields as float attributes documented by unit and
    rule (the config field table, HandConfigBase.fields())."""
    by_section: Dict[str, List[Tuple[str, str, str]]] = {}
    for dotted, unit, rule in core.HandConfigBase.fields():
        section, _, field = dotted.partition(".")
        by_section.setdefault(section, []).append((field, unit, rule))
    lines: List[str] = []
    for section in core.HandConfigBase.sections():
        lines += [f"class {_section_class(section)}(HandConfigSection):",
                  f'{_INDENT}"""The {section} section of a HandConfig (the config field table)."""',
                  ""]
        for field, unit, rule in by_section.get(section, []):
            lines += [f"{_INDENT}{field}: float",
                      f'{_INDENT}"""{section}.{field}: {unit or "dimensionless"}; {rule}."""']
        lines += ["", ""]
    return lines


def _attribute_doc(core: Any, name: str) -> str:
    """The ``#:`` comment of a module attribute: ATTRIBUTE_DOCS, and for the tables' names
    and sizes the values themselves."""
    doc = ATTRIBUTE_DOCS.get(name, "")
    value = getattr(core, name)
    if name == "TELEMETRY_COLUMNS":
        doc += " Columns: " + ", ".join(c["name"] for c in value) + "."
    elif name == "DEFAULT_TELEMETRY":
        doc += " Now: " + ", ".join(value) + "."
    elif name == "PROTOCOL_WIRE_SIZES":
        doc += " Now: " + ", ".join(f"{k} {v}" for k, v in value.items()) + "."
    elif name in ("TELEMETRY_HEADER_SIZE", "PROTOCOL_VERSION"):
        doc += f" Now {value}."
    return doc


def _wrap_comment(text: str, width: int = 100) -> List[str]:
    """``#:`` comment lines of ``text`` within ``width`` columns."""
    lines, cur = [], "#:"
    for word in text.split():
        if len(cur) + 1 + len(word) > width:
            lines.append(cur)
            cur = "#:"
        cur += " " + word
    return lines + [cur] if cur != "#:" else lines


# ------------------------------------------------------------------------------------------
# The stub
# ------------------------------------------------------------------------------------------

def _class_extras(core: Any) -> Dict[str, Dict[str, Any]]:
    """What the tables add to or change in the introspected classes."""
    schema_names = [c["name"] for c in core.SCHEMA]
    fields: Dict[str, List[str]] = {}
    for dotted, unit, _ in core.HandConfigBase.fields():
        section, _, field = dotted.partition(".")
        fields.setdefault(section, []).append(f"{field} ({unit})" if unit else field)
    return {
        "FingerState": {"skip": schema_names, "append": _state_columns(core)},
        "HandConfigBase": {"returns": {s: _section_class(s) for s in fields},
                           "docs": {s: f"The {s} section: {', '.join(f)}."
                                    for s, f in fields.items()}},
    }


def _kinds(core: Any) -> Tuple[List[str], List[str], List[str]]:
    """The module's public names sorted into (attributes, functions, classes)."""
    attributes, functions, classes = [], [], []
    for name in sorted(vars(core)):
        if name.startswith("_") and name != "__version__":
            continue
        value = getattr(core, name)
        if inspect.ismodule(value):
            continue
        if inspect.isclass(value):
            classes.append(name)
        elif callable(value):
            functions.append(name)
        else:
            attributes.append(name)
    return attributes, functions, classes


def generate(core: Any = None) -> str:
    """The whole stub text for ``core`` (default: the installed compiled module)."""
    if core is None:
        from ..api.core import compiled as core
    attributes, functions, classes = _kinds(core)
    lines = [f"# Generated by `{COMMAND}` from {core.__name__}; do not edit.",
             _PREAMBLE.format(command=COMMAND, module=core.__name__).rstrip(), "", "# " + "-" * 90,
             "# Module attributes", "# " + "-" * 90, ""]
    for name in attributes:
        lines += _wrap_comment(_attribute_doc(core, name))
        lines.append(f"{name}: {_attribute_type(getattr(core, name))}")
    lines += ["", "# " + "-" * 90, "# Functions", "# " + "-" * 90, ""]
    for name in functions:
        lines += _function(name, name, getattr(core, name), "", method=False, static=False)
        lines.append("")
    lines += ["# " + "-" * 90, "# Classes", "# " + "-" * 90, ""]
    extras = _class_extras(core)
    for name in classes:
        cls = getattr(core, name)
        if issubclass(cls, BaseException):
            lines += _exception(name, cls)
        elif _is_enum(cls):
            lines += _enum(name, cls)
        else:
            lines += _class(name, cls, extras.get(name, {}))
        lines += ["", ""]
        if name == "HandConfigSection":
            lines += _config_sections(core)
    return "\n".join(lines).rstrip() + "\n"


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Prints the stub, or with --write rewrites python/qddhand/_core.pyi (or --file)."""
    parser = argparse.ArgumentParser(prog="python -m qddhand.tools.stubgen")
    parser.add_argument("--write", action="store_true", help="rewrite the stub")
    parser.add_argument("--file", default=None,
                        help="the stub (default: python/qddhand/_core.pyi of the checkout the "
                             "working directory is in, else the installed package's)")
    args = parser.parse_args(list(argv) if argv is not None else None)
    text = generate()
    if not args.write:
        sys.stdout.write(text)
        return 0
    (Path(args.file) if args.file else default_stub()).write_text(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
