"""The full runs behind `qddhand reproduce --all` (the figures README reports), through the
command line a user types: every result of docs/hand.md section 6 passes its criterion, and the JSON
is the documented form. The other result tests run the short (``quick``) variants."""

from __future__ import annotations

import json
import subprocess
import sys

from qddhand import results


def test_reproduce_all_full_runs_pass() -> None:
    out = subprocess.run([sys.executable, "-m", "qddhand.cli", "reproduce", "--all", "--json"],
                         capture_output=True, text=True, timeout=600)
    got = json.loads(out.stdout)
    assert [r["id"] for r in got] == results.all_ids()
    assert [f"R{i}" for i in range(1, 17)] == sorted(results.all_ids(), key=lambda s: int(s[1:]))
    failed = {r["id"]: r["metrics"] for r in got if not r["passed"]}
    assert not failed, failed
    assert out.returncode == 0, out.stderr
