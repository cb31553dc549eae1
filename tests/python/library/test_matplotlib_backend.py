"""Writing a figure never changes matplotlib's global backend: in a notebook, a result run with
plot=... must leave inline plotting working (issue 14). Figures are drawn outside pyplot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[3] / "python" / "qddhand"


def test_no_module_of_the_package_switches_the_backend():
    offenders = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                 if "matplotlib.use(" in p.read_text() or "switch_backend" in p.read_text()]
    assert offenders == []


def test_results_and_the_demo_leave_the_backend_and_pyplot_alone(tmp_path):
    code = f"""
import matplotlib
matplotlib.use("svg")  # a user's choice, as %matplotlib inline makes one
import matplotlib.pyplot as plt
from qddhand import results, demo
results.get("R16")(plot={str(tmp_path / 'r16.png')!r}, quick=True)
results.get("R8")(plot={str(tmp_path / 'r8.png')!r}, quick=True)
import qddhand as qh
from qddhand import plot
with qh.Hand.simulated() as hand:
    with hand.record() as rec:
        hand.run(0.2)
plot.timeseries(rec)
plot.animate(rec, {str(tmp_path / 'run.gif')!r})
assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
assert plt.get_fignums() == [], plt.get_fignums()  # nothing left open in pyplot
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().endswith("ok")
    for name in ("r16.png", "r8.png"):
        assert (tmp_path / name).stat().st_size > 10_000
