"""The former module paths (qddhand/_moved.py): each imports the module that holds its code
now, the same object, as an attribute of its parent too, and ``python -m`` runs it."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

import pytest

import qddhand as qh
from qddhand import _moved

#: Every module of the package before the layers (python/qddhand at commit 6d5367d).
OLD = ["qddhand", "qddhand.bench", "qddhand.calibration", "qddhand.cli", "qddhand.config",
       "qddhand.demo", "qddhand.experiments", "qddhand.faultline", "qddhand.grasps",
       "qddhand.hand", "qddhand.ident", "qddhand.ident.excite", "qddhand.ident.fit",
       "qddhand.ident.report", "qddhand.link_bench", "qddhand.live", "qddhand.monitor",
       "qddhand.notebook", "qddhand.paths", "qddhand.plot", "qddhand.protocol_doc",
       "qddhand.pytest_plugin", "qddhand.recfile", "qddhand.remote", "qddhand.results",
       "qddhand.results_table", "qddhand.schema", "qddhand.sim", "qddhand.stability",
       "qddhand.sweep", "qddhand.sweep_bench", "qddhand.sweep_reports", "qddhand.trials",
       "qddhand.tune", "qddhand.virtual", "qddhand.world", "qddhand.world.backend",
       "qddhand.world.bench", "qddhand.world.experiments", "qddhand.world.model",
       "qddhand.world.objects", "qddhand.world.palm_experiments"]


@pytest.mark.parametrize("old", OLD)
def test_every_former_path_imports_as_its_new_module(old):
    if "world" in old:
        pytest.importorskip("mujoco")
    module = importlib.import_module(old)
    new = _moved.new_name(old) or old
    assert module is importlib.import_module(new)
    assert module.__name__ == new and module.__spec__.name == new
    parent, _, child = old.rpartition(".")
    if parent:
        assert getattr(importlib.import_module(parent), child) is module


def test_the_table_names_only_former_paths_and_existing_modules():
    assert set(_moved.MOVED) <= set(OLD)
    for new in _moved.MOVED.values():
        importlib.import_module(new)


def test_names_through_former_paths():
    from qddhand.hand import Recording, load_recording, SCHEMA, CommandRefusedError, SIDES
    from qddhand.world import MujocoBackend, CALIBRATION_POSE  # noqa: F401
    from qddhand.calibration import as_truth, HandTruth, FingerCalibration  # noqa: F401
    from qddhand.ident import excite, report  # report left the package ident moved to

    assert report is importlib.import_module("qddhand.thesis.ident_report")
    assert excite is importlib.import_module("qddhand.studies.ident.excite")

    assert Recording is qh.Recording and load_recording is qh.load_recording
    assert SCHEMA is qh.schema.SCHEMA and CommandRefusedError is qh.CommandRefusedError
    assert SIDES == ("left", "right")
    assert qh.sim.SimBackend is importlib.import_module("qddhand.backends.sim").SimBackend
    assert qh.hand.Hand is qh.Hand and qh.virtual.VirtualHand.__module__ == "qddhand.backends.virtual"


def _run_m(name, *args):
    return subprocess.run([sys.executable, "-m", name, *args], capture_output=True, text=True,
                          timeout=120, cwd=os.path.dirname(__file__))


@pytest.mark.parametrize("old", ["qddhand.protocol_doc", "qddhand.schema", "qddhand.cli"])
def test_python_m_runs_a_former_path(old):
    args = ["--version"] if old == "qddhand.cli" else []
    moved = _run_m(old, *args)
    new = _run_m(_moved.new_name(old), *args)
    assert moved.returncode == 0, moved.stderr
    assert moved.stdout == new.stdout and moved.stdout.strip()


@pytest.mark.parametrize("old", ["qddhand.results_table", "qddhand.virtual", "qddhand.sweep_reports"])
def test_python_m_help_of_a_former_path(old):
    moved = _run_m(old, "--help")
    assert moved.returncode == 0, moved.stderr
    assert "usage:" in moved.stdout
