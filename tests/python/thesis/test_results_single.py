"""Results R1-R6 and R16 (docs/hand.md section 6) on the internal simulated hand: each passes its own
criteria, its metrics are measured (they move when the experiment changes), it writes its
figure, and the CLI prints its JSON form."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from qddhand import cli, experiments, results

SINGLE = ["R1", "R2", "R3", "R4", "R5", "R6", "R16"]


@pytest.fixture(scope="module")
def quick_results() -> dict:
    return {rid: results.get(rid)(quick=True) for rid in SINGLE}


@pytest.mark.parametrize("rid", SINGLE)
def test_result_passes_its_criteria(quick_results: dict, rid: str) -> None:
    res = quick_results[rid]
    assert res.id == rid
    assert res.passed, f"{rid} failed: {res.metrics}"


def test_r1_slope_is_kt(quick_results: dict) -> None:
    m = quick_results["R1"].metrics
    for k in ("slope_motor1", "slope_motor2"):
        assert m[k] == pytest.approx(m["kt"], rel=0.02)


def test_r2_pi_lowers_id(quick_results: dict) -> None:
    m = quick_results["R2"].metrics
    assert m["id_rms_with_pi"] < 0.5 * m["id_rms_without_pi"]


def test_r3_slope_follows_the_commanded_stiffness() -> None:
    # Not a constant: another commanded stiffness gives another slope, within the same 3 %.
    res = experiments.r3_stiffness(quick=True, stiffness=150.0)
    assert res.metrics["slope"] == pytest.approx(150.0, rel=0.03)
    assert res.metrics["force_max_n"] >= 8.2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_r3_holds_across_stiffness_for_several_seeds(seed: int) -> None:
    # R3's criterion (docs/hand.md section 6): the slope within 3 % of ky at 1 N/cm on the hand
    # as built, and at every ky from 50 to 2000 N/m after the hand's own calibration. What moves
    # the as-built slopes: cogging's stiffness at the detents the rotors rest in shares the load
    # with the 2e5 N/m scale (-2 % in this pose), and the current-sense noise; calibration feeds
    # the measured cogging forward, so the calibrated sweep is closer to ky than the as-built one.
    res = experiments.r3_stiffness(quick=True, seed=seed)
    m = res.metrics
    assert m["stiffnesses"] == list(experiments.R3_STIFFNESSES)
    assert min(m["stiffnesses"]) <= 50.0 and max(m["stiffnesses"]) >= 2000.0
    assert m["slope"] == pytest.approx(100.0, rel=0.03)
    for ky, slope in zip(m["stiffnesses"], m["calibrated_slopes"]):
        assert slope == pytest.approx(ky, rel=0.03), (seed, ky)
    assert np.mean(m["calibrated_slope_errors"]) < np.mean(m["slope_errors"])
    assert res.passed


def test_r4_error_falls_with_stiffness(quick_results: dict) -> None:
    m = quick_results["R4"].metrics
    err = m["mean_error_m"][:-1] + [m["cured_mean_error_m"]]
    assert all(a > b for a, b in zip(err, err[1:]))
    assert m["base_max_error_m"] < 0.01
    assert m["oscillation_m"][-1] > 3 * m["oscillation_m"][0]  # the highest stiffness rings
    assert m["cured_oscillation_m"] < m["oscillation_m"][-1] / 3  # more damping cures it
    assert m["motors_only_mean_error_m"] < m["mean_error_m"][0]


def test_r6_without_special_case_is_stuck(quick_results: dict) -> None:
    m = quick_results["R6"].metrics
    assert m["theta2_final_without"] < 0 < m["theta2_final_with"]
    assert m["tau_star_engaged_fraction"] > 0


def test_results_write_their_figures(tmp_path) -> None:
    for rid in ("R1", "R16"):
        path = tmp_path / f"{rid}.png"
        res = results.get(rid)(plot=str(path), quick=True)
        assert path.stat().st_size > 1000
        assert res.plot == str(path)


def test_cli_reproduce_prints_json(capsys) -> None:
    rc = cli.main(["reproduce", "R3", "--json", "--quick"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["id"] == "R3" and out["passed"] is True
    assert out["metrics"]["slope"] == pytest.approx(100.0, rel=0.03)
    assert out["metrics"]["stiffnesses"] == list(experiments.R3_STIFFNESSES)  # what it ran


def test_paths_have_the_thesis_shapes() -> None:
    c = experiments.circle_path(2 * np.pi)
    np.testing.assert_allclose(np.linalg.norm(c - [0.0, 0.06], axis=1), 0.02, rtol=1e-12)
    r = experiments.rectangle_path(8.0, 1.0)
    assert r[:, 0].min() == pytest.approx(-0.02) and r[:, 1].max() == pytest.approx(0.075, abs=1e-4)
    step = np.linalg.norm(np.diff(r, axis=0), axis=1)
    assert step.max() < 2.5 * np.median(step)  # constant speed, no jumps


EXAMPLES = sorted((Path(__file__).resolve().parents[3] / "examples").glob("single_finger_*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_run_and_write_their_figure(script: Path, tmp_path: Path) -> None:
    fig = tmp_path / "fig.png"
    args = ["--seconds", "1.0"] if script.stem == "single_finger_circle" else ["--quick"]
    proc = subprocess.run([sys.executable, str(script), "--plot", str(fig), *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert fig.stat().st_size > 1000
    assert "FAIL" not in proc.stdout
