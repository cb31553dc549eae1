"""The documents the code points to are in the repository and say what the code does: every
``docs/...`` reference names a file that exists (and a section of docs/hand.md that exists),
nothing points to a document users do not have, and docs/hand.md's parameter table is the
hand description's defaults."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from qddhand import HandConfig

ROOT = Path(__file__).resolve().parents[3]
HAND_MD = ROOT / "docs" / "hand.md"
SOURCES = [p for d in ("python", "cpp", "firmware", "tests", "examples", "docs")
           for p in (ROOT / d).rglob("*")
           if p.suffix in {".py", ".pyi", ".hpp", ".cpp", ".h", ".md", ".toml", ".txt", ".sh"}
           and "corpus" not in p.parts] + [ROOT / "README.md"]
# A document only the developers had; users get docs/ instead.
PRIVATE_DOC = re.compile(r"\b" + "SP" + r"EC\b")


def _table_rows() -> dict[str, str]:
    rows = {}
    for line in HAND_MD.read_text().splitlines():
        m = re.match(r"\| `([a-z0-9_]+\.[a-z0-9_]+)` \| ([^|]+) \|", line)
        if m:
            rows[m.group(1)] = m.group(2).strip()
    return rows


def test_sources_are_found():
    assert len(SOURCES) > 50 and HAND_MD in SOURCES


def test_no_reference_to_a_document_users_do_not_have():
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in SOURCES
            for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
            if PRIVATE_DOC.search(line)]
    assert not hits, hits


# A test file named anywhere (tests/<folder>/.../<file>): the tests move with the layers, and a
# docstring or document that names an old place sends the reader nowhere.
TEST_PATH = re.compile(r"(?<![\w/])tests/[\w./-]*\w\.(?:py|cpp|hpp|sh|cmake|txt)\b")


def test_every_test_file_named_exists():
    named = [ROOT / "mkdocs.yml", ROOT / "pyproject.toml"] + SOURCES
    missing = [f"{p.relative_to(ROOT)}:{n}: {m.group(0)}" for p in named
               for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
               for m in TEST_PATH.finditer(line) if not (ROOT / m.group(0)).exists()]
    assert not missing, "\n".join(missing)
    assert any(TEST_PATH.search(p.read_text(errors="replace")) for p in SOURCES)  # it finds some


def test_every_docs_reference_exists():
    sections = {int(m.group(1)) for m in re.finditer(r"^## (\d+)\. ", HAND_MD.read_text(), re.M)}
    assert sections == set(range(1, 7))
    checked = 0
    for p in SOURCES:
        text = p.read_text(errors="replace")
        for m in re.finditer(r"\bdocs/([\w-]+\.(?:md|png))", text):
            assert (ROOT / "docs" / m.group(1)).is_file(), f"{p.relative_to(ROOT)}: {m.group(0)}"
            checked += 1
        for m in re.finditer(r"docs/hand\.md,? sections? (\d+)(?: and (\d+))?", text):
            for n in filter(None, m.groups()):
                assert int(n) in sections, f"{p.relative_to(ROOT)}: {m.group(0)}"
    assert checked > 20


def test_parameter_table_is_the_hand_description():
    rows = _table_rows()
    config = HandConfig.thesis()
    names = [name for name, _unit, _rule in config.fields()]
    assert sorted(rows) == sorted(names), set(rows) ^ set(names)
    for name in names:
        written = float(rows[name])
        assert math.isclose(written, config.get(name), rel_tol=5e-5, abs_tol=1e-12), name


@pytest.mark.parametrize("name, unit", [(n, u) for n, u, _r in HandConfig.fields()])
def test_parameter_table_units_are_the_field_table_s(name, unit):
    line = next(line for line in HAND_MD.read_text().splitlines() if line.startswith(f"| `{name}` |"))
    written = line.split("|")[3].strip()
    assert written == (unit or written), (name, written, unit)
    if not unit:
        assert written in {"-", "count", "switch"}, (name, written)
