"""README's results table is written by qddhand.results_table from the results' JSON (the full
comparison runs in tests/python/thesis/test_reproduce_all.py); here its parts, without the runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from qddhand import results, results_table

README = Path(__file__).resolve().parents[3] / "README.md"


def test_readme_holds_one_row_per_result_between_the_markers() -> None:
    rows = results_table.table_in(README.read_text()).splitlines()[2:]
    assert [r.split("|")[1].strip() for r in rows] == results.all_ids()
    assert set(results_table.ROWS) == set(results.all_ids())


def test_a_figure_that_moves_moves_the_row() -> None:
    # A metric the table writes, changed: the rendered row changes, so the README check bites.
    r3 = {"id": "R16", "passed": True,
          "metrics": {"shared_area_m2": 0.00451, "shared_fraction": 0.304}}
    a = results_table.render([r3])
    r3["metrics"]["shared_area_m2"] = 0.00462
    assert results_table.render([r3]) != a
    r3["passed"] = False
    assert "fails its criterion" in results_table.render([r3])


def test_rewrite_replaces_only_the_table() -> None:
    text = README.read_text()
    assert results_table.rewrite(text, results_table.table_in(text)) == text
    with pytest.raises(ValueError, match="markers"):
        results_table.rewrite("no table here", "| x |")
