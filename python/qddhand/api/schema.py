"""The state and recording schema, defined once in C++ (cpp/src/record/schema.cpp) and read
here: which columns exist, their units and frames, and which backends produce them.
``docs/state.md`` is generated from it (``python -m qddhand.schema > docs/state.md``; a test
fails when the file drifts)."""

from __future__ import annotations

import sys
from typing import Dict, List, Optional, Sequence, Tuple

from .. import _core

__all__ = ["SCHEMA", "FAULTS", "REPORT_FLAGS", "BACKENDS", "MESSAGES", "TELEMETRY_COLUMNS",
           "TELEMETRY_HEADER_SIZE", "DEFAULT_TELEMETRY", "telemetry_payload_size", "wire_bytes",
           "telemetry_capacity", "columns", "fault_names", "markdown"]

SCHEMA: Tuple[dict, ...] = _core.SCHEMA  #: one dict per per-finger column
FAULTS: Dict[str, dict] = _core.FAULTS  #: fault name -> {bit, what}
#: telemetry flag name -> {bit, what} (ReportFlagBits, cpp/include/qdd/report.hpp)
REPORT_FLAGS: Dict[str, dict] = _core.REPORT_FLAGS
BACKENDS = ("internal", "mujoco", "serial")  #: backend names, as Hand.kind reports them
fault_names = _core.fault_names

# The interface table (cpp/include/qdd/interface.hpp; docs/interface.md): every message with
# its fields and rules, every telemetry column, and the sizes they give.
MESSAGES: Tuple[dict, ...] = _core.MESSAGES  #: one dict per message
TELEMETRY_COLUMNS: Tuple[dict, ...] = _core.TELEMETRY_COLUMNS  #: one dict per telemetry column
TELEMETRY_HEADER_SIZE: int = _core.TELEMETRY_HEADER_SIZE  #: bytes of a telemetry frame's header
DEFAULT_TELEMETRY: List[str] = list(_core.DEFAULT_TELEMETRY)  #: what connect asks for
telemetry_payload_size = _core.telemetry_payload_size
wire_bytes = _core.wire_bytes
telemetry_capacity = _core.telemetry_capacity


def columns(backend: str, telemetry: Optional[Sequence[str]] = None) -> Tuple[str, ...]:
    """Per-finger column names a backend produces, in schema order. Over serial they depend on
    the telemetry columns the link carries (``telemetry``; None: the default set,
    ``DEFAULT_TELEMETRY``; docs/protocol.md)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "serial":
        return tuple(_core.serial_columns(None if telemetry is None else list(telemetry)))
    return tuple(c["name"] for c in SCHEMA if backend in c["backends"])


def markdown() -> str:
    """docs/state.md: the schema as tables a user reads."""
    out: List[str] = [
        "# Finger state and recordings",
        "",
        "Generated from the C++ schema (`cpp/src/record/schema.cpp`) by `python -m qddhand.schema`;",
        "a test fails when this file and the code disagree.",
        "",
        "Every backend runs the finger firmware application (`firmware/app`), which publishes one",
        "report per impedance period (`qdd::FingerReport`, `cpp/include/qdd/report.hpp`).",
        "`finger.state` is the latest report and a recording holds one row per period, under the",
        "same names on every backend: `t` (s) and `<side>.<column>` with side `left` or `right`.",
        "Vectors are (2,) per row: one value per joint (frame `joint`), per motor (`motor`) or per",
        "axis of the finger frame (`finger`: X away from the other finger with the default",
        "`hand.elbows_out = 1`, Y away from the palm; docs/hand_frame.png). Flags are 0/1.",
        "",
        "Columns a backend cannot produce are absent there, never filled with something else;",
        "reading one from `finger.state` raises AttributeError. Over the serial link the report",
        "travels as telemetry (docs/protocol.md): theta, theta_dot, x, x_dot and force are rebuilt",
        "by the client with the same core functions the firmware uses. Which columns travel is",
        "the client's choice (`Hand.connect(..., telemetry=[...])`, docs/protocol.md): the serial",
        "column below says `yes` for the default set and names the telemetry columns a column",
        "needs otherwise; a column whose telemetry is not carried is absent, never a zero.",
        "Serial recordings add `<side>.t`, each finger's clock.",
        "",
        "| column | unit | frame | internal | mujoco | serial | source | meaning |",
        "|---|---|---|---|---|---|---|---|",
    ]
    default = set(_core.DEFAULT_TELEMETRY)
    for c in SCHEMA:
        marks = ["yes" if b in c["backends"] else "-" for b in BACKENDS[:2]]
        if "serial" not in c["backends"]:
            marks.append("-")
        elif set(c["telemetry"]) <= default:
            marks.append("yes")
        else:
            marks.append("with " + ", ".join(f"`{t}`" for t in c["telemetry"]))
        out.append(f"| `{c['name']}` | {c['unit'] or '-'} | {c['frame'] or '-'} | "
                   + " | ".join(marks) + f" | {c['source']} | {c['meaning']} |")
    out += ["", "## Faults", "",
            "`faults` is a byte of latched fault bits; `finger.faults` names them and",
            "`finger.clear_faults()` clears them. A latched fault refuses every motion command",
            "(CommandRefusedError `fault`).", "",
            "| name | bit | what trips it |", "|---|---|---|"]
    for name, f in FAULTS.items():
        out.append(f"| `{name}` | 0x{f['bit']:02X} | {f['what']} |")
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(markdown())
