"""The full runs behind `qddhand reproduce --all` (the figures README reports), through the
command line a user types: every result of docs/hand.md section 6 passes its criterion, and the JSON
is the documented form, and README's results table is the one these runs write. The other
result tests run the short (``quick``) variants."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from qddhand import results, results_table


def test_reproduce_all_full_runs_pass() -> None:
    out = subprocess.run([sys.executable, "-m", "qddhand.cli", "reproduce", "--all", "--json"],
                         capture_output=True, text=True, timeout=600)
    got = json.loads(out.stdout)
    assert [r["id"] for r in got] == results.all_ids()
    assert [f"R{i}" for i in range(1, 17)] == sorted(results.all_ids(), key=lambda s: int(s[1:]))
    failed = {r["id"]: r["metrics"] for r in got if not r["passed"]}
    assert not failed, failed
    assert out.returncode == 0, out.stderr
    # Numbers in docs come from code: README's table is what results_table writes from this
    # JSON (the runs are deterministic for their seeds), row for row.
    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    want = results_table.render(got).splitlines()
    have = results_table.table_in(readme).splitlines()
    assert have == want, [(h, w) for h, w in zip(have, want) if h != w] or (len(have), len(want))
