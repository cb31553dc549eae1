"""docs/protocol.md agrees with the code: its generated tables (messages, telemetry columns,
registers, fault bits, flag bits) are what qddhand.protocol_doc makes from the C++ tables now,
and the sizes it states are the interface table's."""

from pathlib import Path

from qddhand import _core, protocol_doc

DOC = Path(__file__).resolve().parents[3] / "docs" / "protocol.md"


def test_generated_tables_match_the_code():
    text = DOC.read_text()
    assert protocol_doc.replace_tables(text) == text, (
        "docs/protocol.md drifted from the C++ tables: run `python -m qddhand.protocol_doc --write`")


def test_stated_sizes_are_the_protocol_headers():
    """The version in the title and the bytes-per-cycle row are the code's (the message and
    telemetry tables themselves are generated and checked above)."""
    text = DOC.read_text()
    s = _core.PROTOCOL_WIRE_SIZES
    assert f"protocol version {_core.PROTOCOL_VERSION}" in text.lower()
    cycle = s["joint_impedance"] + s["ack"] + s["telemetry"]
    hz = 921600 / 10 / s["telemetry"]
    assert (f"| this protocol (binary) | {s['joint_impedance']} B | {s['ack']} B (Ack) | "
            f"{s['telemetry']} B | **{cycle} B** | {hz:.0f} Hz |") in text


def test_the_first_line_says_which_parts_are_generated():
    first = DOC.read_text().splitlines()[0]
    assert first.startswith("<!-- Partly generated") and "python -m qddhand.protocol_doc --write" in first
