"""The typed stub python/qddhand/_core.pyi covers everything bound in qddhand._core.

A binding added without its stub entry fails here with the exact names to add, so the stub
(and with it editor completion and type checking) cannot silently fall behind.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import qddhand
from qddhand import _core

STUB = Path(qddhand.__file__).with_name("_core.pyi")

# Members every pybind11 class carries that are not part of its API.
_PYBIND_INTERNALS = {"_pybind11_conduit_v1_"}


def _stub_names() -> tuple[set[str], dict[str, set[str]]]:
    tree = ast.parse(STUB.read_text(), filename=str(STUB))
    top: set[str] = set()
    members: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            top.add(node.target.id)
        elif isinstance(node, ast.Assign):
            top.update(t.id for t in node.targets if isinstance(t, ast.Name))
        if isinstance(node, ast.ClassDef):
            body: set[str] = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    body.add(item.name)
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    body.add(item.target.id)
            members[node.name] = body
    return top, members


def _public_members(cls: type) -> set[str]:
    names = set()
    for name in vars(cls):
        if name in _PYBIND_INTERNALS or (name.startswith("__") and name.endswith("__")):
            continue
        if not name.startswith("_"):
            names.add(name)
    return names


def test_stub_exists_and_parses() -> None:
    assert STUB.is_file(), f"missing typed stub {STUB}"
    top, _ = _stub_names()
    assert "Finger2R" in top


def test_every_public_name_of_core_is_in_the_stub() -> None:
    top, _ = _stub_names()
    public = {n for n in dir(_core) if not n.startswith("_")}
    missing = sorted(public - top)
    assert not missing, (
        f"qddhand._core binds names that python/qddhand/_core.pyi does not declare: "
        f"{', '.join(missing)} (add them to the stub with SI units in their docstrings)"
    )


def test_every_public_member_of_each_class_is_in_the_stub() -> None:
    _, members = _stub_names()
    missing: list[str] = []
    for name in sorted(dir(_core)):
        obj = getattr(_core, name)
        if name.startswith("_") or not inspect.isclass(obj):
            continue
        declared = members.get(name, set())
        missing += [f"{name}.{m}" for m in sorted(_public_members(obj) - declared)]
    assert not missing, (
        f"python/qddhand/_core.pyi lacks these class members bound in qddhand._core: "
        f"{', '.join(missing)}"
    )


def test_stub_declares_nothing_that_is_not_bound() -> None:
    top, _ = _stub_names()
    # Private names (the stub's own type aliases such as _FloatArray) are not bindings.
    extra = sorted(n for n in top if not n.startswith("_") and not hasattr(_core, n))
    assert not extra, f"python/qddhand/_core.pyi declares names qddhand._core lacks: {', '.join(extra)}"


def test_generated_blocks_match_the_schema() -> None:
    """The stub's generated blocks (FingerState's columns) are what the C++ schema makes now."""
    from qddhand import protocol_doc

    text = STUB.read_text()
    assert protocol_doc.replace_stub_blocks(text) == text, (
        "_core.pyi drifted from the C++ schema: run `python -m qddhand.protocol_doc --write`")
