"""The state and recording schema: one table in C++, read by Python, documented in
docs/state.md (generated; this test fails when it drifts)."""

from __future__ import annotations

import pathlib

import pytest

from qddhand import schema
from qddhand.hand import SCHEMA

ROOT = pathlib.Path(__file__).resolve().parents[3]


def test_docs_state_md_is_generated_from_the_schema():
    doc = (ROOT / "docs" / "state.md").read_text()
    assert doc == schema.markdown(), "docs/state.md drifted: run python -m qddhand.schema > docs/state.md"


def test_every_column_is_well_formed():
    names = [c["name"] for c in SCHEMA]
    assert len(names) == len(set(names))
    for c in SCHEMA:
        assert c["width"] in (1, 2)
        assert c["source"] in ("report", "truth")
        assert set(c["backends"]) <= set(schema.BACKENDS) and c["backends"]
        assert c["meaning"]
        if c["width"] == 2:  # physical vectors carry a unit and a frame
            assert c["unit"] and c["frame"] in ("joint", "motor", "finger"), c["name"]


def test_force_is_proprioceptive_and_force_command_is_the_law():
    by = {c["name"]: c for c in SCHEMA}
    assert "J^-T tau_joint" in by["force"]["meaning"]
    assert "force limit" in by["force_command"]["meaning"]
    assert "contact_force" in by and by["contact_force"]["source"] == "truth"


def test_fault_names_decode_bits_from_cpp():
    bits = {n: f["bit"] for n, f in schema.FAULTS.items()}
    assert set(bits) == {"over_temperature", "sensor", "watchdog", "joint_limit"}
    assert schema.fault_names(bits["watchdog"] | bits["joint_limit"]) == ["watchdog", "joint_limit"]
    assert schema.fault_names(0) == []
    with pytest.raises(ValueError, match="faults"):
        schema.fault_names(256)


def test_columns_rejects_an_unknown_backend():
    with pytest.raises(ValueError, match="backend"):
        schema.columns("gazebo")
    assert "x_true" not in schema.columns("serial") and "x_true" in schema.columns("internal")
