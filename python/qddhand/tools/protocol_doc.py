"""The generated parts of docs/protocol.md, from the C++ tables: the messages and the telemetry
columns (the interface table, cpp/include/qdd/interface.hpp, via ``schema.MESSAGES`` and
``schema.TELEMETRY_COLUMNS``), the parameter registers (``config_fields<T>()`` in
cpp/include/qdd/hand_config.hpp, via ``HandConfig.fields()``), the fault bits (``kFaultNames``
in cpp/include/qdd/report.hpp, via ``_core.FAULTS``) and the telemetry flag bits
(``ReportFlagBits``, via ``_core.REPORT_FLAGS``).

    python -m qddhand.protocol_doc            # prints the tables
    python -m qddhand.protocol_doc --write    # rewrites them in docs/protocol.md

tests/python/tools/test_protocol_doc.py fails when the document drifts from the code.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Optional, Sequence

from ..api import schema
from ..api.config import HandConfig

__all__ = ["message_table", "telemetry_table", "register_table", "fault_table", "flag_table",
           "TABLES", "replace_tables", "main"]

#: How each FieldRule (the C++ rule names HandConfig.fields() reports) reads in the table.
_RULE_TEXT = {
    "finite": "finite",
    "non_negative": "finite, >= 0",
    "positive": "finite, > 0",
    "count": "whole number >= 1",
    "switch": "0 or 1",
}


def _field_text(f: dict) -> str:
    pair = "[2]" if f["count"] == 2 else ""
    if f["fields"]:  # a nested struct: its own fields
        return f"{f['name']}{pair} {{{', '.join(_field_text(g) for g in f['fields'])}}}"
    unit = f" {f['unit']}" if f["unit"] else ""
    bound = "" if f["bound"] == "any" else f" ({f['bound'].replace('_', ' ')})"
    return f"{f['name']}{pair} {f['type']}{unit}{bound}"


def message_table() -> str:
    """The markdown table of every message: type, name, payload fields with units and bounds,
    payload and wire sizes, the answer and the request rules."""
    rows = ["| type | name | payload | bytes (payload / wire) | answer | rules | meaning |",
            "|---|---|---|---|---|---|---|"]
    for m in schema.MESSAGES:
        if m["name"] == "Telemetry":
            fields = "header and the subscribed columns (below)"
            size = (f"{schema.TELEMETRY_HEADER_SIZE}–{m['size']} / "
                    f"{schema.wire_bytes(schema.TELEMETRY_HEADER_SIZE)}–{schema.wire_bytes(m['size'])}")
        elif "variable_length" in m["rules"]:
            fields = "0–16 opaque bytes"
            size = f"0–16 / {schema.wire_bytes(0)}–{schema.wire_bytes(16)}"
        else:
            fields = ", ".join(_field_text(f) for f in m["fields"]) or "—"
            size = f"{m['size']} / {schema.wire_bytes(m['size'])}"
        rules = ", ".join(r for r in m["rules"] if r != "from_device") or "—"
        rows.append(f"| 0x{m['id']:02X} | {m['name']} | {fields} | {size} | "
                    f"{m['answer'] or '—'} | {rules} | {m['meaning']} |")
    return "\n".join(rows) + "\n"


def telemetry_table() -> str:
    """The markdown table of the telemetry columns: bit, name, wire type and scale, unit,
    frame, whether the default set has it, and bytes per frame."""
    rows = ["| bit | column | wire | scale | unit | frame | bytes | default | carries |",
            "|---|---|---|---|---|---|---|---|---|"]
    for c in schema.TELEMETRY_COLUMNS:
        scale = "—" if c["wire"] != "i16" else f"{c['scale']:g}"
        rows.append(f"| {c['bit']} | `{c['name']}` | {c['wire']} ×2 | {scale} | "
                    f"{c['unit'] or '—'} | {c['frame'] or '—'} | {c['bytes']} | "
                    f"{'yes' if c['default'] else '—'} | {c['meaning']} |")
    default = schema.telemetry_payload_size(None)
    full = schema.telemetry_payload_size([c["name"] for c in schema.TELEMETRY_COLUMNS])
    rows.append("")
    rows.append(f"Default set: {default} B payload, {schema.wire_bytes(default)} B on the wire, "
                f"{schema.telemetry_capacity(921600.0, None):.0f} frames/s in 80 % of 921600 "
                f"baud; every column: {full} B / {schema.wire_bytes(full)} B, "
                f"{schema.telemetry_capacity(921600.0, [c['name'] for c in schema.TELEMETRY_COLUMNS]):.0f}"
                " frames/s.")
    return "\n".join(rows) + "\n"


def register_table() -> str:
    """The markdown table of every parameter register: id, name, unit, rule, thesis default."""
    defaults = HandConfig.thesis()
    rows = ["| id | name | unit | rule | default |", "|---|---|---|---|---|"]
    for reg, (name, unit, rule) in enumerate(HandConfig.fields()):
        rows.append(f"| {reg} | `{name}` | {unit or '—'} | {_RULE_TEXT.get(rule, rule)} | "
                    f"{defaults.get(name):g} |")
    return "\n".join(rows) + "\n"


def fault_table() -> str:
    """The markdown table of the fault bits (Telemetry.faults)."""
    rows = ["| bit | mask | name | trips when / does |", "|---|---|---|---|"]
    for name, f in sorted(schema.FAULTS.items(), key=lambda kv: kv[1]["bit"]):
        rows.append(f"| {f['bit'].bit_length() - 1} | 0x{f['bit']:02X} | `{name}` | {f['what']} |")
    return "\n".join(rows) + "\n"


def flag_table() -> str:
    """The markdown table of the report flag bits (Telemetry.flags)."""
    rows = ["| bit | mask | state column | set when |", "|---|---|---|---|"]
    for name, f in sorted(schema.REPORT_FLAGS.items(), key=lambda kv: kv[1]["bit"]):
        rows.append(f"| {f['bit'].bit_length() - 1} | 0x{f['bit']:02X} | `{name}` | {f['what']} |")
    return "\n".join(rows) + "\n"


#: Each generated table by its marker name.
TABLES = {"messages": message_table, "telemetry": telemetry_table, "registers": register_table,
          "faults": fault_table, "flags": flag_table}


def _rewrite(text: str, begin: str, end: str, body: str, what: str) -> str:
    """``text`` with what stands between the lines ``begin`` and ``end`` replaced by ``body``;
    ValueError naming ``what`` when the markers are missing."""
    try:
        head, rest = text.split(begin + "\n", 1)
        _, tail = rest.split(end, 1)
    except ValueError:
        raise ValueError(f"text: the markers of {what} are missing ({begin!r})") from None
    return head + begin + "\n" + body + end + tail


def replace_tables(text: str) -> str:
    """``text`` with every generated table between its markers rewritten; ValueError naming
    the table whose markers are missing."""
    for name, make in TABLES.items():
        begin = (f"<!-- {name} table: generated by `python -m qddhand.protocol_doc --write`; "
                 "do not edit -->")
        text = _rewrite(text, begin, f"<!-- end of {name} table -->", make(), f"the {name} table")
    return text


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Prints the tables, or with --write rewrites them in docs/protocol.md."""
    parser = argparse.ArgumentParser(prog="python -m qddhand.protocol_doc")
    parser.add_argument("--write", action="store_true", help="rewrite the tables in the file")
    parser.add_argument("--file", default=str(Path(__file__).resolve().parents[3] / "docs" /
                                              "protocol.md"), help="docs/protocol.md")
    args = parser.parse_args(list(argv) if argv is not None else None)
    if not args.write:
        sys.stdout.write("\n".join(make() for make in TABLES.values()))
        return 0
    path = Path(args.file)
    path.write_text(replace_tables(path.read_text()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
