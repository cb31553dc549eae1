"""The many-trial reports S1-S3 (docs/sweeps.md) in their short (quick) form, through the
registry behind ``qddhand reproduce``, and the Wilson interval they report."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("pandas")
pytest.importorskip("optuna")

from qddhand import cli, results, sweep_reports  # noqa: E402
from qddhand.sweep_reports import wilson  # noqa: E402


def test_wilson_interval() -> None:
    # Wilson's score interval, 95 %: 8 of 10 -> (0.4902, 0.9433); 0 of 10 -> (0, 0.2775);
    # computed by hand from (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n).
    assert wilson(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    lo, hi = wilson(150, 200)
    assert lo < 0.75 < hi and hi - lo < 0.13  # ~ +-1.96 sqrt(0.75 * 0.25 / 200) = +-0.06


def test_reports_are_registered_apart_from_the_thesis_results() -> None:
    assert results.report_ids()[:2] == ["S1", "S2"]
    assert not set(results.report_ids()) & set(results.all_ids())  # --all stays R1-R16


def test_s1_smack_and_snatch_rates(tmp_path, capsys) -> None:
    rc = cli.main(["reproduce", "S1", "--quick", "--json", "--plot", str(tmp_path / "s1.png")])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["passed"] and out["id"] == "S1"
    m = out["metrics"]
    for name in ("ball", "egg", "box"):
        r = m[name]
        assert r["trials"] == m["trials_per_object"] == 6
        assert r["ci95"][0] <= r["rate"] <= r["ci95"][1]
        assert sum(b["n"] for b in r["by_table_height_m"]) == 6 == sum(b["n"] for b in r["by_abs_x_m"])
    # The egg comes down force-limited (R11: 1.5 N) and the ball at full stiffness: its
    # successful snatches squeeze far less than the ball's (R11: 1.6-1.9 N vs 11-15 N).
    if m["egg"]["successes"] and m["ball"]["successes"]:
        assert m["egg"]["mean_peak_force_n"] < 0.5 * m["ball"]["mean_peak_force_n"]
    assert (tmp_path / "s1.png").stat().st_size > 10_000
    assert sweep_reports.render([out]).splitlines()[3].startswith("| S1 | smack-and-snatch")


def test_s2_tuned_circle_beats_the_thesis_gains() -> None:
    res = results.get("S2")(quick=True)
    m = res.metrics
    assert res.passed, m
    assert m["tuned"]["mean_error_m"] < m["thesis"]["mean_error_m"]
    assert m["tuned"]["peak_current_a"] <= m["limits"]["max_current"]
    assert m["trials"] == 10
    # docs/sweeps.md's row is written from these metrics (python -m qddhand.sweep_reports).
    row = sweep_reports.render([res.to_json()]).splitlines()[3]
    assert row.startswith("| S2 |") and f"{m['error_ratio']:.1f}x less error" in row


def test_uart_exchange_time() -> None:
    from qddhand import stability

    # 26 bytes (18 up in SimpleFOC's monitor format, 8 down as a Commander line), 10 bits each
    # at 115200 baud: 2.26 ms.
    assert stability.uart_cycle_s() == pytest.approx(26 * 10 / 115200.0)
    # This project's link: MotorCurrents (16 B) down, a telemetry frame of the default columns
    # (71 B) up at 921600 baud; docs/sweeps.md states the figure.
    from pathlib import Path

    from qddhand import core

    n = core.PROTOCOL_WIRE_SIZES["motor_currents"] + core.PROTOCOL_WIRE_SIZES["telemetry"]
    assert n == 16 + 71
    assert stability.binary_cycle_s() == pytest.approx(n * 10 / 921600.0)
    doc = (Path(__file__).resolve().parents[3] / "docs" / "sweeps.md").read_text()
    assert (f"{n} bytes at 921600 baud, {stability.binary_cycle_s() * 1e3:.2f} ms"
            in " ".join(doc.split()))


def test_host_loop_goes_unstable_where_the_mcu_loop_does_not() -> None:
    from qddhand import stability

    short = {"stiffness": 200.0, "damping": 1.5, "seconds": 1.5}  # the thesis circle's gains
    mcu = stability.trial({**short, "loop": "mcu", "delay": 0.02})
    host_fast = stability.trial({**short, "loop": "host", "delay": 0.001})
    host_slow = stability.trial({**short, "loop": "host", "delay": 0.02})
    # The MCU loop does not see the link: 20 ms only delays its set points. R4's circle at
    # 200 N/m tracks within ~2 mm mean and 0.1 mm oscillation; a host loop polled every 1 ms
    # is close to it, one polled every 20 ms is not (the finger rings or trips).
    assert mcu["stable"] and mcu["mean_error_m"] < 0.004
    assert host_fast["stable"] and host_fast["mean_error_m"] < 0.004
    assert not host_slow["stable"]
    assert host_slow["oscillation_m"] > 10 * mcu["oscillation_m"]


def test_s3_stability_map_quick(tmp_path) -> None:
    res = results.get("S3")(plot=str(tmp_path / "s3.png"), quick=True)
    m = res.metrics
    assert res.passed, m
    assert m["mcu"]["stable"] == m["mcu"]["cells"] == 4
    assert m["host"]["stable"] < m["host"]["cells"]
    assert (tmp_path / "s3.png").stat().st_size > 10_000
    row = sweep_reports.render([res.to_json()]).splitlines()[3]
    assert row.startswith("| S3 |") and f"host loop in {m['host']['stable']} of 4" in row
